"""One continuous joint path from a sequence of tool poses, through the analytic IK.

Every sample is solved for all eight branches at once (:class:`~longarm.ik.pieper.PieperIK`); then each
step takes the solution nearest the previous one, judged by the largest single-joint move with
2 pi unwrapping. The distances between consecutive samples' slots are computed vectorised; the
sequential choice is a loop over integers. Where a sample is at (or numerically near) a
singularity, it is solved again with the previous configuration as reference, so the free angle
(q5 with the wrist aligned, q1 with the wrist centre on the joint-1 axis) is held steady instead
of jumping to an arbitrary value.

The returned path is unwrapped (continuous, so it may leave (-pi, pi]): what a joint must really
travel.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from longarm._util.checks import as_finite_array, as_transform
from longarm.errors import (
    InputError,
    JointLimitError,
    PathContinuityError,
    SingularCrossingError,
    SingularStartError,
)
from longarm.ik.pieper import BRANCH_LABELS, Singularity, branch_index, wrap_angle

if TYPE_CHECKING:
    from longarm.ik.pieper import PieperIK

__all__ = [
    "DEFAULT_MAX_STEP",
    "FAMILY_SWITCH_STEP",
    "IKPathResult",
    "solve_path",
    "solve_path_refined",
]

#: Largest single-joint move allowed between consecutive samples [rad]. At 1 kHz this is far
#: above any real joint speed (0.2 rad per ms = 200 rad/s) and far below a branch jump.
DEFAULT_MAX_STEP = 0.2

_RESOLVE = np.uint8(Singularity.WRIST | Singularity.SHOULDER)


@dataclass(frozen=True)
class IKPathResult:
    """A continuous joint path and how it was chosen.

    Attributes:
        q: joint angles (N, 7) [rad], unwrapped (continuous).
        branch: slot index (N,) of the branch taken at each sample (labels in ``labels``).
        singularity: (N,) :class:`~longarm.ik.pieper.Singularity` flags of the chosen solutions.
        step: (N,) largest single-joint move into each sample [rad] (0 for sample 0, or the move
            from ``q_start`` when a configuration was given).
        switches: the samples where the branch label changes, as (sample, from, to).
        labels: the slot labels.
    """

    q: np.ndarray
    branch: np.ndarray
    singularity: np.ndarray
    step: np.ndarray
    switches: tuple[tuple[int, str, str], ...]
    labels: tuple[str, ...] = BRANCH_LABELS

    @property
    def branch_labels(self) -> list[str]:
        """The branch label at every sample."""
        return [self.labels[int(i)] for i in self.branch]


def _moves(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Largest single-joint move from each of ``a`` (..., 7) to ``b`` (..., 7), NaN -> inf."""
    m = np.abs(wrap_angle(b - a)).max(axis=-1)
    return np.where(np.isnan(m), np.inf, m)


def _follow(qj: np.ndarray, i: int, k0: int, k1: int) -> tuple[np.ndarray, np.ndarray]:
    """From slot i at samples k0-1 .. k1-2, the nearest slot at samples k0 .. k1-1 and the move.

    ``qj`` is the IK's solutions joint-major (7, 8, n). Returns the slots (k1-k0,) and the
    largest single-joint moves [rad] (2 pi wrapped; inf where no solution). Exact, and cheap:
    the four slots of the other shoulder all have q1 exactly pi from this shoulder's (by
    construction of the IK), so they are at least ``pi - m`` away when the nearest slot of the
    same shoulder is ``m`` away; they are only examined where ``m >= pi / 2``.
    """
    two_pi = 2.0 * np.pi
    base = i & 4  # first slot of i's shoulder (slot = 4 * shoulder + 2 * elbow + wrist)
    a = qj[:, i, k0 - 1 : k1 - 1]  # (7, m)
    b = qj[:, base : base + 4, k0:k1]  # (7, 4, m)
    d = np.abs(b - a[:, None, :])
    np.minimum(d, two_pi - d, out=d)  # wrapped: the angles are in (-pi, pi]
    moves = d.max(axis=0)  # (4, m)
    np.nan_to_num(moves, copy=False, nan=np.inf)
    pick = np.argmin(moves, axis=0)
    best = base + pick
    move = np.take_along_axis(moves, pick[None], axis=0)[0]
    far = np.flatnonzero(move >= np.pi / 2)
    if far.size:  # examine all 8 slots exactly there
        all_moves = _moves(a[:, far].T[:, None, :], qj[:, :, k0 + far].transpose(2, 1, 0))
        best[far] = np.argmin(all_moves, axis=1)
        move[far] = all_moves.min(axis=1)
    return best, move


