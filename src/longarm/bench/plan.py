"""``longarm bench plan``: the whole paper pipeline, warm, against roboticstoolbox-python.

The job (no plots): the paper's tool path sampled at 1 ms (12,001 poses), joint positions for
every sample, joint velocities and accelerations, and the checks (FK of the joints against the
path, peak rates against the limits).

- longarm: ``BSplinePath(...).sample()`` then ``LongArm.joint_trajectory`` (analytic IK along the
  path, dq and ddq through the Jacobian, the full report: limits, sigma_min, singular approaches).
- roboticstoolbox-python, where it installs: ``ctraj`` for the poses (piecewise between the
  three targets), ``ik_LM`` per pose warm-started from the previous solution, joint rates by
  ``numpy.gradient``, FK check by ``fkine`` and the same peak/limit checks.

Both are run once before timing (warm); times are the best of ``--repeats``.
"""

from __future__ import annotations

import argparse

import numpy as np

from longarm.bench import best_of
from longarm.geometry.se3 import pose_error
from longarm.planning.arm import LongArm
from longarm.path.tool_path import BSplinePath
from longarm.path.waypoints import paper_waypoints

__all__ = ["main"]


def longarm_job(arm: LongArm, dt: float = 1e-3):
    """The pipeline as a user runs it (no plots)."""
    samples = BSplinePath(paper_waypoints(), duration=12.0).sample(dt=dt)
    return arm.joint_trajectory(samples, 0.0)


def _rtb_robot(arm: LongArm):
    import roboticstoolbox as rtb

    ET = rtb.ET
    ets = None
    for i, row in enumerate(arm.robot_data.dh):
        parts = [ET.Rz(0.0 + row.theta_offset)] if i == 1 else [ET.Rz()]  # joint 2 locked at 0
        if i != 1 and row.theta_offset:
            parts.append(ET.Rz(row.theta_offset))
        parts += [
            e
            for e, v in (
                (ET.tz(row.d), row.d),
                (ET.tx(row.a), row.a),
                (ET.Rx(row.alpha), row.alpha),
            )
            if v
        ]
        for p in parts:
            ets = p if ets is None else ets * p
    return rtb.Robot(ets)


def rtb_job(robot, arm: LongArm, n: int, q0: np.ndarray):
    """The same job in roboticstoolbox-python's idiom."""
    import roboticstoolbox as rtb
    from spatialmath import SE3

    from longarm.geometry.rotations import quat_wxyz_to_matrix

    targets = []
    for wp in paper_waypoints():
        T = np.eye(4)
        T[:3, :3] = quat_wxyz_to_matrix(wp.quat_wxyz)
        T[:3, 3] = wp.position
        targets.append(SE3(T, check=False))
    half = (n + 1) // 2
    poses = (
        list(rtb.ctraj(targets[0], targets[1], half))
        + list(rtb.ctraj(targets[1], targets[2], n - half + 1))[1:]
    )
    t = np.linspace(0.0, 12.0, n)
    free = [0, 2, 3, 4, 5, 6]
    q = np.empty((n, 6))
    guess = q0[free].copy()
    failures = 0
    for k, pose in enumerate(poses):
        sol = robot.ik_LM(pose, q0=guess, tol=1e-20, joint_limits=False, ilimit=100, slimit=1)
        if sol.success:
            guess = np.asarray(sol.q, dtype=float).reshape(-1)
        else:
            failures += 1
        q[k] = guess
    dq = np.gradient(q, t, axis=0)
    ddq = np.gradient(dq, t, axis=0)
    T_fk = robot.fkine(q)
    err = max(float(np.linalg.norm(T_fk[k].t - poses[k].t)) for k in range(0, n, 1))
    vel = arm.robot_data.velocity_limits[free]
    acc = arm.robot_data.acceleration_limits[free]
    over = (np.abs(dq).max(0) > vel).sum() + (np.abs(ddq).max(0) > acc).sum()
    return q, err, int(over), failures


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print the comparison. Returns 0."""
    p = argparse.ArgumentParser(prog="longarm bench plan", description=__doc__.split("\n\n")[0])
    p.add_argument("--repeats", type=int, default=5, help="best of this many runs (default 5)")
    p.add_argument(
        "--rtb-repeats", type=int, default=1, help="runs of the roboticstoolbox job (default 1)"
    )
    p.add_argument(
        "--dt", type=float, default=1e-3, help="sampling step [s] (default 1e-3: 12,001 poses)"
    )
    args = p.parse_args(argv)
    if args.repeats < 1 or args.rtb_repeats < 1:
        p.error("--repeats and --rtb-repeats must be at least 1")
    arm = LongArm.load()
    longarm_job(arm, args.dt)  # warm
    t_la, tr = best_of(lambda: longarm_job(arm, args.dt), args.repeats)
    n = tr.t.shape[0]
    dp, _ = pose_error(arm.fk(tr.q), tr.samples.T_world_tool)
    print(f"Plan benchmark: the paper's pipeline, {n} samples, warm, best of {args.repeats}")
    print(
        f"  longarm  path + IK + dq/ddq + report : {t_la * 1e3:9.1f} ms   (TCP error {dp.max():.1e} m)"
    )
    try:
        robot = _rtb_robot(arm)
    except ImportError:
        print(
            "  roboticstoolbox-python not installed (pip install roboticstoolbox-python): no ratio"
        )
        return 0
    rtb_job(robot, arm, min(n, 50), tr.q[0])  # warm
    t_rtb, (_, err, _, failures) = best_of(
        lambda: rtb_job(robot, arm, n, tr.q[0]), args.rtb_repeats
    )
    print(
        f"  rtb      ctraj + ik_LM + gradient   : {t_rtb * 1e3:9.1f} ms   (TCP error {err:.1e} m, "
        f"{failures} ik_LM failures; note: ctraj is a different, C0 path)"
    )
    print(f"  ratio (rtb / longarm): {t_rtb / t_la:.1f}x")
    return 0
