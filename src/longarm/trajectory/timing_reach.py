"""Velocity + acceleration time-optimal profile on an s-grid, vectorised (no per-stage loop).

The unknowns are x_k = sd^2 at the grid nodes; on stage k (s_k to s_k+1) the path acceleration
u_k = (x_k+1 - x_k) / (2 h_k) is constant. Every joint's acceleration at both nodes of the stage,
``q' u + q'' x``, is linear in (x_k, x_k+1), so each stage is a set of rows ``A x + B y <= a``
(x = x_k, y = x_k+1).

The backward pass K_k = max{x : exists y in [0, K_k+1] with every row} is, for the row that binds,
an increasing affine map of K_k+1 capped by a constant: ``K_k = min(C_k, b_k + m_k K_k+1)``.
Such maps are closed under composition, so the whole pass is a suffix scan (log2 N vectorised
steps) once the binding row of each stage is known; the binding rows are found by iterating
(pick the row that binds at the current K, re-scan) until nothing changes, which takes a few
rounds and is then exact. The forward pass is the backward pass of the reversed path, and the
greatest profile is the pointwise minimum of the two (both sets of reachable values are
intervals, so the two halves join at any node).

Private to ``longarm.trajectory.timing``; imports numpy only.
"""

from __future__ import annotations

import numpy as np

__all__ = ["acceleration_caps", "greatest_profile", "range_min", "velocity_caps"]

_BIG = 1e30
_MAX_ROUNDS = 40


def velocity_caps(q1: np.ndarray, vel: np.ndarray) -> np.ndarray:
    """(N,) largest x = sd^2 allowed by ``|q' sd| <= v`` at every node (``_BIG`` where free)."""
    with np.errstate(divide="ignore"):
        r = np.max(np.abs(q1) / vel, axis=1)
        cap = np.where(r > 0, 1.0 / np.maximum(r, 1e-300) ** 2, _BIG)
    return np.minimum(cap, _BIG)


def acceleration_caps(q1: np.ndarray, q2: np.ndarray, acc: np.ndarray) -> np.ndarray:
    """(N,) (acc: (N, n) per-node limits) largest x for which some sdd meets ``|q' sdd + q'' x| <= a`` for every joint.

    For joints i, l the two intervals of sdd meet iff
    ``|q''_i q'_l - q''_l q'_i| x <= a_i |q'_l| + a_l |q'_i|``; a joint with q' = 0 gives
    ``|q''_i| x <= a_i``.
    """
    n = q1.shape[1]
    cap = np.full(q1.shape[0], _BIG)
    a1 = np.abs(q1)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for i in range(n):
            zero = a1[:, i] == 0
            c = np.where(zero & (q2[:, i] != 0), acc[:, i] / np.abs(q2[:, i]), _BIG)
            cap = np.minimum(cap, c)
            for m in range(i + 1, n):
                den = np.abs(q2[:, i] * q1[:, m] - q2[:, m] * q1[:, i])
                num = acc[:, i] * a1[:, m] + acc[:, m] * a1[:, i]
                c = np.where(den > 0, num / den, _BIG)
                cap = np.minimum(cap, np.nan_to_num(c, nan=_BIG))
    return np.minimum(cap, _BIG)


