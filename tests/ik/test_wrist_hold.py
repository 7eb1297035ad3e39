"""The wrist held near theta6 = 0: q6 signed along the held q5, and the hold next to a path's end
on the wrist singularity (longarm.ik.wrist_hold)."""

from __future__ import annotations

import numpy as np
import pytest

from longarm import BSplinePath, Waypoint
from longarm.geometry import rotations as rot
from longarm.ik import jit
from longarm.ik.path_following import solve_path, solve_path_refined
from longarm.ik.pieper import wrap_angle
from longarm.ik.wrist_hold import HOLD_BANDS, HOLD_POSE_TOL, apply_wrist_holds, find_wrist_hold

from ..conftest import FK_TOL_M, FK_TOL_RAD

#: A configuration on the wrist singularity (theta6 = q6 + pi/2 = 0).
Q_SINGULAR = np.array([0.3, 0.0, 0.4, -0.2, 0.7, -np.pi / 2, -0.5])
#: Relative tolerance of finite differences of the held q5 against its own rates.
FD_REL_TOL = 1e-6


def _tilt_path(arm, axis, *, into: bool) -> BSplinePath:
    """The tool tilting 0.3 rad about a tool axis into theta6 = 0 (``into``) or out of it, at a
    fixed tool position, at rest at both ends."""
    T_s = arm.fk(Q_SINGULAR)
    R_s, p = T_s[:3, :3], T_s[:3, 3]
    tilted = Waypoint(p, rot.matrix_to_quat_wxyz(R_s @ rot.exp_so3(0.3 * np.asarray(axis))))
    on = Waypoint(p, rot.matrix_to_quat_wxyz(R_s))
    return BSplinePath([tilted, on] if into else [on, tilted], 5.0)


@pytest.mark.parametrize("compiled", [True, False], ids=["compiled", "reference"])
@pytest.mark.parametrize("delta", [0.0, 1e-3, 0.5, np.pi])
def test_a_held_q5_takes_the_tilt_along_it_signed(arm, monkeypatch, compiled, delta):
    """With q5 held at the exact angle + delta, q6 is the tilt along it (negative when delta =
    pi): the pose is met up to sin(theta6) |sin(delta)|, exactly when delta is 0 or pi. The
    one-pose and the batch kernels agree."""
    monkeypatch.setattr(jit, "ENABLED", compiled)
    sin6 = 1e-5
    q = Q_SINGULAR.copy()
    q[5] += np.arcsin(sin6)
    T = arm.fk(q)
    ref = q.copy()
    ref[4] += delta
    always = arm.ik_solver.holding(2.0)
    assert always.holding(2.0) is always and arm.ik_solver.holding(2.0) is always
    one = always.solve(T, 0.0, q_ref=ref)
    batch = always.solve(np.stack([T, T]), 0.0, q_ref=ref)
    np.testing.assert_allclose(one.q, batch.q[0], atol=1e-12, equal_nan=True)
    sols = one.q[one.valid]
    best = sols[np.argmin(np.abs(wrap_angle(sols[:, 4] - ref[4])))]  # the slot with q5 = ref
    assert wrap_angle(best[4] - ref[4]) == pytest.approx(0.0, abs=1e-12)
    assert np.sin(best[5] + np.pi / 2) == pytest.approx(sin6 * np.cos(delta), rel=1e-6)
    T_fk = arm.fk(best)
    np.testing.assert_allclose(T_fk[:3, 3], T[:3, 3], atol=FK_TOL_M + 2e-5 * abs(np.sin(delta)))
    miss = np.abs(T_fk[:3, :3] - T[:3, :3]).max()
    assert miss <= 1.01 * sin6 * abs(np.sin(delta)) + FK_TOL_RAD


