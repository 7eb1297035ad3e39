"""The URDF generated from the data: up to date, exact axes, geometry, inertias that run dynamics."""

from __future__ import annotations

import io
import math

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

from longarm import load_robot_data, urdf_text, write_urdf
from longarm.kinematics.dh import dh_chain
from longarm.robot.urdf import Primitive, default_urdf_file, link_primitives, mass_properties

from ..conftest import FK_TOL_M, FK_TOL_RAD

GRAVITY = 9.81  # [m/s^2], Pinocchio's default |g|


def test_committed_urdf_is_what_the_generator_makes_now():
    committed = default_urdf_file().read_text(encoding="utf-8")
    assert committed == urdf_text(load_robot_data()), "run `longarm urdf` and commit the result"


def test_urdf_axes_are_the_dh_z_axes(arm, rng):
    q = rng.uniform(-np.pi, np.pi, size=(50, 7))
    dh = dh_chain(arm.robot_data, q)
    for k in range(q.shape[0]):
        pin.forwardKinematics(arm.model, arm.data, q[k])
        for i in range(7):
            M = arm.data.oMi[i + 1]
            # joint i+1 turns about DH z_i, through the origin of DH frame i
            np.testing.assert_allclose(M.rotation[:, 2], dh[k, i, :3, 2], atol=FK_TOL_RAD)
            np.testing.assert_allclose(M.translation, dh[k, i, :3, 3], atol=FK_TOL_M)


def test_joint_names_limits_and_frames(arm):
    model, data = arm.model, arm.robot_data
    assert list(model.names)[1:] == [f"joint{i}" for i in range(1, 8)]
    np.testing.assert_array_equal(model.lowerPositionLimit, data.q_lower)
    np.testing.assert_array_equal(model.upperPositionLimit, data.q_upper)
    np.testing.assert_array_equal(model.velocityLimit, data.velocity_limits)
    np.testing.assert_array_equal(model.effortLimit, [j.effort for j in data.joints])
    assert model.existFrame("tool") and model.existFrame("wrist_centre")


def test_every_link_has_visual_and_collision_geometry():
    robot = yourdfpy.URDF.load(io.StringIO(urdf_text(load_robot_data())), load_meshes=False)
    assert robot.validate()
    for i in range(1, 8):
        link = robot.link_map[f"link{i}"]
        assert link.visuals and link.collisions, f"link{i}"
        assert link.inertial is not None and link.inertial.mass > 0
    # the long links are drawn at their DH lengths
    box2 = robot.link_map["link2"].visuals[0].geometry.box
    assert box2.size[0] == pytest.approx(5.0)


def test_inertias_are_physical_and_match_the_masses(arm):
    data = arm.robot_data
    for i, body in enumerate(data.links):
        inertia = arm.model.inertias[i + 1]
        assert inertia.mass == pytest.approx(body.mass, rel=1e-14)
        I = inertia.inertia  # noqa: E741
        eig = np.linalg.eigvalsh(I)
        assert eig.min() > 0, body.name
        a, b, c = sorted(eig)
        assert a + b >= c * (1 - 1e-12), f"{body.name}: triangle inequality"
        com, I_ref = mass_properties(link_primitives(data, i), body.mass)
        np.testing.assert_allclose(inertia.lever, com, atol=1e-12)
        np.testing.assert_allclose(I, I_ref, rtol=1e-12, atol=1e-9)


def test_mass_properties_textbook_values():
    box = Primitive("box", (2.0, 0.4, 0.2), (1.0, 0.0, 0.0), (0.0, 0.0, 0.0), "beam")
    com, I = mass_properties([box], 12.0)  # noqa: E741
    np.testing.assert_allclose(com, [1.0, 0.0, 0.0])
    np.testing.assert_allclose(np.diag(I), [0.2, 4.04, 4.16])
    # two equal spheres 2 m apart: parallel axis adds m d^2 about the common centre
    s = [Primitive("sphere", (0.1,), (x, 0.0, 0.0), (0.0, 0.0, 0.0), "wrist") for x in (-1.0, 1.0)]
    _, I2 = mass_properties(s, 2.0)
    each = 0.4 * 1.0 * 0.01
    np.testing.assert_allclose(np.diag(I2), [2 * each, 2 * each + 2.0, 2 * each + 2.0])
    # a cylinder laid along x (pitch pi/2) has its axial inertia about x
    cyl = Primitive("cylinder", (0.1, 1.0), (0.0, 0.0, 0.0), (0.0, math.pi / 2, 0.0), "beam")
    _, I3 = mass_properties([cyl], 1.0)
    np.testing.assert_allclose(np.diag(I3), [0.005, (0.03 + 1) / 12, (0.03 + 1) / 12], atol=1e-15)


def test_gravity_torque_at_home_matches_hand_computation(arm):
    """Holding torque of joint 2 at q = 0 is -g * sum(m_k x_com_k) over the links it carries."""
    q = np.zeros(7)
    tau = pin.rnea(arm.model, arm.data, q, np.zeros(7), np.zeros(7))
    data = arm.robot_data
    frames = arm.joint_frames(q)
    moment = 0.0
    for k in range(1, 7):  # link2 .. link7
        com, _ = mass_properties(link_primitives(data, k), data.links[k].mass)
        x_world = (frames[k] @ np.append(com, 1.0))[0]
        moment += data.links[k].mass * x_world
    np.testing.assert_allclose(frames[1][:3, 2], [0.0, 1.0, 0.0], atol=1e-15)  # joint 2 axis = +y
    assert tau[1] == pytest.approx(-GRAVITY * moment, rel=1e-9)
    assert abs(tau[1]) < arm.robot_data.joints[1].effort  # the arm can hold itself up
    # dynamics run: mass matrix symmetric positive definite
    M = pin.crba(arm.model, arm.data, q)
    M = np.triu(M) + np.triu(M, 1).T
    assert np.linalg.eigvalsh(M).min() > 0


def test_write_urdf_is_atomic_and_complete(tmp_path):
    out = write_urdf(load_robot_data(), tmp_path / "arm.urdf")
    assert out.read_text() == urdf_text(load_robot_data())
    assert [p.name for p in tmp_path.iterdir()] == ["arm.urdf"]  # no temporary file left
