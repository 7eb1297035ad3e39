"""``longarm bench path``: sampling the paper's path, longarm next to scipy, in one process.

Job: the 12,001 samples of the paper's path (Eq. 7 targets, T_end = 12 s, dt = 1 ms, quartic)
with every field: position, velocity, acceleration, jerk [m, m/s, m/s^2, m/s^3], ``quat_wxyz``,
angular velocity and acceleration [rad/s, rad/s^2], world axes. Rows (what each computes):

Axis-angle orientation (the paper's method):

- ``longarm``: :meth:`BSplinePath.sample` with ``orientation="axis-angle"``.
- ``scipy, same job`` (the headline): one 7-channel quartic ``scipy.interpolate.BSpline`` on
  the same knots and control points (position and angle/axis) with its derivatives 1-3 (the
  derivative splines built once, outside the timing), then the same Eq. 14 and rate formulas
  (:func:`longarm.path.orientation.axis_angle_eval`). Same outputs to rounding.
- ``scipy, spline only``: that 7-channel ``BSpline`` and its three derivatives alone, the lower
  bound of scipy's share of the job (no quaternions, no rates).

SO(3) orientation, and scipy's own rotation interpolant:

- ``longarm``: :meth:`BSplinePath.sample` with ``orientation="so3"``.
- ``scipy, RotationSpline``: a 3-channel ``BSpline`` for the position (derivatives 0-3) and
  ``scipy.spatial.transform.RotationSpline`` through the three orientations at t = 0, 6, 12 s
  with its rate and acceleration, turned to world axes (``R @ rate``) as longarm reports them.
  scipy has no cumulative B-spline on SO(3): this is its like-for-like orientation spline, a
  different interpolant (a cubic through the targets, not at rest at the ends); it equals
  longarm's orientation at t = 0 and T only.

Fairness: every row gets the same warm-up (``--warmup`` calls), the same repeats, interleaved
round-robin so that drifts hit all of them alike, and one thread: the process is pinned to a
single CPU (``os.sched_setaffinity``) for the timing, and the BLAS pools are limited to 1 thread
with ``threadpoolctl`` where it is installed. Times are the best (and the median) of
``--repeats``; a ratio is the peer's best time / longarm's.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import statistics
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from longarm.path import bspline
from longarm.path.orientation import axis_angle_eval, axis_angle_targets
from longarm.path.samples import PathSamples
from longarm.path.tool_path import BSplinePath
from longarm.path.waypoints import paper_waypoints

__all__ = ["AGREEMENT", "Row", "main", "run", "single_thread"]

#: Stated accuracy of each peer against longarm (what ``tests/test_bench_path.py`` checks):
#: the same spline and formulas evaluated another way agree to rounding, relative to the
#: largest magnitude of each field (and 1).
AGREEMENT = 1e-12


@dataclass
class Row:
    """One timed job: its label, what it computes, times [s] and its outputs."""

    key: str
    label: str
    computes: str
    job: Callable[[], Any]
    times: list[float]

    @property
    def best(self) -> float:
        return min(self.times)

    @property
    def median(self) -> float:
        return statistics.median(self.times)


@contextlib.contextmanager
def single_thread() -> Iterator[str]:
    """Run the block on one CPU with 1-thread BLAS pools; yields how that was done."""
    how = []
    limiter: Any = contextlib.nullcontext()
    try:
        from threadpoolctl import threadpool_limits

        limiter = threadpool_limits(1)
        how.append("BLAS pools limited to 1 thread (threadpoolctl)")
    except ImportError:
        how.append("threadpoolctl not installed: BLAS pools left as they are")
    old = None
    if hasattr(os, "sched_getaffinity"):
        old = os.sched_getaffinity(0)
        cpu = min(old)
        os.sched_setaffinity(0, {cpu})
        how.insert(0, f"process pinned to CPU {cpu} (os.sched_setaffinity)")
    else:  # pragma: no cover - not Linux
        how.insert(0, "CPU pinning not available on this OS")
    try:
        with limiter:
            yield "; ".join(how)
    finally:
        if old is not None:
            os.sched_setaffinity(0, old)


def _scipy_jobs(dt: float) -> dict[str, Callable[[], dict[str, np.ndarray]]]:
    """The scipy peers, built once (splines, derivatives, rotation spline); each returns its
    fields (world axes, ``quat_wxyz``) as (N, k) arrays."""
    from scipy.interpolate import BSpline
    from scipy.spatial.transform import Rotation, RotationSpline

    wps = paper_waypoints()
    T = 12.0
    n = round(T / dt)
    t = np.arange(n + 1) * dt
    t[-1] = T
    quats = np.array([w.quat_wxyz for w in wps])
    channels = np.hstack([np.array([w.position for w in wps]), axis_angle_targets(quats)])
    ctrl = bspline.repeat_end_points(channels, 4)
    knots = bspline.uniform_knots(ctrl.shape[0], 4, T)
    spl = BSpline(knots, ctrl, 4, extrapolate=False)
    d1, d2, d3 = spl.derivative(1), spl.derivative(2), spl.derivative(3)
    pos = BSpline(knots, ctrl[:, :3], 4, extrapolate=False)
    p1, p2, p3 = pos.derivative(1), pos.derivative(2), pos.derivative(3)
    rot = RotationSpline([0.0, T / 2, T], Rotation.from_quat(quats[:, [1, 2, 3, 0]]))
    q0 = quats[0]
    sign = (
        1.0
        if np.cos(channels[0, 3] / 2) * q0[0]
        + np.sin(channels[0, 3] / 2) * (channels[0, 4:] @ q0[1:])
        >= 0
        else -1.0
    )

    def spline_only() -> dict[str, np.ndarray]:
        c, c1, c2, c3 = spl(t), d1(t), d2(t), d3(t)
        return {"position": c[:, :3], "velocity": c1[:, :3], "acceleration": c2[:, :3],
                "jerk": c3[:, :3], "channels": c}  # fmt: skip

    def same_job() -> dict[str, np.ndarray]:
        c, c1, c2, c3 = spl(t), d1(t), d2(t), d3(t)
        q, w, al = axis_angle_eval(c[:, 3:].T, c1[:, 3:].T, c2[:, 3:].T)
        return {"position": c[:, :3], "velocity": c1[:, :3], "acceleration": c2[:, :3],
                "jerk": c3[:, :3], "quat_wxyz": sign * q.T, "angular_velocity": w.T,
                "angular_acceleration": al.T}  # fmt: skip

    def rotation_spline() -> dict[str, np.ndarray]:
        r = rot(t)
        xyzw = r.as_quat()
        return {"position": pos(t), "velocity": p1(t), "acceleration": p2(t), "jerk": p3(t),
                "quat_wxyz": xyzw[:, [3, 0, 1, 2]], "angular_velocity": r.apply(rot(t, 1)),
                "angular_acceleration": r.apply(rot(t, 2))}  # fmt: skip

    return {"same": same_job, "spline": spline_only, "rotspline": rotation_spline}


def _fields(s: PathSamples) -> dict[str, np.ndarray]:
    return {
        "position": s.position,
        "velocity": s.velocity,
        "acceleration": s.acceleration,
        "jerk": s.jerk,
        "quat_wxyz": s.quat_wxyz,
        "angular_velocity": s.angular_velocity,
        "angular_acceleration": s.angular_acceleration,
    }


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / max(1.0, float(np.abs(b).max())))


def agreement(dt: float = 1e-3) -> dict[str, dict[str, float]]:
    """Each peer's largest difference from longarm, field by field (relative to max(1, |x|));
    for the RotationSpline peer only what should agree: the position fields, the quaternion at
    both ends, and (for information) its largest angle from longarm's so3 orientation [rad] and
    its angular speed at t = 0 [rad/s] (longarm's is 0)."""
    jobs = _scipy_jobs(dt)
    aa = _fields(BSplinePath(paper_waypoints(), 12.0).sample(dt))
    so3 = _fields(BSplinePath(paper_waypoints(), 12.0, orientation="so3").sample(dt))
    out: dict[str, dict[str, float]] = {}
    same = jobs["same"]()
    out["same"] = {k: _rel(same[k], aa[k]) for k in aa}
    spl = jobs["spline"]()
    out["spline"] = {k: _rel(spl[k], aa[k]) for k in ("position", "velocity", "acceleration")}
    rs = jobs["rotspline"]()
    r = {k: _rel(rs[k], so3[k]) for k in ("position", "velocity", "acceleration", "jerk")}
    ends = [0, -1]
    dots = np.abs(np.sum(rs["quat_wxyz"][ends] * so3["quat_wxyz"][ends], axis=1))
    r["quat_wxyz_ends"] = float(np.abs(1.0 - dots).max())
    cosang = np.clip(np.abs(np.sum(rs["quat_wxyz"] * so3["quat_wxyz"], axis=1)), 0.0, 1.0)
    r["max_angle_from_longarm_rad"] = float(2.0 * np.arccos(cosang).max())
    r["angular_speed_at_0"] = float(np.linalg.norm(rs["angular_velocity"][0]))
    out["rotspline"] = r
    return out


def run(repeats: int = 20, dt: float = 1e-3, warmup: int = 5) -> dict[str, Any]:
    """Time every row (same warm-up, repeats interleaved, one thread); returns the rows, the
    ratios (peer best / longarm best) and how one thread was ensured."""
    jobs = _scipy_jobs(dt)
    aa = BSplinePath(paper_waypoints(), duration=12.0, orientation="axis-angle")
    so3 = BSplinePath(paper_waypoints(), duration=12.0, orientation="so3")
    rows = [
        Row("longarm_aa", "longarm BSplinePath.sample, axis-angle", "all 7 fields",
            lambda: aa.sample(dt), []),
        Row("scipy_same", "scipy BSpline 7-ch + d1-d3, then the same Eq. 14 + rates",
            "all 7 fields (same spline, same formulas)", jobs["same"], []),
        Row("scipy_spline", "scipy BSpline 7-ch + d1-d3 only (lower bound)",
            "7 channels x 4 orders, no quaternion or rates", jobs["spline"], []),
        Row("longarm_so3", "longarm BSplinePath.sample, so3", "all 7 fields",
            lambda: so3.sample(dt), []),
        Row("scipy_rotspline", "scipy BSpline 3-ch + d1-d3 + RotationSpline + rate + accel",
            "all 7 fields (another orientation interpolant)", jobs["rotspline"], []),
    ]  # fmt: skip
    with single_thread() as threads:
        for _ in range(max(0, warmup)):
            for row in rows:
                row.job()
        for _ in range(max(1, repeats)):
            for row in rows:
                t0 = time.perf_counter()
                row.job()
                row.times.append(time.perf_counter() - t0)
    by = {r.key: r for r in rows}
    ratios = {
        "scipy_same / longarm_aa": by["scipy_same"].best / by["longarm_aa"].best,
        "scipy_spline / longarm_aa": by["scipy_spline"].best / by["longarm_aa"].best,
        "scipy_rotspline / longarm_aa": by["scipy_rotspline"].best / by["longarm_aa"].best,
        "scipy_rotspline / longarm_so3": by["scipy_rotspline"].best / by["longarm_so3"].best,
        "longarm_so3 / longarm_aa": by["longarm_so3"].best / by["longarm_aa"].best,
    }
    return {"samples": aa.sample(dt).t.size, "rows": rows, "ratios": ratios, "threads": threads}


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print the table; returns the exit status."""
    parser = argparse.ArgumentParser(
        prog="longarm bench path",
        description="Sample the paper's path with every field: longarm vs scipy, side by side.",
    )
    parser.add_argument("--repeats", type=int, default=30, help="timed runs of each row (30)")
    parser.add_argument("--warmup", type=int, default=5, help="untimed runs of each row (5)")
    parser.add_argument("--dt", type=float, default=1e-3, help="sampling step [s] (0.001)")
    args = parser.parse_args(argv)
    if args.repeats < 1 or args.warmup < 0 or not np.isfinite(args.dt) or args.dt <= 0:
        parser.error("--repeats must be >= 1, --warmup >= 0 and --dt > 0")
    try:
        import scipy  # noqa: F401
    except ImportError:  # pragma: no cover - scipy is a core dependency
        print("longarm bench path needs scipy: pip install scipy")
        return 2
    r = run(args.repeats, args.dt, args.warmup)
    n = int(r["samples"])
    print(
        f"longarm bench path: {n:,} samples of the paper's path (T_end = 12 s, dt = {args.dt:g} s), "
        f"every field; {args.warmup} warm-up + {args.repeats} interleaved runs per row"
    )
    print(f"  one thread: {r['threads']}")
    print(f"  {'row':<62} {'best [ms]':>10} {'median [ms]':>12}  computes")
    for row in r["rows"]:
        print(
            f"  {row.label:<62} {row.best * 1e3:>10.3f} {row.median * 1e3:>12.3f}  {row.computes}"
        )
    ratios = r["ratios"]
    print("  ratios (best times):")
    print(f"    ratio scipy / longarm: {ratios['scipy_same / longarm_aa']:.1f}x  (headline: "
          "axis-angle, the same spline and formulas)")  # fmt: skip
    print(f"    scipy spline only / longarm axis-angle: {ratios['scipy_spline / longarm_aa']:.2f}x"
          "  (target > 1)")  # fmt: skip
    print(f"    scipy RotationSpline job / longarm so3: "
          f"{ratios['scipy_rotspline / longarm_so3']:.2f}x  (target >= 4)")  # fmt: skip
    print(f"    scipy RotationSpline job / longarm axis-angle: "
          f"{ratios['scipy_rotspline / longarm_aa']:.2f}x  (a different interpolant)")  # fmt: skip
    print(f"    longarm so3 / longarm axis-angle: {ratios['longarm_so3 / longarm_aa']:.2f}x")
    agree = agreement(args.dt)
    same = max(agree["same"].values())
    rs = agree["rotspline"]
    print(
        f"  agreement with longarm: same job {same:.1e} (every field, relative); spline only "
        f"{max(agree['spline'].values()):.1e}; RotationSpline: positions "
        f"{max(rs[k] for k in ('position', 'velocity', 'acceleration', 'jerk')):.1e}, "
        f"quaternion at the ends {rs['quat_wxyz_ends']:.1e}, up to "
        f"{np.degrees(rs['max_angle_from_longarm_rad']):.1f} deg from longarm's so3 in between, "
        f"|omega(0)| = {rs['angular_speed_at_0']:.3f} rad/s (longarm: 0)"
    )
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