#: Samples examined at a time while following one slot (bounds the work per branch switch).
_FOLLOW_WINDOW = 4096


def solve_path(
    ik: PieperIK,
    T_world_tool: np.ndarray,
    q2: float,
    q_start: np.ndarray | str | None = None,
    *,
    max_step: float = DEFAULT_MAX_STEP,
    enforce_limits: bool = False,
) -> IKPathResult:
    """A continuous joint path through poses ``T_world_tool`` (N, 4, 4) with joint 2 at ``q2``.

    Args:
        q_start: where to start: a configuration (7,) [rad] (the first sample takes the solution
            nearest it, and must lie within ``max_step`` of it), a branch label such as
            ``"front/up/noflip"``, or ``None`` (the solution nearest q = 0, preferring those
            within the joint limits).
        max_step: largest single-joint move allowed between consecutive samples [rad].
        enforce_limits: only consider solutions within the joint position limits, and raise
            :class:`JointLimitError` if the unwrapped path leaves them.

    Raises:
        UnreachableError: a sample has no solution (names the sample and why).
        PathContinuityError: no solution within ``max_step`` of the previous sample (names the
            sample, the joint and the move).
    """
    T, single = as_transform(T_world_tool, "T_world_tool")
    if single:
        T = T.reshape(1, 4, 4)
    step_limit = float(as_finite_array(max_step, "max_step", shape=()))
    if step_limit <= 0:
        raise InputError(
            f"max_step must be positive [rad], got {max_step!r}", value=max_step, field="max_step"
        )
    res = ik.solve(
        T, q2, residual=False, enforce_limits=enforce_limits, on_unreachable="raise", _checked=True
    )
    qs, n = res.q, T.shape[0]
    flags = res.singularity
    held = ik.holding()  # the singular samples: the free angle held where the pose allows

    # --- the first sample
    q_ref0 = None
    if isinstance(q_start, str):
        slot = branch_index(q_start)
        if not res.valid[0, slot]:
            raise InputError(
                f"branch {q_start!r} has no solution at sample 0 (valid: "
                f"{[BRANCH_LABELS[i] for i in np.flatnonzero(res.valid[0])]})",
                value=q_start,
                field="q_start",
            )
    elif q_start is not None:
        q_ref0 = as_finite_array(q_start, "q_start", shape=(7,))
        if flags[0].any():
            qs0 = held.solve(
                T[0], q2, q_ref=wrap_angle(q_ref0), residual=False, enforce_limits=enforce_limits
            ).q
            qs = qs.copy()
            qs[0] = qs0
        moves0 = _moves(q_ref0, qs[0])
        slot = int(np.argmin(moves0))
        if moves0[slot] > step_limit:
            joint = int(np.nanargmax(np.abs(wrap_angle(qs[0, slot] - q_ref0))))
            raise PathContinuityError(
                f"sample 0: the nearest solution to q_start moves joint {joint + 1} by {moves0[slot]:.4g} rad "
                f"(max_step {step_limit:g} rad)",
                sample=0,
                joint=joint + 1,
                step=float(moves0[slot]),
            )
    else:
        size = np.where(res.valid[0], np.abs(np.nan_to_num(qs[0], nan=np.inf)).max(axis=-1), np.inf)
        size = size + np.where(res.within_limits[0], 0.0, 100.0)  # prefer solutions within limits
        slot = int(np.argmin(size))

    # --- follow the chosen slot, vectorised between the (rare) samples where it changes or
    # where the sample is solved again (near a singularity, holding the free angle steady)
    qj = np.ascontiguousarray(qs.transpose(2, 1, 0))  # (7, 8, n): the IK's own layout
    resolve = np.asarray((flags & _RESOLVE).any(axis=1))
    resolve_at = np.flatnonzero(resolve)
    chosen = np.empty(n, dtype=np.intp)
    step = np.zeros(n)
    chosen[0] = i = slot
    override: dict[int, np.ndarray] = {}  # sample -> q where solved again
    k, slow_prev = 1, False
    while k < n:
        if resolve[k] or slow_prev:
            q_prev = override[k - 1] if (k - 1) in override else qs[k - 1, i]
            cand = held.solve(
                T[k : k + 1],
                q2,
                q_ref=q_prev,
                residual=False,
                enforce_limits=enforce_limits,
                _checked=True,  # T was validated with the batch
            ).q[0]
            m = _moves(q_prev, cand)
            chosen[k] = i = int(np.argmin(m))
            override[k], step[k] = cand[i], float(m[i])
            slow_prev = bool(resolve[k])
            k += 1
            continue
        k1 = min(k + _FOLLOW_WINDOW, n)
        nxt = np.searchsorted(resolve_at, k)
        if nxt < resolve_at.size:
            k1 = min(k1, int(resolve_at[nxt]))
        best, move = _follow(qj, i, k, k1)
        change = np.flatnonzero(best != i)
        end = k + int(change[0]) if change.size else k1
        chosen[k:end], step[k:end] = i, move[: end - k]
        if end < k1:  # the nearest slot changes at sample `end`
            chosen[end] = i = int(best[end - k])
            step[end] = move[end - k]
            end += 1
        k = end
    q_sel = qs[np.arange(n), chosen]
    for kk, qk in override.items():
        q_sel[kk] = qk
    if q_ref0 is not None:
        step[0] = _moves(q_ref0, q_sel[0])
    too_far = np.flatnonzero(step[1:] > step_limit)
    if too_far.size:
        k = int(too_far[0]) + 1
        prev = q_sel[k - 1]
        d = np.abs(wrap_angle(q_sel[k] - prev))
        joint = int(np.argmax(d))
        raise PathContinuityError(
            f"sample {k}: no IK solution within max_step {step_limit:g} rad of sample {k - 1}; "
            f"the nearest moves joint {joint + 1} by {d[joint]:.4g} rad",
            sample=k,
            joint=joint + 1,
            step=float(d[joint]),
        )

    # --- unwrap: accumulate the wrapped moves from the start
    start = q_sel[0] if q_ref0 is None else q_ref0 + wrap_angle(q_sel[0] - q_ref0)
    path = np.empty((n, 7))
    path[0] = start
    if n > 1:
        path[1:] = start + np.cumsum(wrap_angle(np.diff(q_sel, axis=0)), axis=0)
    if enforce_limits:
        lo, hi = ik.q_lower, ik.q_upper
        bad = (path < lo - 1e-12) | (path > hi + 1e-12)
        if bad.any():
            k, j = (int(x) for x in np.argwhere(bad)[0])
            raise JointLimitError(
                f"sample {k}: the continuous path takes joint {j + 1} to {path[k, j]:.4g} rad, outside "
                f"[{lo[j]:.4g}, {hi[j]:.4g}] rad",
                value=float(path[k, j]),
                field=f"joint{j + 1}",
            )
    changes = np.flatnonzero(chosen[1:] != chosen[:-1]) + 1
    switches = tuple(
        (int(k), BRANCH_LABELS[chosen[k - 1]], BRANCH_LABELS[chosen[k]]) for k in changes
    )
    sing = np.take_along_axis(flags, chosen[:, None], axis=1)[:, 0]
    return IKPathResult(q=path, branch=chosen, singularity=sing, step=step, switches=switches)


