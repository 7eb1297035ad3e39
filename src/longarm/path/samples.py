"""What every tool path gives: :class:`PathSamples`, and the :class:`ToolPath` protocol.

A tool path is a map from time ``t`` in its path interval ``[0, duration]`` [s] to the tool pose
``T_world_tool`` and its first derivatives (as toppra's ``path(s, order)`` on
``path_interval``, with time as the parameter). :class:`longarm.path.BSplinePath` and
:class:`longarm.path.LSPBPath` implement it; code downstream (the IK, the joint trajectory, the
vibration study) needs nothing else.

Semantics every implementation keeps (checked for both in ``tests/test_tool_path_protocol.py``):

* ``at(t)`` accepts a scalar or an (N,) array of times in ``[0, duration]``, in any order, and
  returns :class:`PathSamples` with N rows, in the order given;
* ``sample(dt)`` is ``at`` on ``0, dt, 2 dt, ...`` and the duration (the last step shorter when
  ``dt`` does not divide it): :func:`sample_times`;
* the path starts and ends at rest (velocity and angular velocity zero at both ends).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from longarm._util.checks import as_finite_array
from longarm.errors import InputError
from longarm.geometry.rotations import quat_wxyz_to_matrix

__all__ = ["PathSamples", "ToolPath", "check_path_times", "sample_times"]

#: Times within this fraction of the duration outside [0, duration] are clamped, not refused.
TIME_SLACK = 1e-9


@dataclass(frozen=True, eq=False)
class PathSamples:
    """The tool path at N times; every vector in world axes.

    Attributes:
        t: (N,) times [s].
        position: (N, 3) [m]; velocity (N, 3) [m/s]; acceleration (N, 3) [m/s^2];
            jerk (N, 3) [m/s^3].
        quat_wxyz: (N, 4) unit ``q_world_tool``, continuous in time (no sign flips); its sign at
            t = 0 is the first waypoint's.
        angular_velocity: (N, 3) [rad/s]; angular_acceleration: (N, 3) [rad/s^2], the tool's
            (``dR/dt = [omega]x R``), not derivatives of any angle.
    """

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    quat_wxyz: np.ndarray
    angular_velocity: np.ndarray
    angular_acceleration: np.ndarray

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def R_world_tool(self) -> np.ndarray:
        """(N, 3, 3) tool orientation matrices; column 2 is the tool z axis in world axes."""
        return quat_wxyz_to_matrix(self.quat_wxyz).reshape(-1, 3, 3)

    @property
    def T_world_tool(self) -> np.ndarray:
        """(N, 4, 4) tool poses in the world [m] (what the IK takes)."""
        T = np.zeros((len(self), 4, 4))
        T[:, :3, :3] = self.R_world_tool
        T[:, :3, 3] = self.position
        T[:, 3, 3] = 1.0
        return T


@runtime_checkable
class ToolPath(Protocol):
    """A 6-DoF tool path on the time interval ``[0, duration]`` [s] (see the module docstring)."""

    @property
    def duration(self) -> float:
        """T [s]: the path runs from t = 0 to t = T."""
        ...

    @property
    def path_interval(self) -> tuple[float, float]:
        """``(0.0, duration)`` [s], the domain of :meth:`at`."""
        ...

    def at(self, times: Any) -> PathSamples:
        """The path at ``times`` [s] (scalar or (N,), any order, in the path interval)."""
        ...

    def sample(self, dt: float = 1e-3) -> PathSamples:
        """The path every ``dt`` [s] from 0 to the duration, both ends included."""
        ...


def sample_times(duration: float, dt: Any) -> np.ndarray:
    """``0, dt, 2 dt, ...`` and ``duration`` [s] (the last step shorter when ``dt`` does not
    divide it; Eq. 11 gives 12,001 times for the paper's 12 s at 1 ms).

    Raises:
        InputError: ``dt`` is not a finite number > 0 (``field="dt"``).
    """
    if (
        isinstance(dt, bool)
        or not isinstance(dt, int | float | np.number)
        or not np.isfinite(dt)
        or dt <= 0
    ):
        raise InputError(f"dt must be a finite number > 0 [s], got {dt!r}", value=dt, field="dt")
    T = float(duration)
    n = int(np.floor(T / dt + 1e-9))
    t = np.arange(n + 1) * float(dt)
    if T - t[-1] > TIME_SLACK * T:
        t = np.append(t, T)
    else:
        t[-1] = T
    return t


def check_path_times(times: Any, duration: float) -> np.ndarray:
    """``times`` [s] as a finite (N,) array inside ``[0, duration]`` (up to rounding, clamped).

    Raises:
        InputError: a time is not finite or lies outside the path interval (``field="times"``).
    """
    t = as_finite_array(times, "times").reshape(-1)
    T = float(duration)
    slack = TIME_SLACK * T
    bad = np.flatnonzero((t < -slack) | (t > T + slack))
    if bad.size:
        raise InputError(
            f"times must lie in [0, {T:g}] s, got {t[int(bad[0])]:g}",
            value=times,
            field="times",
        )
    return np.clip(t, 0.0, T)
