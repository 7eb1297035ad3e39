"""Analytic IK: every branch right everywhere (random, singular, stretched, folded, on-axis)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from longarm import InputError, UnreachableError
from longarm.ik.pieper import BRANCH_LABELS, IKFailure, Singularity, wrap_angle

from .conftest import FK_TOL_M, FK_TOL_RAD

N_RANDOM = 100_000
#: The generating configuration is recovered to this, divided by the conditioning of the pose:
#: the smallest of sin(elbow), sin(theta6) and the wrist centre's distance from the joint-1 axis
#: over the reach (near a singularity the joints it couples are ill-determined by rounding / that
#: factor, while the pose itself is still reproduced to rounding) [rad].
GEN_TOL_RAD = 1e-11
#: Reach of the arm, the length scale of its conditioning [m].
REACH_M = 15.0
#: Distance from a singularity used for the "near" cases [rad].
NEAR = 1e-7


def _gen_error(result_q: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Smallest max-joint distance (wrapped) from q (N, 7) to any solution (N, 8, 7)."""
    d = np.abs(wrap_angle(result_q - q[:, None, :])).max(axis=-1)
    return np.nanmin(np.where(np.isnan(d), np.inf, d), axis=1)


def _check_round_trip(arm, T, result):
    """FK of every valid solution gives the pose back; invalid slots are all NaN."""
    valid = result.valid
    assert not np.isnan(result.q[valid]).any(), "NaN leaked into a valid slot"
    assert np.isnan(result.q[~valid]).all()
    T_fk = arm.fk(result.q[valid])
    T_want = np.broadcast_to(T[:, None], (*valid.shape, 4, 4))[valid]
    assert np.abs(T_fk[:, :3, 3] - T_want[:, :3, 3]).max() < FK_TOL_M
    dR = np.swapaxes(T_fk[:, :3, :3], 1, 2) @ T_want[:, :3, :3]
    assert np.abs(dR - np.eye(3)).max() < FK_TOL_RAD
    assert np.nanmax(result.residual_m) < FK_TOL_M and np.nanmax(result.residual_rad) < FK_TOL_RAD
    q = result.q[valid]
    assert (q > -np.pi).all() and (q <= np.pi).all(), "angles wrapped to (-pi, pi]"


@pytest.mark.parametrize("q2_index", [0, 1, 2])
def test_random_configurations_every_branch_round_trips(arm, q2_index):
    q2 = arm.joint2_angles[q2_index]
    rng = np.random.default_rng(100 + q2_index)
    n = N_RANDOM // 3 + 1
    q = rng.uniform(-np.pi, np.pi, size=(n, 7))
    q[:, 1] = q2
    T = arm.fk(q)
    result = arm.ik(T, q2)
    assert result.q.shape == (n, 8, 7) and result.valid.shape == (n, 8)
    _check_round_trip(arm, T, result)
    r_axis = np.hypot(*arm.wrist_centre(q)[:, :2].T) / REACH_M  # q1 is ill-determined near the axis
    cond = np.maximum(
        np.minimum.reduce([np.abs(np.cos(q[:, 5])), np.abs(np.cos(q[:, 3])), r_axis]), 1e-4
    )
    gen = _gen_error(result.q, q)
    assert (gen <= GEN_TOL_RAD / cond).all(), f"generator not recovered: worst {gen.max():.3g} rad"
    # both wrist solutions exist whenever the arm does; shoulder-front always for q2 = 0
    assert (result.valid[:, 0::2] == result.valid[:, 1::2]).all()


def test_round_trip_through_pinocchio_directly(arm):
    rng = np.random.default_rng(5)
    q = rng.uniform(-np.pi, np.pi, size=(200, 7))
    q[:, 1] = 0.0
    for qk in q:
        pin.framesForwardKinematics(arm.model, arm.data, qk)
        target = arm.data.oMf[arm.tool_frame_id].copy()
        result = arm.ik(target.homogeneous, 0.0)
        for sol in result.q[result.valid]:
            pin.framesForwardKinematics(arm.model, arm.data, sol)
            err = pin.log6(arm.data.oMf[arm.tool_frame_id].actInv(target)).vector
            assert np.abs(err).max() < FK_TOL_M


