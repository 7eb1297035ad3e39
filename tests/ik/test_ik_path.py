"""ik_path: one continuous joint path, nearest-solution steps, steady through singularities."""

from __future__ import annotations

import numpy as np
import pytest

from longarm import InputError, JointLimitError, PathContinuityError, UnreachableError
from longarm.ik.pieper import Singularity, wrap_angle

from ..conftest import FK_TOL_M, FK_TOL_RAD

#: A joint path recovered from its own poses, to this [rad] (away from singularities).
RECOVER_TOL_RAD = 1e-9


def _smooth_joint_path(q0, q1, n):
    s = np.linspace(0.0, 1.0, n)
    return q0 + (q1 - q0) * (10 * s**3 - 15 * s**4 + 6 * s**5)[:, None]


def _fk_matches(arm, q, T):
    T_fk = arm.fk(q)
    assert np.abs(T_fk[:, :3, 3] - T[:, :3, 3]).max() < FK_TOL_M
    assert np.abs(T_fk[:, :3, :3] - T[:, :3, :3]).max() < FK_TOL_RAD


def test_recovers_a_smooth_joint_path(arm):
    rng = np.random.default_rng(4)
    for _ in range(5):
        q0, q1 = rng.uniform(-2.5, 2.5, 7), rng.uniform(-2.5, 2.5, 7)
        q0[1] = q1[1] = 0.0
        q = _smooth_joint_path(q0, q1, 3001)
        T = arm.fk(q)
        path = arm.ik_path(T, 0.0, q_start=q[0])
        assert path.shape == (3001, 7)
        _fk_matches(arm, path, T)
        cond = np.minimum(np.abs(np.cos(q[:, 5])), np.abs(np.cos(q[:, 3]))).min()
        if cond > 1e-3:
            assert np.abs(path - q).max() < RECOVER_TOL_RAD / cond


def test_path_is_continuous_and_unwrapped(arm):
    # joint 7 turns through +-pi: the path keeps going instead of jumping by 2 pi
    q = np.zeros((2001, 7))
    q[:, 0] = 0.3
    q[:, 6] = np.linspace(2.5, 4.0, 2001)
    path = arm.ik_path(arm.fk(q), 0.0, q_start=wrap_angle(q[0]))
    np.testing.assert_allclose(path[:, 6], q[:, 6], atol=1e-10)
    assert np.abs(np.diff(path, axis=0)).max() < 1e-3


def test_start_from_a_branch_label_and_default(arm):
    q = _smooth_joint_path(
        np.array([0.2, 0, 0.3, -0.4, 0.5, 0.3, 0.1]),
        np.array([0.5, 0, 0.1, -0.2, 0.7, 0.1, 0.4]),
        500,
    )
    T = arm.fk(q)
    result = arm.ik_path_result(T, 0.0, q_start="back/down/flip")
    assert result.branch_labels[0] == "back/down/flip" and result.switches == ()
    _fk_matches(arm, result.q, T)
    default = arm.ik_path_result(T, 0.0)
    np.testing.assert_allclose(default.q, q, atol=1e-9)  # nearest to q = 0 is the generator here
    with pytest.raises(InputError, match=r"unknown branch label 'upside-down'"):
        arm.ik_path(T, 0.0, q_start="upside-down")


