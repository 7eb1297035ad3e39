"""Flexible arm: rigid limit, section stiffness, modes vs a cantilever estimate, energy
conservation of the integrator, equilibrium and tracking of the controller."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pinocchio as pin
import pytest

from longarm import InputError
from longarm.dynamics.flexible import BEAM_STIFFNESS_FACTOR, E_STEEL, FlexibleArm
from longarm.dynamics.simulation import Gains, simulate, simulate_free

#: The flexible model with zero deflection against the rigid URDF model (rounding of sums of
#: inertias of order 1e5 kg m^2).
RIGID_MATCH_REL = 1e-12
#: Lumped first bending frequency against the Rayleigh estimate of an Euler-Bernoulli cantilever
#: with the wrist and tool as a tip body (the two agree to 1-3 %).
CANTILEVER_REL = 0.05
#: Energy drift of the undamped, uncontrolled arm over 1 s, relative to its peak kinetic energy,
#: with RK4 at 1 ms (measured 0.7-1.1e-5 for several seeds; halving dt divides it by 32).
ENERGY_REL = 2e-5
#: Halving the step must shrink the energy drift by at least this factor (RK4: about 16-32).
ENERGY_ORDER_FACTOR = 8.0
#: [m] TCP deviation of a controller holding an equilibrium, and of the rigid model tracking its
#: own exact feedforward (torque held over 1 ms steps: O(dt^2), measured 2e-6 m on a 2 s move).
HOLD_TOL_M = 1e-9
RIGID_TRACK_TOL_M = 1e-5
#: A 100x stiffer arm must deviate at least this many times less (ideal: 100).
STIFF_RATIO = 30.0
#: Dynamic deviation with 2 RK4 substeps against 1, relative to its peak.
SUBSTEP_REL = 1e-3


@pytest.fixture(scope="module")
def flex(arm) -> FlexibleArm:
    return FlexibleArm(arm)


def _smooth_move(q0: np.ndarray, dq: np.ndarray, duration: float, dt: float = 1e-3):
    """Rest-to-rest quintic joint move (N, 7): q0 + dq * s(t)."""
    t = np.arange(round(duration / dt) + 1) * dt
    u = t / duration
    s = 10 * u**3 - 15 * u**4 + 6 * u**5
    ds = (30 * u**2 - 60 * u**3 + 30 * u**4) / duration
    dds = (60 * u - 180 * u**2 + 120 * u**3) / duration**2
    return SimpleNamespace(
        t=t, q=q0 + np.outer(s, dq), dq=np.outer(ds, dq), ddq=np.outer(dds, dq)
    )  # fmt: skip


Q_START = np.array([0.0, 0.0, 0.688, 0.665, 0.217, 0.0, 1.571])
MOVE = np.array([0.3, 0.0, -0.6, -0.8, 0.5, 0.6, 0.5])


def test_zero_deflection_is_the_rigid_model(arm, flex, rng):
    rdata = arm.model.createData()
    a = flex.actuated_index
    for qa in rng.uniform(-1.5, 1.5, (5, 7)):
        q = flex.configuration(qa)
        M_rigid = pin.crba(arm.model, rdata, qa)
        M_rigid = np.triu(M_rigid) + np.triu(M_rigid, 1).T
        M_flex = flex.mass_matrix(q)[np.ix_(a, a)]
        scale = np.abs(M_rigid).max()
        assert np.abs(M_flex - M_rigid).max() < RIGID_MATCH_REL * scale
        g_rigid = pin.computeGeneralizedGravity(arm.model, rdata, qa)
        g_flex = pin.computeGeneralizedGravity(flex.model, flex.data, q)[a]
        assert np.abs(g_flex - g_rigid).max() < RIGID_MATCH_REL * np.abs(g_rigid).max()
        np.testing.assert_allclose(flex.tool_pose(q), arm.fk(qa), atol=1e-12)
    total = sum(flex.model.inertias[k].mass for k in range(1, flex.model.njoints))
    assert total == pytest.approx(sum(b.mass for b in arm.robot_data.links), rel=1e-14)


def test_section_stiffness_from_the_data_file(flex):
    sec = flex.sections[0]
    assert (sec.link, sec.width, sec.height, sec.wall) == ("link2", 0.6, 0.6, 0.020)
    I_box = (0.6**4 - 0.56**4) / 12.0  # hollow square, 20 mm wall [m^4]
    assert sec.I_z == pytest.approx(I_box) and sec.I_y == pytest.approx(I_box)
    k = flex.elastic[0].stiffness
    assert k == pytest.approx(BEAM_STIFFNESS_FACTOR * E_STEEL * I_box / 5.0)
    assert [e.name for e in flex.elastic] == [
        f"link{i}_bend_{ax}" for i in (2, 3, 4) for ax in ("z", "y")
    ]


def test_first_mode_matches_a_cantilever_with_tip_body(arm):
    """Only link 4 flexible, in plane, q = 0 (link 4 horizontal, tool along it): the lumped
    mode against Rayleigh's quotient for the static shape of a cantilever under an end force,
    carrying the wrist and tool (mass M, centre of mass e beyond the tip, inertia J_c)."""
    f = FlexibleArm(arm, links=("link4",), out_of_plane=False, damping_ratio=0.0)
    q = np.zeros(7)
    f1 = f.modes(q).frequencies_hz[0]
    sec = f.sections[0]
    L, EI = sec.length, E_STEEL * sec.I_z
    rd = arm.model.createData()
    pin.crba(arm.model, rd, q)
    pin.forwardKinematics(arm.model, rd, q)
    tip = rd.Ycrb[5]  # joints 5-7 and their links, in joint 5's frame (origin at the tip)
    R = rd.oMi[4].rotation.T @ rd.oMi[5].rotation
    e = (R @ tip.lever)[0]
    J_c = (R @ tip.inertia @ R.T)[2, 2]
    r = 1.5 / L  # tip slope / tip deflection of the static shape
    m_eff = 33.0 / 140.0 * sec.beam_mass + tip.mass * (1 + r * e) ** 2 + J_c * r**2
    f_rayleigh = np.sqrt(3 * EI / L**3 / m_eff) / (2 * np.pi)
    assert f1 == pytest.approx(f_rayleigh, rel=CANTILEVER_REL)


def test_modes_are_realistic_and_damped_as_asked(flex):
    m0 = flex.modes(np.zeros(7))  # the damping reference configuration
    np.testing.assert_allclose(m0.damping_ratios, 0.02, atol=1e-9)
    assert 0.5 < m0.frequencies_hz[0] < 5.0  # a 15 m steel arm: lowest modes of a few Hz
    assert np.all(np.diff(m0.frequencies_hz) >= 0)
    shapes = m0.shapes
    M = flex.mass_matrix(m0.q)[np.ix_(flex.elastic_index, flex.elastic_index)]
    np.testing.assert_allclose(shapes.T @ M @ shapes, np.eye(flex.n_elastic), atol=1e-9)


def test_static_deflection_is_an_equilibrium(flex):
    qe = flex.static_deflection(Q_START)
    q = flex.configuration(Q_START, qe)
    g = pin.computeGeneralizedGravity(flex.model, flex.data, q)[flex.elastic_index]
    np.testing.assert_allclose(flex.stiffness * qe + g, 0.0, atol=1e-6)  # [N m] of ~1e5


def test_energy_is_conserved_without_control_and_damping(arm, rng):
    f = FlexibleArm(arm, damping_ratio=0.0)
    q0 = f.configuration(Q_START, f.static_deflection(Q_START))
    v0 = np.zeros(f.nq)
    v0[f.actuated_index] = rng.uniform(-0.3, 0.3, 7)
    v0[f.elastic_index] = rng.uniform(-0.01, 0.01, f.n_elastic)
    drift = []
    for dt in (1e-3, 5e-4):
        _, Q, V = simulate_free(f, q0, v0, 1.0, dt=dt)
        E = np.array([f.energy(q, v).total for q, v in zip(Q, V, strict=True)])
        kin = max(f.energy(q, v).kinetic for q, v in zip(Q, V, strict=True))
        drift.append(np.abs(E - E[0]).max() / kin)
    assert drift[0] < ENERGY_REL
    assert drift[0] / drift[1] > ENERGY_ORDER_FACTOR


def test_controller_holds_the_static_equilibrium(flex):
    hold = _smooth_move(Q_START, np.zeros(7), 1.0)
    sim = simulate(flex, hold, settle=0.0)
    assert sim.deviation.max() < HOLD_TOL_M


def test_rigid_arm_tracks_its_feedforward_exactly(arm):
    rigid = FlexibleArm(arm, links=())
    assert rigid.nq == 7
    sim = simulate(rigid, _smooth_move(Q_START, MOVE, 2.0), settle=0.5)
    assert sim.deviation_from_rigid.max() < RIGID_TRACK_TOL_M


def test_stiffer_arm_deviates_less(arm, flex):
    move = _smooth_move(Q_START, MOVE, 1.5)
    soft = simulate(flex, move, settle=0.5).deviation.max()
    stiff_arm = FlexibleArm(arm, stiffness_scale=100.0)
    stiff = simulate(stiff_arm, move, settle=0.5, substeps=4).deviation.max()
    assert soft / stiff > STIFF_RATIO


def test_integration_converged_and_ideal_controller_imposes_the_reference(flex):
    move = _smooth_move(Q_START, MOVE, 1.5)
    one = simulate(flex, move, settle=0.5)
    two = simulate(flex, move, settle=0.5, substeps=2)
    assert np.abs(one.deviation - two.deviation).max() < SUBSTEP_REL * one.deviation.max()
    ideal = simulate(flex, move, settle=0.3, controller="ideal")
    np.testing.assert_allclose(ideal.q[:, flex.actuated_index], ideal.q_ref, atol=1e-12)
    assert np.all(np.isfinite(ideal.tau))


def test_bad_inputs_raise(arm, flex):
    with pytest.raises(InputError, match="links"):
        FlexibleArm(arm, links=("link1",))
    with pytest.raises(InputError, match="damping_ratio"):
        FlexibleArm(arm, damping_ratio=1.5)
    move = _smooth_move(Q_START, MOVE, 0.2)
    with pytest.raises(InputError, match="dt"):
        simulate(flex, move, dt=2e-3)
    with pytest.raises(InputError, match="controller"):
        simulate(flex, move, controller="magic")
    with pytest.raises(InputError, match="bandwidth_hz"):
        Gains(bandwidth_hz=0.0)
    with pytest.raises(InputError, match="trajectory"):
        simulate(flex, object())
