"""The backbone s*(t) of :mod:`longarm.trajectory.timing` and its moving average.

The backbone is piecewise quadratic in time (constant sdd on each stage of the grid). The timing
streamed is its centred moving average with a half-width w(t) that may vary smoothly in time:

    s(t) = (F(t + w) - F(t - w)) / (2 w),    F the antiderivative of s*,

closed form at any t, and so are its first three derivatives (chain rule in w', w'', w''';
w is a quintic blend, so w''' is bounded and s''' too). A jump of the backbone's sdd by D
becomes a ramp of jerk D / (2 w): the rest-to-rest ends, where sdd* jumps by one acceleration
limit, need half the width a full reversal (a jump of two) needs, and each end costs its own
half-width in time.

:class:`SigmaMap` re-parametrizes a path by the time it takes at its velocity limits (used by the
timing where the plain average is far from the bound: a sharp velocity dip).
"""

from __future__ import annotations

import numpy as np

__all__ = ["Backbone", "EndWindow", "SigmaMap", "moving_average"]

#: Newton steps inverting sigma(s) (quadratic convergence from a linear guess: ~1e-16 after 5)
NEWTON_STEPS = 8


class Backbone:
    """Piecewise-quadratic s*(t) from a profile x on nodes s (constant sdd per stage)."""

    def __init__(self, s: np.ndarray, x: np.ndarray) -> None:
        x = np.maximum(x, 0.0)
        x[1:-1] = np.maximum(x[1:-1], 1e-30)
        sd = np.sqrt(x)
        h = np.diff(s)
        self.s, self.sd = s, sd
        self.u = np.diff(x) / (2.0 * h)
        dur = 2.0 * h / (sd[1:] + sd[:-1])
        self.tn = np.concatenate([[0.0], np.cumsum(dur)])
        self.T = float(self.tn[-1])
        L = np.longdouble
        sl, sdl, ul, dl = s[:-1].astype(L), sd[:-1].astype(L), self.u.astype(L), dur.astype(L)
        stage_int = sl * dl + sdl * dl**2 / 2 + ul * dl**3 / 6
        self.integ = np.concatenate([[L(0)], np.cumsum(stage_int)])
        self.S = float(s[-1])

    def eval(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """F(t), s*(t) (both longdouble), sd*(t), sdd*(t), continued by rest outside [0, T]."""
        tc = np.clip(t, 0.0, self.T)
        k = np.clip(np.searchsorted(self.tn, tc, side="right") - 1, 0, self.s.size - 2)
        L = np.longdouble
        r = (tc - self.tn[k]).astype(L)
        s0, v0, u0 = self.s[k].astype(L), self.sd[k].astype(L), self.u[k].astype(L)
        integ = self.integ[k] + s0 * r + v0 * r**2 / 2 + u0 * r**3 / 6
        s = s0 + v0 * r + u0 * r**2 / 2
        sd = self.sd[k] + self.u[k] * (tc - self.tn[k])
        sdd = self.u[k].copy()
        before, after = t <= 0.0, t >= self.T
        integ = np.where(before, L(0), integ)
        integ = np.where(after, self.integ[-1] + L(self.S) * (t - self.T).astype(L), integ)
        s = np.where(before, L(0), np.where(after, L(self.S), s))
        sd = np.where(before | after, 0.0, sd)
        sdd = np.where(before | after, 0.0, sdd)
        return integ, s, sd, sdd


def _blend(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Quintic smoothstep p(x) = 10x^3 - 15x^4 + 6x^5 on [0, 1] (0 before, 1 after), p', p'',
    p'''."""
    x = np.clip(x, 0.0, 1.0)
    inside = (x > 0.0) & (x < 1.0)
    p = x**3 * (10.0 - 15.0 * x + 6.0 * x * x)
    p1 = np.where(inside, 30.0 * x**2 * (1.0 - x) ** 2, 0.0)
    p2 = np.where(inside, 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x), 0.0)
    p3 = np.where(inside, 60.0 * (1.0 - 6.0 * x + 6.0 * x * x), 0.0)
    return p, p1, p2, p3


class EndWindow:
    """Half-width w(t) in backbone time: ``w0`` at the start, ``w1`` at the end, ``wm`` between,
    blended (quintic) over [b0, b0 + d] after the start and [b1 - d, b1] before the end."""

    def __init__(self, w0: float, wm: float, w1: float, b0: float, b1: float, d: float) -> None:
        self.w0, self.wm, self.w1, self.b0, self.b1, self.d = w0, wm, w1, b0, b1, d

    def __call__(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        d = self.d
        p, p1, p2, p3 = _blend((t - self.b0) / d)
        q, q1, q2, q3 = _blend((self.b1 - t) / d)
        a, b = self.wm - self.w0, self.wm - self.w1
        w = self.wm - a * (1.0 - p) - b * (1.0 - q)
        w1 = (a * p1 - b * q1) / d
        w2 = (a * p2 + b * q2) / d**2
        w3 = (a * p3 - b * q3) / d**3
        return w, w1, w2, w3


def moving_average(bb: Backbone, t: np.ndarray, win: EndWindow):
    """s, sd, sdd, sddd of the centred average of the backbone over [t - w(t), t + w(t)] at
    backbone times t; also s*(t - w) and s*(t + w) (the s-range each sample saw)."""
    w, w1, w2, w3 = win(t)
    Ih, sh, vh, ah = bb.eval(t + w)
    Il, sl, vl, al = bb.eval(t - w)
    L = np.longdouble
    s = (Ih - Il) / (2.0 * w.astype(L))
    f = np.float64
    # the trapezoid minus the mean: small, from a difference in extended precision
    ms = np.asarray(sh + sl - 2.0 * s, dtype=f)
    ds = np.asarray(sh - sl, dtype=f)
    two_w = 2.0 * w
    dh, dl = 1.0 + w1, 1.0 - w1
    sd = (ds + w1 * ms) / two_w
    sdd = (vh * dh**2 - vl * dl**2 + w2 * ms - 4.0 * w1 * sd) / two_w
    sddd = (
        ah * dh**3
        - al * dl**3
        + 3.0 * w2 * (vh * dh + vl * dl)
        + w3 * ms
        - 6.0 * w1 * sdd
        - 6.0 * w2 * sd
    ) / two_w
    return (
        np.asarray(s, dtype=f),
        sd,
        sdd,
        sddd,
        np.asarray(sl, dtype=f),
        np.asarray(sh, dtype=f),
    )


class SigmaMap:
    """A re-parametrization sigma(s) of the path by the time it takes at the velocity limits.

    ``d sigma / ds = rho(s)`` with ``rho = (sum_i (q_i' / v_i)^p + c^p)^(1/p) / r_med``, p =
    ``power`` even (large: near the max-norm, the time at the limit of the fastest joint), c a
    floor, ``floor`` times the median r_med of the p-norm, so that the rest-to-rest ends,
    where q' = 0, keep a finite d s / d sigma; between the nodes the quintic Hermite interpolant of
    rho's values and first two derivatives (exact from q', q'', q'''): sigma(s) is C^3, and its
    inverse s(sigma) with three derivatives is found by Newton's method to machine precision.

    Where one joint runs at its velocity limit, |q_i' sd| = v_i, sigma grows linearly in time, and
    a moving average of sigma*(t) keeps it exactly (the average of a straight line is the line):
    a sharp velocity dip, where s*(t) bends hard, is straight in sigma.
    """

    def __init__(
        self,
        s: np.ndarray,
        q1: np.ndarray,
        q2: np.ndarray,
        q3: np.ndarray,
        vel: np.ndarray,
        floor: float,
        power: int = 2,
    ) -> None:
        u, u1, u2 = q1 / vel, q2 / vel, q3 / vel
        p = power
        m = np.max(np.abs(u), axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            norm = m * np.sum((u / m[:, None]) ** p, axis=1) ** (1.0 / p)
        med = float(np.median(np.where(m > 0, norm, 0.0)))
        med = med if med > 0 else 1.0
        c = floor * med
        # rho = (sum_i u_i^p + c^p)^(1/p), p even, evaluated scaled by M (no overflow)
        M = np.maximum(m, c)[:, None]
        v, v1, v2 = u / M, u1 / M, u2 / M
        P = np.sum(v**p, axis=1) + (c / M[:, 0]) ** p
        P1 = p * np.sum(v ** (p - 1) * v1, axis=1)
        P2 = p * np.sum((p - 1) * v ** (p - 2) * v1**2 + v ** (p - 1) * v2, axis=1)
        rho = M[:, 0] * P ** (1.0 / p)
        g1 = P1 / (p * P)  # rho' / rho
        d = rho * g1
        c = rho * (g1**2 + (P2 * P - P1**2) / (p * P**2))
        rho, d, c = rho / med, d / med, c / med
        h = np.diff(s)
        p0, p1, d0, d1 = rho[:-1], rho[1:], h * d[:-1], h * d[1:]
        c0, c1 = h * h * c[:-1], h * h * c[1:]
        # rho(s_k + h t) = sum_j a_j t^j (quintic Hermite: value, slope, curvature at both ends)
        self.a = np.stack(
            [
                p0,
                d0,
                c0 / 2,
                -10 * p0 + 10 * p1 - 6 * d0 - 4 * d1 - 1.5 * c0 + 0.5 * c1,
                15 * p0 - 15 * p1 + 8 * d0 + 7 * d1 + 1.5 * c0 - c1,
                -6 * p0 + 6 * p1 - 3 * d0 - 3 * d1 - 0.5 * c0 + 0.5 * c1,
            ],
            axis=1,
        )
        self.s, self.h = s, h
        self.ia = self.a / np.arange(1, 7)
        self.sig = np.concatenate([[0.0], np.cumsum(h * np.sum(self.ia, axis=1))])
        self.S = float(self.sig[-1])
        tt = np.linspace(0.0, 1.0, 9)
        #: the least rho at 9 points per stage (> 0 for a usable map)
        self.min_rho = float(np.min(np.polynomial.polynomial.polyval(tt, self.a.T)))

    def inverse(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """s(sigma) and its first three derivatives d^k s / d sigma^k at ``x`` (sigma units)."""
        x = np.asarray(x, dtype=np.float64)
        k = np.clip(np.searchsorted(self.sig, x, side="right") - 1, 0, self.h.size - 1)
        h, a, ia, s0 = self.h[k], self.a[k], self.ia[k], self.sig[k]
        t = np.clip((x - s0) / (self.sig[k + 1] - s0), 0.0, 1.0)

        def poly(c: np.ndarray, t: np.ndarray) -> np.ndarray:
            out = c[:, -1].copy()
            for j in range(c.shape[1] - 2, -1, -1):
                out = out * t + c[:, j]
            return out

        for _ in range(NEWTON_STEPS):
            f = s0 + h * t * poly(ia, t) - x
            t = np.clip(t - f / (h * poly(a, t)), 0.0, 1.0)
        H = poly(a, t)
        H1 = poly(a[:, 1:] * np.arange(1, 6), t) / h
        H2 = poly(a[:, 2:] * np.array([2.0, 6.0, 12.0, 20.0]), t) / h**2
        s = np.where(x <= 0.0, 0.0, np.where(x >= self.S, self.s[-1], self.s[k] + h * t))
        return s, 1.0 / H, -H1 / H**3, -H2 / H**4 + 3.0 * H1**2 / H**5
