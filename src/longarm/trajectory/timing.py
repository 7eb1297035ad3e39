"""Time-optimal, jerk-limited re-timing of a geometric joint path (numerical core).

Given a joint path q(s), s in [0, S], and per-joint limits on velocity, acceleration and jerk,
find a rest-to-rest timing s(t), t in [0, T], with T near its minimum, such that at every sample
streamed at ``dt`` (by the chain rule and by finite differences of q) every limit holds.

Method (see :func:`retime_joint_path`):

1. **Grid.** One coarse call of the geometry locates where the path is slow (velocity and
   acceleration limits); nodes are then spread half uniformly in s and half uniformly in the
   estimated time, graded geometrically towards both ends.
2. **Backbone.** The greatest velocity + acceleration profile x = sd^2 on that grid
   (:mod:`longarm.trajectory.timing_reach`, a vectorised reachability scan), with per-node scale factors on
   the limits (all 1 at first). It is the exact optimum of the discretised vel + acc problem: the
   lower bound a jerk-limited timing cannot beat. In time it is piecewise quadratic: s*(t) has
   constant sdd on each stage.
3. **Jerk.** The timing streamed is the moving average of the backbone over a window tau:
   ``s(t) = (1/tau) * integral of s*(t') over [t - tau, t]``. A jump of the backbone's sdd
   becomes a ramp of length tau, so the path jerk is (sdd*(t) - sdd*(t - tau)) / tau;
   tau = max_i(2 a_i / j_i) bounds the joint jerk of a full reversal of the acceleration, and
   the default is a little shorter (:data:`WINDOW_FRACTION`): the few reversals that need the
   full window get it by the repair (step 4) cutting the acceleration there.
   At the two ends, where from rest sdd* jumps by one acceleration limit (a reversal jumps by
   two), the window is half as long (:data:`END_FRACTION`), or shorter where the path's q' is
   small there (:data:`END_CANDIDATES`), blended smoothly into the middle's
   (:mod:`longarm.trajectory.timing_average`: a centred average with a time-varying half-width
   w(t) is still closed form).
   The average of a piecewise-quadratic s*(t) is piecewise cubic: s, sd, sdd, sddd at any t are
   closed-form (an antiderivative in extended precision), exact to ~1e-16, and rest to rest
   (sd = sdd = 0 at both ends) by construction; the duration grows by the two ends' half-widths.
4. **Repair.** The streamed samples are checked (chain rule on the grid's geometry first, then
   on the real geometry at the samples, and finite differences of q). Where a ratio exceeds 1,
   the limits behind it are scaled down on the s-range the window saw (by about the factor the
   excess asks for: the first repair with a small extra margin, later ones with 1 %), and
   steps 2-4 repeat.
5. **Retry in sigma.** A law longer than :data:`SIGMA_TRIGGER` times the bound (a sharp velocity
   dip) is timed again on the path re-parametrized by sigma, its time at the velocity limits
   (a velocity-limited arc is straight in sigma, so the average keeps it), the backbone's speed
   capped where the geometry's own jerk term would use half a limit
   (:mod:`longarm.trajectory.timing_sigma`), and the shorter kept.
6. **The path's own timing.** For a path at rest at both ends, its own timing stretched by the
   one factor that meets every limit (:mod:`longarm.trajectory.timing_uniform`) is taken when
   it is shorter and holds on the streamed samples (short moves, where the jerk rules).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from longarm.errors import InputError
from longarm.trajectory import timing_sigma
from longarm.trajectory.timing_average import Backbone, EndWindow, moving_average
from longarm.trajectory.timing_checks import KINDS, chain_rates, fd_ratios, ratio
from longarm.trajectory.timing_reach import greatest_profile, range_min
from longarm.trajectory.timing_uniform import stretched_own_timing

__all__ = ["GeometryFn", "TimingLaw", "retime_joint_path"]

GeometryFn = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]

#: a timing longer than this factor times the vel+acc optimum, plus the margin [s], is given
#: up with an error (a geometry the timing cannot resolve; the repairs would only grow it)
GIVE_UP_FACTOR = 20.0
GIVE_UP_MARGIN_S = 30.0
#: ratio the in-loop checks aim below (leaves room for what the grid geometry does not see)
TARGET_RATIO = 0.999
#: relative extra cut applied with every repair after the first, so that repairs converge from
#: one side
REPAIR_SLACK = 0.01
#: the first repair's extra cut per kind (velocity, acceleration, jerk): that repair undoes the
#: bare moving average's excesses, large ones, so it cuts by about what they need (a velocity
#: excess scales exactly with the cut; acceleration and jerk excesses less than exactly) and the
#: next round usually passes; measured on the paper's path (both orientations) against durations
#: and rounds
FIRST_REPAIR_SLACK = (0.0, 0.007, 0.02)
#: the default window as a fraction of max_i(2 a_i / j_i): the full value is what a complete
#: reversal of the acceleration at the limits needs, and few reversals are complete; a jerk
#: excess where one is cuts the acceleration limit there (see :func:`_repair`)
WINDOW_FRACTION = 0.92
#: if the jerk still exceeds its target after this many rounds with the shorter default window,
#: the window widens to the full max_i(2 a_i / j_i)
WIDEN_AFTER = 4
#: with the default window, the half-width at the two ends as a fraction of max_i(2 a_i / j_i)
#: (the middle's is WINDOW_FRACTION / 2 of it): from rest sdd* jumps by one acceleration limit,
#: not two
END_FRACTION = 0.25
#: where the end half-width blends into the middle's: from BLEND_START to BLEND_START +
#: BLEND_LENGTH (backbone time after the start, before the end), in max_i(2 a_i / j_i)
BLEND_START = 0.0
BLEND_LENGTH = 2.0
#: shorter end half-widths tried (fractions as END_FRACTION's, ascending): each end takes the
#: first that passes :func:`_choose_ends` (where the path starts from rest with q' = 0, the
#: jump of sdd* the window smooths meets a small q', and a shorter window costs little jerk)
END_CANDIDATES = (0.1, 0.15, 0.2)
#: a shorter end half-width passes if its jerk near that end is at most this factor over
#: END_FRACTION's: the repair then cuts the acceleration limit there by the excess, which on the
#: paper's path costs less time than the longer window (measured; 1.5 did not converge)
END_JERK_FACTOR = 1.25
#: a law longer than this factor over the vel + acc bound is tried again in sigma, the path's
#: time at its velocity limits (:class:`~longarm.trajectory.timing_average.SigmaMap`), and the
#: shorter kept: a sharp velocity dip (a near-singular pass) bends s*(t) on a time scale far
#: below the window; in sigma it is straight
SIGMA_TRIGGER = 1.2


@dataclass(frozen=True)
class TimingLaw:
    """A timing s(t) of a joint path, sampled on a uniform grid, and the joint rates it gives.

    Attributes:
        t: (M,) k * dt from 0; t[-1] = duration (an exact multiple of dt).
        s: (M,) path parameter, non-decreasing, s[0] = 0, s[-1] = S exactly.
        sd, sdd, sddd: (M,) its first three time derivatives (closed form, not differenced);
            0 at both ends, except for a path's own timing stretched (``window`` NaN, see
            :mod:`longarm.trajectory.timing_uniform`): sd = 1/k throughout, the joints at rest
            at the ends by the path's own rest.
        q, dq, ddq, dddq: (M, n) joint positions and rates at the samples (chain rule).
        duration: T [s].
        worst_ratio: max over joints and samples of |dq|/v, |ddq|/a, |dddq|/j ("velocity",
            "acceleration", "jerk") and of the k-th finite difference of q at dt against the
            same limits ("fd_velocity", "fd_acceleration", "fd_jerk").
        lower_bound: duration of the velocity + acceleration optimum on the same grid, with the
            full limits (no jerk limit): no timing meeting the limits is shorter (up to the grid).
        window: the averaging window tau in the middle of the path [s] (the ends' is shorter;
            NaN for the path's own timing stretched).
        n_grid: nodes of the s-grid; rounds: backbone solves; geometry_calls; solve_time [s].
    """

    t: np.ndarray
    s: np.ndarray
    sd: np.ndarray
    sdd: np.ndarray
    sddd: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    dddq: np.ndarray
    duration: float
    worst_ratio: dict[str, float]
    lower_bound: float = math.nan
    window: float = math.nan
    n_grid: int = 0
    rounds: int = 0
    geometry_calls: int = 0
    solve_time: float = 0.0
    history: tuple[tuple[float, dict[str, float]], ...] = field(default=(), repr=False)


# -- validation ---------------------------------------------------------------------------------


def _positive_scalar(value: object, name: str, unit: str) -> float:
    ok = isinstance(value, int | float | np.integer | np.floating) and not isinstance(value, bool)
    v = float(value) if ok else math.nan  # type: ignore[arg-type]
    if not (v > 0 and math.isfinite(v)):  # NaN fails this comparison
        raise InputError(
            f"{name} must be a finite number > 0 [{unit}], got {value!r}", value=value, field=name
        )
    return v


def _limit_vector(value: object, name: str, n: int | None) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(
            f"{name} must be a 1-D array of numbers, got {type(value).__name__}",
            value=value,
            field=name,
        ) from None
    if arr.ndim != 1 or arr.size == 0 or (n is not None and arr.size != n):
        want = f"({n},)" if n is not None else "(n,) with n >= 1"
        raise InputError(
            f"{name} must have shape {want}, got shape {arr.shape}", value=value, field=name
        )
    bad = np.flatnonzero(~(arr > 0) | ~np.isfinite(arr))  # NaN fails `> 0`
    if bad.size:
        i = int(bad[0])
        raise InputError(
            f"{name} must be finite and > 0 for every joint, got {arr[i]!r} at joint index {i}",
            value=value,
            field=name,
        )
    return arr


class _Geometry:
    """Calls the user's geometry on sorted, unique s and checks what comes back."""

    def __init__(self, fn: GeometryFn, n: int, s_end: float) -> None:
        self.fn, self.n, self.s_end, self.calls = fn, n, s_end, 0

    def __call__(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        su, inv = np.unique(s, return_inverse=True)
        self.calls += 1
        out = self.fn(su)
        if not isinstance(out, tuple | list) or len(out) != 4:
            raise InputError(
                "geometry(s) must return a tuple (q, q1, q2, q3), got "
                f"{type(out).__name__}"
                + (f" of length {len(out)}" if hasattr(out, "__len__") else ""),
                value=out,
                field="geometry",
            )
        arrs = []
        for name, a in zip(("q", "q1", "q2", "q3"), out, strict=True):
            a = np.asarray(a, dtype=np.float64)
            if a.shape != (su.size, self.n):
                raise InputError(
                    f"geometry(s) returned {name} of shape {a.shape}, expected "
                    f"({su.size}, {self.n}) for {su.size} values of s",
                    value=a.shape,
                    field=f"geometry.{name}",
                )
            if not np.all(np.isfinite(a)):
                k, j = (int(v) for v in np.argwhere(~np.isfinite(a))[0])
                raise InputError(
                    f"geometry(s) returned a non-finite {name} ({float(a[k, j])!r}) at s = {su[k]:.6g}, "
                    f"joint index {j}; expected finite values",
                    value=float(su[k]),
                    field=f"geometry.{name}",
                )
            arrs.append(a[inv] if su.size != s.size else a)
        return arrs[0], arrs[1], arrs[2], arrs[3]


# -- the grid -----------------------------------------------------------------------------------


def _graded_ends(S: float, h_end: float, first: float = 1e-7, ratio: float = 1.25) -> np.ndarray:
    """Geometric points from ``first * S`` up to ``h_end`` at both ends."""
    k = max(1, math.ceil(math.log(max(h_end / (first * S), 1.0 + 1e-9)) / math.log(ratio)))
    g = first * S * ratio ** np.arange(k)
    g = g[g < h_end]
    return np.concatenate([g, S - g])


def _build_grid(
    geo: _Geometry, S: float, vel: np.ndarray, acc: np.ndarray, n_grid: int
) -> np.ndarray:
    sc = np.linspace(0.0, S, 401)
    _, q1, q2, _ = geo(sc)
    with np.errstate(divide="ignore", over="ignore"):
        sd_v = np.min(vel / np.abs(q1), axis=1)
        sd_a = np.min(np.sqrt(acc / np.abs(q2)), axis=1)
    sd_est = np.minimum(sd_v, sd_a)
    mid = sd_est[40:-40]
    sd_est = np.minimum(sd_est, float(np.max(mid[np.isfinite(mid)])) if mid.size else 1.0)
    rho_t = 1.0 / np.maximum(sd_est, 1e-12)  # time per unit s
    rho_t *= S / np.trapezoid(rho_t, sc)
    rho = 0.5 * rho_t + 0.5  # half uniform in time, half uniform in s
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (rho[1:] + rho[:-1]) * np.diff(sc))])
    s = np.interp(np.linspace(0.0, cum[-1], n_grid), cum, sc)
    s[0], s[-1] = 0.0, S
    ends = _graded_ends(S, 0.5 * min(s[1], S - s[-2]))
    return np.unique(np.concatenate([s, ends]))


