"""The timing's checks: the joint rates of a timing by the chain rule, and their ratios to the
limits (analytic, and by finite differences of q at the output step)."""

from __future__ import annotations

import numpy as np

__all__ = ["KINDS", "chain_rates", "fd_ratios", "ratio"]

#: The kinds of limit, in the order of the derivatives.
KINDS = ("velocity", "acceleration", "jerk")


def chain_rates(q1, q2, q3, sd, sdd, sddd):
    """dq, ddq, dddq (M, n) from the path derivatives q1, q2, q3 (M, n) of q and the time
    derivatives sd, sdd, sddd (M,) of the path parameter."""
    sd_, sdd_, sddd_ = sd[:, None], sdd[:, None], sddd[:, None]
    return q1 * sd_, q1 * sdd_ + q2 * sd_**2, q1 * sddd_ + 3.0 * q2 * sd_ * sdd_ + q3 * sd_**3


def ratio(x: np.ndarray, lim: np.ndarray) -> np.ndarray:
    """(M,) max over joints of |x| / lim, NaN-safe: a NaN or inf rate gives inf."""
    r = np.abs(x) / lim
    r = np.where(np.isfinite(r), r, np.inf)
    return np.max(r, axis=1)


def fd_ratios(q: np.ndarray, dt: float, lim: np.ndarray) -> list[np.ndarray]:
    """(M,) ratios of the first three finite differences of q at dt (uniform grid) to the
    limits, padded at the end so that entry k is the difference starting at sample k."""
    out = []
    d = q
    M = q.shape[0]
    for k in range(3):
        d = np.diff(d, axis=0)
        r = ratio(d / dt ** (k + 1), lim[k])
        out.append(np.concatenate([r, np.zeros(M - r.size)]))
    return out
