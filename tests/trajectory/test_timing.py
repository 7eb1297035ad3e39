"""Tests of the jerk-limited re-timing core on synthetic joint paths with analytic derivatives."""

from __future__ import annotations

import math

import numpy as np
import pytest

from longarm.errors import InputError
from longarm.trajectory.timing import TimingLaw, retime_joint_path
from longarm.trajectory.timing_checks import ratio as _ratio

RATIO_TOL = 1e-9  # every limit ratio must be <= 1 + this
CHAIN_TOL = 5e-5  # |dq - central difference of q| relative to the velocity limit (O(dt^2))
LINE_OPT_TOL = {2.0: 0.01, 0.3: 0.03}  # line, window a/j: vs the S-curve optimum (cruise; reversal)
NEAR_OPT = 1.10  # default window: within 10 % of the vel+acc optimum on a line
WORST_OPT = 1.25  # on curved paths: within 25 % of the vel+acc lower bound
DIP_OPT = 1.2  # the default dip path (a 30x velocity dip): within 20 % of it


def sinusoid_path(seed: int, n: int = 3, S: float = 4.0):
    """q_i(s) = A_i sin(w_i s + p_i) + c_i s, plus a locked joint, analytic derivatives."""
    rng = np.random.default_rng(seed)
    A = rng.uniform(0.2, 0.8, n)
    w = rng.uniform(0.5, 2.5, n)
    p = rng.uniform(0, 2 * np.pi, n)
    c = rng.uniform(-0.3, 0.3, n)

    def geometry(s):
        s = np.asarray(s)[:, None]
        ph = w * s + p
        z = np.zeros((s.shape[0], 1))
        q = np.hstack([A * np.sin(ph) + c * s, z + 0.3])
        q1 = np.hstack([A * w * np.cos(ph) + c, z])
        q2 = np.hstack([-A * w**2 * np.sin(ph), z])
        q3 = np.hstack([-A * w**3 * np.cos(ph), z])
        return q, q1, q2, q3

    return geometry, S, n + 1


def dip_path(S: float = 3.0, width: float = 0.02, height: float = 30.0):
    """Joint 0 is a line with a sharp bump of q' (a near-singular pass: width 0.02 in s, q' up to
    30x); joint 1 a smooth curve. The velocity limit of joint 0 binds at the bump."""
    s0 = 0.5 * S

    def geometry(s):
        s = np.asarray(s)
        z = (s - s0) / width
        g = np.exp(-0.5 * z**2)
        erf = np.vectorize(math.erf)(z / math.sqrt(2.0))
        q0 = 0.3 * s + height * width * math.sqrt(math.pi / 2) * erf
        q1_0 = 0.3 + height * g
        q2_0 = -height * g * z / width
        q3_0 = height * g * (z**2 - 1) / width**2
        q1 = np.stack([q1_0, 0.4 * np.cos(s)], axis=1)
        return (
            np.stack([q0, 0.4 * np.sin(s)], axis=1),
            q1,
            np.stack([q2_0, -0.4 * np.sin(s)], axis=1),
            np.stack([q3_0, -0.4 * np.cos(s)], axis=1),
        )

    return geometry, S, 2


def line_path(D: float, S: float = 1.0):
    def geometry(s):
        s = np.asarray(s)[:, None]
        return D * s / S, np.full_like(s, D / S), np.zeros_like(s), np.zeros_like(s)

    return geometry, S


def s_curve_time(D: float, v: float, a: float, j: float) -> float:
    """Minimum rest-to-rest time of one joint over D with constant limits (S-curve)."""
    a = min(a, math.sqrt(v * j))  # a is never reached beyond sqrt(v j)
    if D >= v * (v / a + a / j):  # v reached: cruise
        return D / v + v / a + a / j
    # v not reached; with a reached for t1 >= 0: D = a (t1 + a/j) (t1 + 2a/j)
    y = math.sqrt(D / a + (a / (2 * j)) ** 2)
    t1 = y - 1.5 * a / j
    if t1 >= 0:
        return 2 * (y + 0.5 * a / j)
    return 4 * (D / (2 * j)) ** (1 / 3)  # pure jerk: a not reached either


def independent_ratios(law: TimingLaw, vel, acc, jerk, dt):
    """Limits re-checked from the law's samples: chain-rule rates and finite differences of q."""
    lims = (vel, acc, jerk)
    out = {}
    for name, x, lim in zip(("v", "a", "j"), (law.dq, law.ddq, law.dddq), lims, strict=True):
        out[name] = float(np.max(_ratio(x, lim)))
    d = law.q
    steps = np.diff(law.t)
    assert np.allclose(steps, dt, rtol=0, atol=1e-12)
    for k, lim in enumerate(lims):
        d = np.diff(d, axis=0)
        out[f"fd{k + 1}"] = float(np.max(_ratio(d / dt ** (k + 1), lim)))
    return out


