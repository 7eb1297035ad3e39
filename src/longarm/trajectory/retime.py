"""Time-optimal, jerk-limited re-timing of a tool path: the fastest motion the arm can follow.

The tool stays on the geometric path exactly; only the timing changes. With ``s`` the time of
the original path (its *path time*), the joint path ``q(s)`` comes from the analytic IK on the
path's poses, its first and second derivatives in s from the Jacobian (:func:`joint_rates`), and
the third by differences of the analytic second one (between the samples where they are dense,
as at the output; else a central difference of step :data:`THIRD_DERIVATIVE_STEP`): all in
:class:`~longarm.trajectory.path_geometry.PathGeometry`. The timing
law ``s(t)`` (:mod:`longarm.trajectory.timing`) is the fastest that keeps every joint within its
velocity, acceleration and jerk limits, rest to rest; the streamed trajectory at the output rate
is then, by the chain rule,

    dq = q' sd,  ddq = q' sdd + q'' sd^2,  dddq = q' sddd + 3 q'' sd sdd + q''' sd^3,

with ``q`` evaluated by the IK at the exact ``s(t)`` of every output sample.

The start branch: when ``q_start`` is not given, every IK branch at the first pose is followed
along the path; the first (fastest) of those that keep every joint within its position limits is
taken. When no shoulder family reaches the whole path, the error says which, when and by how
much (:func:`longarm.ik.reachability.explain_unreachable`).

Stops on a singularity: where the path reaches a singularity exactly and leaves it with another
free angle than it arrived with (:class:`~longarm.errors.SingularCrossingError`; a
:class:`~longarm.path.compose.PathSequence` in to the column axis and out another way), the
path is cut there into stretches timed from rest to rest, and between them the free joint turns
with the tool standing still (:mod:`longarm.trajectory.self_motion`), timed by the same law; so
at a singular start from a ``q_start`` with another free angle. Next to a stop (or an end) on
the wrist singularity, where the IK knows q5 only to rounding / sin(theta6), q5 is held on its
own smooth expansion (:mod:`longarm.ik.wrist_hold`), so the 1 kHz differences stay smooth.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from longarm.errors import (
    InputError,
    LongArmError,
    PathContinuityError,
    SingularCrossingError,
    SingularStartError,
    UnreachableError,
)
from longarm.ik.branches import wrap_angle
from longarm.ik.reachability import explain_unreachable
from longarm.path.compose import PathWindow
from longarm.trajectory.joint_trajectory import (
    FREE_JOINTS,
    JointRates,
    JointTrajectory,
    trajectory_report,
)
from longarm.trajectory.path_geometry import THIRD_DERIVATIVE_STEP, PathGeometry
from longarm.trajectory.self_motion import plan_self_motion, rates_of
from longarm.trajectory.timing import TimingLaw, retime_joint_path

if TYPE_CHECKING:
    from longarm.ik.pieper import PieperIK
    from longarm.kinematics.model import ArmModel
    from longarm.path.samples import PathSamples, ToolPath

__all__ = ["THIRD_DERIVATIVE_STEP", "PathGeometry", "choose_start", "retime"]

#: Path-time step of the branch survey [s] (refined locally where it must be).
SURVEY_DT = 1e-2
#: Path-time step of the explanation when no branch follows the path [s].
EXPLAIN_DT = 1e-3
#: Most exact singular crossings (self-motions) planned along one path.
MAX_CROSSINGS = 50
#: A stretch starts in a wrist hold at the q5 it is given when the two differ by less than this
#: times the hold's band [rad] (the orientation error that costs); else the free joint turns.
PIN_TOL = 1e-10
#: A stretch of the path shorter than this [s of path time] between a crossing and the next
#: stop is not timed (the tool is there already, to far below the IK's tolerances).
MIN_STRETCH_S = 1e-9


def _too_many_crossings() -> PathContinuityError:
    return PathContinuityError(
        f"the path reaches singularities exactly in more than {MAX_CROSSINGS} places; move "
        "waypoints off them",
        sample=0,
        joint=0,
        step=0.0,
    )


def _survey(
    arm: ArmModel, solver: PieperIK, path: ToolPath, q2: float, label: str, s: np.ndarray
) -> tuple[np.ndarray, float]:
    """The joint path from the branch ``label`` at the path times ``s`` (and at every exact
    singular crossing, continuing with the angle the path leaves with), and its
    velocity-limited duration ``sum over samples of max_i |dq_i| / v_i`` [s]."""
    vel = arm.robot_data.velocity_limits
    qs, cost = [], 0.0
    s0, S = 0.0, float(path.duration)
    q_from_: np.ndarray | str = label
    for _ in range(MAX_CROSSINGS + 1):
        times = np.concatenate([[0.0], s[s > s0] - s0])
        rest = path if s0 == 0.0 else PathWindow(path, s0, S)
        try:
            jr = PathGeometry(arm, solver, rest, q2, q_from_, hold_wrist=False).rates(times)
            end = None
        except SingularCrossingError as exc:
            end = exc.path_time
            times = np.append(times[times < end], end)
            window = PathWindow(path, s0, s0 + end)
            jr = PathGeometry(arm, solver, window, q2, q_from_, hold_wrist=False).rates(times)
            q_from_ = exc.departs
        qs.append(jr.q)
        cost += float(np.sum(np.diff(times) * np.max(np.abs(jr.dq[1:]) / vel, axis=1)))
        if end is None:
            return np.concatenate(qs), cost
        s0 += end
    raise _too_many_crossings()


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
    scored = []
    for slot in np.flatnonzero(start.valid[0]):
        label = start.labels[int(slot)]
        try:
            q, cost = _survey(arm, solver, path, q2, label, s)
        except LongArmError:
            continue
        excess = float(np.max(np.maximum(q - data.q_upper, data.q_lower - q).max(axis=0).clip(0.0)))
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


@dataclass(frozen=True)
class _Piece:
    """One rest-to-rest part of a re-timed trajectory: a stretch of the path, or a self-motion
    at one pose (``jr`` None, ``path_time`` constant)."""

    law: TimingLaw
    q: np.ndarray
    path_time: np.ndarray
    branch: np.ndarray
    switches: tuple[tuple[int, str, str], ...]
    jr: JointRates | None = None
    samples: PathSamples | None = None


def _stretch(law: TimingLaw, jr: JointRates, samples: PathSamples, s0: float) -> _Piece:
    return _Piece(law, jr.q, s0 + law.s, jr.path.branch, jr.path.switches, jr, samples)


def _turn(
    arm: ArmModel,
    solver: PieperIK,
    path: ToolPath,
    q2: float,
    s_at: float,
    q_from: np.ndarray,
    q_to: np.ndarray,
    dt: float,
    branch: int,
    why: str,
) -> tuple[_Piece, str]:
    """The self-motion at the path's pose at ``s_at`` [s] from ``q_from`` to the free angle of
    ``q_to``, and the report's note on it."""
    T = path.at(np.array([s_at])).T_world_tool[0]
    law, q = plan_self_motion(arm, solver, T, q2, q_from, q_to, dt=dt)
    m = q.shape[0]
    j = 0 if abs(q[-1, 0] - q_from[0]) > abs(q[-1, 4] - q_from[4]) else 4  # the free joint
    note = (
        f"self-motion at path time {s_at:.3f} s: the tool waits for {law.duration:.3f} s while "
        f"joint {j + 1} turns from {q_from[j]:.4g} to {q[-1, j]:.4g} rad, joint 7 with it "
        f"({why})"
    )
    return _Piece(law, q, np.full(m, s_at), np.full(m, branch), ()), note


