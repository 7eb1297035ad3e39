"""``longarm bench ik``: the analytic IK side by side with its peers, in one process, as ratios.

Job: the IK of each of the 12,001 poses of the paper's path (joint 2 locked at 0). Every peer
solves the same poses (all of them, or the first ``--poses``), gets the same warm-up (one
untimed run) and is timed once per round; the rounds interleave the peers, each round starting
with the next peer in turn, and ratios are taken within a round. Spreads are printed as
min / median / max over the rounds.

- longarm: :meth:`LongArm.ik`, all 8 branches per pose, vectorised numpy; with its default FK
  residuals and without (``residual=False``).
- EAIK (PyPI ``eaik``): ``DhRobot`` with joint 2 locked through ``fixed_axes``; all of its
  branches per pose (least-squares ones left out), ``IK_batched`` on 1 worker thread.
- Pinocchio damped-least-squares CLIK (:func:`longarm.ik.numerical.solve_ik_path` on the arm's
  model with joint 2 locked, its default tolerance, limits not clipped as longarm and EAIK do
  not enforce them): 1 solution per pose, warm-started from the previous pose's.
- roboticstoolbox-python: ``ETS.ik_LM`` (the ETS built once, outside the timing) with its
  default options but the warm start: 1 solution per pose, warm-started likewise.

Threads: 1 everywhere. EAIK is given 1 worker thread; longarm, Pinocchio and roboticstoolbox
make single-threaded calls; BLAS/OpenMP pools are limited to 1 thread by ``threadpoolctl``
when it is installed (else set ``OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1`` before running).

Accuracy: the worst FK error (longarm's batch FK, checked against Pinocchio by the tests) of
every solution a method returns, and how far each solution is from the nearest of longarm's
branches (largest joint difference, wrapped).
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from longarm.bench import one_thread
from longarm.geometry.se3 import pose_error
from longarm.ik import jit as ik_jit
from longarm.ik.pieper import wrap_angle
from longarm.planning.arm import LongArm

__all__ = ["BenchRow", "RatioSpread", "main", "paper_path_poses", "run"]

#: Locked joint-2 angle of the job [rad].
Q2 = 0.0


@dataclass(frozen=True)
class BenchRow:
    """One peer: its times per round [s], its solutions and their accuracy."""

    method: str
    computes: str
    poses: int
    seconds: list[float]
    q: np.ndarray  # (M, 7) solutions [rad]
    pose_index: np.ndarray  # (M,) the pose of each solution
    err_m: float
    err_rad: float
    #: largest joint distance of a solution from the nearest longarm branch [rad]
    from_longarm_rad: float
    note: str = ""

    @property
    def solutions(self) -> int:
        return int(self.q.shape[0])

    @property
    def per_pose(self) -> float:
        """Median time per pose [s]."""
        return float(np.median(self.seconds)) / self.poses


@dataclass(frozen=True)
class RatioSpread:
    """A ratio measured in every round: min / median / max."""

    name: str
    values: list[float] = field(default_factory=list)

    @property
    def min(self) -> float:
        return float(np.min(self.values))

    @property
    def median(self) -> float:
        return float(np.median(self.values))

    @property
    def max(self) -> float:
        return float(np.max(self.values))

    def line(self) -> str:
        return (
            f"{self.name:<58} min {self.min:7.2f}x  median {self.median:7.2f}x  "
            f"max {self.max:7.2f}x  ({len(self.values)} rounds)"
        )


def paper_path_poses(dt: float = 1e-3) -> np.ndarray:
    """The paper's path (Eq. 7 targets, 12 s, quartic, axis-angle) as poses (N, 4, 4)."""
    from longarm.path.tool_path import BSplinePath, paper_waypoints

    return BSplinePath(paper_waypoints(), duration=12.0).sample(dt=dt).T_world_tool


def _interleaved(runs: dict[str, Callable[[], object]], rounds: int) -> dict[str, list[float]]:
    """Each callable once untimed (warm-up), then ``rounds`` rounds of one timed call each; round
    r starts with the r-th callable (the order rotates)."""
    names = list(runs)
    for name in names:
        runs[name]()
    times: dict[str, list[float]] = {name: [] for name in names}
    for r in range(rounds):
        order = names[r % len(names) :] + names[: r % len(names)]
        for name in order:
            t0 = time.perf_counter()
            runs[name]()
            times[name].append(time.perf_counter() - t0)
    return times