def _stage_rows(
    h: np.ndarray, q1: np.ndarray, q2: np.ndarray, acc: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows (A, B, a), each (N-1, R), of ``A x_k + B x_k+1 <= a`` on every stage: the lower-side
    row of each joint at both nodes (the side that bounds x_k+1 from below)."""
    g = 1.0 / (2.0 * h)[:, None]
    # node k: q1_k (y - x) g + q2_k x ; node k+1: q1_k1 (y - x) g + q2_k1 y
    A0, B0 = -q1[:-1] * g + q2[:-1], q1[:-1] * g
    A1, B1 = -q1[1:] * g, q1[1:] * g + q2[1:]
    A = np.concatenate([A0, A1], axis=1)
    B = np.concatenate([B0, B1], axis=1)
    a = np.concatenate([acc[:-1], acc[1:]], axis=1)
    sign = np.where(B > 0, -1.0, 1.0)  # choose the sign whose row bounds y from below
    return A * sign, B * sign, a


def _backward(A: np.ndarray, B: np.ndarray, a: np.ndarray, cap: np.ndarray) -> np.ndarray:
    """K_k for k = 0..N-1 (K_N-1 = 0 is the end) from stage rows and node caps (N,)."""
    n_st = A.shape[0]
    # a row with A' > 0 and B' <= 0 gives x <= (a + |B| K) / A; one with A' <= 0 gives a
    # row-only cap through the opposite side (y >= 0): x <= a / |A| (if A != 0).
    pos = A > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        b_all = np.where(pos, a / np.where(pos, A, 1.0), _BIG)
        m_all = np.where(pos, -B / np.where(pos, A, 1.0), 0.0)
        opp = np.where(~pos & (A < 0), a / np.abs(np.where(A < 0, A, 1.0)), _BIG)
    m_all = np.clip(m_all, 0.0, _BIG)
    C = np.minimum(np.minimum(cap[:-1], np.min(opp, axis=1)), _pair_caps(A, B, a))
    rows = np.arange(n_st)
    # start from the row binding at K = cap (an upper bound of the true K)
    K_next = cap[1:].copy()
    K_next[-1] = 0.0
    choice = np.argmin(b_all + m_all * K_next[:, None], axis=1)
    K = np.empty(n_st + 1)
    for _ in range(_MAX_ROUNDS):
        b = b_all[rows, choice]
        m = m_all[rows, choice]
        K[:-1] = _suffix_scan(C, b, m)
        K[-1] = 0.0
        new = np.argmin(b_all + m_all * K[1:, None], axis=1)
        val_new = b_all[rows, new] + m_all[rows, new] * K[1:]
        val_old = b_all[rows, choice] + m_all[rows, choice] * K[1:]
        changed = val_new < val_old * (1 - 1e-12) - 1e-300
        if not np.any(changed):
            break
        choice = np.where(changed, new, choice)
    return np.maximum(K, 0.0)


def _pair_caps(A: np.ndarray, B: np.ndarray, a: np.ndarray) -> np.ndarray:
    """(N-1,) largest x for which the lower bounds on y (rows j) stay below the upper bounds on
    y (the opposite rows m): ``x (A_j |B_m| - A_m |B_j|) <= a_m |B_j| + a_j |B_m|``.

    The right side is symmetric in (j, m) and the coefficient antisymmetric, so each unordered
    pair binds through the orientation with the positive coefficient: ``x <= rhs / |coef|``.
    Rows are processed one at a time on contiguous (rows, stages) arrays.
    """
    At = np.ascontiguousarray(A.T)
    Bt = np.ascontiguousarray(np.abs(B).T)
    at = np.ascontiguousarray(a.T)
    best = np.full(At.shape[1], _BIG)
    for j in range(At.shape[0] - 1):
        coef = np.abs(At[j] * Bt[j + 1 :] - At[j + 1 :] * Bt[j])
        rhs = at[j + 1 :] * Bt[j] + at[j] * Bt[j + 1 :]
        c = np.full(coef.shape, _BIG)
        np.divide(rhs, coef, out=c, where=coef > 0)
        np.minimum(best, c.min(axis=0), out=best)
    return best


def _suffix_scan(C: np.ndarray, b: np.ndarray, m: np.ndarray) -> np.ndarray:
    """K_k = f_k(f_k+1(... f_N-1(0))) with f_k(K) = min(C_k, b_k + m_k K), m_k >= 0."""
    C, b, m = C.copy(), b.copy(), m.copy()
    n = C.size
    d = 1
    while d < n:
        # f_k <- f_k o f_k+d  (f_k+d already covers k+d .. k+2d-1 or to the end)
        Cg, bg, mg = C[d:], b[d:], m[d:]
        Cf, bf, mf = C[:-d], b[:-d], m[:-d]
        newC = np.minimum(Cf, bf + mf * Cg)
        newb = bf + mf * bg
        newm = np.minimum(mf * mg, _BIG)
        C[:-d], b[:-d], m[:-d] = newC, np.minimum(newb, _BIG), newm
        d *= 2
    return np.minimum(C, b)


def greatest_profile(
    s: np.ndarray,
    q1: np.ndarray,
    q2: np.ndarray,
    vel: np.ndarray,
    acc: np.ndarray,
    x_cap: np.ndarray | None = None,
) -> np.ndarray:
    """(N,) greatest x = sd^2 on the nodes ``s`` with x = 0 at both ends, meeting
    ``|q' sd| <= vel`` and ``|q' sdd + q'' sd^2| <= acc`` at every node for the stage's constant
    sdd. ``vel``/``acc`` are (N, n) per-node limits (already scaled by any margin), ``x_cap``
    an optional extra (N,) cap."""
    h = np.diff(s)
    cap = np.minimum(velocity_caps(q1, vel), acceleration_caps(q1, q2, acc))
    if x_cap is not None:
        cap = np.minimum(cap, x_cap)
    cap = cap.copy()
    cap[0] = cap[-1] = 0.0
    A, B, a = _stage_rows(h, q1, q2, acc)
    Kb = _backward(A, B, a, cap)
    # the reversed path: s~ = S - s, q1~ = -q1, q2~ = q2
    Ar, Br, ar = _stage_rows(h[::-1], -q1[::-1], q2[::-1], acc[::-1])
    Kf = _backward(Ar, Br, ar, cap[::-1])[::-1]
    return np.minimum(Kb, Kf)


def range_min(f: np.ndarray, k1: np.ndarray, k2: np.ndarray) -> np.ndarray:
    """min(f[k1:k2]) for every pair (1 where the range is empty), by a sparse table."""
    table = [f]
    span = 1
    while 2 * span <= f.size:
        prev = table[-1]
        table.append(np.minimum(prev[:-span], prev[span:]))
        span *= 2
    out = np.ones(k1.size)
    ok = k2 > k1
    length = (k2 - k1)[ok]
    lev = np.floor(np.log2(length)).astype(int)
    lo, hi = k1[ok], k2[ok] - (1 << lev)
    vals = np.empty(lo.size)
    for L in np.unique(lev):
        m = lev == L
        vals[m] = np.minimum(table[L][lo[m]], table[L][hi[m]])
    out[ok] = vals
    return out