def check_law(law: TimingLaw, S, vel, acc, jerk, dt=1e-3):
    r = independent_ratios(law, vel, acc, jerk, dt)
    assert max(r.values()) <= 1.0 + RATIO_TOL, r
    assert max(law.worst_ratio.values()) <= 1.0 + RATIO_TOL, law.worst_ratio
    # uniform grid from 0, duration a multiple of dt
    M = law.t.size
    np.testing.assert_allclose(law.t, np.arange(M) * dt, rtol=0, atol=1e-12)
    assert law.t[-1] == law.duration
    # s monotone from 0 to S exactly
    assert law.s[0] == 0.0 and law.s[-1] == S
    assert np.all(np.diff(law.s) >= 0)
    # rest to rest
    for x in (law.sd, law.sdd):
        assert x[0] == 0.0 and x[-1] == 0.0
    for x in (law.dq, law.ddq):
        assert np.all(x[0] == 0.0) and np.all(x[-1] == 0.0)
    # chain rule: dq equals the central difference of q to O(dt^2)
    cd = (law.q[2:] - law.q[:-2]) / (2 * dt)
    err = np.max(np.abs(cd - law.dq[1:-1]) / vel)
    assert err < CHAIN_TOL, err
    cd2 = (law.q[2:] - 2 * law.q[1:-1] + law.q[:-2]) / dt**2
    assert np.max(np.abs(cd2 - law.ddq[1:-1]) / acc) < 100 * CHAIN_TOL * 1e3 * dt


@pytest.mark.parametrize("seed", [0, 1])
def test_sinusoids_meet_limits(seed):
    geometry, S, n = sinusoid_path(seed)
    vel = np.full(n, 0.6)
    acc = np.full(n, 0.8)
    jerk = np.full(n, 3.0)
    law = retime_joint_path(geometry, S, vel, acc, jerk, n_grid=800)
    check_law(law, S, vel, acc, jerk)
    assert law.lower_bound < law.duration < WORST_OPT * law.lower_bound
    assert np.all(law.dq[:, -1] == 0.0)  # the locked joint stays put


def test_sharp_velocity_dip():
    geometry, S, _n = dip_path()
    vel = np.array([0.5, 0.8])
    acc = np.array([0.5, 1.0])
    jerk = np.array([2.0, 4.0])
    law = retime_joint_path(geometry, S, vel, acc, jerk, n_grid=800)
    check_law(law, S, vel, acc, jerk)
    # the velocity limit binds at the dip: joint 0 runs close to it there
    at_dip = np.abs(law.s - 0.5 * S) < 0.005
    assert np.max(np.abs(law.dq[at_dip, 0]) / vel[0]) > 0.9


@pytest.mark.parametrize(
    ("width", "height"), [(0.02, 30.0), (0.015, 30.0), (0.03, 30.0), (0.02, 20.0), (0.02, 40.0)]
)
def test_sharp_velocity_dip_near_optimal(width, height):
    # the plain law is 5-9x the bound on these; the retry in sigma, with the backbone's speed
    # capped by the geometry's own jerk there, 1.15-1.24x (the default dip 1.19x)
    geometry, S, _n = dip_path(width=width, height=height)
    vel, acc, jerk = np.array([0.5, 0.8]), np.array([0.5, 1.0]), np.array([2.0, 4.0])
    law = retime_joint_path(geometry, S, vel, acc, jerk, n_grid=800)
    check_law(law, S, vel, acc, jerk)
    assert law.duration < WORST_OPT * law.lower_bound
    if (width, height) == (0.02, 30.0):
        assert law.duration < DIP_OPT * law.lower_bound


@pytest.mark.parametrize("D", [2.0, 0.3])
def test_line_against_s_curve(D):
    v, a, j = 0.5, 0.4, 1.6
    geometry, S = line_path(D)
    lims = np.array([v]), np.array([a]), np.array([j])
    opt = s_curve_time(D, v, a, j)
    law = retime_joint_path(geometry, S, *lims, window=a / j, n_grid=600)
    check_law(law, S, *lims)
    assert law.duration >= opt - 2e-3
    assert law.duration <= opt * (1 + LINE_OPT_TOL[D]), (law.duration, opt)
    law = retime_joint_path(geometry, S, *lims, n_grid=600)  # default window 2 a / j
    check_law(law, S, *lims)
    # the default window pays a / j more than needed where the acceleration does not reverse
    assert law.duration <= (NEAR_OPT if D == 2.0 else WORST_OPT) * opt
    # the vel+acc bound matches the trapezoid's closed form
    tri = 2 * math.sqrt(D / a) if D < v * v / a else D / v + v / a
    assert law.lower_bound == pytest.approx(tri, rel=2e-3)