def _start_of(
    arm: ArmModel,
    path: ToolPath,
    s0: float,
    geometry: PathGeometry,
    q_from: np.ndarray | str,
    dt: float,
    branch: int,
    why: str,
) -> list[tuple[_Piece, str]]:
    """Start the stretch of ``geometry`` (from path time ``s0`` [s] of ``path``) at ``q_from``.

    The stretch leaves with ``geometry.q_start`` (the configuration the path leaves a singular
    start with, or ``q_from`` itself), q5 taken from its wrist hold if it starts in one: where
    that differs from ``q_from``, the free joint turns first (the self-motion and its note are
    returned). Then the stretch starts from where the turn ends, its hold at that q5."""
    if not isinstance(q_from, np.ndarray):
        return []
    hold = next((h for h in geometry.wrist_holds() if not h.at_end), None)
    leaves = np.array(geometry.q_start, dtype=np.float64)
    if hold is not None:
        leaves[4] = float(hold.angle(hold.s_end))
    turns = []
    if np.max(np.abs(wrap_angle(leaves - q_from))) * (hold.band if hold else 1.0) > PIN_TOL:
        turns.append(
            _turn(arm, geometry.solver, path, geometry.q2, s0, q_from, leaves, dt, branch, why)
        )
        q_from = turns[0][0].q[-1]
    geometry.q_start = q_from
    if hold is not None:
        geometry.pin_start(float(q_from[4]))
    return turns


