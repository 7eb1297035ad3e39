"""``longarm bench plan``: the whole paper pipeline, warm, against roboticstoolbox-python.

The job (no plots): the paper's tool path sampled at 1 ms (12,001 poses ``T_world_tool``), the
joint positions for every pose (joint 2 locked at 0), joint velocities and accelerations, and
the checks (FK of the joints against the poses, peak rates against the limits).

- longarm: ``BSplinePath(...).sample()`` then ``LongArm.joint_trajectory`` (analytic IK along the
  path, dq and ddq through the Jacobian, the full report: limits, sigma_min, singular
  approaches).
- roboticstoolbox-python (where it installs): the same poses (longarm's path: both sides solve
  the same problem, and the path costs longarm about a millisecond), ``ETS.ik_LM`` per pose on
  the ETS built once, warm-started from the previous solution, with rtb's default tolerance;
  joint rates by ``numpy.gradient``, FK check by ``ETS.fkine`` and the same peak/limit checks.

Both sides get the same warm-up (one full run) and the same repeats; times are the best and the
median of ``--repeats``. rtb's joint path is checked against the poses (its FK error, within
rtb's accuracy :func:`rtb_accuracy`) and against longarm's joints.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from longarm.geometry.se3 import pose_error
from longarm.path.tool_path import BSplinePath
from longarm.path.waypoints import paper_waypoints
from longarm.planning.arm import LongArm
from longarm.trajectory.joint_trajectory import JointTrajectory

__all__ = ["FREE_JOINTS", "longarm_job", "main", "rtb_accuracy", "rtb_job", "rtb_robot", "timed"]

#: The six joints rtb solves for (joint 2, index 1, is locked at 0 as in longarm's job).
FREE_JOINTS = (0, 2, 3, 4, 5, 6)
#: rtb's ``ik_LM`` default: it stops when ``E = 0.5 e^T e < tol`` (e: pose error [m, rad]).
RTB_DEFAULT_TOL = 1e-6


def rtb_accuracy(tol: float = RTB_DEFAULT_TOL) -> float:
    """The largest pose error [m or rad] rtb's ``ik_LM`` accepts: ``|e| <= sqrt(2 tol)``."""
    return float(np.sqrt(2.0 * tol))


def timed(f: Callable[[], Any], repeats: int) -> tuple[list[float], Any]:
    """Wall times [s] of ``repeats`` calls of ``f``, and the last result."""
    times, out = [], None
    for _ in range(max(int(repeats), 1)):
        t0 = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t0)
    return times, out


def longarm_job(arm: LongArm, dt: float = 1e-3) -> JointTrajectory:
    """The pipeline as a user runs it (no plots)."""
    samples = BSplinePath(paper_waypoints(), duration=12.0).sample(dt=dt)
    return arm.joint_trajectory(samples, 0.0)


def rtb_robot(arm: LongArm) -> Any:
    """The arm as a roboticstoolbox ``ETS`` (joint 2 locked at 0), built once."""
    import roboticstoolbox as rtb
    from roboticstoolbox.ets import ET, ETS

    elems: list[ET] = []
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
        elems += parts
    return rtb.Robot(ETS(elems)).ets()


def rtb_job(ets: Any, arm: LongArm, T_world_tool: np.ndarray, t: np.ndarray, q0: np.ndarray):
    """The same job in roboticstoolbox-python's idiom: ``ik_LM`` per pose (default tolerance),
    warm-started; returns ``(q (N, 7) [rad], worst FK error [m], limits exceeded, failures)``."""
    n = T_world_tool.shape[0]
    free = list(FREE_JOINTS)
    q = np.zeros((n, 7))
    guess = np.asarray(q0, dtype=float)[free].copy()
    failures = 0
    for k in range(n):
        sol = ets.ik_LM(T_world_tool[k], q0=guess, joint_limits=False)
        if sol.success:
            guess = np.asarray(sol.q, dtype=float).reshape(-1)
        else:
            failures += 1
        q[k, free] = guess
    dq = np.gradient(q[:, free], t, axis=0)
    ddq = np.gradient(dq, t, axis=0)
    T_fk = np.asarray([np.asarray(ets.fkine(qk)) for qk in q[:, free]])
    err = float(np.linalg.norm(T_fk[:, :3, 3] - T_world_tool[:, :3, 3], axis=1).max())
    vel = arm.robot_data.velocity_limits[free]
    acc = arm.robot_data.acceleration_limits[free]
    over = (np.abs(dq).max(0) > vel).sum() + (np.abs(ddq).max(0) > acc).sum()
    return q, err, int(over), failures


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print the comparison. Returns 0."""
    p = argparse.ArgumentParser(prog="longarm bench plan", description=__doc__.split("\n\n")[0])
    p.add_argument("--repeats", type=int, default=3, help="timed runs of each side (default 3)")
    p.add_argument(
        "--dt", type=float, default=1e-3, help="sampling step [s] (default 1e-3: 12,001 poses)"
    )
    args = p.parse_args(argv)
    if args.repeats < 1 or not np.isfinite(args.dt) or args.dt <= 0:
        p.error("--repeats must be at least 1 and --dt > 0")
    arm = LongArm.load()
    longarm_job(arm, args.dt)  # warm-up: one full run
    t_la, tr = timed(lambda: longarm_job(arm, args.dt), args.repeats)
    n = tr.t.shape[0]
    T = tr.samples.T_world_tool
    dp, _ = pose_error(arm.fk(tr.q), T)
    print(
        f"Plan benchmark: the paper's pipeline, {n} samples, 1 warm-up + {args.repeats} runs per "
        "side (best, median)"
    )
    print(
        f"  longarm  path + IK + dq/ddq + report : {min(t_la) * 1e3:9.1f} ms "
        f"{statistics.median(t_la) * 1e3:9.1f} ms   (TCP error {dp.max():.1e} m)"
    )
    try:
        ets = rtb_robot(arm)
    except ImportError:
        print(
            "  roboticstoolbox-python not installed (pip install roboticstoolbox-python): no ratio"
        )
        return 0
    rtb_job(ets, arm, T, tr.t, tr.q[0])  # warm-up: one full run
    t_rtb, (q_rtb, err, _, failures) = timed(
        lambda: rtb_job(ets, arm, T, tr.t, tr.q[0]), args.repeats
    )
    dq_joint = float(np.abs(np.angle(np.exp(1j * (q_rtb - tr.q)))).max())  # modulo 2 pi
    print(
        f"  rtb      ik_LM + gradient + fkine   : {min(t_rtb) * 1e3:9.1f} ms "
        f"{statistics.median(t_rtb) * 1e3:9.1f} ms   (TCP error {err:.1e} m, {failures} ik_LM "
        f"failures on the same poses; joints within {dq_joint:.1e} rad of longarm's, modulo 2 pi)"
    )
    print(
        f"  ratio (rtb / longarm): {min(t_rtb) / min(t_la):.1f}x best, "
        f"{statistics.median(t_rtb) / statistics.median(t_la):.1f}x median"
    )
    return 0
