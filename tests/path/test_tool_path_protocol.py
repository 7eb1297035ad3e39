"""The ToolPath protocol (BSplinePath and LSPBPath implement it alike), the fast sampling paths
against straightforward reference implementations, and the robustness checks of issue 12."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import BSpline

from longarm import InputError, WaypointError
from longarm.geometry import rotations as rot
from longarm.path import (
    BSplinePath,
    LSPBPath,
    PathSamples,
    PathSequence,
    PathWindow,
    ToolPath,
    Waypoint,
    paper_waypoints,
)
from longarm.path.orientation import axis_angle_eval

#: Two evaluations of the same quantity (rounding only).
SAME_TOL = 1e-12
#: A rest end: velocity and angular velocity zero to rounding.
REST_TOL = 1e-9
FIELDS = (
    "position",
    "velocity",
    "acceleration",
    "jerk",
    "quat_wxyz",
    "angular_velocity",
    "angular_acceleration",
)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(2024)


def _random_waypoints(rng: np.random.Generator, m: int) -> list[Waypoint]:
    q = [rot.rotvec_to_quat_wxyz(rng.normal(size=3))]
    for _ in range(m - 1):
        step = rot.axis_angle_to_quat_wxyz(rng.normal(size=3), rng.uniform(0.2, 1.2))
        q.append(rot.quat_wxyz_multiply(q[-1], step))
    return [Waypoint(rng.uniform(-1.0, 1.0, 3), qi) for qi in q]


PATHS = {
    "bspline axis-angle": lambda: BSplinePath(paper_waypoints(), 12.0),
    "bspline so3": lambda: BSplinePath(paper_waypoints(), 12.0, orientation="so3"),
    "bspline through": lambda: BSplinePath(paper_waypoints(), 12.0, through=True),
    "lspb": lambda: LSPBPath(paper_waypoints(), 12.0),
    "sequence": lambda: PathSequence(
        [BSplinePath(paper_waypoints()[:2], 5.0), LSPBPath(paper_waypoints()[1:], 7.0)]
    ),
}


@pytest.mark.parametrize("name", PATHS)
def test_both_paths_satisfy_the_protocol_with_the_same_semantics(name, rng):
    path = PATHS[name]()
    assert isinstance(path, ToolPath)
    assert path.path_interval == (0.0, path.duration) == (0.0, 12.0)
    s = path.sample(0.01)
    assert isinstance(s, PathSamples) and len(s) == 1201
    assert s.t[0] == 0.0 and s.t[-1] == path.duration
    wps = paper_waypoints()
    np.testing.assert_allclose(s.position[[0, -1]], [wps[0].position, wps[-1].position], atol=1e-12)
    ends = [0, -1]
    for q, w in zip(s.quat_wxyz[ends], (wps[0], wps[-1]), strict=True):
        assert rot.rotation_angle_between(q, w.quat_wxyz) < 1e-9
    np.testing.assert_allclose(s.velocity[ends], 0.0, atol=REST_TOL)
    np.testing.assert_allclose(s.angular_velocity[ends], 0.0, atol=REST_TOL)
    # at(t) == sample() at the same times, also shuffled and as a scalar
    at = path.at(s.t)
    for field in FIELDS:
        np.testing.assert_allclose(getattr(at, field), getattr(s, field), atol=SAME_TOL)
    order = rng.permutation(s.t.size)
    shuffled = path.at(s.t[order])
    for field in FIELDS:
        np.testing.assert_allclose(
            getattr(shuffled, field), getattr(s, field)[order], atol=SAME_TOL
        )
    one = path.at(6.0)
    assert one.position.shape == (1, 3)


def test_lspb_refuses_times_outside_its_interval():
    from longarm import InputError

    with pytest.raises(InputError, match=r"times must lie in \[0, 12\] s, got 13"):
        LSPBPath(paper_waypoints(), 12.0).at([1.0, 13.0])


# ---------------------------------------------------------------------------------------------
# Fast paths against references
# ---------------------------------------------------------------------------------------------


def _so3_reference(path: BSplinePath, t: np.ndarray):
    """R(t) = C_0 prod_j exp(~B_j(t) Omega_j) over *all* n increments, sample by sample, with
    matrices: omega = sum_j ~B_j' v_j, alpha = sum_j (~B_j'' v_j + omega_<j x ~B_j' v_j)."""
    from longarm.path.so3 import so3_increments, so3_through

    p = path.degree
    knots = path.knots
    quats = np.array([w.quat_wxyz for w in path.waypoints])
    if path.through:
        om = so3_through(knots, p, min(p - 1, 3), path.waypoint_times, quats)
    else:
        from longarm.path.bspline import repeat_end_points

        om = so3_increments(repeat_end_points(quats, p))
    n = om.shape[0]
    tails = BSpline(knots, np.tril(np.ones((n, n))), p)
    B, Bd, Bdd = tails(t), tails(t, 1), tails(t, 2)
    R0 = rot.quat_wxyz_to_matrix(quats[0])
    q_out, w_out, a_out = [], [], []
    for k in range(t.size):
        R = R0.copy()
        w = np.zeros(3)
        al = np.zeros(3)
        for j in range(1, n):
            v = R @ om[j]
            al += Bdd[k, j] * v + np.cross(w, Bd[k, j] * v)
            w += Bd[k, j] * v
            R = R @ rot.exp_so3(B[k, j] * om[j])
        q_out.append(rot.matrix_to_quat_wxyz(R))
        w_out.append(w)
        a_out.append(al)
    return np.array(q_out), np.array(w_out), np.array(a_out)


@pytest.mark.parametrize("through", (False, True))
@pytest.mark.parametrize("degree", (2, 4, 5))
def test_so3_fast_sampling_equals_the_reference(rng, through, degree):
    path = BSplinePath(_random_waypoints(rng, 5), 8.0, through=through, orientation="so3",
                       degree=degree)  # fmt: skip
    t = np.concatenate([rng.uniform(0.0, 8.0, 150), path.knots[degree:-degree], [0.0, 8.0]])
    t = np.clip(t, 0.0, 8.0)
    fast = path.at(t)
    q, w, al = _so3_reference(path, t)
    dots = np.abs(np.sum(fast.quat_wxyz * q, axis=1))
    np.testing.assert_allclose(dots, 1.0, atol=SAME_TOL)
    np.testing.assert_allclose(fast.angular_velocity, w, atol=SAME_TOL)
    np.testing.assert_allclose(fast.angular_acceleration, al, atol=SAME_TOL * 10)


def test_axis_angle_expanded_rates_equal_the_paper_form(rng):
    """axis_angle_eval's expansion against the unexpanded omega/alpha formulas (docstring)."""
    N = 400
    c = rng.normal(size=(4, N))
    c[0] *= 3.0
    cd, cdd = rng.normal(size=(4, N)), rng.normal(size=(4, N))
    q, w, al = axis_angle_eval(c, cd, cdd)
    th, thd, thdd = c[0], cd[0], cdd[0]
    a, ad, add = c[1:].T, cd[1:].T, cdd[1:].T
    r = np.linalg.norm(a, axis=1)[:, None]
    n = a / r
    rd = np.sum(n * ad, axis=1)[:, None]  # |a|'
    nd = (ad - n * rd) / r  # n' from n = a / |a|
    rdd = np.sum(nd * ad, axis=1)[:, None] + np.sum(n * add, axis=1)[:, None]  # |a|''
    ndd = (add - nd * rd - n * rdd - nd * rd) / r  # n'' from differentiating n' r = a' - n r'
    s, cth = np.sin(th)[:, None], np.cos(th)[:, None]
    w_ref = thd[:, None] * n + s * nd + (1 - cth) * np.cross(n, nd)
    al_ref = (thdd[:, None] * n + (1 + cth) * thd[:, None] * nd + s * ndd
              + s * thd[:, None] * np.cross(n, nd) + (1 - cth) * np.cross(n, ndd))  # fmt: skip
    q_ref = np.hstack([np.cos(th / 2)[:, None], np.sin(th / 2)[:, None] * n])
    scale = max(1.0, np.abs(al_ref).max())
    np.testing.assert_allclose(q.T, q_ref, atol=SAME_TOL)
    np.testing.assert_allclose(w.T, w_ref, atol=SAME_TOL * max(1.0, np.abs(w_ref).max()))
    np.testing.assert_allclose(al.T, al_ref, atol=SAME_TOL * scale)


