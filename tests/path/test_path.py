"""BSplinePath: the paper's example, analytic derivatives vs finite differences, continuity,
through-targets, the SO(3) method against the paper's, local control, validation."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import BSpline

import longarm
from longarm import BSplinePath, InputError, Waypoint, WaypointError, paper_waypoints
from longarm.geometry import rotations as rot
from longarm.path import bspline as bs

#: Positions, quaternions computed two ways (rounding only).
ROUND_TOL = 1e-12
#: Through-targets: every waypoint hit to this [m] and [rad].
HIT_TOL = 1e-9
#: Analytic derivative vs central finite differences, relative to max(1, |value|).
FD_STEP = 1e-5  # [s]
FD_TOL = 1e-6
#: Left and right limits at a knot of a continuous quantity, 2 * KNOT_STEP apart [s].
KNOT_STEP = 1e-7
KNOT_TOL = 1e-5
#: No ringing: peak speed through random via points vs a clamped cubic through them.
PEAK_SPEED_RATIO = 1.5
MODES = ("axis-angle", "so3")
H = float(np.sqrt(0.5))


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(7)


def _random_waypoints(rng: np.random.Generator, m: int, max_angle: float = 1.2) -> list[Waypoint]:
    """A random walk of m poses: positions in a 2 m box, orientation steps up to max_angle [rad]."""
    q = [rot.rotvec_to_quat_wxyz(rng.normal(size=3))]
    for _ in range(m - 1):
        axis = rng.normal(size=3)
        step = rot.axis_angle_to_quat_wxyz(axis, rng.uniform(0.2, max_angle))
        q.append(rot.quat_wxyz_multiply(q[-1], step))
    return [Waypoint(rng.uniform(-1.0, 1.0, 3), qi) for qi in q]


def _rotated(wps: list[Waypoint], q: np.ndarray) -> list[Waypoint]:
    """Every waypoint moved by the world rotation q (position and orientation)."""
    return [
        Waypoint(
            rot.quat_wxyz_rotate(q, w.position), rot.quat_wxyz_multiply(q, w.quat_wxyz), w.time
        )
        for w in wps
    ]


def _angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return rot.rotation_angle_between(a, b)


def _fd_errors(path: BSplinePath, t: np.ndarray) -> dict[str, float]:
    """Relative errors of every analytic derivative against central differences, away from the
    knots (where the next, discontinuous derivative would spoil the differences)."""
    h = FD_STEP * path.duration / 12.0
    t = t[np.abs(t[:, None] - path.knots[None, :]).min(axis=1) > 10 * h]
    lo, mid, hi = path.at(t - h), path.at(t), path.at(t + h)

    def rel(fd: np.ndarray, exact: np.ndarray) -> float:
        return float(np.abs(fd - exact).max() / max(1.0, np.abs(exact).max()))

    qdot = (hi.quat_wxyz - lo.quat_wxyz) / (2 * h)
    omega_fd = 2.0 * rot.quat_wxyz_multiply(qdot, rot.quat_wxyz_conjugate(mid.quat_wxyz))[:, 1:]
    return {
        "velocity": rel((hi.position - lo.position) / (2 * h), mid.velocity),
        "acceleration": rel((hi.velocity - lo.velocity) / (2 * h), mid.acceleration),
        "jerk": rel((hi.acceleration - lo.acceleration) / (2 * h), mid.jerk),
        "angular_velocity": rel(omega_fd, mid.angular_velocity),
        "angular_acceleration": rel(
            (hi.angular_velocity - lo.angular_velocity) / (2 * h), mid.angular_acceleration
        ),
    }


# ---------------------------------------------------------------------------------------------
# The paper's example
# ---------------------------------------------------------------------------------------------


def test_paper_example_12001_samples_from_p1_to_p3_at_rest():
    path = longarm.BSplinePath(paper_waypoints(), duration=12.0)
    s = path.sample(dt=1e-3)
    assert len(s) == 12001 and s.t.shape == (12001,)
    assert s.t[0] == 0.0 and s.t[-1] == 12.0
    np.testing.assert_allclose(np.diff(s.t), 1e-3, atol=1e-12)
    assert path.n_segments == 5
    np.testing.assert_allclose(s.position[0], [4.0, 0.0, 4.0], atol=ROUND_TOL)
    np.testing.assert_allclose(s.position[-1], [4.0, 0.0, 14.0], atol=ROUND_TOL)
    for field in ("velocity", "acceleration", "jerk", "angular_velocity", "angular_acceleration"):
        np.testing.assert_allclose(getattr(s, field)[[0, -1]], 0.0, atol=ROUND_TOL, err_msg=field)
    np.testing.assert_allclose(s.quat_wxyz[0], [0.0, 0.0, 1.0, 0.0], atol=ROUND_TOL)
    assert _angle(s.quat_wxyz[-1], np.array([H, H, 0.0, 0.0])) < ROUND_TOL
    # Fig. 7: the tool z axis starts pointing down and ends at [0, -1, 0] (docs/paper_notes.md)
    np.testing.assert_allclose(s.R_world_tool[0][:, 2], [0.0, 0.0, -1.0], atol=ROUND_TOL)
    np.testing.assert_allclose(s.R_world_tool[-1][:, 2], [0.0, -1.0, 0.0], atol=ROUND_TOL)
    # Eq. 8 control points; the spline does not reach P2 (docs/paper_notes.md)
    np.testing.assert_allclose(path.control_points[:, 2], [4, 4, 4, 4, 6.5, 14, 14, 14, 14])
    assert np.abs(s.position[:, 2] - 6.5).min() < 1e-3
    z_at_p2 = s.quat_wxyz[np.argmin(np.abs(s.position[:, 2] - 6.5))]
    assert _angle(z_at_p2, np.array([H, 0.0, H, 0.0])) > np.radians(10)


@pytest.mark.parametrize("orientation", MODES)
def test_paper_example_is_the_matrix_form_and_scipys_bspline(orientation):
    path = BSplinePath(paper_waypoints(), orientation=orientation)
    s = path.sample()
    literal = bs.matrix_form_curve(path.control_points, 4, 2400)  # Eqs. 9-13 as printed (corrected)
    np.testing.assert_allclose(s.position, literal, atol=ROUND_TOL)
    knots = path.knots
    np.testing.assert_allclose(knots, (np.arange(14) - 4) * 2.4, atol=ROUND_TOL)
    t = np.linspace(0.0, 12.0, 997)
    at = path.at(t)
    spl = BSpline(knots, path.control_points, 4)
    for nu, field in enumerate(("position", "velocity", "acceleration", "jerk")):
        np.testing.assert_allclose(getattr(at, field), spl(t, nu), atol=ROUND_TOL, err_msg=field)


def test_paper_orientation_is_eq14_with_the_axis_renormalised():
    """Eqs. 15-17 splined as four numbers, the axis renormalised, back through Eq. 14; without
    the renormalisation |Q| would drop to about 0.85 (docs/paper_notes.md)."""
    path = BSplinePath(paper_waypoints())
    eq15_17 = np.array([[np.pi, 0, 1, 0], [np.pi / 2, 0, 1, 0], [np.pi / 2, 1, 0, 0]], dtype=float)
    pp = bs.PiecewisePolynomial.from_matrix_form(bs.repeat_end_points(eq15_17, 4), 4, 12.0)
    t = np.linspace(0.0, 12.0, 2001)
    c = pp.evaluate(t, 0)[0]
    raw = np.hstack([np.cos(c[:, :1] / 2), np.sin(c[:, :1] / 2) * c[:, 1:]])
    assert 0.8 < np.linalg.norm(raw, axis=1).min() < 0.9
    axis = c[:, 1:] / np.linalg.norm(c[:, 1:], axis=1, keepdims=True)
    eq14 = np.hstack([np.cos(c[:, :1] / 2), np.sin(c[:, :1] / 2) * axis])
    s = path.at(t)
    np.testing.assert_allclose(s.quat_wxyz, eq14, atol=ROUND_TOL)
    np.testing.assert_allclose(np.linalg.norm(s.quat_wxyz, axis=1), 1.0, atol=ROUND_TOL)


# ---------------------------------------------------------------------------------------------
# Derivatives and continuity
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("orientation", MODES)
@pytest.mark.parametrize("through", [False, True])
@pytest.mark.parametrize("degree", [3, 4, 5])
def test_analytic_derivatives_match_finite_differences(rng, orientation, through, degree):
    wps = _random_waypoints(rng, 6)
    path = BSplinePath(wps, duration=10.0, through=through, orientation=orientation, degree=degree)
    t = np.linspace(0.05, 9.95, 211)
    errors = _fd_errors(path, t)
    assert max(errors.values()) < FD_TOL, errors
    s = path.at(t)
    np.testing.assert_allclose(np.linalg.norm(s.quat_wxyz, axis=1), 1.0, atol=ROUND_TOL)


@pytest.mark.parametrize("orientation", MODES)
@pytest.mark.parametrize("through", [False, True])
def test_quartic_path_is_c3_at_every_knot(rng, orientation, through):
    path = BSplinePath(_random_waypoints(rng, 5), through=through, orientation=orientation)
    knots = np.unique(path.knots)
    knots = knots[(knots > 0) & (knots < path.duration)]
    left, right = path.at(knots - KNOT_STEP), path.at(knots + KNOT_STEP)
    for field in ("position", "velocity", "acceleration", "jerk", "quat_wxyz"):
        jump = np.abs(getattr(right, field) - getattr(left, field)).max()
        assert jump < KNOT_TOL, (field, jump)
    for field in ("angular_velocity", "angular_acceleration"):  # orientation C3: alpha continuous
        assert np.abs(getattr(right, field) - getattr(left, field)).max() < KNOT_TOL, field
    # and the check can fail: the snap (4th derivative) of a quartic jumps at the knots
    snap = (path.at(knots + 2 * KNOT_STEP).jerk - right.jerk) - (
        left.jerk - path.at(knots - 2 * KNOT_STEP).jerk
    )
    assert np.abs(snap / KNOT_STEP).max() > 1e-3


# ---------------------------------------------------------------------------------------------
# Through the targets
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("orientation", MODES)
@pytest.mark.parametrize("degree", [3, 4, 5])
def test_through_hits_every_target_and_starts_and_ends_at_rest(rng, orientation, degree):
    wps = _random_waypoints(rng, 7)
    path = BSplinePath(wps, duration=9.0, through=True, orientation=orientation, degree=degree)
    times = path.waypoint_times
    assert times[0] == 0.0 and times[-1] == 9.0 and np.all(np.diff(times) > 0)
    s = path.at(times)
    np.testing.assert_allclose(s.position, [w.position for w in wps], atol=HIT_TOL)
    assert _angle(s.quat_wxyz, np.array([w.quat_wxyz for w in wps])).max() < HIT_TOL
    ends = path.at([0.0, 9.0])
    rest = ["velocity", "acceleration", "angular_velocity", "angular_acceleration"]
    rest += ["jerk"] if degree >= 4 else []
    for field in rest:
        np.testing.assert_allclose(getattr(ends, field), 0.0, atol=1e-9, err_msg=field)


def test_through_the_paper_targets_reaches_p2(rng):
    for orientation in MODES:
        path = BSplinePath(paper_waypoints(), through=True, orientation=orientation)
        s = path.at(path.waypoint_times[1])
        np.testing.assert_allclose(s.position[0], [4.0, 0.0, 6.5], atol=HIT_TOL)
        assert _angle(s.quat_wxyz[0], np.array([H, 0.0, H, 0.0])) < HIT_TOL


def test_through_uses_given_times_and_spreads_the_missing_ones(rng):
    base = _random_waypoints(rng, 5)
    given = [0.0, None, 4.0, None, 10.0]
    wps = [Waypoint(w.position, w.quat_wxyz, t) for w, t in zip(base, given, strict=True)]
    path = BSplinePath(wps, through=True)
    times = path.waypoint_times
    assert path.duration == 10.0
    np.testing.assert_array_equal(times[[0, 2, 4]], [0.0, 4.0, 10.0])
    assert 0.0 < times[1] < 4.0 < times[3] < 10.0
    np.testing.assert_allclose(path.at(times).position, [w.position for w in wps], atol=HIT_TOL)
    # no times at all: spread over the duration, longer moves get more time
    spread = BSplinePath(
        [
            Waypoint([0, 0, 0], [1, 0, 0, 0]),
            Waypoint([0.1, 0, 0], [1, 0, 0, 0]),
            Waypoint([5, 0, 0], [1, 0, 0, 0]),
        ],
        duration=6.0,
        through=True,
    ).waypoint_times
    assert spread[0] == 0.0 and spread[-1] == 6.0 and spread[1] < 3.0


@pytest.mark.parametrize("degree", [3, 4, 5])
@pytest.mark.parametrize("timing", ["spread", "uniform"])
def test_no_ringing_through_50_random_via_points(degree, timing):
    """Peak speed within 1.5x of a clamped cubic through the same points at the same times."""
    scipy_interpolate = pytest.importorskip("scipy.interpolate")
    rng = np.random.default_rng(100 + degree)
    for _ in range(3):
        pts = rng.uniform(-1.0, 1.0, (50, 3))
        times = np.linspace(0.0, 12.0, 50) if timing == "uniform" else [None] * 50
        wps = [Waypoint(p, [1.0, 0.0, 0.0, 0.0], t) for p, t in zip(pts, times, strict=True)]
        path = BSplinePath(wps, duration=12.0, through=True, degree=degree)
        tt = np.linspace(0.0, 12.0, 24001)
        speed = np.linalg.norm(path.at(tt).velocity, axis=1).max()
        cubic = scipy_interpolate.CubicSpline(path.waypoint_times, pts, bc_type="clamped")
        cubic_speed = np.linalg.norm(cubic(tt, 1), axis=1).max()
        assert speed < PEAK_SPEED_RATIO * cubic_speed, (speed, cubic_speed)


# ---------------------------------------------------------------------------------------------
# Orientation on SO(3) vs the paper's method
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("through", [False, True])
def test_so3_is_independent_of_the_world_frame(rng, through):
    wps = _random_waypoints(rng, 6)
    q = rot.rotvec_to_quat_wxyz([0.4, -1.1, 2.0])
    a = BSplinePath(wps, through=through, orientation="so3").sample(0.01)
    b = BSplinePath(_rotated(wps, q), through=through, orientation="so3").sample(0.01)
    Q = np.tile(q, (len(a), 1))
    assert _angle(b.quat_wxyz, rot.quat_wxyz_multiply(Q, a.quat_wxyz)).max() < ROUND_TOL * 10
    np.testing.assert_allclose(b.position, rot.quat_wxyz_rotate(Q, a.position), atol=ROUND_TOL * 10)
    for field in ("angular_velocity", "angular_acceleration"):
        np.testing.assert_allclose(
            getattr(b, field), rot.quat_wxyz_rotate(Q, getattr(a, field)), atol=1e-10
        )


@pytest.mark.parametrize("through", [False, True])
def test_so3_is_robust_to_half_turns_and_to_q_versus_minus_q(through):
    rz = rot.axis_angle_to_quat_wxyz([0, 0, 1], np.pi)  # 180 deg from the identity
    rzx = rot.quat_wxyz_multiply(
        rz, rot.axis_angle_to_quat_wxyz([1, 0, 0], np.pi)
    )  # another half turn
    quats = [np.array([1.0, 0, 0, 0]), rz, rzx, np.array([0.5, 0.5, 0.5, 0.5])]
    pos = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 1.0]]
    wps = [Waypoint(p, q) for p, q in zip(pos, quats, strict=True)]
    flipped = [Waypoint(p, -q) for p, q in zip(pos, quats, strict=True)]
    a = BSplinePath(wps, through=through, orientation="so3")
    b = BSplinePath(flipped, through=through, orientation="so3")
    sa, sb = a.sample(0.01), b.sample(0.01)
    assert _angle(sa.quat_wxyz, sb.quat_wxyz).max() < ROUND_TOL * 10  # same rotations
    np.testing.assert_allclose(sa.quat_wxyz, -sb.quat_wxyz, atol=1e-10)  # sign follows waypoint 0
    np.testing.assert_allclose(sa.angular_velocity, sb.angular_velocity, atol=1e-10)
    assert np.all(np.isfinite(sa.angular_acceleration))
    assert np.abs(np.linalg.norm(sa.quat_wxyz, axis=1) - 1).max() < ROUND_TOL
    assert np.abs(np.diff(sa.quat_wxyz, axis=0)).max() < 0.05  # continuous, no sign flips
    if through:
        s = a.at(a.waypoint_times)
        assert _angle(s.quat_wxyz, np.array(quats)).max() < HIT_TOL
    else:  # a half turn between two targets is a geodesic at the spline's pace
        two = BSplinePath([wps[0], wps[1]], orientation="so3").sample(0.01)
        assert np.abs(two.angular_velocity[:, :2]).max() < ROUND_TOL
        assert abs(_angle(two.quat_wxyz[-1], two.quat_wxyz[0]) - np.pi) < 1e-9


def test_axis_angle_is_blind_to_q_versus_minus_q():
    wps = paper_waypoints()
    flipped = [Waypoint(w.position, -w.quat_wxyz) for w in wps]
    for through in (False, True):
        a = BSplinePath(wps, through=through).sample(0.01)
        b = BSplinePath(flipped, through=through).sample(0.01)
        assert _angle(a.quat_wxyz, b.quat_wxyz).max() < ROUND_TOL * 10
        np.testing.assert_allclose(b.quat_wxyz[0], flipped[0].quat_wxyz, atol=ROUND_TOL)


def test_so3_through_large_rotations_between_targets():
    rng = np.random.default_rng(5)
    wps = _random_waypoints(rng, 8, max_angle=3.0)
    path = BSplinePath(wps, through=True, orientation="so3")
    s = path.at(path.waypoint_times)
    assert _angle(s.quat_wxyz, np.array([w.quat_wxyz for w in wps])).max() < HIT_TOL


def _geodesic_deviation(q: np.ndarray, q0: np.ndarray, q1: np.ndarray) -> float:
    """Largest rotation angle [rad] of q (N, 4) away from the great circle through q0 and q1."""
    e0 = q0 / np.linalg.norm(q0)
    e1 = q1 - (q1 @ e0) * e0
    e1 /= np.linalg.norm(e1)
    par = np.stack([q @ e0, q @ e1], axis=1)
    perp = q - par[:, :1] * e0 - par[:, 1:] * e1
    return float(2.0 * np.arctan2(np.linalg.norm(perp, axis=1), np.linalg.norm(par, axis=1)).max())


def test_compare_the_paper_method_with_so3():
    """Peak angular acceleration, deviation from the geodesic, dependence on the world frame."""
    paper = BSplinePath(paper_waypoints(), orientation="axis-angle").sample(0.01)
    so3 = BSplinePath(paper_waypoints(), orientation="so3").sample(0.01)
    peak = {
        "axis-angle": np.linalg.norm(paper.angular_acceleration, axis=1).max(),
        "so3": np.linalg.norm(so3.angular_acceleration, axis=1).max(),
    }
    assert peak["so3"] < 0.75 * peak["axis-angle"], peak  # about 0.25 vs 0.44 rad/s^2

    # from P3's orientation to P2's: two axes, one rotation
    q0, q1 = np.array([H, H, 0.0, 0.0]), np.array([H, 0.0, H, 0.0])
    two = [Waypoint([0, 0, 0], q0), Waypoint([1, 0, 0], q1)]
    dev = {
        m: _geodesic_deviation(BSplinePath(two, orientation=m).sample(0.01).quat_wxyz, q0, q1)
        for m in MODES
    }
    assert dev["so3"] < 1e-7 and dev["axis-angle"] > 0.2, dev

    q = rot.rotvec_to_quat_wxyz([0.3, 0.9, -0.4])
    frame = {}
    for m in MODES:
        a = BSplinePath(paper_waypoints(), orientation=m).sample(0.01)
        b = BSplinePath(_rotated(paper_waypoints(), q), orientation=m).sample(0.01)
        frame[m] = _angle(
            b.quat_wxyz, rot.quat_wxyz_multiply(np.tile(q, (len(a), 1)), a.quat_wxyz)
        ).max()
    assert frame["so3"] < 1e-10 and frame["axis-angle"] > 0.1, frame


# ---------------------------------------------------------------------------------------------
# Local control
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("orientation", MODES)
def test_moving_one_waypoint_changes_only_the_segments_it_supports(rng, orientation):
    wps = _random_waypoints(rng, 7, max_angle=0.8)
    k = 3  # control point k + 3 of [W0 x4, W1 .. W5, W6 x4]: segments k-1 .. k+3 of 9
    nudge = rot.rotvec_to_quat_wxyz([0.05, -0.05, 0.02])
    moved = list(wps)
    moved[k] = Waypoint(
        wps[k].position + np.array([0.3, -0.2, 0.1]),
        rot.quat_wxyz_multiply(wps[k].quat_wxyz, nudge),
    )
    a, b = BSplinePath(wps, orientation=orientation), BSplinePath(moved, orientation=orientation)
    assert a.n_segments == 9
    h = a.duration / 9
    t = np.linspace(0.0, a.duration, 1801)
    sa, sb = a.at(t), b.at(t)
    inside = (t > (k - 1) * h) & (t < (k + 4) * h)
    for field in ("position", "velocity", "quat_wxyz", "angular_velocity", "angular_acceleration"):
        diff = np.abs(getattr(sa, field) - getattr(sb, field)).max(axis=1)
        assert diff[~inside].max() < ROUND_TOL, field
        assert diff[inside].max() > 1e-3, field


# ---------------------------------------------------------------------------------------------
# Sampling and validation
# ---------------------------------------------------------------------------------------------


def test_sample_and_at_shapes():
    path = BSplinePath(paper_waypoints(), duration=1.0)
    s = path.sample(dt=0.3)
    np.testing.assert_allclose(s.t, [0.0, 0.3, 0.6, 0.9, 1.0])
    one = path.at(0.5)
    assert one.position.shape == (1, 3) and one.quat_wxyz.shape == (1, 4)
    unsorted = path.at([0.9, 0.1, 0.5])
    np.testing.assert_allclose(unsorted.position[1], path.at(0.1).position[0], atol=ROUND_TOL)
    assert "3 waypoints" in repr(path)


def test_axis_shrinking_to_zero_is_reported(monkeypatch):
    monkeypatch.setattr(longarm.path.orientation, "AXIS_NORM_MIN", 2.0)  # every axis is "too short"
    with pytest.raises(WaypointError, match="orientation='so3'"):
        BSplinePath(paper_waypoints())


def test_validation_errors():
    wps = paper_waypoints()
    with pytest.raises(WaypointError, match="at least two waypoints, got 1"):
        BSplinePath(wps[:1])
    with pytest.raises(WaypointError, match=r"waypoints\[1\]: expected a Waypoint"):
        BSplinePath([wps[0], ([4, 0, 6], [1, 0, 0, 0])])
    with pytest.raises(InputError, match="orientation must be one of 'axis-angle', 'so3'"):
        BSplinePath(wps, orientation="quaternion")
    with pytest.raises(InputError, match="degree must be one of"):
        BSplinePath(wps, degree=8)
    with pytest.raises(InputError, match="degree must be an integer"):
        BSplinePath(wps, degree=4.0)
    with pytest.raises(InputError, match="through must be one of"):
        BSplinePath(wps, through="yes")
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(InputError, match="duration must be a finite number > 0"):
            BSplinePath(wps, duration=bad)
    path = BSplinePath(wps)
    for bad in (0.0, -1e-3, float("nan")):
        with pytest.raises(InputError, match="dt must be a finite number > 0"):
            path.sample(dt=bad)
    with pytest.raises(InputError, match=r"times must lie in \[0, 12\] s, got 12.5"):
        path.at([1.0, 12.5])
    with pytest.raises(InputError, match="finite"):
        path.at([np.nan])


def test_waypoint_and_time_errors():
    with pytest.raises(WaypointError, match="position: expected finite numbers"):
        Waypoint([0.0, np.nan, 0.0], [1.0, 0.0, 0.0, 0.0])
    with pytest.raises(WaypointError, match="quat_wxyz: expected a unit quaternion"):
        Waypoint([0.0, 0.0, 0.0], [1.0, 1.0, 0.0, 0.0])
    with pytest.raises(WaypointError, match="quat_wxyz: expected 4 numbers"):
        Waypoint([0.0, 0.0, 0.0], [1.0, 0.0, 0.0])
    with pytest.raises(WaypointError, match="time: expected a finite time >= 0"):
        Waypoint([0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], -1.0)
    Waypoint([4.0, 0.0, 6.5], [0.7071, 0.0, 0.7071, 0.0])  # the paper's 4-digit values pass
    p = [Waypoint([i, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], t) for i, t in enumerate([0.0, 2.0, 1.0])]
    with pytest.raises(WaypointError, match=r"waypoints\[2\].time: times must increase"):
        BSplinePath(p, through=True)
    p = [Waypoint([i, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], t) for i, t in enumerate([0.0, 1.0, 2.0])]
    with pytest.raises(WaypointError, match="only used with through=True"):
        BSplinePath(p)
    with pytest.raises(WaypointError, match=r"must equal the duration \(3.0 s\)"):
        BSplinePath(p, duration=3.0, through=True)
    p = [Waypoint([i, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], t) for i, t in enumerate([1.0, 2.0, 3.0])]
    with pytest.raises(WaypointError, match=r"waypoints\[0\].time: the path starts at t = 0 s"):
        BSplinePath(p, through=True)


def test_waypoints_are_frozen_and_do_not_freeze_the_callers_arrays():
    pos = np.array([1.0, 2.0, 3.0])
    w = Waypoint(pos, [1.0, 0.0, 0.0, 0.0])
    pos[0] = 9.0  # the caller's array stays writable and the waypoint keeps its copy
    assert w.position[0] == 1.0
    with pytest.raises(ValueError, match="read-only"):
        w.position[0] = 5.0
    with pytest.raises(AttributeError):
        w.time = 1.0  # type: ignore[misc]
    assert w == Waypoint([1.0, 2.0, 3.0], [1.0, 0.0, 0.0, 0.0])