def _ratios(name: str, num: list[float], den: list[float]) -> RatioSpread:
    return RatioSpread(name, [a / b for a, b in zip(num, den, strict=True)])


def _accuracy(arm: LongArm, q: np.ndarray, idx: np.ndarray, T: np.ndarray, ref) -> tuple:
    """Worst FK error [m], [rad] of the solutions q (M, 7) of poses idx, and their largest
    distance from the nearest of longarm's valid branches ``ref`` (IKResult of T) [rad]."""
    if q.shape[0] == 0:
        return np.nan, np.nan, np.nan
    dp, dr = pose_error(arm.fk(q), T[idx])
    d = np.abs(wrap_angle(ref.q[idx] - q[:, None, :])).max(axis=-1)  # (M, 8), NaN if invalid
    near = np.where(np.isnan(d), np.inf, d).min(axis=1)
    return float(dp.max()), float(dr.max()), float(near.max())


def _eaik_robot(arm: LongArm):
    from eaik.IK_DH import DhRobot

    dh = arm.robot_data.dh_array
    return DhRobot(dh[:, 3], dh[:, 2], dh[:, 1], fixed_axes=[(1, Q2 + dh[1, 0])])


def _eaik_solutions(arm: LongArm, sols) -> tuple[np.ndarray, np.ndarray, int]:
    offset = arm.robot_data.dh_array[:, 0]
    qs, idx, n_ls = [], [], 0
    for k, s in enumerate(sols):
        exact = ~np.asarray(s.is_LS, dtype=bool)
        n_ls += int((~exact).sum())
        qs.append(np.asarray(s.Q, dtype=float).reshape(-1, 7)[exact] - offset)  # DH angles
        idx.append(np.full(int(exact.sum()), k))
    q = np.concatenate(qs) if qs else np.empty((0, 7))
    q[:, 1] = Q2
    return wrap_angle(q), np.concatenate(idx).astype(int), n_ls


def _clik_runner(arm: LongArm, T: np.ndarray, q0: np.ndarray):
    """Pinocchio DLS CLIK of longarm.ik.numerical on the arm with joint 2 locked at Q2."""
    import pinocchio as pin

    from longarm.ik.numerical import solve_ik_path
    from longarm.robot.urdf import TOOL_FRAME

    q_lock = np.zeros(arm.model.nq)
    q_lock[1] = Q2
    reduced = pin.buildReducedModel(arm.model, [arm.model.getJointId("joint2")], q_lock)
    free = [0, 2, 3, 4, 5, 6]

    def run():
        return solve_ik_path(
            reduced, TOOL_FRAME, T, q0[free], on_failure="report", clip_to_limits=False
        )

    def solutions(res) -> tuple[np.ndarray, int]:
        q = np.empty((T.shape[0], 7))
        q[:, free] = res.q
        q[:, 1] = Q2
        return q, int((~res.converged).sum())

    return run, solutions


def _rtb_runner(arm: LongArm, T: np.ndarray, q0: np.ndarray):
    """roboticstoolbox ``ETS.ik_LM`` along the path, warm-started; the ETS is built here."""
    import roboticstoolbox as rtb

    ET = rtb.ET
    parts = []
    for i, row in enumerate(arm.robot_data.dh):
        if i == 1:
            parts.append(ET.Rz(Q2 + row.theta_offset))  # joint 2 locked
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
    ets = rtb.ETS(parts)  # type: ignore[operator]  # the class, re-exported
    free = [0, 2, 3, 4, 5, 6]
    start = q0[free].copy()
    n = T.shape[0]

    def run():
        q = start
        out = np.empty((n, 6))
        failures = 0
        for k in range(n):
            sol = ets.ik_LM(T[k], q0=q)
            if sol.success:
                q = sol.q
            else:
                failures += 1
            out[k] = q
        return out, failures

    def solutions(res) -> tuple[np.ndarray, int]:
        out, failures = res
        q = np.empty((n, 7))
        q[:, free] = out
        q[:, 1] = Q2
        return wrap_angle(q), failures

    return run, solutions