#: A step this large between samples is a jump between shoulder families, not motion [rad].
FAMILY_SWITCH_STEP = 3.0
#: Smallest interval of path time that refinement splits [s]: a jump that persists below it is
#: an exact singular crossing (a self-motion of the free joint, the tool standing still).
MIN_REFINE_INTERVAL = 1e-9
#: Most rounds of refinement.
MAX_REFINE = 40


def _held_until(path: IKPathResult, k: int) -> bool:
    """Whether samples 0 .. k-1 are all singular (the free angle held from the start choice)."""
    return bool(k > 0 and np.all(path.singularity[:k] != 0))


#: Golden-section steps that locate the most singular pose of an exact crossing in path time.
_GOLDEN_STEPS = 80


def _crossing(
    ik: PieperIK,
    poses_at: Callable[[np.ndarray], np.ndarray],
    grid: np.ndarray,
    path: IKPathResult,
    k: int,
    q2: float,
) -> tuple[float, np.ndarray, np.ndarray]:
    """Where the jump into sample k is an exact singular crossing: the path time of the most
    singular pose between the samples around it (the wrist centre nearest the joint-1 axis
    where the IK flags the shoulder singular, else the least |sin theta6|), and the configurations there that the path
    arrives with (held from sample k-1) and leaves with (held from sample k)."""
    shoulder = bool(path.singularity[k - 1] & Singularity.SHOULDER)
    i0 = k - 1
    while i0 > 0 and path.singularity[i0 - 1] != 0:
        i0 -= 1
    lo, hi = float(grid[max(i0 - 1, 0)]), float(grid[k])
    ref = wrap_angle(path.q[k - 1])
    off5 = float(ik.offsets[5])

    def measure(times: np.ndarray) -> np.ndarray:
        T = poses_at(times)
        if shoulder:
            pA = T[:, :3, 3] - ik.d7 * T[:, :3, 2]
            return np.hypot(pA[:, 0], pA[:, 1])
        sols = ik.holding().solve(T, q2, q_ref=ref, residual=False, on_unreachable="nan").q
        slot = np.argmin(_moves(ref, sols), axis=-1)
        q6 = np.take_along_axis(sols[..., 5], slot[:, None], axis=1)[:, 0]
        return np.nan_to_num(np.abs(np.sin(q6 + off5)), nan=np.inf)

    scan = np.linspace(lo, hi, 65)
    i = int(np.argmin(measure(scan)))
    a, b = float(scan[max(i - 1, 0)]), float(scan[min(i + 1, scan.size - 1)])
    g = (math.sqrt(5.0) - 1.0) / 2.0
    for _ in range(_GOLDEN_STEPS):  # the measure is unimodal there (approach, stop, leave)
        if b - a <= 1e-15 * max(1.0, abs(b)):
            break
        x1, x2 = b - g * (b - a), a + g * (b - a)
        m1, m2 = measure(np.array([x1, x2]))
        a, b = (a, x2) if m1 <= m2 else (x1, b)
    s_c = min(max(0.5 * (a + b), lo), hi)
    ia = max(int(np.searchsorted(grid, s_c, side="right")) - 1, 0)
    arrives = solve_path(
        ik, poses_at(np.array([grid[ia], s_c])), q2, path.q[ia], max_step=FAMILY_SWITCH_STEP
    ).q[-1]
    leaves = solve_path(
        ik, poses_at(np.array([grid[k], s_c])), q2, path.q[k], max_step=FAMILY_SWITCH_STEP
    ).q[-1]
    return s_c, arrives, leaves