def _singular_cases(rng, n=200):
    """Configurations at and near every singularity, with q2 = 0."""
    q = rng.uniform(-np.pi, np.pi, size=(n, 7))
    q[:, 1] = 0.0
    cases = {}
    for name, joint, centre in (
        ("wrist", 5, np.pi / 2),  # theta6 = pi: joint 5 and 7 axes aligned
        ("wrist_neg", 5, -np.pi / 2),  # theta6 = 0
        ("stretched", 3, -np.pi / 2),  # theta4 = 0
        ("folded", 3, np.pi / 2),  # theta4 = pi
    ):
        for offset in (0.0, NEAR, -NEAR):
            qc = q.copy()
            qc[:, joint] = centre + offset
            cases[f"{name}{offset:+g}"] = qc
    both = q.copy()
    both[:, 5] = np.pi / 2
    both[:, 3] = -np.pi / 2
    cases["stretched+wrist"] = both
    return cases


@pytest.mark.parametrize("name", list(_singular_cases(np.random.default_rng(0)).keys()))
def test_singular_and_near_singular_poses(arm, name):
    q = _singular_cases(np.random.default_rng(11))[name]
    T = arm.fk(q)
    result = arm.ik(T, 0.0)
    assert result.valid.any(axis=1).all(), "valid solutions come back"
    _check_round_trip(arm, T, result)
    kind = Singularity.WRIST if name.startswith("wrist") else Singularity.ELBOW
    flagged = (result.singularity & kind).astype(bool) & result.valid
    assert flagged.any(axis=1).all(), (
        "the singular case is flagged (at least the generator's branch)"
    )
    if name.endswith("+1e-07") or name.endswith("-1e-07"):
        # near (not at) the singularity the generator is still among the solutions
        gen = _gen_error(result.q, q)
        assert (gen <= GEN_TOL_RAD / NEAR).all()


def test_exact_wrist_singularity_holds_q5_at_reference(arm):
    q = np.array([[0.3, 0.0, 0.4, -0.2, 0.7, np.pi / 2, -0.5]])  # theta6 = pi
    T = arm.fk(q)
    ref = np.array([[0.0, 0.0, 0.0, 0.0, 1.1, 0.0, 0.0]])
    result = arm.ik(T, 0.0, q_ref=ref)
    _check_round_trip(arm, T, result)
    assert (result.singularity[result.valid] & Singularity.WRIST).all()
    noflip = result.q[0, 0::2][result.valid[0, 0::2]]
    np.testing.assert_allclose(noflip[:, 4], 1.1, atol=1e-15)  # q5 held at the reference
    # with theta6 = pi the pose fixes q5 - q7 only: the generator's difference is reproduced
    front = result.branch("front/up/noflip")[0]
    assert wrap_angle(front[4] - front[6]) == pytest.approx(
        wrap_angle(q[0, 4] - q[0, 6]), abs=1e-12
    )


def test_wrist_centre_on_the_joint1_axis(arm):
    """A on the joint-1 axis: q1 is free; valid solutions come back, flagged SHOULDER."""
    rng = np.random.default_rng(3)
    L3, L4 = 4.5, 5.3
    q = np.zeros((100, 7))
    q[:, 4:] = rng.uniform(-np.pi, np.pi, size=(100, 3))
    q[:, 0] = rng.uniform(-np.pi, np.pi, size=100)
    phi3 = -np.pi / 2 + rng.uniform(-0.5, 0.5, size=100)  # link 3 direction, near vertical
    # L3 cos(phi3) + L4 cos(phi3 + theta4) = 0 puts A on the axis (theta2 = -pi/2)
    th4 = np.arccos(-L3 * np.cos(phi3) / L4) - phi3
    q[:, 2] = phi3 + np.pi / 2
    q[:, 3] = th4 - np.pi / 2
    T = arm.fk(q)
    assert np.abs(arm.wrist_centre(q)[:, :2]).max() < 1e-12
    result = arm.ik(T, 0.0)
    assert result.valid.any(axis=1).all()
    _check_round_trip(arm, T, result)
    assert (result.singularity[result.valid] & Singularity.SHOULDER).all()


def test_single_pose_matches_batch(arm, rng):
    q = rng.uniform(-np.pi, np.pi, size=(50, 7))
    q[:, 1] = np.pi / 6
    T = arm.fk(q)
    batch = arm.ik(T, np.pi / 6, on_unreachable="nan")
    for k in range(50):
        one = arm.ik(T[k], np.pi / 6, on_unreachable="nan")
        assert one.q.shape == (8, 7)
        np.testing.assert_array_equal(one.valid, batch.valid[k])
        np.testing.assert_allclose(one.q, batch.q[k], atol=1e-13, equal_nan=True)
        np.testing.assert_array_equal(one.singularity, batch.singularity[k])
        np.testing.assert_allclose(one.residual_m, batch.residual_m[k], atol=1e-14, equal_nan=True)


