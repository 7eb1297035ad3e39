"""A tool path seen through the IK: the joint path q(s) and its path-time derivatives.

With ``s`` the time of the original path (its *path time*), :class:`PathGeometry` gives q(s)
from the analytic IK on the path's poses (refined locally near singular passages), its first
and second derivatives in s through the Jacobian
(:func:`~longarm.trajectory.joint_trajectory.joint_rates`) and the third by differences of the
analytic second. Next to an end of the path on the wrist singularity, q5 is held on its own
expansion (:mod:`longarm.ik.wrist_hold`). The re-timing (:mod:`longarm.trajectory.retime`)
times the path through it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from longarm.ik.path_following import FAMILY_SWITCH_STEP, solve_path_refined
from longarm.ik.wrist_hold import HOLD_BANDS, WristHold, apply_wrist_holds, find_wrist_hold
from longarm.trajectory.joint_trajectory import JointRates, joint_rates, take_samples

if TYPE_CHECKING:
    from longarm.ik.pieper import PieperIK
    from longarm.kinematics.model import ArmModel
    from longarm.path.samples import PathSamples, ToolPath

__all__ = ["DENSE_SPACING", "GEOMETRY_MAX_STEP", "THIRD_DERIVATIVE_STEP", "PathGeometry"]


#: Step of the central difference of q'' that gives q''' [s of path time]: truncation
#: ~ h^2 q^(5) (features 0.01 s wide near the paper's wrist pass) against rounding ~ eps q''/h.
THIRD_DERIVATIVE_STEP = 1e-5
#: Samples this close in path time [s] are dense enough for the third derivative by
#: differences of the analytic second derivative between them; sparser ones get the central
#: difference of step THIRD_DERIVATIVE_STEP.
DENSE_SPACING = 0.05
#: Largest joint move between the IK samples of the geometry [rad]; a larger one is refined by
#: inserting samples between the two (near-singular passages).
GEOMETRY_MAX_STEP = 0.05
#: Path times at which the IK path is surveyed for wrist holds (refined where it must be).
HOLD_SURVEY = 257
#: The path counts as at rest at an end below this speed there [m/s and rad/s].
REST_SPEED = 1e-12


class PathGeometry:
    """``geometry(s) -> (q, q', q'', q''')`` of a tool path through the IK, for sorted path times
    s (M,) [s]; the joint path starts at ``q_start`` (a configuration or branch label)."""

    def __init__(
        self,
        arm: ArmModel,
        solver: PieperIK,
        path: ToolPath,
        q2: float,
        q_start: np.ndarray | str | None,
        *,
        hold_wrist: bool = True,
    ) -> None:
        self.arm, self.solver, self.path, self.q2 = arm, solver, path, q2
        self.q_start, self.hold_wrist = q_start, hold_wrist
        self.last: tuple[np.ndarray, JointRates] | None = None
        self.last_samples: tuple[np.ndarray, PathSamples] | None = None
        self._holds: tuple[WristHold, ...] | None = None

    def wrist_holds(self) -> tuple[WristHold, ...]:
        """Where q5 is held next to an end of the path on the wrist singularity
        (:mod:`longarm.ik.wrist_hold`): found once, on the IK path at :data:`HOLD_SURVEY`
        path times, so every evaluation holds alike (none when ``hold_wrist`` is False, or
        when no IK branch at either end pose is within the widest band)."""
        if self._holds is not None:
            return self._holds
        ends = self.path.at(np.array([0.0, float(self.path.duration)])) if self.hold_wrist else None
        if ends is None or not self._near_wrist_singularity(ends.T_world_tool):
            self._holds = ()
        else:
            s = np.linspace(0.0, float(self.path.duration), HOLD_SURVEY)
            grid, _, ik = solve_path_refined(
                self.solver, self._poses, s, self.q2, self.q_start, max_step=GEOMETRY_MAX_STEP
            )
            speed = np.hypot(
                np.linalg.norm(ends.velocity, axis=1), np.linalg.norm(ends.angular_velocity, axis=1)
            )
            found = (
                find_wrist_hold(
                    self.solver,
                    self._poses,
                    grid,
                    ik,
                    self.q2,
                    at_end=end,
                    rest=speed[i] <= REST_SPEED,
                )
                for i, end in enumerate((False, True))
            )
            self._holds = tuple(h for h in found if h is not None)
        return self._holds

    def pin_start(self, q5: float) -> None:
        """Hold q5 at ``q5`` [rad] in the start's band (where a self-motion left it)."""
        self._holds = tuple(h if h.at_end else h.shifted(q5) for h in self.wrist_holds())

    def inherit_start(self, other: PathGeometry) -> None:
        """Take the start hold of ``other`` (the same start, a nearer end) if it has one."""
        if other._holds is not None:
            start = [h for h in other._holds if not h.at_end]
            self._holds = (*start, *(h for h in self.wrist_holds() if h.at_end))

    def _near_wrist_singularity(self, ends: np.ndarray) -> bool:
        """Whether any IK branch at the end poses ``ends`` (2, 4, 4) is within the widest band."""
        q6 = self.solver.solve(ends, self.q2, residual=False, on_unreachable="nan").q[..., 5]
        with np.errstate(invalid="ignore"):
            return bool(np.any(np.abs(np.sin(q6 + self.solver.offsets[5])) < HOLD_BANDS[0]))

    def _poses(self, times: np.ndarray) -> np.ndarray:
        return self.path.at(times).T_world_tool

    def rates(self, s: np.ndarray) -> JointRates:
        """q, q', q'' (path-time derivatives) at sorted path times, refining locally where a
        joint would move more than :data:`GEOMETRY_MAX_STEP` between two of them."""
        s = np.asarray(s, dtype=np.float64)
        evaluated: list[PathSamples] = []

        def poses_at(times: np.ndarray) -> np.ndarray:
            evaluated[:] = [self.path.at(times)]  # the last grid's samples are kept
            return evaluated[0].T_world_tool

        holds = self.wrist_holds()
        grid, asked, ik = solve_path_refined(
            self.solver, poses_at, s, self.q2, self.q_start, max_step=GEOMETRY_MAX_STEP
        )
        samples = evaluated[0]
        if asked.all():
            self.last_samples = (s, samples)
        ik, held, q5_rates = apply_wrist_holds(
            self.solver, holds, grid, samples.T_world_tool, ik, self.q2
        )
        jr = joint_rates(
            self.arm,
            self.solver,
            samples,
            self.q2,
            self.q_start,
            max_step=FAMILY_SWITCH_STEP,
            ik_path=ik,
            wrist_held=held,
            q5_rates=q5_rates,
        )
        if not asked.all():
            jr = take_samples(jr, np.flatnonzero(asked))
        return jr

    def __call__(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        s = np.asarray(s, dtype=np.float64)
        steps = np.diff(s)
        if s.shape[0] >= 3 and np.all(steps > 0) and steps.max() <= DENSE_SPACING:
            # dense samples (the output): the third derivative by second-order differences of
            # the analytic second derivative between them
            jr = self.rates(s)
            q3 = np.gradient(jr.ddq, s, axis=0, edge_order=2)
            self.last = (s, jr)
            return jr.q, jr.dq, jr.ddq, q3
        end = float(self.path.duration)
        h = THIRD_DERIVATIVE_STEP * max(end, 1.0)
        lo = np.clip(s - h, 0.0, end)
        hi = np.clip(s + h, 0.0, end)
        stack = np.unique(np.concatenate([lo, s, hi]))  # sorted, for the branch continuity
        jr = self.rates(stack)
        i_lo, i_s, i_hi = (np.searchsorted(stack, x) for x in (lo, s, hi))
        width = (hi - lo)[:, None]
        with np.errstate(invalid="ignore", divide="ignore"):
            q3 = (jr.ddq[i_hi] - jr.ddq[i_lo]) / np.where(width > 0, width, np.nan)
        q3 = np.nan_to_num(q3, nan=0.0)
        sub = take_samples(jr, i_s)
        self.last = (s, sub)
        return sub.q, sub.dq, sub.ddq, q3