@pytest.mark.parametrize("axis", [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.6, 0.8, 0.0)])
def test_the_hold_into_the_singularity_is_within_its_tolerance(arm, axis):
    """A tilt into theta6 = 0: the hold is found next to the end, in one of the bands, and
    meets the pose within HOLD_POSE_TOL everywhere on it; its rates are the derivatives of its
    angle; the path's q5 is continuous with its first two derivatives at the edge."""
    path = _tilt_path(arm, axis, into=True)
    solver = arm.ik_solver
    s = np.linspace(0.0, path.duration, 257)

    def poses(t):
        return path.at(t).T_world_tool

    ik = solve_path(solver, poses(s), 0.0, "front/up/flip")
    assert find_wrist_hold(solver, poses, s, ik, 0.0, at_end=False) is None  # not singular there
    hold = find_wrist_hold(solver, poses, s, ik, 0.0, at_end=True)
    assert hold is not None and hold.at_end and hold.s_end == path.duration
    assert HOLD_BANDS[-1] <= hold.band <= HOLD_BANDS[0] and hold.error_rad <= HOLD_POSE_TOL
    # on a fine grid through the edge: FK within the tolerance, q5 on the expansion
    grid = np.concatenate([np.linspace(hold.s_edge - 0.2, path.duration, 4001)])
    T = poses(grid)
    plain = solve_path(solver, T, 0.0, ik.q[np.searchsorted(s, grid[0])])
    held, mask, (d5, dd5) = apply_wrist_holds(solver, (hold,), grid, T, plain, 0.0)
    assert mask.any() and not mask.all() and np.all(mask == (grid >= hold.s_edge))
    T_fk = arm.fk(held.q)
    assert np.abs(T_fk[:, :3, 3] - T[:, :3, 3]).max() < 1.5 * HOLD_POSE_TOL + FK_TOL_M
    assert np.abs(T_fk[:, :3, :3] - T[:, :3, :3]).max() < HOLD_POSE_TOL + FK_TOL_RAD
    np.testing.assert_array_equal(held.q[~mask], plain.q[~mask])
    np.testing.assert_allclose(held.q[mask, 4], hold.angle(grid[mask]), atol=1e-15)
    # the rates of the expansion: finite differences of its angle
    h = 1e-4
    x = grid[mask]
    fd1 = (hold.angle(x + h) - hold.angle(x - h)) / (2 * h)
    fd2 = (hold.angle(x + h) - 2 * hold.angle(x) + hold.angle(x - h)) / h**2
    np.testing.assert_allclose(d5[mask], fd1, rtol=FD_REL_TOL, atol=1e-10)
    np.testing.assert_allclose(dd5[mask], fd2, rtol=FD_REL_TOL, atol=1e-7)
    # C2 at the edge: the plain q5 just outside continues into the expansion
    out = np.flatnonzero(~mask)[-3:]
    q5 = plain.q[out, 4]
    dx = np.diff(grid[out])
    assert abs(q5[-1] - hold.angle(grid[out[-1]])) < 1e-10
    fd_out = (q5[2] - q5[0]) / (dx[0] + dx[1])
    assert fd_out == pytest.approx(hold.rates(grid[out[1]])[0], rel=1e-3, abs=1e-9)


def test_the_hold_out_of_the_singularity_is_at_the_start(arm):
    path = _tilt_path(arm, (0.0, 1.0, 0.0), into=False)
    solver = arm.ik_solver
    s = np.linspace(0.0, path.duration, 257)

    def poses(t):
        return path.at(t).T_world_tool

    # it starts with q5 held from the branch's reference: the refined follower starts with the
    # angle it leaves with instead
    s, _, ik = solve_path_refined(solver, poses, s, 0.0, "front/up/flip", max_step=0.05)
    hold = find_wrist_hold(solver, poses, s, ik, 0.0, at_end=False)
    assert hold is not None and not hold.at_end and hold.s_end == 0.0
    assert hold.covers(np.array([0.0]))[0] and not hold.covers(np.array([path.duration]))[0]
    assert find_wrist_hold(solver, poses, s, ik, 0.0, at_end=True) is None
    moved = hold.shifted(1.25)
    assert float(moved.angle(0.0)) == pytest.approx(1.25, abs=1e-15)
    np.testing.assert_allclose(moved.rates(s)[0], hold.rates(s)[0], atol=0)


def test_no_hold_on_a_path_that_lies_on_the_singularity(arm):
    """On the singularity throughout (q5 constant, the plain locks hold it): nothing to do."""
    q = np.tile(Q_SINGULAR, (101, 1))
    q[:, 0] += np.linspace(0.0, 0.3, 101)  # joint 1 turns, the wrist stays aligned
    T = arm.fk(q)
    s = np.linspace(0.0, 1.0, 101)
    ik = solve_path(arm.ik_solver, T, 0.0, q[0])
    for at_end in (False, True):
        assert find_wrist_hold(arm.ik_solver, lambda t: T, s, ik, 0.0, at_end=at_end) is None


def test_a_hold_at_a_rest_comes_to_rest_with_the_path(arm):
    """Where the path stops on the singularity, the hold is the quartic that continues q5 C2 at
    the edge and has zero first and second derivatives at the end (the joint path at rest)."""
    path = _tilt_path(arm, (0.6, 0.8, 0.0), into=True)
    solver = arm.ik_solver
    s = np.linspace(0.0, path.duration, 257)

    def poses(t):
        return path.at(t).T_world_tool

    ik = solve_path(solver, poses(s), 0.0, "front/up/flip")
    plain = find_wrist_hold(solver, poses, s, ik, 0.0, at_end=True)
    hold = find_wrist_hold(solver, poses, s, ik, 0.0, at_end=True, rest=True)
    assert plain is not None and hold is not None and len(hold.coef) == 5
    assert hold.error_rad <= HOLD_POSE_TOL
    d1, d2 = hold.rates(np.array([hold.s_end]))
    assert abs(d1[0]) < 1e-12 and abs(d2[0]) < 1e-10
    # C1 with the IK's q5 at the edge (by differences just outside it)
    h = 1e-4 * (hold.s_end - hold.s_edge)
    x = hold.s_edge - np.array([2 * h, h, 0.0])
    q5 = solve_path(solver, poses(x), 0.0, ik.q[np.searchsorted(s, x[0]) - 1]).q[:, 4]
    assert abs(q5[-1] - float(hold.angle(x[-1]))) < 1e-10
    slope = (3 * q5[2] - 4 * q5[1] + q5[0]) / (2 * h)
    assert slope == pytest.approx(float(hold.rates(x[-1:])[0][0]), rel=1e-3, abs=1e-8)
