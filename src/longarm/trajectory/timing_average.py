"""The backbone s*(t) of :mod:`longarm.trajectory.timing` and its moving average.

The backbone is piecewise quadratic in time (constant sdd on each stage of the grid). The timing
streamed is its centred moving average with a half-width w(t) that may vary smoothly in time:

    s(t) = (F(t + w) - F(t - w)) / (2 w),    F the antiderivative of s*,

closed form at any t, and so are its first three derivatives (chain rule in w', w'', w''';
w is a quintic blend, so w''' is bounded and s''' too). A jump of the backbone's sdd by D
becomes a ramp of jerk D / (2 w): the rest-to-rest ends, where sdd* jumps by one acceleration
limit, need half the width a full reversal (a jump of two) needs, and each end costs its own
half-width in time.
"""

from __future__ import annotations

import numpy as np

__all__ = ["Backbone", "EndWindow", "moving_average"]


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
