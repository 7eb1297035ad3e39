"""The path's own timing stretched by one factor: a candidate law for paths at rest at both ends.

A path that is at rest at both ends in its own time (q' = q'' = 0 there, as every leg of a
B-spline path is) can be streamed on its own timing stretched by one factor k, s = t / k. The
joint rates are then q'/k, q''/k^2 and q'''/k^3, so the smallest k that keeps every limit is the
largest over the path of max(|q'|/v, sqrt(|q''|/a), cbrt(|q'''|/j)). Such a law is as smooth as
the path's own (to the jerk) and rest to rest.

Where it helps: a short move whose duration the jerk limits set. The moving average of the
velocity + acceleration optimum (:mod:`longarm.trajectory.timing`) runs its backbone fastest
where the path's own q' is small, as near a B-spline leg's ends, and the path's own q'' and q'''
then cost jerk that the repairs must buy back; on the 5 s legs of the wrist-stop test the
stretched own timing is about 40 % shorter. On long paths (the paper's) it is far longer, and
is not built. The re-timing takes it only when it is shorter and every limit holds on the
streamed samples, by the chain rule and by finite differences of q.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from longarm.trajectory.timing_checks import KINDS, chain_rates, fd_ratios, ratio

__all__ = ["REST_TOL", "stretched_own_timing"]

#: The path counts as at rest at an end when |q'| / v and |q''| / a there are below this
#: (units of the path's time [s] and [s^2]): the streamed trajectory then starts and ends at
#: rest to within it times the stretch.
REST_TOL = 1e-12
#: Headroom the stretch leaves below every limit (the grid's geometry sees not every sample).
_TARGET = 0.999
#: Most evaluations at the output samples (each one grows k by what the excess asks).
_ROUNDS = 3


def stretched_own_timing(
    geometry: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]],
    S: float,
    grid: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    lim: np.ndarray,
    dt: float,
    beat: float,
):
    """The path's own timing stretched to meet every limit ``lim`` (3, n) at the output step
    ``dt`` [s], as the timing's candidate tuple ``(T, s, sd, sdd, sddd, q, (dq, ddq, dddq),
    worst, window)``; None when the path is not at rest at both ends, or the stretched timing
    is not shorter than ``beat`` [s], or breaks a limit after :data:`_ROUNDS` tries. ``grid``
    is the timing's s-grid and the path's derivatives there; ``geometry`` gives them at any
    sorted s."""
    _, g1, g2, g3 = grid
    vel, acc, jerk = lim
    at_rest = max(np.max(np.abs(g1[[0, -1]]) / vel), np.max(np.abs(g2[[0, -1]]) / acc))
    if not at_rest <= REST_TOL:
        return None
    need = (np.abs(g1) / vel, np.sqrt(np.abs(g2) / acc), np.cbrt(np.abs(g3) / jerk))
    k = max(float(np.max(x)) for x in need) / _TARGET
    for _ in range(_ROUNDS):
        M = math.ceil(k * S / dt - 1e-9)  # whole output steps: k as stretched as that makes it
        T = M * dt
        if not (M >= 3 and T < beat):
            return None
        k = T / S
        t = np.arange(M + 1) * dt
        s = np.minimum(t / k, S)
        s[-1] = S
        q, q1, q2, q3 = geometry(s)
        sd, sdd, sddd = np.full(M + 1, 1.0 / k), np.zeros(M + 1), np.zeros(M + 1)
        rates = chain_rates(q1, q2, q3, sd, sdd, sddd)
        analytic = [float(np.max(ratio(r, lm))) for r, lm in zip(rates, lim, strict=True)]
        fd = [float(np.max(r)) for r in fd_ratios(q, dt, lim)]
        worst = dict(zip(KINDS, analytic, strict=True))
        worst.update({f"fd_{kind}": x for kind, x in zip(KINDS, fd, strict=True)})
        over = [max(a, f) for a, f in zip(analytic, fd, strict=True)]
        if max(over) <= 1.0:
            for x in rates:  # at rest to within REST_TOL / k: rounding of the path's own rest
                x[[0, -1]] = 0.0
            return T, s, sd, sdd, sddd, q, rates, worst, math.nan
        grow = max(over[0], math.sqrt(over[1]), math.cbrt(over[2]))
        k *= grow / _TARGET
    return None
