"""``longarm bench path``: sampling the paper's path, longarm next to scipy, in one process.

Job: the 12,001 samples of the paper's path (Eq. 7 targets, T_end = 12 s, dt = 1 ms, quartic,
the paper's axis-angle orientation) with every field.

- longarm: :meth:`BSplinePath.sample` — position, velocity, acceleration, jerk, quaternion,
  angular velocity and angular acceleration (world axes).
- scipy: ``scipy.interpolate.BSpline`` of degree 4 on the same knots and control points (all
  seven channels: position and angle/axis) with its first two derivatives, plus
  ``scipy.spatial.transform.RotationSpline`` through the same three orientations (at t = 0, 6,
  12 s) with its rate and acceleration. scipy's spline is checked to give longarm's positions.

Times are the best of ``--repeats`` interleaved runs; the ratio is scipy's time / longarm's.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np

from longarm.path import bspline
from longarm.path.orientation import axis_angle_targets as _axis_angle_targets
from longarm.path.tool_path import BSplinePath
from longarm.path.waypoints import paper_waypoints

__all__ = ["main", "run"]


def _timed(f: Callable[[], object]) -> float:
    t0 = time.perf_counter()
    f()
    return time.perf_counter() - t0


def run(repeats: int = 20, dt: float = 1e-3, orientation: str = "axis-angle") -> dict[str, float]:
    """Time both sides; returns seconds per job and the ratio (and the position mismatch [m])."""
    from scipy.interpolate import BSpline
    from scipy.spatial.transform import Rotation, RotationSpline

    wps = paper_waypoints()
    path = BSplinePath(wps, duration=12.0, orientation=orientation)
    t = path.sample(dt).t
    quats = np.array([w.quat_wxyz for w in wps])
    channels = np.hstack([np.array([w.position for w in wps]), _axis_angle_targets(quats)])
    ctrl = bspline.repeat_end_points(channels, 4)
    knots = bspline.uniform_knots(ctrl.shape[0], 4, 12.0)
    spl = BSpline(knots, ctrl, 4, extrapolate=False)
    d1, d2 = spl.derivative(1), spl.derivative(2)
    rot = RotationSpline([0.0, 6.0, 12.0], Rotation.from_quat(quats[:, [1, 2, 3, 0]]))

    def scipy_job() -> tuple[np.ndarray, ...]:
        return spl(t), d1(t), d2(t), rot(t).as_quat(), rot(t, 1), rot(t, 2)

    def longarm_job() -> object:
        return path.sample(dt)

    mismatch = float(np.abs(spl(t)[:, :3] - path.sample(dt).position).max())
    best_l = best_s = np.inf
    for _ in range(max(1, repeats)):
        best_l = min(best_l, _timed(longarm_job))
        best_s = min(best_s, _timed(scipy_job))
    return {
        "samples": float(t.size),
        "longarm_s": best_l,
        "scipy_s": best_s,
        "ratio": best_s / best_l,
        "position_mismatch_m": mismatch,
    }


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print the table; returns the exit status."""
    parser = argparse.ArgumentParser(
        prog="longarm bench path",
        description="Sample the paper's path with every field: longarm vs scipy, side by side.",
    )
    parser.add_argument("--repeats", type=int, default=20, help="best of this many runs (20)")
    parser.add_argument("--dt", type=float, default=1e-3, help="sampling step [s] (0.001)")
    parser.add_argument(
        "--orientation",
        choices=("axis-angle", "so3"),
        default="axis-angle",
        help="longarm's orientation method (the paper's: axis-angle)",
    )
    args = parser.parse_args(argv)
    if args.repeats < 1 or not np.isfinite(args.dt) or args.dt <= 0:
        parser.error("--repeats must be >= 1 and --dt > 0")
    try:
        import scipy  # noqa: F401
    except ImportError:
        print("longarm bench path needs scipy: pip install 'longarm[bench]'")
        return 2
    r = run(args.repeats, args.dt, args.orientation)
    n = int(r["samples"])
    print(
        f"longarm bench path: {n:,} samples of the paper's path (T_end = 12 s, dt = {args.dt:g} s), "
        f"every field, best of {args.repeats}"
    )
    print(f"  {'method':<68} {'time [ms]':>10}")
    print(
        f"  {'longarm BSplinePath.sample (' + args.orientation + ', all 8 fields)':<68} "
        f"{r['longarm_s'] * 1e3:>10.3f}"
    )
    print(
        f"  {'scipy BSpline(k=4) + 2 derivatives + RotationSpline + rate + accel':<68} "
        f"{r['scipy_s'] * 1e3:>10.3f}"
    )
    print(f"  ratio scipy / longarm: {r['ratio']:.1f}x")
    print(
        f"  (scipy's B-spline vs longarm's positions: max difference {r['position_mismatch_m']:.1e} m)"
    )
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
