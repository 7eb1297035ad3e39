"""Linear segments with parabolic blends (LSPB): the classic C1 tool path, the baseline of the
vibration study (:mod:`longarm.dynamics.study`).

The tool moves along straight segments between the waypoints at constant speed and blends from
one segment's velocity to the next at constant acceleration over ``blend`` seconds centred on each
via time (Craig, *Introduction to Robotics*, §7.3); the motion starts and ends at rest with a
constant-acceleration ramp. Velocity is continuous, acceleration jumps at the start and end of
every blend (C1), jerk is impulsive there (reported as zero between the jumps). A sample
exactly at a jump holds the acceleration after it (the right-hand limit).

Construction: segment ``j`` (waypoint ``j-1`` to ``j``) has a progress ``s_j(t)`` in [0, 1], the
moving average over a window of width ``blend`` of the ramp that goes linearly from 0 to 1
between the segment's via times ``tau_{j-1}``, ``tau_j``. The moving average of a ramp is
exactly the LSPB time law (a parabola over the window around each corner, linear elsewhere). The
via times are ``blend/2``, the interior waypoint times of the through-targets B-spline (the same
centripetal rule), and ``T - blend/2``, so the motion fills ``[0, T]``.

* position: ``p(t) = P_0 + sum_j s_j(t) (P_j - P_{j-1})``;
* orientation: ``R(t) = R_0 prod_j exp(s_j(t) Omega_j)`` with ``Omega_j = log(R_{j-1}^T R_j)``
  (each segment a constant-axis rotation, blended like the position: unit quaternions by
  construction); angular velocity ``omega_j = omega_{j-1} + R_{j-1}(t) s_j' Omega_j`` and
  acceleration ``alpha_j = alpha_{j-1} + omega_{j-1} x (R_{j-1} s_j' Omega_j) +
  R_{j-1} s_j'' Omega_j``, world axes.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from longarm.errors import InputError
from longarm.geometry.rotations import (
    exp_so3,
    matrix_to_quat_wxyz,
    quat_wxyz_conjugate,
    quat_wxyz_multiply,
    quat_wxyz_to_matrix,
    quat_wxyz_to_rotvec,
)
from longarm.path.samples import PathSamples, check_path_times, sample_times
from longarm.path.tool_path import BSplinePath
from longarm.path.waypoints import Waypoint

__all__ = ["DEFAULT_BLEND_FRACTION", "LSPBPath"]

#: Blend (acceleration) time as a fraction of the duration: 2 s of the paper's 12 s, about the
#: 1.5-2 s a large hydraulic joint takes to reach full speed (long_arm.toml, joint limits). A
#: fixed fraction makes a change of duration a pure time scaling, as for the B-splines.
DEFAULT_BLEND_FRACTION = 1.0 / 6.0


class LSPBPath:
    """Straight segments through the waypoints with parabolic blends (C1), at rest at both ends.

    Implements :class:`longarm.path.ToolPath` (:meth:`at`, :meth:`sample`, ``duration``,
    ``path_interval``), with the same semantics as :class:`~longarm.path.BSplinePath`.

    Args:
        waypoints: at least two :class:`~longarm.path.Waypoint` (positions [m], orientations).
        duration: T [s].
        blend: blend time [s] (default ``DEFAULT_BLEND_FRACTION * duration``); every segment
            must last at least one blend between its via times.

    Raises:
        InputError: bad duration or blend, or a blend longer than a segment.
    """

    def __init__(
        self,
        waypoints: Sequence[Waypoint],
        duration: float = 12.0,
        blend: float | None = None,
    ) -> None:
        if blend is None and isinstance(duration, int | float | np.number):
            blend = DEFAULT_BLEND_FRACTION * duration
        for name, value in (("duration", duration), ("blend", blend)):
            if (
                isinstance(value, bool)
                or not isinstance(value, int | float | np.number)
                or not np.isfinite(value)
                or value <= 0
            ):
                raise InputError(
                    f"{name} must be a finite number > 0 [s], got {value!r}",
                    value=value,
                    field=name,
                )
        through = BSplinePath(waypoints, float(duration), through=True, orientation="so3")
        self._duration = T = float(duration)
        self._blend = tb = float(blend)
        times = through.waypoint_times
        assert times is not None  # through=True
        tau = times.copy()
        tau[0], tau[-1] = tb / 2.0, T - tb / 2.0
        spans = np.diff(tau)
        if np.any(spans < tb):
            j = int(np.argmin(spans))
            raise InputError(
                f"blend {tb:g} s is longer than segment {j + 1} ({spans[j]:.3g} s between its via "
                "times): use a shorter blend or a longer duration",
                value=blend,
                field="blend",
            )
        self._tau = tau
        wps = through.waypoints
        self._waypoints = wps
        self._pos = np.array([w.position for w in wps])
        quats = np.array([w.quat_wxyz for w in wps])
        self._q0 = quats[0]
        self._R0 = quat_wxyz_to_matrix(quats[0])
        rel = quat_wxyz_multiply(quat_wxyz_conjugate(quats[:-1]), quats[1:])
        self._omega = quat_wxyz_to_rotvec(rel).reshape(-1, 3)

    @property
    def duration(self) -> float:
        """T [s]."""
        return self._duration

    @property
    def path_interval(self) -> tuple[float, float]:
        """``(0.0, duration)`` [s]: the times :meth:`at` accepts."""
        return (0.0, self._duration)

    @property
    def blend(self) -> float:
        """Blend time [s]."""
        return self._blend

    @property
    def via_times(self) -> np.ndarray:
        """(M,) the corners of the linear segments [s] (the first and last are blend/2 in)."""
        return self._tau.copy()

    @property
    def waypoints(self) -> tuple[Waypoint, ...]:
        return self._waypoints

    def __repr__(self) -> str:
        return (
            f"LSPBPath({len(self._waypoints)} waypoints, duration={self._duration:g} s, "
            f"blend={self._blend:g} s)"
        )

    def _progress(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(s, s', s'')`` of every segment, (M-1, N) each [-, 1/s, 1/s^2]."""
        h = self._blend / 2.0
        a, b = self._tau[:-1, None], self._tau[1:, None]
        d = b - a

        def ramp_integral(u: np.ndarray) -> np.ndarray:
            x = np.clip(u - a, 0.0, d)
            return x * x / (2.0 * d) + np.maximum(u - b, 0.0)

        def ramp(u: np.ndarray) -> np.ndarray:
            return np.clip((u - a) / d, 0.0, 1.0)

        def slope(u: np.ndarray) -> np.ndarray:
            return np.where((u >= a) & (u < b), 1.0 / d, 0.0)

        tb = self._blend
        lo, hi = t[None, :] - h, t[None, :] + h
        s = (ramp_integral(hi) - ramp_integral(lo)) / tb
        return s, (ramp(hi) - ramp(lo)) / tb, (slope(hi) - slope(lo)) / tb

    def sample(self, dt: float = 1e-3) -> PathSamples:
        """The path every ``dt`` [s] from 0 to the duration, both ends included (the last step
        shorter when ``dt`` does not divide the duration)."""
        return self.at(sample_times(self._duration, dt))

    def at(self, times: Any) -> PathSamples:
        """The path at ``times`` [s] (scalar or (N,), any order, within [0, duration])."""
        t = check_path_times(times, self._duration)
        s, ds, dds = self._progress(t)
        delta = np.diff(self._pos, axis=0)  # (M-1, 3)
        position = self._pos[0] + s.T @ delta
        velocity = ds.T @ delta
        acceleration = dds.T @ delta
        R = np.broadcast_to(self._R0, (t.size, 3, 3)).copy()
        w = np.zeros((t.size, 3))
        al = np.zeros((t.size, 3))
        for j, om in enumerate(self._omega):
            rate = np.einsum("nij,j->ni", R, om)  # R_{j-1} Omega_j, world axes
            al += np.cross(w, rate * ds[j][:, None]) + rate * dds[j][:, None]
            w += rate * ds[j][:, None]
            R = R @ exp_so3(s[j][:, None] * om[None, :])
        quat = matrix_to_quat_wxyz(R)
        flips = np.cumsum(np.r_[0, (np.einsum("ni,ni->n", quat[1:], quat[:-1]) < 0)]) % 2
        quat[flips == 1] *= -1.0
        if quat[0] @ self._q0 < 0:
            quat = -quat
        return PathSamples(
            t=t,
            position=position,
            velocity=velocity,
            acceleration=acceleration,
            jerk=np.zeros_like(position),
            quat_wxyz=quat,
            angular_velocity=w,
            angular_acceleration=al,
        )