# ---------------------------------------------------------------------------------------------
# Robustness (issue 12)
# ---------------------------------------------------------------------------------------------


def test_very_uneven_times_are_refused_with_the_field_and_the_excursion():
    times = (0.0, 0.01, 10.0, 10.01, 20.0)
    wps = [Waypoint([float(i), 0.5 * i, 1.0], [1.0, 0.0, 0.0, 0.0], t) for i, t in enumerate(times)]
    with pytest.raises(WaypointError, match=r"swing .* m outside the waypoints") as err:
        BSplinePath(wps, through=True, degree=5)
    assert err.value.field in ("waypoints[1].time", "waypoints[3].time")  # the 0.01 s gaps
    assert err.value.value > 100.0  # the peak excursion [m]
    assert "Space the times more evenly" in str(err.value)
    with pytest.raises(WaypointError, match="swing"):
        BSplinePath(wps, through=True, degree=2)  # no degree copes with these times
    even = [Waypoint(w.position, w.quat_wxyz) for w in wps]
    BSplinePath(even, through=True, degree=5)  # spread times: accepted


@pytest.mark.parametrize("through", (False, True))
def test_end_rest_orders_are_what_the_docstring_promises(rng, through):
    """Velocity zero at both ends for every degree; acceleration for degree >= 3; jerk for
    degree >= 4; degree 2 starts with a non-zero acceleration."""
    wps = _random_waypoints(rng, 4)
    for degree in (2, 3, 4, 5):
        for orientation in ("axis-angle", "so3"):
            ends = BSplinePath(wps, 6.0, through=through, orientation=orientation,
                               degree=degree).at([0.0, 6.0])  # fmt: skip
            zero = ["velocity", "angular_velocity"]
            if degree >= 3:
                zero += ["acceleration", "angular_acceleration"]
            if degree >= 4:
                zero += ["jerk"]
            for field in zero:
                np.testing.assert_allclose(getattr(ends, field), 0.0, atol=REST_TOL, err_msg=field)
            if degree == 2:
                assert np.abs(ends.acceleration).max() > 1e-3


