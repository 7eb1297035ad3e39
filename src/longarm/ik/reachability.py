"""Why a tool path cannot be followed: which branches lose the path, when, and by how much.

The analytic IK has two shoulder families (*front*: the arm plane towards the wrist centre A;
*back*: turned by pi). Switching between them mid-path means turning joint 1 by pi, which no
continuous motion does (except through the shoulder singularity). So a path can be followed
only if one family reaches every pose. :func:`explain_unreachable` says, for each family, the
time spans where it is out of reach, whether A is beyond the stretched arm or inside the folded
arm, the shortfall [m], and which joint-2 angle would let the whole path be followed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from longarm.errors import LongArmError
from longarm.ik.path_following import FAMILY_SWITCH_STEP, solve_path
from longarm.ik.pieper import PieperIK
from longarm.kinematics.model import ArmModel

__all__ = ["FamilyReach", "Reachability", "explain_unreachable", "reachability"]

FAMILIES = ("front", "back")


@dataclass(frozen=True)
class FamilyReach:
    """How one shoulder family covers a path.

    Attributes:
        family: ``"front"`` or ``"back"``.
        gaps: time spans ``(t_start, t_end)`` [s] where no branch of the family reaches the pose.
        too_close: whether the wrist centre is inside the folded arm there (else beyond the
            stretched arm).
        shortfall_m: the largest distance of the wrist centre from the reachable annulus of the
            elbow in those spans [m].
    """

    family: str
    gaps: tuple[tuple[float, float], ...]
    too_close: bool
    shortfall_m: float

    @property
    def covers(self) -> bool:
        """True when the family reaches every pose."""
        return not self.gaps


@dataclass(frozen=True)
class Reachability:
    """Both families on one path with joint 2 locked at ``q2`` [rad], and the joint-2 angles
    with which some family reaches every pose (``working_q2``)."""

    q2: float
    families: tuple[FamilyReach, ...]
    working_q2: tuple[float, ...]

    @property
    def followable(self) -> bool:
        return any(f.covers for f in self.families)

    def message(self) -> str:
        """The explanation in one paragraph."""
        parts = []
        for f in self.families:
            if f.covers:
                parts.append(f"every pose is within reach of a {f.family} branch")
                continue
            spans = ", ".join(f"from t = {a:.3f} s to {b:.3f} s" for a, b in f.gaps)
            where = "inside the folded arm" if f.too_close else "beyond the stretched arm"
            parts.append(
                f"every {f.family} branch is out of reach {spans} (the wrist centre {where}, "
                f"up to {f.shortfall_m:.3g} m outside the elbow's reach)"
            )
        head = (
            f"no continuous motion exists with q2 = {self.q2:.6g} rad: "
            if not self.followable
            else ""
        )
        tail = (
            "; the whole path is within reach with q2 = "
            + " or ".join(f"{x:.6g} rad" for x in self.working_q2)
            if self.working_q2
            else "; no joint-2 angle of the robot reaches the whole path: move the waypoints"
        )
        return head + " and ".join(parts) + (tail if not self.followable else "")


def _family_reach(
    arm: ArmModel, solver: PieperIK, T: np.ndarray, t: np.ndarray, q2: float
) -> tuple[FamilyReach, ...]:
    res = solver.solve(T, q2, residual=False, on_unreachable="nan")
    valid = res.valid
    dh = arm.robot_data.dh
    a3, a4 = abs(dh[2].a), abs(dh[3].a)
    lo, hi = abs(a3 - a4), a3 + a4
    z = T[:, :3, 2]
    p_wrist = T[:, :3, 3] - abs(dh[6].d) * z
    out = []
    for k, family in enumerate(FAMILIES):
        ok = valid[:, 4 * k : 4 * k + 4].any(axis=1)
        miss = np.flatnonzero(~ok)
        if miss.size == 0:
            out.append(FamilyReach(family, (), False, 0.0))
            continue
        # the elbow (joint 3's axis) for this family: q1 towards A (front) or away (back)
        q = np.zeros((miss.size, 7))
        q[:, 0] = np.arctan2(p_wrist[miss, 1], p_wrist[miss, 0]) + (np.pi if k else 0.0)
        q[:, 1] = q2
        p3 = arm.joint_frames(q)[:, 2, :3, 3]
        d = np.linalg.norm(p_wrist[miss] - p3, axis=1)
        short = np.maximum(lo - d, d - hi)
        breaks = np.flatnonzero(np.diff(miss) > 1)
        starts = np.concatenate([[miss[0]], miss[breaks + 1]])
        ends = np.concatenate([miss[breaks], [miss[-1]]])
        gaps = tuple((float(t[a]), float(t[b])) for a, b in zip(starts, ends, strict=True))
        out.append(
            FamilyReach(family, gaps, bool(np.median(lo - d) > 0), float(max(short.max(), 0.0)))
        )
    return tuple(out)


def reachability(
    arm: ArmModel, solver: PieperIK, T_world_tool: np.ndarray, t: np.ndarray, q2: float
) -> Reachability:
    """Which shoulder family reaches the poses (N, 4, 4) at times t (N,) [s], and with which of
    the robot's joint-2 angles some family reaches them all."""
    q2 = solver.check_q2(q2)
    fams = _family_reach(arm, solver, T_world_tool, t, q2)
    working = []
    for other in arm.robot_data.joint2_angles:
        f = fams if other == q2 else _family_reach(arm, solver, T_world_tool, t, other)
        if any(x.covers for x in f):
            try:
                # a family switch turns joint 1 by pi: any smaller step is continuous motion
                solve_path(solver, T_world_tool, other, None, max_step=FAMILY_SWITCH_STEP)
            except LongArmError:
                continue
            working.append(float(other))
    return Reachability(q2, fams, tuple(working))


def explain_unreachable(
    arm: ArmModel, solver: PieperIK, T_world_tool: np.ndarray, t: np.ndarray, q2: float
) -> str | None:
    """The explanation when no shoulder family follows the whole path, else ``None``."""
    r = reachability(arm, solver, T_world_tool, t, q2)
    return None if r.followable else r.message()