def run(
    *, dt: float = 1e-3, poses: int | None = None, rounds: int = 5, single_stride: int = 10
) -> dict:
    """Run the benchmark; returns the rows, the ratio spreads and the notes (see :func:`main`).

    Args:
        dt: path sampling step [s] (1e-3: 12,001 poses); poses: only the first this many.
        rounds: interleaved timing rounds (each peer timed once per round, after one warm-up).
        single_stride: the single-pose timing loops over every this-th pose.
    """
    arm = LongArm.load()
    T = paper_path_poses(dt)
    if poses is not None:
        T = T[: max(int(poses), 1)]
    n = T.shape[0]
    limit, thread_note = one_thread()
    notes = [thread_note]
    # the compiled kernels (numba), loaded now rather than once they would pay for loading
    kernel = "numba" if ik_jit.load() is not None else "numpy"
    with limit:
        ref = arm.ik(T, Q2)
        q0 = arm.ik_path(T[:1], Q2)[0]
        runs: dict[str, Callable[[], object]] = {
            "longarm": lambda: arm.ik(T, Q2, residual=False),
            "longarm+res": lambda: arm.ik(T, Q2),
        }
        missing = []
        try:
            eaik = _eaik_robot(arm)
            runs["eaik"] = lambda: eaik.IK_batched(T, 1)
        except ImportError:
            missing.append("EAIK not installed (pip install eaik)")
        clik_run, clik_sol = _clik_runner(arm, T, q0)
        runs["clik"] = clik_run
        try:
            rtb_run, rtb_sol = _rtb_runner(arm, T, q0)
            runs["rtb"] = rtb_run
        except ImportError:
            missing.append(
                "roboticstoolbox-python not installed (pip install roboticstoolbox-python)"
            )
        results: dict[str, Any] = {
            name: f() for name, f in runs.items()
        }  # the solutions (and the warm-up)
        times = _interleaved(runs, rounds)

        rows: list[BenchRow] = []
        every = np.repeat(np.arange(n), 8)
        for name, label in (("longarm", ""), ("longarm+res", " + residuals")):
            res = results[name]
            v = res.valid.reshape(-1)
            q, idx = res.q.reshape(-1, 7)[v], every[v]
            e_m, e_r, near = _accuracy(arm, q, idx, T, ref)
            rows.append(
                BenchRow(
                    f"longarm ik, 8 branches{label}",
                    "all 8 branches per pose",
                    n,
                    times[name],
                    q,
                    idx,
                    e_m,
                    e_r,
                    near,
                    f"{kernel}, 1 thread" + (" (default call)" if label else ""),
                )
            )
        if "eaik" in runs:
            q, idx, n_ls = _eaik_solutions(arm, results["eaik"])
            e_m, e_r, near = _accuracy(arm, q, idx, T, ref)
            rows.append(
                BenchRow(
                    "EAIK IK_batched (1 thread)",
                    "all branches per pose",
                    n,
                    times["eaik"],
                    q,
                    idx,
                    e_m,
                    e_r,
                    near,
                    f"{n_ls} least-squares solutions left out",
                )
            )
        iterative: list[tuple[str, str, Callable[[Any], tuple[np.ndarray, int]]]] = [
            ("clik", "Pinocchio CLIK (DLS, other_robots)", clik_sol)
        ]
        if "rtb" in runs:
            iterative.append(("rtb", "roboticstoolbox ETS.ik_LM", rtb_sol))
        for name, label, sol in iterative:
            q, failures = sol(results[name])
            idx = np.arange(n)
            e_m, e_r, near = _accuracy(arm, q, idx, T, ref)
            rows.append(
                BenchRow(
                    label,
                    "1 solution per pose",
                    n,
                    times[name],
                    q,
                    idx,
                    e_m,
                    e_r,
                    near,
                    f"warm-started along the path; {failures} not converged",
                )
            )

        spreads = [
            _ratios(
                "residual overhead: longarm default / residual=False",
                times["longarm+res"],
                times["longarm"],
            )
        ]
        for name, label in (
            ("eaik", "batch: EAIK IK_batched / longarm (no residuals)"),
            ("eaik", "batch: EAIK IK_batched / longarm (default, residuals)"),
            ("clik", "batch: Pinocchio CLIK / longarm (no residuals), per pose"),
            ("rtb", "batch: roboticstoolbox ik_LM / longarm (no residuals), per pose"),
        ):
            if name in times:
                base = times["longarm+res" if "default" in label else "longarm"]
                spreads.append(_ratios(label, times[name], base))

        # one pose per call, looped over a subset of the path
        sub = T[:: max(int(single_stride), 1)]
        m = sub.shape[0]

        def loop(f):
            def go():
                for Tk in sub:
                    f(Tk)

            return go

        single = {
            "longarm": loop(lambda Tk: arm.ik(Tk, Q2)),
            "longarm-nores": loop(lambda Tk: arm.ik(Tk, Q2, residual=False)),
        }
        if "eaik" in runs:
            single["eaik"] = loop(eaik.IK)
        st = _interleaved(single, rounds)
        single_us = {k: float(np.median(v)) / m * 1e6 for k, v in st.items()}
        if "eaik" in st:
            spreads.append(
                _ratios("single pose: longarm default / EAIK IK", st["longarm"], st["eaik"])
            )
            spreads.append(
                _ratios(
                    "single pose: longarm residual=False / EAIK IK", st["longarm-nores"], st["eaik"]
                )
            )
    return {
        "poses": n,
        "rounds": rounds,
        "rows": rows,
        "spreads": spreads,
        "single_us": single_us,
        "single_poses": m,
        "missing": missing,
        "notes": notes,
        "reference": ref,
        "T": T,
    }