def test_error_messages_speak_the_users_words():
    with pytest.raises(
        WaypointError,
        match=r"waypoints: expected a list of at least two Waypoint, got nothing \(None\)",
    ):
        BSplinePath(None)  # type: ignore[arg-type]
    with pytest.raises(
        WaypointError, match=r"waypoints\[1\]: expected a Waypoint\(position, quat_wxyz\)"
    ):
        BSplinePath([paper_waypoints()[0], "P2"])  # type: ignore[list-item]


def test_a_sequence_is_its_pieces_one_after_another_stopping_at_each_join():
    first, second = BSplinePath(paper_waypoints()[:2], 5.0), LSPBPath(paper_waypoints()[1:], 7.0)
    seq = PathSequence([first, second])
    assert seq.duration == 12.0 and seq.joins.tolist() == [5.0]
    t = np.array([0.0, 2.5, 5.0, 11.0])
    got = seq.at(t)
    want = [first.at(2.5), second.at(0.0), second.at(6.0)]
    for field in FIELDS:
        for row, w in zip(got.__getattribute__(field)[1:], want, strict=True):
            np.testing.assert_allclose(row, getattr(w, field)[0], atol=SAME_TOL)
    np.testing.assert_allclose(got.velocity[2], 0.0, atol=REST_TOL)  # at rest at the join
    # quaternions stay continuous across the join, whatever sign the second piece starts with
    flipped = [Waypoint(w.position, -np.asarray(w.quat_wxyz)) for w in paper_waypoints()[1:]]
    seq = PathSequence([first, LSPBPath(flipped, 7.0)])
    q = seq.sample(1e-3).quat_wxyz
    assert np.min(np.sum(q[1:] * q[:-1], axis=1)) > 0.99


def test_a_sequence_refuses_pieces_that_do_not_meet():
    wps = paper_waypoints()
    with pytest.raises(InputError, match=r"paths\[1\] must start where paths\[0\] ends"):
        PathSequence([BSplinePath(wps[:2], 5.0), BSplinePath(wps[::2], 7.0)])
    with pytest.raises(InputError, match=r"paths\[1\] is not a tool path"):
        PathSequence([BSplinePath(wps, 5.0), "path"])
    with pytest.raises(InputError, match="one or more tool paths"):
        PathSequence([])


def test_a_window_is_the_part_of_a_path_in_its_own_time():
    path = BSplinePath(paper_waypoints(), 12.0)
    win = PathWindow(path, 2.0, 7.5)
    assert win.duration == 5.5 and win.path_interval == (0.0, 5.5)
    s = win.sample(0.5)
    assert s.t[0] == 0.0 and s.t[-1] == 5.5
    np.testing.assert_allclose(s.position, path.at(2.0 + s.t).position, atol=SAME_TOL)
    with pytest.raises(InputError, match="a path window must lie in"):
        PathWindow(path, 7.5, 2.0)