#: where the end zones end (see :func:`_dilate_ends`); 0.025 before the ends had their own
#: shorter window, 0.01 no longer converges on the so3 path
END_ZONE = 0.015


def _dilate_ends(q1: np.ndarray, q2: np.ndarray, vel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """q', q'' for the backbone, made conservative where the path starts or stops.

    Near a rest-to-rest end q' = q'' = 0, so no limit bounds sd and the vel + acc optimum races
    through (sd -> inf); its moving average would carry that speed to where q' is no longer 0.
    Within the end zones (from each end until max_i |q'_i| / v_i first exceeds END_ZONE times its
    median) every joint's |q'| and |q''| are replaced by their largest value between the node and
    the zone's inner edge, with the signs of a start (q' u and q'' x adding for u > 0) or of a
    stop (adding for u < 0): the backbone then starts and stops with the limits of the zone's
    edge, smoothly from sd = 0.
    """
    r = np.max(np.abs(q1) / vel, axis=1)
    fast = np.flatnonzero(r >= END_ZONE * float(np.median(r)))
    q1, q2 = q1.copy(), q2.copy()
    if fast.size == 0:
        return q1, q2
    a, b = int(fast[0]), int(fast[-1])
    if a > 0:
        q1[: a + 1] = np.maximum.accumulate(np.abs(q1[a::-1]), axis=0)[::-1]
        q2[: a + 1] = np.maximum.accumulate(np.abs(q2[a::-1]), axis=0)[::-1]
    if b < r.size - 1:
        q1[b:] = -np.maximum.accumulate(np.abs(q1[b:]), axis=0)
        q2[b:] = np.maximum.accumulate(np.abs(q2[b:]), axis=0)
    return q1, q2


# -- checks -------------------------------------------------------------------------------------


def _proxy_geometry(grid_s, gq1, gq2, gq3, s):
    """q', q'', q''' at s from the grid's values (q''' linear between nodes)."""
    k = np.clip(np.searchsorted(grid_s, s, side="right") - 1, 0, grid_s.size - 2)
    h = (grid_s[k + 1] - grid_s[k])[:, None]
    d = (s - grid_s[k])[:, None]
    c = (gq3[k + 1] - gq3[k]) / h
    q3 = gq3[k] + c * d
    q2 = gq2[k] + gq3[k] * d + c * d**2 / 2
    q1 = gq1[k] + gq2[k] * d + gq3[k] * d**2 / 2 + c * d**3 / 6
    return q1, q2, q3


# -- the solver ---------------------------------------------------------------------------------


def retime_joint_path(
    geometry: GeometryFn,
    s_end: float,
    vel: np.ndarray,
    acc: np.ndarray,
    jerk: np.ndarray,
    *,
    dt: float = 1e-3,
    n_grid: int = 2500,
    window: float | None = None,
    max_rounds: int = 12,
    _stretch: float = 0.0,
    _beat: float = math.inf,
    _jerk_cap: bool = False,
) -> TimingLaw:
    """Time-optimal rest-to-rest timing of the joint path ``geometry`` meeting velocity,
    acceleration and jerk limits at every sample streamed at ``dt``.

    Args:
        geometry: ``geometry(s) -> (q, q1, q2, q3)``, each (len(s), n): q and its first three
            derivatives in s at a sorted 1-D array s in [0, s_end]. Called a few times: once on
            a coarse grid, once on the solver's grid, and once per check of the streamed samples.
        s_end: S > 0, the end of the path parameter.
        vel, acc, jerk: (n,) limits > 0 [rad/s, rad/s^2, rad/s^3].
        dt: output sampling step [s].
        n_grid: nodes of the s-grid (before grading towards the ends).
        window: averaging window tau [s], the same at the ends; default WINDOW_FRACTION *
            max_i(2 acc_i / jerk_i), widened to the full value if the jerk has not settled after
            WIDEN_AFTER rounds, and 2 END_FRACTION * max_i(2 acc_i / jerk_i) at the two ends.
        max_rounds: most backbone solves before giving up (the best result so far is returned
            with its ratios, which then may exceed 1).
        _stretch: private, the damped stretch of the jerk repair (0: cut the acceleration
            only); set by the retry in sigma (:data:`SIGMA_TRIGGER`), which it also disables.
        _beat: private, the retry's duration to beat: a backbone longer than it raises
            :class:`~longarm.trajectory.timing_sigma.NotShorter`; _jerk_cap: private, cap the
            backbone's speed by the geometry's own jerk (the retry's first try).

    Raises:
        InputError: a bad argument, or a geometry returning a wrong shape or non-finite values.
    """
    t_start = time.perf_counter()
    if not callable(geometry):
        raise InputError(
            f"geometry must be callable as geometry(s), got {type(geometry).__name__}",
            value=geometry,
            field="geometry",
        )
    S = _positive_scalar(s_end, "s_end", "path time")
    dt = _positive_scalar(dt, "dt", "s")
    vel = _limit_vector(vel, "vel", None)
    n = vel.size
    acc = _limit_vector(acc, "acc", n)
    jerk = _limit_vector(jerk, "jerk", n)
    if not (isinstance(n_grid, int | np.integer) and n_grid >= 16):
        raise InputError(
            f"n_grid must be an integer >= 16, got {n_grid!r}", value=n_grid, field="n_grid"
        )
    tau_full = float(np.max(2.0 * acc / jerk))
    tau_min = (
        WINDOW_FRACTION * tau_full if window is None else _positive_scalar(window, "window", "s")
    )

    geo = _Geometry(geometry, n, S)
    gs = _build_grid(geo, S, vel, acc, int(n_grid))
    _, gq1, gq2, gq3 = geo(gs)
    N = gs.size
    lim = np.stack([vel, acc, jerk])
    # the lower bound: vel + acc optimum with the full limits
    x_full = greatest_profile(
        gs, gq1, gq2, np.broadcast_to(vel, (N, n)), np.broadcast_to(acc, (N, n))
    )
    lower = Backbone(gs, x_full).T

    # the ends' half-width (the default window only), before the in-loop target's widening
    w_ends = (math.inf, math.inf)
    d1, d2 = _dilate_ends(gq1, gq2, vel)
    # start just inside the limits (the in-loop target), the window widened to match
    v_scale = np.full(N, TARGET_RATIO)
    a_scale = np.full(N, TARGET_RATIO)
    if _jerk_cap:  # in sigma: the geometry's own jerk caps the speed
        v_scale *= timing_sigma.jerk_scale(gq1, gq3, vel, jerk)
    tau_min /= TARGET_RATIO
    history: list[tuple[float, dict[str, float]]] = []
    best = None
    rounds = 0
    exact_checks = 0
    while rounds < max_rounds:
        rounds += 1
        x = greatest_profile(gs, d1, d2, vel * v_scale[:, None], acc * a_scale[:, None])
        bb = Backbone(gs, x)
        if not bb.T < _beat:  # the retry cannot win (its law is longer than the backbone)
            raise timing_sigma.NotShorter(rounds, geo.calls)
        if rounds == 1 and window is None:
            w_ends = _choose_ends(bb, (gs, gq1, gq2, gq3), lim, 0.5 * tau_min, tau_full, dt)
        win = _window(bb.T, dt, 0.5 * tau_min, w_ends, tau_full)
        T = bb.T + win.w0 + win.w1
        if _beat == math.inf and T > GIVE_UP_FACTOR * lower + GIVE_UP_MARGIN_S:
            raise InputError(
                f"the path cannot be re-timed within reason: its timing would take {T:.4g} s "
                f"against a velocity+acceleration optimum of {lower:.4g} s (the joint path "
                "turns faster or rougher somewhere than the timing resolves, as where it comes "
                "to rest within about 1e-5 of the wrist singularity without reaching it, where "
                "q5 is known only to rounding / sin(theta6)); move such waypoints onto the "
                "singularity or off it",
                value=T,
                field="path",
            )
        M = round(T / dt)
        t = np.arange(M + 1) * dt
        t[-1] = T
        s, sd, sdd, sddd, s_lo, s_hi = moving_average(bb, t - win.w0, win)
        s = np.clip(np.maximum.accumulate(s), 0.0, S)
        s[0], s[-1] = 0.0, S
        sd[0] = sd[-1] = sdd[0] = sdd[-1] = 0.0
        pq1, pq2, pq3 = _proxy_geometry(gs, gq1, gq2, gq3, s)
        rates = chain_rates(pq1, pq2, pq3, sd, sdd, sddd)
        ratios = [ratio(r, lm) for r, lm in zip(rates, lim, strict=True)]
        worst = {k: float(np.max(r)) for k, r in zip(KINDS, ratios, strict=True)}
        exact = None
        if max(worst.values()) <= TARGET_RATIO * (1 + 1e-6) or rounds == max_rounds:
            exact_checks += 1
            q, q1, q2, q3 = geo(s)
            exact = chain_rates(q1, q2, q3, sd, sdd, sddd)
            ratios = [ratio(r, lm) for r, lm in zip(exact, lim, strict=True)]
            fd = fd_ratios(q, dt, lim)
            worst = {k: float(np.max(r)) for k, r in zip(KINDS, ratios, strict=True)}
            worst.update({f"fd_{k}": float(np.max(r)) for k, r in zip(KINDS, fd, strict=True)})
            # a finite-difference excess counts against the sample it starts at
            for i in range(3):
                ratios[i] = np.maximum(ratios[i], fd[i])
        history.append((T, dict(worst)))
        if exact is not None:
            cand = (T, s, sd, sdd, sddd, q, exact, worst, 2.0 * win.wm)
            if max(worst.values()) <= 1.0:
                best = cand
                break
            if best is None or max(best[7].values()) > max(worst.values()):
                best = cand
        if window is None and rounds == WIDEN_AFTER and worst["jerk"] > TARGET_RATIO:
            tau_min = max(tau_min, tau_full / TARGET_RATIO)  # the short window did not settle
        slack = FIRST_REPAIR_SLACK if rounds == 1 else (REPAIR_SLACK,) * 3
        _repair(s_lo, s_hi, gs, ratios, v_scale, a_scale, slack, _stretch)

    assert best is not None
    T, s, sd, sdd, sddd, q, (dq, ddq, dddq), worst, tau = best
    if window is None and _stretch == 0.0 and T > SIGMA_TRIGGER * lower:
        alt, alt_rounds, alt_calls = timing_sigma.retry(
            retime_joint_path, geometry, S, (gs, gq1, gq2, gq3), lim, dt, N, T
        )
        rounds += alt_rounds
        geo.calls += alt_calls
        if alt is not None and alt[0] < T:
            T, s, sd, sdd, sddd, q, (dq, ddq, dddq), worst, tau = alt
    if window is None and _stretch == 0.0 and _beat == math.inf:
        own = stretched_own_timing(geo, S, (gs, gq1, gq2, gq3), lim, dt, T)
        if own is not None:
            T, s, sd, sdd, sddd, q, (dq, ddq, dddq), worst, tau = own
    t = np.arange(s.size) * dt
    t[-1] = T
    return TimingLaw(
        t=t,
        s=s,
        sd=sd,
        sdd=sdd,
        sddd=sddd,
        q=q,
        dq=dq,
        ddq=ddq,
        dddq=dddq,
        duration=float(T),
        worst_ratio=worst,
        lower_bound=float(lower),
        window=float(tau),
        n_grid=int(N),
        rounds=rounds,
        geometry_calls=geo.calls,
        solve_time=time.perf_counter() - t_start,
        history=tuple(history),
    )


def _window(
    T_bb: float, dt: float, wm: float, w_ends: tuple[float, float], tau_full: float
) -> EndWindow:
    """The half-width w(t) for a backbone of duration T_bb: ``min(w_ends[0], wm)`` at the
    start, ``wm`` in the middle, at the end ``min(w_ends[1], wm)`` and what makes the duration
    a multiple of dt; constant (but for the rounding) when the path is too short for the two
    blends."""
    b0, d = BLEND_START * tau_full, BLEND_LENGTH * tau_full
    w0, w1 = min(w_ends[0], wm), min(w_ends[1], wm)
    if 2.0 * (b0 + d) > T_bb:
        w0 = w1 = wm
    T = math.ceil((T_bb + w0 + w1) / dt - 1e-9) * dt
    return EndWindow(w0, wm, T - T_bb - w0, b0, T_bb - b0, d)


def _choose_ends(bb, grid, lim, wm, tau_full, dt) -> tuple[float, float]:
    """Per end, the shortest half-width of END_CANDIDATES (else END_FRACTION's) whose samples
    near that end, checked with the grid's geometry on the first backbone, keep the jerk
    within END_JERK_FACTOR times END_FRACTION's (or the target)."""
    gs, gq1, gq2, gq3 = grid
    b0, d = BLEND_START * tau_full, BLEND_LENGTH * tau_full
    safe = END_FRACTION * tau_full / TARGET_RATIO
    if 2.0 * (b0 + d) > bb.T:
        return safe, safe
    h = max(dt, 4e-3)  # the window's jerk ramps last >= 2 w: a coarse check suffices
    out = []
    for side in (0, 1):
        worst = math.inf
        for frac in (END_FRACTION, *END_CANDIDATES):
            w = min(frac * tau_full / TARGET_RATIO, wm)
            if side == 0:
                win = EndWindow(w, wm, wm, b0, bb.T - b0, d)
                t = np.arange(-w, b0 + d, h)
            else:
                win = EndWindow(wm, wm, w, b0, bb.T - b0, d)
                t = bb.T + w - np.arange(0.0, w + b0 + d, h)
            s, sd, sdd, sddd, _, _ = moving_average(bb, t, win)
            p1, p2, p3 = _proxy_geometry(gs, gq1, gq2, gq3, np.clip(s, 0.0, bb.S))
            rates = chain_rates(p1, p2, p3, sd, sdd, sddd)
            r = float(np.max(ratio(rates[2], lim[2])))
            if frac == END_FRACTION:
                worst, w_side = END_JERK_FACTOR * max(r, TARGET_RATIO), w
            elif r <= worst:
                w_side = w
                break
        out.append(w_side)
    return out[0], out[1]


def _repair(s_lo, s_hi, gs, ratios, v_scale, a_scale, slack, stretch=0.0) -> None:
    """Scale the limits down at every node by the worst factor among the samples whose window
    [s_lo, s_hi] of the backbone covered it (those samples form a contiguous range, because the
    window's ends s*(t - w) and s*(t + w) increase with t, |w'| < 1)."""
    # samples covering node j: s_lo[k] <= gs[j] <= s_hi[k]
    k1 = np.searchsorted(s_hi, gs, side="left")
    k2 = np.searchsorted(s_lo, gs, side="right")
    # a local stretch of time by k divides velocities by k, accelerations by k^2 and jerks by
    # k^3: an excess r of the p-th derivative asks for k = r^(1/p). A velocity excess cuts v by
    # k; an acceleration or a jerk excess only a, by r: the backbone's acceleration limit bounds
    # both of its terms, q' sdd and q'' sd^2, and the jerk of the average is mostly the jump of
    # the backbone's sdd over the window, so the velocity limit need not follow (cutting it too
    # cost time and, with the shorter window, rounds)
    for p, r in enumerate(ratios, start=1):
        if not np.any(r > TARGET_RATIO * (1 + 1e-6)):
            continue
        cut = TARGET_RATIO * (1.0 - slack[p - 1])
        k = (np.clip(r, TARGET_RATIO, 1e6) / cut) ** (1.0 / p)
        f = np.where(r > TARGET_RATIO * (1 + 1e-6), 1.0 / k, 1.0)
        fac = np.minimum(range_min(f, k1, k2), 1.0)
        if p == 1:
            v_scale *= fac
        elif p == 3 and stretch > 0.0:  # a damped stretch of time (timing_sigma.SIGMA_STRETCH)
            v_scale *= fac**stretch
            a_scale *= fac ** (2.0 * stretch)
        else:
            a_scale *= fac**p