def format_table(rows: list[BenchRow], reference: BenchRow) -> str:
    """The table; ratio = median time per pose / the reference's (longarm, no residuals)."""
    head = (
        f"{'method':<38} {'computes':<24} {'poses':>6} {'solutions':>9} {'per pose [us]':>13} "
        f"{'ratio':>8} {'max FK err [m]':>14} {'[rad]':>8} {'from longarm [rad]':>18}"
    )
    out = [head, "-" * len(head)]
    for r in rows:
        out.append(
            f"{r.method:<38} {r.computes:<24} {r.poses:>6} {r.solutions:>9} "
            f"{r.per_pose * 1e6:>13.3f} {r.per_pose / reference.per_pose:>7.2f}x "
            f"{r.err_m:>14.1e} {r.err_rad:>8.1e} {r.from_longarm_rad:>18.1e}"
            + (f"  {r.note}" if r.note else "")
        )
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print the table and the ratio spreads. Returns 0."""
    p = argparse.ArgumentParser(prog="longarm bench ik", description=__doc__.split("\n\n")[0])
    p.add_argument("--repeats", type=int, default=5, help="interleaved timing rounds (default 5)")
    p.add_argument(
        "--dt", type=float, default=1e-3, help="path sampling step [s] (default 1e-3: 12,001 poses)"
    )
    p.add_argument("--poses", type=int, default=None, help="only the first N poses, for every peer")
    p.add_argument(
        "--single-stride",
        type=int,
        default=10,
        help="the single-pose loop takes every this-th pose (default 10)",
    )
    # accepted for old command lines; every peer now solves the same poses
    p.add_argument("--clik-poses", type=int, default=None, help=argparse.SUPPRESS)
    p.add_argument("--rtb-poses", type=int, default=None, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.repeats < 1:
        p.error("--repeats must be >= 1")
    out = run(dt=args.dt, poses=args.poses, rounds=args.repeats, single_stride=args.single_stride)
    n = out["poses"]
    print(
        f"IK benchmark: {n} poses of the paper's path, q2 = 0, the same poses for every peer; "
        f"{out['rounds']} interleaved rounds after one warm-up run each (median shown)"
    )
    if args.clik_poses is not None or args.rtb_poses is not None:
        print(
            "  (--clik-poses / --rtb-poses are ignored: every peer solves the same poses; use --poses)"
        )
    for note in out["notes"]:
        print(f"  {note}")
    rows = out["rows"]
    print(format_table(rows, rows[0]))
    for miss in out["missing"]:
        print(f"  ({miss})")
    print(
        "ratio = time per pose / longarm's (8 branches, no residuals); > 1 means longarm is faster"
    )
    us = out["single_us"]
    line = (
        f"single pose ({out['single_poses']} poses, one call each): longarm {us['longarm']:.1f} us "
        f"(default, with residuals), {us['longarm-nores']:.1f} us (residual=False)"
    )
    if "eaik" in us:
        line += f"; EAIK IK {us['eaik']:.1f} us"
    print(line)
    print("ratio spreads over the rounds (each ratio taken within one round):")
    for s in out["spreads"]:
        print(f"  {s.line()}")
    return 0
