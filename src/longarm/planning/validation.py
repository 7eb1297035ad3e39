"""The IK round trip a user runs before trusting the analytic IK (``longarm validate``).

FK -> IK -> FK over random configurations (every joint-2 angle) and along the paper's path, all
branches; the kinematics checks (FK three ways, Jacobians) are in
:mod:`longarm.kinematics.validation`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from longarm._util.progress import Progress
from longarm.geometry.se3 import pose_error
from longarm.ik.pieper import IKResult, Singularity, wrap_angle
from longarm.path.tool_path import BSplinePath
from longarm.path.waypoints import paper_waypoints
from longarm.planning.arm import LongArm

__all__ = ["IKReport", "format_ik_report", "ik_round_trip"]


@dataclass(frozen=True)
class IKReport:
    """FK/IK round trip: worst FK error of every returned solution, and what was seen.

    Attributes:
        n_random, n_path: poses checked (random configurations for every joint-2 angle; the
            paper's path).
        solutions: valid solutions checked.
        worst_m, worst_rad: worst FK error of any solution [m], [rad].
        generator_missed: random poses whose generating configuration was not among the
            solutions (to 1e-8 rad, poses within 1e-4 of a singularity excepted).
        singular: solutions flagged singular, by kind (shoulder, elbow, wrist).
        path_max_step: largest single-joint move of the continuous path along the paper's path
            [rad per sample]; ``path_switches`` its branch switches.
    """

    n_random: int
    n_path: int
    solutions: int
    worst_m: float
    worst_rad: float
    generator_missed: int
    singular: dict[str, int]
    path_max_step: float
    path_switches: int


def ik_round_trip(
    arm: LongArm, n: int = 20000, seed: int = 2, *, progress: bool = False
) -> IKReport:
    """Round trip FK -> IK -> FK over random configurations (every joint-2 angle) and the paper's
    path, all branches, in chunks (progress shown)."""
    rng = np.random.default_rng(seed)
    worst_m = worst_rad = 0.0
    solutions = missed = 0
    singular = {"shoulder": 0, "elbow": 0, "wrist": 0}
    chunk = 2000
    angles = arm.joint2_angles

    def account(T: np.ndarray, result: IKResult) -> None:
        nonlocal worst_m, worst_rad, solutions
        valid = result.valid
        dp, dr = pose_error(
            arm.fk(result.q[valid]), np.broadcast_to(T[:, None], (*valid.shape, 4, 4))[valid]
        )
        worst_m, worst_rad = max(worst_m, float(dp.max())), max(worst_rad, float(dr.max()))
        solutions += int(valid.sum())
        flags = result.singularity[valid]
        for name, bit in (
            ("shoulder", Singularity.SHOULDER),
            ("elbow", Singularity.ELBOW),
            ("wrist", Singularity.WRIST),
        ):
            singular[name] += int(np.count_nonzero(flags & bit))

    with Progress("IK: random poses", n, enabled=progress) as bar:
        for start in range(0, n, chunk):
            m = min(chunk, n - start)
            q = rng.uniform(-np.pi, np.pi, size=(m, 7))
            q2 = angles[(start // chunk) % len(angles)]
            q[:, 1] = q2
            T = arm.fk(q)
            result = arm.ik(T, q2, on_unreachable="nan")
            account(T, result)
            d = np.abs(wrap_angle(result.q - q[:, None, :])).max(axis=-1)
            gen = np.nanmin(np.where(np.isnan(d), np.inf, d), axis=1)
            away = np.minimum(np.abs(np.cos(q[:, 5])), np.abs(np.cos(q[:, 3]))) > 1e-4
            missed += int(np.count_nonzero((gen > 1e-8) & away))
            bar.update(m)
    T_path = BSplinePath(paper_waypoints(), duration=12.0).sample(dt=1e-3).T_world_tool
    with Progress("IK: paper path", 1, enabled=progress) as bar:
        result = arm.ik(T_path, 0.0)
        account(T_path, result)
        path = arm.ik_path_result(T_path, 0.0)
        bar.update()
    return IKReport(
        n_random=n,
        n_path=T_path.shape[0],
        solutions=solutions,
        worst_m=worst_m,
        worst_rad=worst_rad,
        generator_missed=missed,
        singular=singular,
        path_max_step=float(path.step.max()),
        path_switches=len(path.switches),
    )


def format_ik_report(r: IKReport) -> str:
    """A short text report of the IK round trip."""
    s = r.singular
    return "\n".join(
        [
            f"Inverse kinematics, {r.n_random} random poses (all joint-2 angles) + {r.n_path} paper-path poses, all branches:",
            f"  solutions checked        : {r.solutions}",
            f"  worst FK error           : {r.worst_m:.2e} m  {r.worst_rad:.2e} rad",
            f"  generator not recovered  : {r.generator_missed} (of the random poses away from singularities)",
            f"  flagged singular         : shoulder {s['shoulder']}, elbow {s['elbow']}, wrist {s['wrist']} solutions",
            f"  paper path, continuous   : largest joint step {r.path_max_step:.3g} rad/sample, {r.path_switches} branch switches",
        ]
    )
