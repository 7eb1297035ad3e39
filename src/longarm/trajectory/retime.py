"""Time-optimal, jerk-limited re-timing of a tool path: the fastest motion the arm can follow.

The tool stays on the geometric path exactly; only the timing changes. With ``s`` the time of
the original path (its *path time*), the joint path ``q(s)`` comes from the analytic IK on the
path's poses, its first and second derivatives in s from the Jacobian (:func:`joint_rates`), and
the third by differences of the analytic second one (between the samples where they are dense,
as at the output; else a central difference of step :data:`THIRD_DERIVATIVE_STEP`). The timing
law ``s(t)`` (:mod:`longarm.trajectory.timing`) is the fastest that keeps every joint within its
velocity, acceleration and jerk limits, rest to rest; the streamed trajectory at the output rate
is then, by the chain rule,

    dq = q' sd,  ddq = q' sdd + q'' sd^2,  dddq = q' sddd + 3 q'' sd sdd + q''' sd^3,

with ``q`` evaluated by the IK at the exact ``s(t)`` of every output sample.

The start branch: when ``q_start`` is not given, every IK branch at the first pose is followed
along the path; the first (fastest) of those that keep every joint within its position limits is
taken. When no shoulder family reaches the whole path, the error says which, when and by how
much (:func:`longarm.ik.reachability.explain_unreachable`).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from longarm.errors import InputError, LongArmError, SingularStartError, UnreachableError
from longarm.ik.path_following import FAMILY_SWITCH_STEP, solve_path_refined
from longarm.ik.reachability import explain_unreachable
from longarm.trajectory.joint_trajectory import (
    FREE_JOINTS,
    JointRates,
    JointTrajectory,
    joint_rates,
    take_samples,
    trajectory_report,
)
from longarm.trajectory.self_motion import plan_self_motion, rates_of
from longarm.trajectory.timing import TimingLaw, retime_joint_path

if TYPE_CHECKING:
    from longarm.ik.pieper import PieperIK
    from longarm.kinematics.model import ArmModel
    from longarm.path.samples import PathSamples, ToolPath

__all__ = ["THIRD_DERIVATIVE_STEP", "PathGeometry", "choose_start", "retime"]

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
#: Path-time step of the branch survey [s] (refined locally where it must be).
SURVEY_DT = 1e-2
#: Path-time step of the explanation when no branch follows the path [s].
EXPLAIN_DT = 1e-3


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
    ) -> None:
        self.arm, self.solver, self.path, self.q2 = arm, solver, path, q2
        self.q_start = q_start
        self.last: tuple[np.ndarray, JointRates] | None = None
        self.last_samples: tuple[np.ndarray, PathSamples] | None = None

    def rates(self, s: np.ndarray) -> JointRates:
        """q, q', q'' (path-time derivatives) at sorted path times, refining locally where a
        joint would move more than :data:`GEOMETRY_MAX_STEP` between two of them."""
        s = np.asarray(s, dtype=np.float64)
        evaluated: list[PathSamples] = []

        def poses_at(times: np.ndarray) -> np.ndarray:
            evaluated[:] = [self.path.at(times)]  # the last grid's samples are kept
            return evaluated[0].T_world_tool

        _, asked, ik = solve_path_refined(
            self.solver, poses_at, s, self.q2, self.q_start, max_step=GEOMETRY_MAX_STEP
        )
        samples = evaluated[0]
        if asked.all():
            self.last_samples = (s, samples)
        jr = joint_rates(
            self.arm,
            self.solver,
            samples,
            self.q2,
            self.q_start,
            max_step=FAMILY_SWITCH_STEP,
            ik_path=ik,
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


def choose_start(
    arm: ArmModel, solver: PieperIK, path: ToolPath, q2: float
) -> tuple[str, tuple[str, ...]]:
    """The start branch that keeps the whole path within the position limits, fastest first.

    Every branch that exists at the first pose is followed along the path (path-time step
    :data:`SURVEY_DT`, refined where needed); among those within every position limit the one
    with the smallest velocity-limited duration (``sum over samples of max_i |dq_i|/v_i``) is
    taken. Returns the label and a note for the report. When none stays within the limits, the
    one that leaves them least is returned (the report then says the plan is not feasible).

    Raises:
        UnreachableError: no shoulder family reaches the whole path (which, when and by how
            much, and the joint-2 angle that works).
    """
    n = max(math.ceil(path.duration / SURVEY_DT), 2)
    s = np.linspace(0.0, path.duration, n + 1)
    first = path.at(s[:1]).T_world_tool
    start = solver.solve(first, q2, residual=False, on_unreachable="nan")
    data = arm.robot_data
    vel = data.velocity_limits
    scored = []
    for slot in np.flatnonzero(start.valid[0]):
        label = start.labels[int(slot)]
        try:
            jr = PathGeometry(arm, solver, path, q2, label).rates(s)
        except LongArmError:
            continue
        excess = float(
            np.max(np.maximum(jr.q - data.q_upper, data.q_lower - jr.q).max(axis=0).clip(0.0))
        )
        ds = np.diff(s)
        cost = float(np.sum(ds * np.max(np.abs(jr.dq[1:]) / vel, axis=1)))
        scored.append((excess > 1e-12, excess, cost, label))
    if not scored:
        fine = path.sample(EXPLAIN_DT)  # the times in the explanation to the millisecond
        why = explain_unreachable(arm, solver, fine.T_world_tool, fine.t, q2)
        raise UnreachableError(
            why or "no IK branch at the first pose can follow the whole path",
            value=q2,
            field="q2",
        )
    scored.sort()
    outside, excess, _, label = scored[0]
    inside = [x[3] for x in scored if not x[0]]
    if outside:
        note = (
            f"start branch {label}: no branch keeps every joint within its position limits "
            f"along this path (the best leaves them by {excess:.3g} rad)"
        )
    else:
        note = (
            f"start branch {label} chosen: the fastest of those within every position limit "
            f"({', '.join(inside)})"
        )
    return label, (note,)


def retime(
    arm: ArmModel,
    solver: PieperIK,
    path: ToolPath,
    q2: float,
    *,
    dt: float = 1e-3,
    q_start: np.ndarray | str | None = None,
) -> JointTrajectory:
    """The time-optimal joint trajectory along ``path`` within every joint velocity,
    acceleration and jerk limit of the robot file, from rest to rest.

    Args:
        path: a tool path (``BSplinePath``, ``LSPBPath``: anything with ``duration`` [s] and
            ``at(t)``).
        q2: the locked joint-2 angle [rad].
        dt: output step [s]; ``t`` is the grid ``k dt`` from 0 (the last step may be shorter).
        q_start: start configuration (7,) [rad] or branch label; default: chosen by
            :func:`choose_start`.

    Returns:
        A :class:`JointTrajectory` with ``t``, ``q``, ``dq``, ``ddq``, ``dddq`` (chain rule),
        ``path_time`` (the original path's time at each sample) and a report whose ``feasible``
        says whether every limit, position included, holds.
    """
    if not (isinstance(dt, int | float) and math.isfinite(dt) and dt > 0):
        raise InputError(f"dt must be a positive time step [s], got {dt!r}", value=dt, field="dt")
    q2 = solver.check_q2(q2)
    notes: tuple[str, ...] = ()
    if q_start is None:
        q_start, notes = choose_start(arm, solver, path, q2)
    try:
        law, jr, samples = _timed(arm, solver, path, q2, q_start, dt)
    except SingularStartError as exc:
        if not isinstance(q_start, np.ndarray | list | tuple):
            raise
        # the tool waits at its start pose while the free joint turns to the angle the path
        # leaves with, then follows the path: two rest-to-rest laws joined at rest
        T0 = path.at(np.zeros(1)).T_world_tool[0]
        q_from = np.asarray(q_start, dtype=np.float64)
        turn, q_turn = plan_self_motion(arm, solver, T0, q2, q_from, exc.departs, dt=dt)
        law, jr, samples = _timed(arm, solver, path, q2, q_turn[-1], dt)
        j = int(np.argmax(np.abs(q_turn[-1] - q_from)))
        notes = (
            *notes,
            f"self-motion: the tool waits at its start pose for {turn.duration:.3f} s while "
            f"joint {j + 1} turns from {q_from[j]:.4g} to {q_turn[-1, j]:.4g} rad (the path "
            "starts on a singularity and leaves it with that angle)",
        )
        return _joined(arm, path, q2, turn, q_turn, law, jr, notes, dt)
    ratio = max(law.worst_ratio.values()) if law.worst_ratio else float("nan")
    notes = (
        *notes,
        f"re-timed: {law.duration:.3f} s (the path's own timing: {path.duration:.3f} s); worst "
        f"limit ratio {ratio:.4f} (analytic rates and finite differences of q at {dt:g} s)",
    )
    return _trajectory(arm, q2, law.t, jr, law, samples, law.s, notes)


def _timed(
    arm: ArmModel,
    solver: PieperIK,
    path: ToolPath,
    q2: float,
    q_start: np.ndarray | str,
    dt: float,
) -> tuple[TimingLaw, JointRates, PathSamples]:
    """The timing law along the path from ``q_start``, the joint rates and the path samples at
    its output samples."""
    geometry = PathGeometry(arm, solver, path, q2, q_start)
    data = arm.robot_data
    free = list(FREE_JOINTS)

    def free_geometry(s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        q, d1, d2, d3 = geometry(s)
        return q[:, free], d1[:, free], d2[:, free], d3[:, free]

    limits = (data.velocity_limits[free], data.acceleration_limits[free], data.jerk_limits[free])
    law: TimingLaw = retime_joint_path(free_geometry, float(path.duration), *limits, dt=dt)
    if not max(law.worst_ratio.values()) <= 1.0:
        # not settled within its rounds: the conservative window (the full 2a/j everywhere,
        # ends included) before giving up; the report then says what still fails
        full = float(np.max(2.0 * limits[1] / limits[2]))
        safe = retime_joint_path(free_geometry, float(path.duration), *limits, dt=dt, window=full)
        if max(safe.worst_ratio.values()) < max(law.worst_ratio.values()):
            law = safe
    s_out = law.s
    if geometry.last is not None and np.array_equal(geometry.last[0], s_out):
        jr = geometry.last[1]
    else:
        jr = geometry.rates(s_out)
    cached = geometry.last_samples
    samples = (
        cached[1] if cached is not None and np.array_equal(cached[0], s_out) else path.at(s_out)
    )
    return law, jr, samples


def _rates_array(law: TimingLaw) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    n = law.s.shape[0]
    out = [np.zeros((n, 7)) for _ in range(3)]
    for x, y in zip(out, (law.dq, law.ddq, law.dddq), strict=True):
        x[:, list(FREE_JOINTS)] = y
    return out[0], out[1], out[2]


def _trajectory(
    arm: ArmModel,
    q2: float,
    t: np.ndarray,
    jr: JointRates,
    law: TimingLaw,
    samples: PathSamples,
    path_time: np.ndarray,
    notes: tuple[str, ...],
) -> JointTrajectory:
    dq, ddq, dddq = _rates_array(law)
    report = trajectory_report(arm, t, jr, dq, ddq, dddq, samples.T_world_tool, notes=notes)
    return JointTrajectory(
        t=t,
        q=jr.q,
        dq=dq,
        ddq=ddq,
        dddq=dddq,
        q2=q2,
        branch=jr.path.branch,
        rates=jr.rates,
        samples=samples,
        report=report,
        path_time=path_time,
    )


def _joined(
    arm: ArmModel,
    path: ToolPath,
    q2: float,
    turn: TimingLaw,
    q_turn: np.ndarray,
    law: TimingLaw,
    jr: JointRates,
    notes: tuple[str, ...],
    dt: float,
) -> JointTrajectory:
    """The self-motion then the path, joined at rest (the path's first sample dropped)."""
    m = turn.t.shape[0]
    t = np.concatenate([turn.t, turn.t[-1] + law.t[1:]])
    q = np.concatenate([q_turn, jr.q[1:]])
    path_time = np.concatenate([np.zeros(m), law.s[1:]])
    parts = [_rates_array(turn), _rates_array(law)]
    dq, ddq, dddq = (np.concatenate([parts[0][i], parts[1][i][1:]]) for i in range(3))
    branch = np.concatenate([np.full(m, jr.path.branch[0]), jr.path.branch[1:]])
    switches = tuple((k + m - 1, a, b) for k, a, b in jr.path.switches)
    joined = rates_of(arm, q, branch, jr.path.labels, switches)
    samples = path.at(path_time)
    worst = max(max(turn.worst_ratio.values()), max(law.worst_ratio.values()))
    notes = (
        *notes,
        f"re-timed: {t[-1]:.3f} s in all, {law.duration:.3f} s along the path (its own timing: "
        f"{path.duration:.3f} s); worst limit ratio {worst:.4f} (analytic rates and finite "
        f"differences of q at {dt:g} s)",
    )
    report = trajectory_report(arm, t, joined, dq, ddq, dddq, samples.T_world_tool, notes=notes)
    return JointTrajectory(
        t=t,
        q=q,
        dq=dq,
        ddq=ddq,
        dddq=dddq,
        q2=q2,
        branch=branch,
        rates=joined.rates,
        samples=samples,
        report=report,
        path_time=path_time,
    )