def test_through_the_wrist_singularity_wrist_stays_steady(arm):
    """theta6 passes exactly through 0: q5 and q7 do not flip, the label switches noflip/flip."""
    n = 401
    q = np.zeros((n, 7))
    q[:, 0], q[:, 2], q[:, 4], q[:, 6] = 0.2, 0.3, 0.4, -0.3
    q[:, 5] = -np.pi / 2 + np.linspace(-0.2, 0.2, n)
    T = arm.fk(q)
    result = arm.ik_path_result(T, 0.0, q_start=q[0])
    assert result.singularity[n // 2] & Singularity.WRIST
    _fk_matches(arm, result.q, T)
    np.testing.assert_allclose(result.q, q, atol=1e-9)
    assert result.step.max() < 2e-3
    assert len(result.switches) == 1
    assert result.switches[0][0] in (n // 2, n // 2 + 1)


def test_a_jump_stops_with_sample_joint_and_size(arm):
    q = _smooth_joint_path(
        np.array([0.2, 0, 0.3, -0.4, 0.5, 0.3, 0.1]),
        np.array([0.5, 0, 0.1, -0.2, 0.7, 0.1, 0.4]),
        400,
    )
    q[200:, 0] += 0.5  # the tool jumps: joint 1 would have to move 0.5 rad in one sample
    with pytest.raises(
        PathContinuityError,
        match=r"sample 200: no IK solution within max_step 0\.2 rad.*joint 1 by 0\.5",
    ) as info:
        arm.ik_path(arm.fk(q), 0.0, q_start=q[0])
    assert info.value.sample == 200 and info.value.joint == 1
    assert info.value.step == pytest.approx(0.5, abs=5e-3)
    path = arm.ik_path(arm.fk(q), 0.0, q_start=q[0], max_step=0.6)  # allowed when asked
    assert np.abs(np.diff(path[:, 0])).max() == pytest.approx(0.5, abs=5e-3)


def test_q_start_far_from_the_path_is_an_error(arm):
    q = np.zeros((10, 7))
    with pytest.raises(
        PathContinuityError, match=r"sample 0: the nearest solution to q_start moves joint"
    ):
        arm.ik_path(arm.fk(q), 0.0, q_start=np.full(7, 1.0))


def test_unreachable_sample_is_named(arm):
    T = arm.fk(np.zeros((5, 7)))
    T[3, 0, 3] = 40.0
    with pytest.raises(UnreachableError, match=r"^pose 3 .*beyond the stretched arm"):
        arm.ik_path(T, 0.0)


def test_enforced_limits_on_the_unwrapped_path(arm):
    q = np.zeros((500, 7))
    q[:, 0] = np.linspace(3.0, 3.3, 500)  # joint 1 beyond its +pi limit, continuously
    T = arm.fk(q)
    path = arm.ik_path(T, 0.0, q_start=q[0])
    assert path[-1, 0] == pytest.approx(3.3)
    with pytest.raises(
        JointLimitError, match=r"takes joint 1 to 3\.14.* outside \[-3\.142, 3\.142\] rad"
    ):
        arm.ik_path(T, 0.0, q_start=q[0], enforce_limits=True)


def test_bad_max_step(arm):
    with pytest.raises(InputError, match=r"max_step must be positive"):
        arm.ik_path(arm.fk(np.zeros((2, 7))), 0.0, max_step=0.0)


def test_a_path_leaving_a_singularity_it_starts_on_starts_with_the_angle_it_leaves_with(arm):
    """A crane move from above the column outwards: the wrist centre starts on the joint-1 axis
    (q1 free) and leaves along +y, so q1 = +-pi/2 from the start, not the reference 0 and a
    quarter turn later."""
    from longarm import BSplinePath, PathContinuityError, Waypoint
    from longarm.ik.path_following import solve_path_refined

    down = [0.0, 1.0, 0.0, 0.0]
    path = BSplinePath([Waypoint([0.0, 0.0, 9.0], down), Waypoint([0.0, 3.0, 9.0], down)], 10.0)
    t = path.sample(1e-2).t
    _, asked, result = solve_path_refined(arm.ik_solver, lambda s: path.at(s).T_world_tool, t, 0.0)
    q = result.q[asked]
    assert abs(abs(q[0, 0]) - np.pi / 2) < 1e-9 and np.abs(np.diff(q, axis=0)).max() < 0.05
    assert np.abs(arm.fk(q) - path.at(t).T_world_tool).max() < 1e-9
    with pytest.raises(
        PathContinuityError, match=r"starts on a singularity and leaves it with joint 1"
    ):
        solve_path_refined(arm.ik_solver, lambda s: path.at(s).T_world_tool, t, 0.0, np.zeros(7))