def _pieces(
    arm: ArmModel,
    solver: PieperIK,
    path: ToolPath,
    q2: float,
    q_start: np.ndarray | str,
    dt: float,
) -> tuple[list[_Piece], list[str]]:
    """The rest-to-rest pieces of the re-timed path: stretches between the path's own stops
    (a :class:`~longarm.path.compose.PathSequence`'s joins) and its exact singular crossings,
    and the self-motions at those (and at a singular start)."""
    pieces: list[_Piece] = []
    notes: list[str] = []
    S = float(path.duration)
    stops = sorted(float(x) for x in getattr(path, "joins", ()) if 0.0 < float(x) < S)
    bounds = [0.0, *stops, S]
    q_from: np.ndarray | str = q_start
    if isinstance(q_from, list | tuple):
        q_from = np.asarray(q_from, dtype=np.float64)
    reach = "the path reaches a singularity there and leaves it with that angle"

    def leave(s0: float) -> str:
        where = "starts" if s0 == 0.0 else "stops"
        return f"the path {where} there on a singularity and leaves it with that angle"

    def start(
        s0: float, geometry: PathGeometry, q: np.ndarray | str, b: int, why: str
    ) -> np.ndarray | str:
        """Start ``geometry``'s stretch from ``q`` (see _start_of); where it starts from."""
        for piece, note in _start_of(arm, path, s0, geometry, q, dt, b, why):
            if sum(p.jr is None for p in pieces) >= MAX_CROSSINGS:
                raise _too_many_crossings()
            pieces.append(piece)
            notes.append(note)
        after = geometry.q_start
        return after if isinstance(after, np.ndarray) else q

    for lo, hi in itertools.pairwise(bounds):
        s0 = lo
        ahead: PathGeometry | None = None  # made while planning the turn into this stretch
        while hi - s0 > MIN_STRETCH_S:
            part = path if (s0, hi) == (0.0, S) else PathWindow(path, s0, hi)
            geometry = ahead if ahead is not None else PathGeometry(arm, solver, part, q2, q_from)
            ahead = None
            b = int(pieces[-1].branch[-1]) if pieces else 0
            try:
                q_from = start(s0, geometry, q_from, b, leave(s0))
                law, jr, samples = _timed(geometry, dt)
            except SingularStartError as exc:
                if not isinstance(q_from, np.ndarray):
                    raise
                # the tool waits at the stretch's first pose while the free joint turns to the
                # angle the path leaves with, then follows the path
                ahead = PathGeometry(arm, solver, part, q2, exc.departs)
                q_from = start(s0, ahead, q_from, b, leave(s0))
                continue
            except SingularCrossingError as exc:
                s_c = s0 + exc.path_time
                window = PathGeometry(arm, solver, PathWindow(path, s0, s_c), q2, q_from)
                window.inherit_start(geometry)
                start(s0, window, q_from, b, leave(s0))
                law, jr, samples = _timed(window, dt)
                pieces.append(_stretch(law, jr, samples, s0))
                ahead = PathGeometry(arm, solver, PathWindow(path, s_c, hi), q2, exc.departs)
                s0, q_from = s_c, start(s_c, ahead, jr.q[-1], int(jr.path.branch[-1]), reach)
                continue
            pieces.append(_stretch(law, jr, samples, s0))
            q_from = jr.q[-1]
            break
    if pieces[0].jr is None:  # a self-motion at the start: the branch the path starts on
        first = pieces[0]
        pieces[0] = replace(first, branch=np.full_like(first.branch, pieces[1].branch[0]))
    return pieces, notes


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

    Where the path reaches a singularity exactly and leaves it with another free angle than it
    arrived with (a stop above the column, then out in another direction; or a start there
    from a ``q_start`` with another free angle), the trajectory stops there and the free joint
    turns while the tool stands still (a self-motion, timed by the same law); the report's
    notes say where and for how long.

    Args:
        path: a tool path (``BSplinePath``, ``LSPBPath``, ``PathSequence``: anything with
            ``duration`` [s] and ``at(t)``).
        q2: the locked joint-2 angle [rad].
        dt: output step [s]; ``t`` is the grid ``k dt`` from 0 (the last step may be shorter).
        q_start: start configuration (7,) [rad] or branch label; default: chosen by
            :func:`choose_start`.

    Returns:
        A :class:`JointTrajectory` with ``t``, ``q``, ``dq``, ``ddq``, ``dddq`` (chain rule),
        ``path_time`` (the original path's time at each sample, constant during a
        self-motion) and a report whose ``feasible`` says whether every limit, position
        included, holds.
    """
    if not (isinstance(dt, int | float) and math.isfinite(dt) and dt > 0):
        raise InputError(f"dt must be a positive time step [s], got {dt!r}", value=dt, field="dt")
    q2 = solver.check_q2(q2)
    notes: tuple[str, ...] = ()
    if q_start is None:
        q_start, notes = choose_start(arm, solver, path, q2)
    pieces, turns = _pieces(arm, solver, path, q2, q_start, dt)
    notes = (*notes, *turns)
    if len(pieces) == 1:
        (one,) = pieces
        law = one.law
        assert one.jr is not None and one.samples is not None  # a stretch of the path
        ratio = max(law.worst_ratio.values()) if law.worst_ratio else float("nan")
        notes = (
            *notes,
            f"re-timed: {law.duration:.3f} s (the path's own timing: {path.duration:.3f} s); "
            f"worst limit ratio {ratio:.4f} (analytic rates and finite differences of q at "
            f"{dt:g} s)",
        )
        return _trajectory(arm, q2, law.t, one.jr, law, one.samples, law.s, notes)
    return _joined(arm, path, q2, pieces, notes, dt)


def _timed(geometry: PathGeometry, dt: float) -> tuple[TimingLaw, JointRates, PathSamples]:
    """The timing law along the geometry's path, the joint rates and the path samples at its
    output samples."""
    path, data = geometry.path, geometry.arm.robot_data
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
    pieces: list[_Piece],
    notes: tuple[str, ...],
    dt: float,
) -> JointTrajectory:
    """The pieces one after another, joined at rest (each later piece's first sample, the same
    configuration as the last of the one before, dropped)."""
    labels = next(p.jr.path.labels for p in pieces if p.jr is not None)
    ts: list[np.ndarray] = []
    qs: list[np.ndarray] = []
    times: list[np.ndarray] = []
    branches: list[np.ndarray] = []
    rates: list[list[np.ndarray]] = []
    switches: list[tuple[int, str, str]] = []
    t_end, n = 0.0, 0
    for i, p in enumerate(pieces):
        cut = 0 if i == 0 else 1
        if n and p.branch[cut] != branches[-1][-1]:
            switches.append((n, labels[int(branches[-1][-1])], labels[int(p.branch[cut])]))
        ts.append(t_end + p.law.t[cut:])
        qs.append(p.q[cut:])
        times.append(p.path_time[cut:])
        branches.append(p.branch[cut:])
        rates.append([x[cut:] for x in _rates_array(p.law)])
        switches += [(k + n - cut, a, b) for k, a, b in p.switches if k >= cut]
        t_end = float(ts[-1][-1])
        n += p.q.shape[0] - cut
    t, q, path_time = np.concatenate(ts), np.concatenate(qs), np.concatenate(times)
    branch = np.concatenate(branches)
    dq, ddq, dddq = (np.concatenate([r[i] for r in rates]) for i in range(3))
    joined = rates_of(arm, q, branch, labels, tuple(switches))
    samples = path.at(path_time)
    worst = max(max(p.law.worst_ratio.values()) for p in pieces)
    moving = sum(p.law.duration for p in pieces if p.jr is not None)
    notes = (
        *notes,
        f"re-timed: {t[-1]:.3f} s in all, {moving:.3f} s along the path (its own timing: "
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
