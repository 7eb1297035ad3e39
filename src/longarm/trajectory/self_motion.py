"""The tool waits while a free joint turns: a self-motion at a singular start pose.

When a path starts on a singularity (the wrist centre on the joint-1 axis: q1 free; the wrist
axes aligned: q5 free) and leaves it with another free angle than the given start
configuration's, no motion along the path can start from that configuration. The self-motion
turns the configuration into the one the path leaves with while the tool stands still: along
``lambda`` in [0, 1] the IK holds the free angle at ``q_start + lambda (q_leave - q_start)``
(its reference) and solves the other joints for the same pose, so FK(q(lambda)) is the start
pose throughout. Its timing is the same time-optimal, jerk-limited law as the path's, rest to
rest, so it joins the re-timed path at rest.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from longarm.errors import InputError
from longarm.ik.branches import wrap_angle
from longarm.ik.path_following import IKPathResult
from longarm.robot.urdf import TOOL_FRAME
from longarm.trajectory.joint_trajectory import (
    ARM_JOINTS,
    FREE_JOINTS,
    WRIST_JOINTS,
    JointRates,
)
from longarm.trajectory.rates import WristRates
from longarm.trajectory.timing import TimingLaw, retime_joint_path

if TYPE_CHECKING:
    from longarm.ik.pieper import PieperIK
    from longarm.kinematics.model import ArmModel

__all__ = ["SelfMotion", "plan_self_motion", "rates_of"]

#: The self-motion keeps the tool within this of its pose [m, and matrix entries].
STILL_TOL = 1e-9


class SelfMotion:
    """The joint path ``q(lambda)`` of a self-motion at the pose ``T_world_tool`` (4, 4)."""

    def __init__(
        self,
        solver: PieperIK,
        T_world_tool: np.ndarray,
        q2: float,
        q_from: np.ndarray,
        q_to: np.ndarray,
    ) -> None:
        self.solver, self.T, self.q2 = solver, T_world_tool, q2
        self.q_from = np.asarray(q_from, dtype=np.float64)
        self.delta = wrap_angle(np.asarray(q_to, dtype=np.float64) - self.q_from)

    def q(self, lam: np.ndarray) -> np.ndarray:
        """(M, 7) [rad] at sorted ``lam`` in [0, 1], continuous from ``q_from``."""
        lam = np.asarray(lam, dtype=np.float64)
        refs = self.q_from + lam[:, None] * self.delta
        T = np.broadcast_to(self.T, (lam.shape[0], 4, 4))
        held = self.solver.holding()  # the path follower's locks: the pose is (just) singular
        sols = held.solve(T, self.q2, q_ref=wrap_angle(refs), residual=False).q
        out = np.empty((lam.shape[0], 7))
        prev = self.q_from
        for k in range(lam.shape[0]):
            d = wrap_angle(sols[k] - prev)
            m = np.where(np.isnan(d), np.inf, np.abs(d)).max(axis=1)
            i = int(np.argmin(m))
            out[k] = prev = prev + d[i]
        return out

    def geometry(self, lam: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """q and its first three derivatives in lambda (differences of the exact q), free
        joints only, for :func:`~longarm.trajectory.timing.retime_joint_path`."""
        free = list(FREE_JOINTS)
        q = self.q(lam)
        d1 = np.gradient(q, lam, axis=0, edge_order=2)
        d2 = np.gradient(d1, lam, axis=0, edge_order=2)
        d3 = np.gradient(d2, lam, axis=0, edge_order=2)
        return q[:, free], d1[:, free], d2[:, free], d3[:, free]


def rates_of(
    arm: ArmModel,
    q: np.ndarray,
    branch: np.ndarray,
    labels: tuple[str, ...],
    switches: tuple[tuple[int, str, str], ...] = (),
) -> JointRates:
    """The kinematics of configurations q (N, 7) as :class:`JointRates` (for the report; the
    rates themselves come from the timing law)."""
    kin = arm.batch_kinematics(q)
    z, p, frames = kin.chain_arrays()
    with np.errstate(all="ignore"):  # a self-motion sits on a singularity: J^-1 is not finite
        rates = WristRates(z, p, frames[TOOL_FRAME][1], ARM_JOINTS, WRIST_JOINTS)
        inv_frobenius = rates.inverse_frobenius()
    step = np.zeros(q.shape[0])
    step[1:] = np.abs(np.diff(q, axis=0)).max(axis=1)
    path = IKPathResult(
        q=q,
        branch=branch,
        singularity=np.zeros(q.shape[0], dtype=np.uint8),
        step=step,
        switches=switches,
        labels=labels,
    )
    zeros = np.zeros_like(q)
    return JointRates(
        q=q,
        dq=zeros,
        ddq=zeros,
        path=path,
        rates=rates,
        T_world_tool=kin.T_world_tool(),
        inverse_frobenius=inv_frobenius,
        p_wrist=np.stack(p[WRIST_JOINTS[0]], axis=1),
    )


def plan_self_motion(
    arm: ArmModel,
    solver: PieperIK,
    T_world_tool: np.ndarray,
    q2: float,
    q_from: np.ndarray,
    q_to: np.ndarray,
    *,
    dt: float,
) -> tuple[TimingLaw, np.ndarray]:
    """The time-optimal, jerk-limited self-motion from ``q_from`` to (the configuration with
    the free angle of) ``q_to`` at the pose, rest to rest. Returns the timing law (its ``q``
    etc. are the free joints) and the full configurations (N, 7) [rad] at its samples.

    Raises:
        InputError: the tool would not stand still (the pose is not exactly singular).
    """
    motion = SelfMotion(solver, T_world_tool, q2, q_from, q_to)
    d = arm.robot_data
    free = list(FREE_JOINTS)
    law = retime_joint_path(
        motion.geometry,
        1.0,
        d.velocity_limits[free],
        d.acceleration_limits[free],
        d.jerk_limits[free],
        dt=dt,
    )
    q = motion.q(law.s)
    moved = np.abs(arm.fk(q) - T_world_tool).max()
    if not moved <= STILL_TOL:
        raise InputError(
            f"the start pose is not exactly singular: turning the free joint moves the tool by "
            f"{moved:.3g}; start from the configuration the path leaves with instead",
            value=q_from,
            field="q_start",
        )
    return law, q
