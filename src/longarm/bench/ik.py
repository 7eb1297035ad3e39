"""``longarm bench ik``: the analytic IK side by side with its peers, in one process, as ratios.

Job: every branch for each of the 12,001 poses of the paper's path (joint 2 locked at 0).

- longarm: :meth:`LongArm.ik`, all 8 branches, vectorised numpy, one thread (timed with and
  without the FK residuals longarm also returns).
- EAIK (PyPI ``eaik``): ``DhRobot`` with joint 2 locked through ``fixed_axes``, ``IK_batched``
  on the same number of threads as longarm uses (1), and on 2 for reference.
- Pinocchio damped-least-squares CLIK: one solution per pose, warm-started from the previous
  pose's solution (its best case on a path), to 1e-12.
- roboticstoolbox-python ``ik_LM`` (where it installs), on the same chain as an ETS with joint 2
  constant, warm-started likewise, on a subset of the poses (it is slow).

Times are the best of ``--repeats`` runs; ratios are peer time per pose / longarm time per pose.
Accuracy is the worst FK error (longarm's batch FK, checked against Pinocchio by the tests) of
every solution each method returns.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from longarm.bench import best_of
from longarm.geometry.se3 import pose_error
from longarm.planning.arm import LongArm

__all__ = ["BenchRow", "main", "paper_path_poses"]


@dataclass(frozen=True)
class BenchRow:
    """One line of the table: time per pose [s] and worst FK errors [m], [rad]."""

    method: str
    poses: int
    solutions: int
    seconds: float
    err_m: float
    err_rad: float
    note: str = ""

    @property
    def per_pose(self) -> float:
        return self.seconds / self.poses


def paper_path_poses(dt: float = 1e-3) -> np.ndarray:
    """The paper's path (Eq. 7 targets, 12 s, quartic, axis-angle) as poses (N, 4, 4)."""
    from longarm.path.tool_path import BSplinePath, paper_waypoints

    return BSplinePath(paper_waypoints(), duration=12.0).sample(dt=dt).T_world_tool


def _errors(arm: LongArm, q: np.ndarray, T: np.ndarray) -> tuple[float, float]:
    if q.shape[0] == 0:
        return np.nan, np.nan
    dp, dr = pose_error(arm.fk(q), T)
    return float(dp.max()), float(dr.max())


def _bench_longarm(arm: LongArm, T: np.ndarray, repeats: int) -> list[BenchRow]:
    rows = []
    for residual in (False, True):
        t, res = best_of(lambda residual=residual: arm.ik(T, 0.0, residual=residual), repeats)
        valid = res.valid
        e_m, e_r = _errors(
            arm, res.q[valid], np.broadcast_to(T[:, None], (*valid.shape, 4, 4))[valid]
        )
        name = "longarm ik, 8 branches" + (" + residuals" if residual else "")
        rows.append(BenchRow(name, T.shape[0], int(valid.sum()), t, e_m, e_r, "1 thread (numpy)"))
    return rows


def _bench_eaik(arm: LongArm, T: np.ndarray, repeats: int, threads: int) -> BenchRow | str:
    try:
        from eaik.IK_DH import DhRobot
    except ImportError:
        return "EAIK not installed (pip install eaik)"
    dh = arm.robot_data.dh_array
    offset = dh[:, 0]
    robot = DhRobot(dh[:, 3], dh[:, 2], dh[:, 1], fixed_axes=[(1, 0.0 + offset[1])])
    t, sols = best_of(lambda: robot.IK_batched(T, threads), repeats)
    qs, Ts, n_ls = [], [], 0
    for k, s in enumerate(sols):
        exact = ~np.asarray(s.is_LS, dtype=bool)
        n_ls += int((~exact).sum())
        qs.append(np.asarray(s.Q)[exact] - offset)  # EAIK works on DH angles theta = q + offset
        Ts.append(np.broadcast_to(T[k], (int(exact.sum()), 4, 4)))
    q = np.concatenate(qs)
    q[:, 1] = 0.0
    e_m, e_r = _errors(arm, q, np.concatenate(Ts))
    return BenchRow(
        f"EAIK IK_batched ({threads} thread{'s' if threads > 1 else ''})",
        T.shape[0],
        q.shape[0],
        t,
        e_m,
        e_r,
        f"{n_ls} least-squares solutions left out",
    )


def _clik(
    arm: LongArm, T: np.ndarray, q0: np.ndarray, tol: float = 1e-12, it_max: int = 100
) -> tuple[np.ndarray, int]:
    """Damped-least-squares CLIK on the six free joints, warm-started along the path."""
    model, data, fid = arm.model, arm.data, arm.tool_frame_id
    free = [0, 2, 3, 4, 5, 6]
    q = q0.copy()
    out = np.empty((T.shape[0], 7))
    failures = 0
    damp = 1e-12
    for k in range(T.shape[0]):
        target = pin.SE3(T[k, :3, :3], T[k, :3, 3])
        for _ in range(it_max):
            pin.framesForwardKinematics(model, data, q)
            iMd = data.oMf[fid].actInv(target)
            err = pin.log6(iMd).vector
            if np.linalg.norm(err) < tol:
                break
            J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL)[:, free]
            J = -pin.Jlog6(iMd.inverse()) @ J
            dq = -J.T @ np.linalg.solve(J @ J.T + damp * np.eye(6), err)
            q[free] += dq
        else:
            failures += 1
        out[k] = q
    return out, failures


