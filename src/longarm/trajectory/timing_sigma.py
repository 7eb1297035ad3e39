"""The retry in sigma of :func:`longarm.trajectory.timing.retime_joint_path`.

A sharp velocity dip (a near-singular pass) bends the backbone s*(t) on a time scale far below the
averaging window, and the plain law ends far from the bound. Re-parametrized by sigma, the path's
time at its velocity limits (:class:`~longarm.trajectory.timing_average.SigmaMap`), the
velocity-limited arc is straight, and what is left of the jerk there is the geometry's own: the
joints that are not at their limit slow down with the path on the dip's flanks, in sigma a large
``d^3 q / d sigma^3``. :func:`jerk_scale` caps the backbone's speed where that term alone would use
a share of a jerk limit, so that the backbone slows down for the flanks before the average rather
than the repairs after it (which cut the limits over the whole range a window saw).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from longarm.trajectory.timing_average import SigmaMap

__all__ = [
    "SIGMA_FLOOR",
    "SIGMA_JERK_SHARE",
    "SIGMA_POWER",
    "SIGMA_ROUNDS",
    "SIGMA_STRETCH",
    "NotShorter",
    "jerk_scale",
    "retry",
]

#: the floor of d sigma / ds as a fraction of its median (the rest-to-rest ends, where q' = 0)
SIGMA_FLOOR = 0.1
#: d sigma / ds is the p-norm of q_i' / v_i with this p: near the max-norm, so that the joint at
#: its velocity limit has a constant d q / d sigma (the 2-norm mixes in the other joints, whose
#: share changes on a dip's flanks; 8 against 2: about 1 % shorter on the dip paths, measured)
SIGMA_POWER = 8
#: in sigma, a jerk excess r cuts the velocity limit by k^b and the acceleration limit by k^(2b),
#: k = r^(1/3) (a damped stretch of time: there the excess is the geometry's q3 sd^3, not a
#: jump of sdd; b = 1 over-cuts over the window's range, measured on the dip path)
SIGMA_STRETCH = 0.5
#: the share of each jerk limit the geometry's term q''' sd^3 alone may use at the backbone's
#: speed in sigma (:func:`jerk_scale`); the rest is left to the terms in sdd and sddd. Measured on
#: the dip paths of the tests (widths 0.015-0.03, heights 20-40): 0.4-0.6 within 1 %, 1.0 1-2 %
#: longer, no cap 8-18 % longer
SIGMA_JERK_SHARE = 0.5
#: backbone solves allowed in sigma (the damped repairs take more rounds)
SIGMA_ROUNDS = 30


class NotShorter(Exception):
    """Raised by the solver in sigma when a backbone is already longer than the law to beat
    (no law from it can win; a tiny capped speed would also mean a huge number of samples)."""

    def __init__(self, rounds: int, calls: int) -> None:
        super().__init__(rounds, calls)
        self.rounds, self.calls = rounds, calls


def jerk_scale(q1: np.ndarray, q3: np.ndarray, vel: np.ndarray, jerk: np.ndarray) -> np.ndarray:
    """(N,) factors <= 1 on the velocity limits at the nodes that cap sd where
    ``|q_i''' sd^3| <= SIGMA_JERK_SHARE * j_i`` (|q'''| the largest of the node and its two
    neighbours: the peaks of a dip's flanks fall between nodes)."""
    a3 = np.abs(q3)
    a3 = np.maximum(a3, np.maximum(np.vstack([a3[1:], a3[-1:]]), np.vstack([a3[:1], a3[:-1]])))
    with np.errstate(divide="ignore"):
        cap_j = np.min((SIGMA_JERK_SHARE * jerk / a3) ** (1.0 / 3.0), axis=1)
        cap_v = 1.0 / np.max(np.abs(q1) / vel, axis=1)
    return np.minimum(1.0, cap_j / cap_v)


def retry(
    retime: Callable[..., Any],
    geometry: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]],
    S: float,
    grid: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    lim: np.ndarray,
    dt: float,
    n_grid: int,
    beat: float,
):
    """The law of the same path re-timed in sigma by ``retime`` (the timing's solver), mapped back
    to s (s = s(sigma), then its time derivatives by the chain rule with d^k s / d sigma^k), or
    None if it breaks a limit or is not shorter than ``beat``; also the rounds and geometry calls
    it took."""
    rounds = calls = 0
    law = None
    # the capped try first; if it does not win, the plain one (2-norm, no cap: on a crane move
    # it wins where the capped one does not)
    for power, cap in ((SIGMA_POWER, True), (2, False)):
        sm = SigmaMap(*grid, lim[0], SIGMA_FLOOR, power)
        if not sm.min_rho > 0.0:
            continue

        def in_sigma(x: np.ndarray, sm: SigmaMap = sm):
            s, s1, s2, s3 = sm.inverse(x)
            s1, s2, s3 = s1[:, None], s2[:, None], s3[:, None]
            q, q1, q2, q3 = geometry(np.clip(s, 0.0, S))
            return q, q1 * s1, q2 * s1**2 + q1 * s2, q3 * s1**3 + 3.0 * q2 * s1 * s2 + q1 * s3

        try:
            law = retime(
                in_sigma,
                sm.S,
                *lim,
                dt=dt,
                n_grid=n_grid,
                max_rounds=SIGMA_ROUNDS,
                _stretch=SIGMA_STRETCH,
                _beat=beat,
                _jerk_cap=cap,
            )
        except NotShorter as e:
            rounds, calls, law = rounds + e.rounds, calls + e.calls, None
            continue
        rounds, calls = rounds + law.rounds, calls + law.geometry_calls
        if max(law.worst_ratio.values()) <= 1.0 and law.duration < beat:
            break
        law = None
    if law is None:
        return None, rounds, calls
    s, s1, s2, s3 = sm.inverse(law.s)
    s = np.clip(np.maximum.accumulate(s), 0.0, S)
    s[0], s[-1] = 0.0, S
    x1, x2, x3 = law.sd, law.sdd, law.sddd
    sd, sdd = s1 * x1, s2 * x1**2 + s1 * x2
    sddd = s3 * x1**3 + 3.0 * s2 * x1 * x2 + s1 * x3
    rates = (law.dq, law.ddq, law.dddq)
    out = (law.duration, s, sd, sdd, sddd, law.q, rates, law.worst_ratio, law.window)
    return out, rounds, calls
