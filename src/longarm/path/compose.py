"""Tool paths made of tool paths: one after another (:class:`PathSequence`), or a time window of
one (:class:`PathWindow`).

A :class:`PathSequence` is the natural way to say "move here, stop, then move on there": each
piece is a :class:`~longarm.path.samples.ToolPath` (so it starts and ends at rest), and each
starts at the pose where the one before it ends. Where a stop lies exactly on a singularity
(say the wrist centre on the joint-1 axis) and the path leaves it in another direction than it
came, the arm must turn its free joint while the tool stands still: :func:`longarm.trajectory.
retime` plans that self-motion.

A :class:`PathWindow` is a part ``[t0, t1]`` of a path, in its own time from 0; it starts and
ends at rest only where the path does there (the re-timing uses windows between stops).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import fields, replace
from typing import Any

import numpy as np

from longarm.errors import InputError
from longarm.geometry.rotations import rotation_angle_between
from longarm.path.samples import PathSamples, ToolPath, check_path_times, sample_times

__all__ = ["JOIN_TOL", "PathSequence", "PathWindow"]

#: Two pieces of a sequence join where the first ends: positions within this [m] (relative to
#: the size of the coordinates when they exceed 1 m) and orientations within this [rad]; both
#: are at rest there within this [m/s, rad/s].
JOIN_TOL = 1e-9

#: The per-sample fields of PathSamples besides its times.
_FIELDS = tuple(f.name for f in fields(PathSamples) if f.name != "t")


def _rows(samples: list[PathSamples], order: np.ndarray, t: np.ndarray) -> PathSamples:
    """Samples of several pieces, stacked, back into the order the times were asked in."""
    fields = {f: np.concatenate([getattr(s, f) for s in samples])[order] for f in _FIELDS}
    return PathSamples(t=t, **fields)


class PathWindow:
    """The part ``[t0, t1]`` [s] of ``path`` as a tool path on ``[0, t1 - t0]``: its sample at
    time ``t`` is the path's at ``t0 + t`` (with ``t`` as its time)."""

    def __init__(self, path: ToolPath, t0: float, t1: float) -> None:
        if not (0.0 <= t0 < t1 <= path.duration):
            raise InputError(
                f"a path window must lie in [0, {path.duration:g}] s with t0 < t1, got "
                f"[{t0!r}, {t1!r}]",
                value=(t0, t1),
                field="window",
            )
        self.path, self.t0, self.t1 = path, float(t0), float(t1)

    @property
    def duration(self) -> float:
        """t1 - t0 [s]."""
        return self.t1 - self.t0

    @property
    def path_interval(self) -> tuple[float, float]:
        """``(0.0, duration)`` [s]."""
        return (0.0, self.duration)

    def at(self, times: Any) -> PathSamples:
        """The window at ``times`` [s] of its own (scalar or (N,), in [0, duration])."""
        t = check_path_times(times, self.duration)
        inner = np.clip(self.t0 + t, self.t0, self.t1)
        return replace(self.path.at(inner), t=t)

    def sample(self, dt: float = 1e-3) -> PathSamples:
        """The window every ``dt`` [s], both ends included."""
        return self.at(sample_times(self.duration, dt))


class PathSequence:
    """Tool paths one after another: piece ``k`` runs on ``[T_k, T_k + duration_k]`` [s], with
    ``T_k`` the sum of the durations before it. Each piece is at rest at its ends (the
    :class:`~longarm.path.samples.ToolPath` promise), so the sequence stops at every join; the
    quaternions are kept continuous across the joins (sign).

    Raises:
        InputError: fewer than one piece, a piece that is not a tool path, or two pieces that do
            not meet (the position or orientation gap, or the speed, at the join).
    """

    def __init__(self, paths: Sequence[ToolPath]) -> None:
        pieces = list(paths) if isinstance(paths, Sequence) else []
        if not pieces:
            raise InputError(
                f"a path sequence needs a list of one or more tool paths, got {paths!r}",
                value=paths,
                field="paths",
            )
        for k, p in enumerate(pieces):
            if not isinstance(p, ToolPath):
                raise InputError(
                    f"paths[{k}] is not a tool path (it needs duration, path_interval, at, "
                    f"sample): got {type(p).__name__}",
                    value=p,
                    field=f"paths[{k}]",
                )
        self._pieces = tuple(pieces)
        durations = np.array([float(p.duration) for p in pieces])
        self._starts = np.concatenate([[0.0], np.cumsum(durations)])
        self._signs = np.ones(len(pieces))
        for k in range(1, len(pieces)):
            self._signs[k] = self._check_join(k)

    def _check_join(self, k: int) -> float:
        """The quaternion sign that makes piece k continuous with piece k-1 (after checking that
        they meet at rest)."""
        a = self._pieces[k - 1].at(self._pieces[k - 1].duration)
        b = self._pieces[k].at(0.0)
        scale = max(1.0, float(np.abs(a.position).max()))
        gap = float(np.linalg.norm(a.position[0] - b.position[0]))
        angle = float(rotation_angle_between(a.quat_wxyz[0], b.quat_wxyz[0]))
        speed = max(
            float(np.linalg.norm(x[0]))
            for x in (a.velocity, b.velocity, a.angular_velocity, b.angular_velocity)
        )
        if gap > JOIN_TOL * scale or angle > JOIN_TOL or speed > JOIN_TOL:
            raise InputError(
                f"paths[{k}] must start where paths[{k - 1}] ends, both at rest: the gap is "
                f"{gap:.3g} m and {angle:.3g} rad, the speed there {speed:.3g} (expected "
                f"<= {JOIN_TOL:g})",
                value=(gap, angle, speed),
                field=f"paths[{k}]",
            )
        sign = float(np.sign(np.dot(a.quat_wxyz[0], b.quat_wxyz[0]))) or 1.0
        return sign * self._signs[k - 1]

    @property
    def pieces(self) -> tuple[ToolPath, ...]:
        """The paths, in order."""
        return self._pieces

    @property
    def joins(self) -> np.ndarray:
        """(K-1,) the times [s] where one piece ends and the next starts (the tool at rest)."""
        return self._starts[1:-1].copy()

    @property
    def duration(self) -> float:
        """The sum of the pieces' durations [s]."""
        return float(self._starts[-1])

    @property
    def path_interval(self) -> tuple[float, float]:
        """``(0.0, duration)`` [s]."""
        return (0.0, self.duration)

    def at(self, times: Any) -> PathSamples:
        """The sequence at ``times`` [s] (scalar or (N,), any order, in [0, duration]); a time
        on a join takes the later piece (the same pose, at rest)."""
        t = check_path_times(times, self.duration)
        k = np.clip(np.searchsorted(self._starts, t, side="right") - 1, 0, len(self._pieces) - 1)
        parts, index = [], []
        for i in np.unique(k):
            rows = np.flatnonzero(k == i)
            local = np.clip(t[rows] - self._starts[i], 0.0, self._pieces[i].duration)
            s = self._pieces[i].at(local)
            if self._signs[i] < 0:
                s = replace(s, quat_wxyz=-s.quat_wxyz)
            parts.append(s)
            index.append(rows)
        order = np.argsort(np.concatenate(index), kind="stable")
        return _rows(parts, order, t)

    def sample(self, dt: float = 1e-3) -> PathSamples:
        """The sequence every ``dt`` [s] from 0 to the duration, both ends included."""
        return self.at(sample_times(self.duration, dt))