def _bench_clik(arm: LongArm, T: np.ndarray, q0: np.ndarray, n: int) -> BenchRow:
    Tn = T[:n]
    t0 = time.perf_counter()
    q, failures = _clik(arm, Tn, q0)
    t = time.perf_counter() - t0
    e_m, e_r = _errors(arm, q, Tn)
    return BenchRow(
        "Pinocchio CLIK (DLS, 1 solution)",
        n,
        n,
        t,
        e_m,
        e_r,
        f"warm-started; {failures} not converged",
    )


def _bench_rtb(arm: LongArm, T: np.ndarray, q0: np.ndarray, n: int) -> BenchRow | str:
    try:
        import roboticstoolbox as rtb
    except ImportError:
        return "roboticstoolbox-python not installed (pip install roboticstoolbox-python)"
    ET = rtb.ET
    ets = None
    for i, row in enumerate(arm.robot_data.dh):
        parts = []
        if i == 1:
            parts.append(ET.Rz(0.0 + row.theta_offset))  # joint 2 locked at q2 = 0
        else:
            parts.append(ET.Rz())
            if row.theta_offset:
                parts.append(ET.Rz(row.theta_offset))
        if row.d:
            parts.append(ET.tz(row.d))
        if row.a:
            parts.append(ET.tx(row.a))
        if row.alpha:
            parts.append(ET.Rx(row.alpha))
        for p in parts:
            ets = p if ets is None else ets * p
    robot = rtb.Robot(ets)
    free = [0, 2, 3, 4, 5, 6]
    q = q0[free].copy()
    out = np.empty((n, 7))
    failures = 0
    t0 = time.perf_counter()
    for k in range(n):
        sol = robot.ik_LM(T[k], q0=q, tol=1e-20, joint_limits=False, ilimit=100, slimit=1)
        if sol.success:
            q = np.asarray(sol.q, dtype=float).reshape(-1)
        else:
            failures += 1
        out[k, free] = q
        out[k, 1] = 0.0
    t = time.perf_counter() - t0
    e_m, e_r = _errors(arm, out, T[:n])
    return BenchRow(
        "roboticstoolbox ik_LM (1 solution)",
        n,
        n,
        t,
        e_m,
        e_r,
        f"warm-started; {failures} not converged",
    )


def _single_pose(arm: LongArm, T: np.ndarray, repeats: int = 2000) -> list[str]:
    k = T.shape[0] // 2
    lines = []
    t, _ = best_of(lambda: arm.ik(T[k], 0.0), repeats)
    t0, _ = best_of(lambda: arm.ik(T[k], 0.0, residual=False), repeats)
    lines.append(
        f"single pose, longarm, 8 branches: {t0 * 1e6:.1f} us ({t * 1e6:.1f} us with residuals)"
    )
    try:
        from eaik.IK_DH import DhRobot

        dh = arm.robot_data.dh_array
        robot = DhRobot(dh[:, 3], dh[:, 2], dh[:, 1], fixed_axes=[(1, 0.0 + dh[1, 0])])
        te, _ = best_of(lambda: robot.IK(T[k]), repeats)
        lines.append(f"single pose, EAIK IK:                {te * 1e6:.1f} us")
    except ImportError:
        pass
    return lines


def format_table(rows: list[BenchRow | str], reference: BenchRow) -> str:
    """The benchmark table; ratio = method's time per pose / the reference's."""
    head = f"{'method':<38} {'poses':>6} {'solutions':>9} {'total [ms]':>11} {'per pose [us]':>13} {'ratio':>8} {'max err [m]':>11} {'[rad]':>9}"
    out = [head, "-" * len(head)]
    for r in rows:
        if isinstance(r, str):
            out.append(f"  ({r})")
            continue
        ratio = r.per_pose / reference.per_pose
        out.append(
            f"{r.method:<38} {r.poses:>6} {r.solutions:>9} {r.seconds * 1e3:>11.2f} {r.per_pose * 1e6:>13.3f} "
            f"{ratio:>7.2f}x {r.err_m:>11.1e} {r.err_rad:>9.1e}" + (f"  {r.note}" if r.note else "")
        )
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print the table. Returns 0."""
    p = argparse.ArgumentParser(prog="longarm bench ik", description=__doc__.split("\n\n")[0])
    p.add_argument("--repeats", type=int, default=5, help="best of this many runs (default 5)")
    p.add_argument("--clik-poses", type=int, default=12001, help="poses for CLIK (default all)")
    p.add_argument("--rtb-poses", type=int, default=1000, help="poses for ik_LM (default 1000)")
    p.add_argument(
        "--dt", type=float, default=1e-3, help="path sampling step [s] (default 1e-3: 12,001 poses)"
    )
    args = p.parse_args(argv)
    arm = LongArm.load()
    T = paper_path_poses(args.dt)
    n = T.shape[0]
    print(f"IK benchmark: {n} poses of the paper's path, q2 = 0, best of {args.repeats}")
    q0 = arm.ik_path(T[:1], 0.0)[0]
    rows: list[BenchRow | str] = []
    rows += _bench_longarm(arm, T, args.repeats)
    reference = rows[0]
    rows.append(_bench_eaik(arm, T, args.repeats, threads=1))
    rows.append(_bench_eaik(arm, T, args.repeats, threads=2))
    rows.append(_bench_clik(arm, T, q0, min(args.clik_poses, n)))
    rows.append(_bench_rtb(arm, T, q0, min(args.rtb_poses, n)))
    print(format_table(rows, reference))
    for line in _single_pose(arm, T):
        print(line)
    print(
        "ratio = time per pose / longarm's (8 branches, no residuals); > 1 means longarm is faster"
    )
    return 0