def solve_path_refined(
    ik: PieperIK,
    poses_at: Callable[[np.ndarray], np.ndarray],
    t: np.ndarray,
    q2: float,
    q_start: np.ndarray | str | None = None,
    *,
    max_step: float = DEFAULT_MAX_STEP,
) -> tuple[np.ndarray, np.ndarray, IKPathResult]:
    """:func:`solve_path` at the times ``t`` (N,) [s] of a path, refined locally: where a joint
    would move more than ``max_step`` between two samples (a near-singular passage), samples
    are inserted there (``poses_at(times) -> (M, 4, 4)`` gives the path's poses) until every
    step is below it.

    A path that starts on a singularity (the wrist centre on the joint-1 axis, say: a crane
    move from above the column) and leaves it in a direction that needs another free angle than
    the start choice gives starts with the free angle it leaves with, unless ``q_start`` is a
    configuration (then the self-motion that would be needed is refused, as below).

    Returns ``(grid, asked, path)``: the refined times, a mask of the samples of ``t`` among
    them, and the IK path on the refined grid.

    Raises:
        SingularCrossingError: a jump persists down to :data:`MIN_REFINE_INTERVAL` in the
            middle of the path (an exact singular crossing: the path time, the configurations
            it arrives and leaves with).
        PathContinuityError: a jump that is a switch of shoulder family; names the time.
        UnreachableError: a pose out of reach (from the IK).
    """
    grid = np.asarray(t, dtype=np.float64)
    asked = np.ones(grid.shape[0], dtype=bool)  # False for the samples refinement inserts
    departs: np.ndarray | None = None  # the start configuration found by leaving a singularity
    for _ in range(MAX_REFINE + 1):
        T = poses_at(grid)
        try:
            path = solve_path(ik, T, q2, q_start, max_step=FAMILY_SWITCH_STEP)
        except PathContinuityError as exc:
            k = exc.sample
            a = grid[k - 1] if k > 0 else grid[0]
            raise PathContinuityError(
                f"at path time {a:.9g} s the joint path would jump by {exc.step:.4g} rad "
                f"(joint {exc.joint}): no continuous motion follows the path there",
                sample=exc.sample,
                joint=exc.joint,
                step=exc.step,
            ) from None
        big = [k for k in np.flatnonzero(path.step > max_step).tolist() if k > 0]
        if not big:
            return grid, asked, path
        pieces, masks, start = [], [], 0
        for k in big:
            a, b = grid[k - 1], grid[k]
            if b - a < MIN_REFINE_INTERVAL:
                j = int(np.argmax(np.abs(path.q[k] - path.q[k - 1])))
                if departs is None and not isinstance(q_start, np.ndarray) and _held_until(path, k):
                    # the path starts on a singularity with the free angle held from the start
                    # choice, then leaves it: start with the free angle it leaves with instead
                    departs = solve_path(ik, T[k::-1], q2, q_start, max_step=FAMILY_SWITCH_STEP).q[
                        -1
                    ]
                    q_start = departs
                    break
                if _held_until(path, k):
                    leaves = solve_path(ik, T[k::-1], q2, q_start, max_step=FAMILY_SWITCH_STEP)
                    raise SingularStartError(
                        f"the path starts on a singularity and leaves it with joint {j + 1} at "
                        f"{path.q[k, j]:.4g} rad, {path.step[k]:.4g} rad from q_start's: start "
                        f"there (q_start with q{j + 1} = {path.q[k, j]:.6g}), give no q_start, or "
                        "re-time the path (arm.retime plans the turn of the free joint with the "
                        "tool standing still)",
                        sample=int(k),
                        joint=j + 1,
                        step=float(path.step[k]),
                        departs=leaves.q[-1],
                    )
                s_c, arrives, leaves_q = _crossing(ik, poses_at, grid, path, k, q2)
                if path.singularity[k - 1] & Singularity.SHOULDER:
                    j = 0  # the free joint (q7 turns back with it)
                raise SingularCrossingError(
                    f"the path reaches a singularity exactly at path time {s_c:.9g} s and "
                    f"leaves it with joint {j + 1} {path.step[k]:.4g} rad from the angle it "
                    f"arrives with: the tool must stand still there while joint {j + 1} turns "
                    "(arm.retime plans that self-motion), or move a waypoint off the singularity",
                    sample=int(k),
                    joint=j + 1,
                    step=float(path.step[k]),
                    path_time=s_c,
                    arrives=arrives,
                    departs=leaves_q,
                )
            m = min(int(np.ceil(path.step[k] / max_step)) * 2, 64)
            pieces += [grid[start:k], np.linspace(a, b, m + 1)[1:-1]]
            masks += [asked[start:k], np.zeros(m - 1, dtype=bool)]
            start = k
        else:
            grid = np.concatenate([*pieces, grid[start:]])
            asked = np.concatenate([*masks, asked[start:]])
    raise PathContinuityError(  # pragma: no cover - refinement limit
        "the joint path jumps in too many places to refine", sample=0, joint=0, step=0.0
    )