def test_s_curve_reference():
    # the closed form itself: cruise; a reached but not v (peak 0.3 at t1 = 0.5); jerk only
    assert s_curve_time(2.0, 0.5, 0.4, 1.6) == pytest.approx(2.0 / 0.5 + 0.5 / 0.4 + 0.25)
    assert s_curve_time(0.3, 0.5, 0.4, 1.6) == pytest.approx(2.0)
    D, j = 0.01, 1.6  # a = 0.4 not reached: T = 4 (D / 2j)^(1/3)
    assert s_curve_time(D, 0.5, 0.4, j) == pytest.approx(4 * (D / (2 * j)) ** (1 / 3))


def test_against_toppra():
    ta = pytest.importorskip("toppra")
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    ta.setup_logging("WARNING")
    geometry, S, n = sinusoid_path(3, n=2)
    vel, acc, jerk = np.full(n, 0.6), np.full(n, 0.8), np.full(n, 3.0)
    law = retime_joint_path(geometry, S, vel, acc, jerk, n_grid=800)
    s = np.linspace(0, S, 2001)
    q = geometry(s)[0][:, :2]
    path = ta.SplineInterpolator(s, q)
    inst = algo.TOPPRA(
        [
            constraint.JointVelocityConstraint(np.stack([-vel[:2], vel[:2]], 1)),
            constraint.JointAccelerationConstraint(np.stack([-acc[:2], acc[:2]], 1)),
        ],
        path,
        gridpoints=np.linspace(0, S, 1001),
        parametrizer="ParametrizeConstAccel",
    )
    T_toppra = inst.compute_trajectory(0, 0).duration
    assert law.lower_bound == pytest.approx(T_toppra, rel=0.02)
    assert law.duration <= WORST_OPT * T_toppra


def test_ratio_fails_nan():
    r = _ratio(np.array([[np.nan, 0.0], [np.inf, 0.0], [0.5, 0.1]]), np.array([1.0, 1.0]))
    assert np.isinf(r[0]) and np.isinf(r[1]) and r[2] == 0.5
    assert not (r[0] <= 1.0)


GOOD = dict(vel=np.ones(2), acc=np.ones(2), jerk=np.ones(2))


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(vel=np.array([1.0, -1.0])), r"vel must be finite and > 0.*-1\.0.*joint index 1"),
        (dict(acc=np.array([1.0, np.nan])), r"acc must be finite and > 0.*nan"),
        (dict(jerk=np.array([1.0, 0.0])), r"jerk must be finite and > 0"),
        (dict(jerk=np.ones(3)), r"jerk must have shape \(2,\), got shape \(3,\)"),
        (dict(vel=np.ones((2, 1))), r"vel must have shape"),
        (dict(s_end=0.0), r"s_end must be a finite number > 0.*got 0\.0"),
        (dict(s_end=float("nan")), r"s_end must be a finite number > 0"),
        (dict(dt=-1e-3), r"dt must be a finite number > 0.*-0\.001"),
    ],
)
def test_bad_inputs(kw, match):
    geometry, S = line_path(1.0)

    def geo2(s):
        q, q1, q2, q3 = geometry(s)
        return (np.hstack([q, q]), np.hstack([q1, q1]), np.hstack([q2, q2]), np.hstack([q3, q3]))

    args = dict(s_end=S, **GOOD)
    args.update(kw)
    with pytest.raises(InputError, match=match) as err:
        retime_joint_path(
            geo2, args.pop("s_end"), args.pop("vel"), args.pop("acc"), args.pop("jerk"), **args
        )
    assert err.value.field in {"vel", "acc", "jerk", "s_end", "dt"}


