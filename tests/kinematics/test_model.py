"""LongArm: FK three ways, batch vs Pinocchio, Jacobian and its derivative vs finite differences."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from longarm import InputError, LongArm
from longarm.kinematics.validation import fk_three_way, jacobian_check, twist_fd

from ..conftest import FD_TOL, FK_TOL_M, FK_TOL_RAD, SAME_FORMULA_TOL

N_RANDOM = 300


def test_home_configuration(arm):
    T = arm.fk(np.zeros(7))
    np.testing.assert_allclose(arm.wrist_centre(np.zeros(7)), [5.3, 0.0, 11.7], atol=FK_TOL_M)
    np.testing.assert_allclose(T[:3, 3], [6.8, 0.0, 11.7], atol=FK_TOL_M)
    np.testing.assert_allclose(T[:3, 2], [1.0, 0.0, 0.0], atol=FK_TOL_RAD)


def test_three_way_forward_kinematics(arm):
    report = fk_three_way(arm, n=N_RANDOM, seed=7)
    assert report.pinocchio_vs_dh_m < FK_TOL_M and report.pinocchio_vs_dh_rad < FK_TOL_RAD
    assert report.yourdfpy_vs_dh_m < FK_TOL_M and report.yourdfpy_vs_dh_rad < FK_TOL_RAD
    assert report.batch_vs_pinocchio_m < FK_TOL_M and report.batch_vs_pinocchio_rad < FK_TOL_RAD
    assert report.home_error_m < FK_TOL_M


def test_three_way_check_detects_a_wrong_model(arm):
    """The check can fail: a URDF whose joint 6 offset differs from the DH table is caught."""
    wrong = LongArm(
        arm.robot_data,
        arm.urdf.replace(
            'name="joint7" type="revolute">\n    <origin xyz="0.0 0.0 0.0"',
            'name="joint7" type="revolute">\n    <origin xyz="0.0 0.0 1e-9"',
        ),
    )
    report = fk_three_way(wrong, n=5, seed=0)
    assert report.pinocchio_vs_dh_m > 1e-10


def test_batch_fk_matches_pinocchio_and_is_vectorised(arm, rng, monkeypatch):
    q = rng.uniform(-np.pi, np.pi, size=(200, 7))
    single = np.array([arm.fk(qk) for qk in q])
    # the batch must not loop over Pinocchio calls
    for name in ("framesForwardKinematics", "forwardKinematics", "updateFramePlacements"):
        monkeypatch.setattr(
            pin, name, lambda *a, **k: (_ for _ in ()).throw(AssertionError("loop"))
        )
    batch = arm.fk(q)
    assert batch.shape == (200, 4, 4)
    np.testing.assert_allclose(batch, single, atol=FK_TOL_M)
    assert arm.fk(np.zeros((0, 7))).shape == (0, 4, 4)


def test_jacobian_matches_finite_differences_and_pinocchio(arm):
    report = jacobian_check(arm, n=N_RANDOM, seed=3)
    assert report.jacobian_fd < FD_TOL
    assert report.jacobian_dot_fd < FD_TOL
    assert report.jacobian_vs_pinocchio < SAME_FORMULA_TOL
    assert report.jacobian_dot_vs_pinocchio < SAME_FORMULA_TOL


def test_jacobian_single_and_batch_agree(arm, rng):
    q = rng.uniform(-np.pi, np.pi, size=(20, 7))
    J = arm.jacobian(q)
    assert J.shape == (20, 6, 7)
    for k in range(20):
        np.testing.assert_allclose(arm.jacobian(q[k]), J[k], atol=SAME_FORMULA_TOL)
    np.testing.assert_allclose(twist_fd(arm, q), J, atol=FD_TOL)


def test_tcp_acceleration_is_j_ddq_plus_jdot_dq(arm, rng):
    """Second difference of the TCP position along q(t) = q0 + dq t + ddq t^2 / 2."""
    q0, dq, ddq = rng.uniform(-np.pi, np.pi, 7), rng.uniform(-1, 1, 7), rng.uniform(-1, 1, 7)
    h = 1e-4
    p = [arm.fk(q0 + dq * t + 0.5 * ddq * t * t)[:3, 3] for t in (-h, 0.0, h)]
    a_fd = (p[0] - 2 * p[1] + p[2]) / (h * h)
    a = arm.jacobian(q0) @ ddq + arm.jacobian_dot(q0, dq) @ dq
    np.testing.assert_allclose(a[:3], a_fd, atol=1e-5)


@pytest.mark.parametrize(
    ("bad", "pattern"),
    [
        (np.zeros(6), r"q must have shape \(7,\) or \(N, 7\) of numbers, got shape \(6,\)"),
        (np.zeros((2, 3)), r"q must have shape \(7,\) or \(N, 7\) of numbers, got shape \(2, 3\)"),
        (np.array([0, 0, np.nan, 0, 0, 0, 0.0]), r"q must be finite, got nan at index \(2,\)"),
        (np.array([[0, 0, 0, 0, 0, 0, np.inf]]), r"q must be finite, got inf at index \(0, 6\)"),
        ("seven", r"q must have shape"),
    ],
)
def test_bad_joint_input_is_a_clear_error(arm, bad, pattern):
    for call in (arm.fk, arm.jacobian, arm.wrist_centre):
        with pytest.raises(InputError, match=pattern):
            call(bad)


def test_jacobian_dot_checks_dq(arm):
    with pytest.raises(InputError, match=r"dq must have the same shape as q"):
        arm.jacobian_dot(np.zeros((3, 7)), np.zeros((2, 7)))
    with pytest.raises(InputError, match=r"dq must be finite"):
        arm.jacobian_dot(np.zeros(7), np.full(7, np.nan))