def test_labels_and_branch_access(arm):
    T = arm.fk(np.zeros(7))
    result = arm.ik(T, 0.0)
    assert result.labels == BRANCH_LABELS and len(set(BRANCH_LABELS)) == 8
    np.testing.assert_allclose(result.branch("front/up/noflip"), np.zeros(7), atol=1e-12)
    with pytest.raises(InputError, match=r"unknown branch label 'sideways'"):
        result.branch("sideways")


def test_q2_must_be_a_joint2_angle(arm):
    T = arm.fk(np.zeros(7))
    with pytest.raises(
        InputError,
        match=r"q2 = 0\.1 rad is not one of the robot's joint-2 angles \[-0\.523599, 0, 0\.523599\]",
    ):
        arm.ik(T, 0.1)
    with pytest.raises(InputError, match=r"q2 must be a number"):
        arm.ik(T, "zero")


def test_unreachable_poses_say_why(arm):
    T = np.eye(4)
    T[:3, 3] = [30.0, 0.0, 5.0]
    with pytest.raises(
        UnreachableError, match=r"out of reach: wrist centre [0-9.]+ m beyond the stretched arm"
    ):
        arm.ik(T, 0.0)
    T[:3, 3] = [0.0, 0.0, 7.2 + 1.5]  # A at joint 3 (tool pointing up): inside the folded arm
    with pytest.raises(UnreachableError, match=r"inside the folded arm"):
        arm.ik(T, 0.0)
    batch = np.stack([arm.fk(np.zeros(7)), T])
    with pytest.raises(UnreachableError, match=r"^pose 1 "):
        arm.ik(batch, 0.0)
    result = arm.ik(batch, 0.0, on_unreachable="nan")
    assert result.valid[0].all() and not result.valid[1].any()
    assert (result.reason[1] == IKFailure.WRIST_TOO_CLOSE).all()
    assert result.reach_excess_m[1].min() > 0


def test_joint_limits_are_a_mask_not_a_silent_drop(arm):
    rng = np.random.default_rng(8)
    q = rng.uniform(-np.pi, np.pi, size=(2000, 7))
    q[:, 1] = 0.0
    T = arm.fk(q)
    result = arm.ik(T, 0.0)
    inside = np.all((result.q >= arm.q_lower - 1e-12) & (result.q <= arm.q_upper + 1e-12), axis=-1)
    np.testing.assert_array_equal(result.within_limits, inside & result.valid)
    assert result.valid.all() and not result.within_limits.all()  # kept, and marked
    limited = arm.ik(T, 0.0, enforce_limits=True, on_unreachable="nan")
    assert (limited.valid == result.within_limits).all()
    assert (limited.reason[~limited.valid] == IKFailure.OUTSIDE_LIMITS).all()


def test_every_solution_outside_limits_is_an_error(arm):
    rng = np.random.default_rng(21)
    q = rng.uniform(-np.pi, np.pi, size=(5000, 7))
    q[:, 1] = 0.0
    T = arm.fk(q)
    limited = arm.ik(T, 0.0, enforce_limits=True, on_unreachable="nan")
    none = np.flatnonzero(~limited.valid.any(axis=1))
    assert none.size > 0, "the seeded sample holds poses with every solution outside the limits"
    with pytest.raises(UnreachableError, match=r"every solution is outside the joint limits"):
        arm.ik(T[none[0]], 0.0, enforce_limits=True)
    with pytest.raises(
        UnreachableError, match=rf"^pose {none[0]} .*every solution is outside the joint limits"
    ):
        arm.ik(T, 0.0, enforce_limits=True)


@pytest.mark.parametrize(
    ("bad", "pattern"),
    [
        (np.eye(3), r"T_world_tool must have shape \(4, 4\) or \(N, 4, 4\)"),
        (np.full((4, 4), np.nan), r"T_world_tool must be finite"),
        (np.diag([2.0, 1.0, 1.0, 1.0]), r"rotation is not orthonormal"),
        (np.diag([-1.0, 1.0, 1.0, 1.0]), r"det = -1"),
    ],
)
def test_bad_pose_input(arm, bad, pattern):
    with pytest.raises(InputError, match=pattern):
        arm.ik(bad, 0.0)
    with pytest.raises(InputError, match=pattern.replace("T_world_tool", "T_world_tool")):
        arm.ik(np.stack([np.eye(4), bad]) if bad.shape == (4, 4) else bad[None], 0.0)