def test_bad_geometry():
    def nan_geo(s):
        q = np.zeros((s.size, 2))
        q1 = np.ones((s.size, 2))
        q1[s > 0.5, 1] = np.nan
        return q, q1, q, q

    with pytest.raises(InputError, match=r"non-finite q1 \(nan\) at s = .*joint index 1") as err:
        retime_joint_path(nan_geo, 1.0, **GOOD)
    assert err.value.field == "geometry.q1"

    def short_geo(s):
        return tuple(np.zeros((s.size, 3)) for _ in range(4))

    with pytest.raises(InputError, match=r"q of shape \(\d+, 3\), expected \(\d+, 2\)"):
        retime_joint_path(short_geo, 1.0, **GOOD)

    with pytest.raises(InputError, match=r"must return a tuple \(q, q1, q2, q3\)"):
        retime_joint_path(lambda s: np.zeros((s.size, 2)), 1.0, **GOOD)

    with pytest.raises(InputError, match=r"geometry must be callable"):
        retime_joint_path(None, 1.0, **GOOD)  # type: ignore[arg-type]


def test_geometry_called_sorted():
    geometry, S, n = sinusoid_path(4, n=2)
    seen = []

    def spy(s):
        seen.append(np.asarray(s).copy())
        return geometry(s)

    retime_joint_path(spy, S, np.full(n, 0.6), np.full(n, 0.8), np.full(n, 3.0), n_grid=400)
    for s in seen:
        assert s.ndim == 1 and s.size >= 3 and np.all(np.diff(s) > 0)
        assert s[0] >= 0 and s[-1] <= S


def rest_path(D: tuple[float, ...] = (0.1, -0.25), S: float = 5.0):
    """q_i(s) = D_i p(s / S) with the septic smoothstep p (q', q'', q''' zero at both ends): a
    short move at rest at both ends, like a B-spline leg."""
    D_ = np.asarray(D)

    def geometry(s):
        u = np.asarray(s)[:, None] / S
        p = 35 * u**4 - 84 * u**5 + 70 * u**6 - 20 * u**7
        p1 = (140 * u**3 - 420 * u**4 + 420 * u**5 - 140 * u**6) / S
        p2 = (420 * u**2 - 1680 * u**3 + 2100 * u**4 - 840 * u**5) / S**2
        p3 = (840 * u - 5040 * u**2 + 8400 * u**3 - 4200 * u**4) / S**3
        return D_ * p, D_ * p1, D_ * p2, D_ * p3

    return geometry, S, D_.size


def test_a_short_move_at_rest_takes_its_own_timing_stretched():
    """Jerk-dominated and at rest at both ends: the path's own timing stretched by one factor
    beats the moving average of the vel + acc optimum, meets every limit as streamed, and is
    the smallest such stretch to within the headroom and one output step."""
    geometry, S, n = rest_path()
    vel, acc, jerk = np.full(n, 0.4), np.full(n, 0.25), np.full(n, 1.0)
    law = retime_joint_path(geometry, S, vel, acc, jerk)
    averaged = retime_joint_path(geometry, S, vel, acc, jerk, window=2 * 0.25 / 1.0)
    assert math.isnan(law.window) and not math.isnan(averaged.window)
    assert law.duration < averaged.duration
    r = independent_ratios(law, vel, acc, jerk, 1e-3)
    assert max(r.values()) <= 1.0 + RATIO_TOL and max(law.worst_ratio.values()) <= 1.0
    s = np.linspace(0.0, S, 20001)
    _, q1, q2, q3 = geometry(s)
    k = max(
        np.max(np.abs(q1) / vel),
        np.sqrt(np.max(np.abs(q2) / acc)),
        np.cbrt(np.max(np.abs(q3) / jerk)),
    )
    assert k * S * (1 - 1e-6) <= law.duration <= k * S / 0.999 + 1e-3 + 1e-9
    assert law.s[0] == 0.0 and law.s[-1] == S and np.all(np.diff(law.s) > 0)
    np.testing.assert_allclose(law.t, np.arange(law.t.size) * 1e-3, rtol=0, atol=1e-12)
    for x in (law.dq, law.ddq):
        assert np.all(x[[0, -1]] == 0.0)
    np.testing.assert_allclose(np.diff(law.s), law.sd[:-1] * 1e-3, rtol=1e-9)


def test_the_own_timing_needs_rest_at_both_ends_and_a_shorter_result():
    from longarm.trajectory.timing_uniform import stretched_own_timing

    lim = np.array([[0.4], [0.25], [1.0]])
    moving, S = line_path(0.3, 2.0)  # q' = 0.15 at both ends: not at rest
    s = np.linspace(0.0, S, 101)
    assert stretched_own_timing(moving, S, moving(s), lim, 1e-3, math.inf) is None
    geometry, S, _ = rest_path((0.1,))
    s = np.linspace(0.0, S, 101)
    own = stretched_own_timing(geometry, S, geometry(s), lim, 1e-3, math.inf)
    assert own is not None
    assert stretched_own_timing(geometry, S, geometry(s), lim, 1e-3, own[0] - 1e-3) is None
