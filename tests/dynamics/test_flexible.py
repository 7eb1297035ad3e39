"""Flexible arm: rigid limit, section stiffness, first bending frequencies against the exact
frequency equation of a continuous cantilever, modal damping along a path, energy conservation
of the integrator, equilibrium and tracking of the controller, the typed reference."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import brentq

from longarm import InputError
from longarm.dynamics.beams import E_STEEL, STRETCHED_Q, stiffness_factor
from longarm.dynamics.flexible import DEFAULT_DAMPING_RATIO, FlexibleArm
from longarm.dynamics.profiles import make_path
from longarm.dynamics.simulation import (
    Gains,
    JointReference,
    reference_track,
    simulate,
    simulate_free,
)
from longarm.robot.urdf import link_primitives

#: The flexible model with zero deflection against the rigid URDF model (rounding of sums of
#: inertias of order 1e5 kg m^2).
RIGID_MATCH_REL = 1e-12
#: Lumped first bending frequency of one link (gravity off, stretched arm) against the exact
#: frequency equation of an Euler-Bernoulli cantilever carrying the rest of the arm as a rigid tip
#: body (measured -2.9 % link 2, -3.1 % link 3, +2.0 % link 4; the tip-force spring 3EI/(4L)
#: misses links 2 and 3 by 11-12 %).
CANTILEVER_REL = 0.04
#: The frequency-equation solver against tabulated first roots (given to 6 digits).
TABLE_REL = 1e-5
#: Density of the steel of the box beams (long_arm.toml, comment on the link masses) [kg/m^3].
STEEL_DENSITY = 7850.0
#: Modal damping ratio of the lowest modes along the path, from the interpolated damping matrix,
#: against the stated ratio (interpolation over 10 ms).
DAMPING_TOL = 1e-3
#: The lowest modes checked for their damping ratio.
LOW_MODES = 4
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


def _smooth_move(
    q0: np.ndarray, dq: np.ndarray, duration: float, dt: float = 1e-3
) -> JointReference:
    """Rest-to-rest quintic joint move (N, 7): q0 + dq * s(t)."""
    t = np.arange(round(duration / dt) + 1) * dt
    u = t / duration
    s = 10 * u**3 - 15 * u**4 + 6 * u**5
    ds = (30 * u**2 - 60 * u**3 + 30 * u**4) / duration
    dds = (60 * u - 180 * u**2 + 120 * u**3) / duration**2
    return JointReference(t, q0 + np.outer(s, dq), np.outer(ds, dq), np.outer(dds, dq))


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


def test_section_from_the_data_file(flex):
    sec = flex.sections[0]
    assert (sec.link, sec.width, sec.height, sec.wall) == ("link2", 0.6, 0.6, 0.020)
    I_box = (0.6**4 - 0.56**4) / 12.0  # hollow square, 20 mm wall [m^4]
    assert sec.I_z == pytest.approx(I_box) and sec.I_y == pytest.approx(I_box)
    assert [e.name for e in flex.elastic] == [
        f"link{i}_bend_{ax}" for i in (2, 3, 4) for ax in ("z", "y")
    ]
    # the rest of the arm beyond link 2's tip: links 3-7 of the data file
    assert sec.tip.mass == pytest.approx(sum(b.mass for b in flex.arm.robot_data.links[2:]))


def test_hinge_matches_the_beam_tip_deflection_under_a_force_and_a_moment(rng):
    """``k = c(r) E I / L`` gives the hinged link the tip deflection of the Euler-Bernoulli
    cantilever, ``F L^3 / 3EI + M L^2 / 2EI``, for a tip force F and moment M = r F L."""
    EI, L = 2.1e9, 4.5
    for F, r in zip(rng.uniform(1e3, 1e5, 6), [0.0, 0.1, 0.5, 1.0, 3.0, 50.0], strict=True):
        M = r * F * L
        k = stiffness_factor(r) * EI / L
        hinge = (F * L / 2 + M) / k * (L / 2)
        assert hinge == pytest.approx(F * L**3 / (3 * EI) + M * L**2 / (2 * EI), rel=1e-12)


def _cantilever_det(bL, EI, m, L, tip_mass, e, J):
    """Frequency determinant of a clamped Euler-Bernoulli beam (EI [N m^2], m [kg/m], L [m])
    carrying at x = L a rigid body of mass ``tip_mass`` [kg], centre of mass ``e`` [m] beyond
    the tip along the beam, inertia ``J`` [kg m^2] about its centre of mass.

    ``W = A (cos - cosh) + B (sin - sinh)`` meets the clamp; the tip conditions are the body's
    equations of motion, with ``W1, W2, W3`` the derivatives of W at the tip and ``w`` the
    circular frequency: ``EI W3 + M w^2 (W + e W1) = 0`` and
    ``-EI W2 + M e w^2 (W + e W1) + J w^2 W1 = 0``.
    """
    b = bL / L
    w2 = EI * b**4 / m
    c, s, ch, sh = np.cos(bL), np.sin(bL), np.cosh(bL), np.sinh(bL)
    W = np.array([c - ch, s - sh])
    W1 = b * np.array([-s - sh, c - ch])
    W2 = b**2 * np.array([-c - ch, -s - sh])
    W3 = b**3 * np.array([s - sh, -c - ch])
    body = tip_mass * w2 * (W + e * W1)
    return np.linalg.det(np.array([EI * W3 + body, -EI * W2 + e * body + J * w2 * W1]))


def _cantilever_bL(EI, m, L, tip_mass=0.0, e=0.0, J=0.0):
    """The first root beta L of :func:`_cantilever_det`."""
    grid = np.linspace(0.05, 2.0, 400)
    d = [_cantilever_det(x, EI, m, L, tip_mass, e, J) for x in grid]
    i = next(i for i in range(len(grid) - 1) if np.sign(d[i]) != np.sign(d[i + 1]))
    args = (EI, m, L, tip_mass, e, J)
    return brentq(_cantilever_det, grid[i], grid[i + 1], args=args, xtol=1e-14)


def test_the_cantilever_reference_is_right(flex):
    """The solver against the tables: beta_1 L = 1.87510 without a tip mass, 1.24792 with a tip
    mass equal to the beam's (Blevins, Formulas for natural frequency and mode shape, table
    8-8); and the closed form ``1.875^2 sqrt(EI / (m L^4))`` of link 4's bare steel box."""
    assert _cantilever_bL(1.0, 1.0, 1.0) == pytest.approx(1.87510, rel=TABLE_REL)
    assert _cantilever_bL(1.0, 1.0, 1.0, tip_mass=1.0) == pytest.approx(1.24792, rel=TABLE_REL)
    sec = flex.sections[2]
    area = sec.width * sec.height - (sec.width - 2 * sec.wall) * (sec.height - 2 * sec.wall)
    EI, m = E_STEEL * sec.I_z, STEEL_DENSITY * area
    f_closed = 1.875104**2 * np.sqrt(EI / (m * sec.length**4)) / (2 * np.pi)
    f_solver = _cantilever_bL(EI, m, sec.length) ** 2 * np.sqrt(EI / m) / sec.length**2
    assert f_solver / (2 * np.pi) == pytest.approx(f_closed, rel=TABLE_REL)


@pytest.mark.parametrize("axis", ["z", "y"])
@pytest.mark.parametrize("k", [2, 3, 4])
def test_first_bending_frequency_matches_a_continuous_cantilever(arm, k, axis):
    """One link flexible, gravity off, the arm stretched (the rest of it in line): the lumped
    first mode against the exact Euler-Bernoulli cantilever with the link's distributed mass
    (the data file's mass share of its box) and the rest of the arm as a rigid tip body (mass,
    centre of mass and inertia from the rigid Pinocchio model, not from the flexible one)."""
    link = f"link{k}"
    f = FlexibleArm(arm, links=(link,), out_of_plane=axis == "y", damping_ratio=0.0)
    f.model.gravity = pin.Motion.Zero()
    modes = f.modes(STRETCHED_Q)
    lumped = modes.frequencies_hz[modes.labels.index(f"{link}_bend_{axis}")]
    sec = f.sections[0]
    prims = link_primitives(arm.robot_data, k - 1)
    box = next(p for p in prims if p.kind == "box")
    m = arm.robot_data.links[k - 1].mass * box.volume / sum(p.volume for p in prims) / box.size[0]
    rd = arm.model.createData()
    pin.crba(arm.model, rd, STRETCHED_Q)
    pin.forwardKinematics(arm.model, rd, STRETCHED_Q)
    Y = rd.Ycrb[k + 1]  # joints k+1.. of the rigid arm, in joint k+1's frame (link k's tip)
    R = rd.oMi[k].rotation.T @ rd.oMi[k + 1].rotation
    J = (R @ Y.inertia @ R.T)[(2, 2) if axis == "z" else (1, 1)]
    EI, L = E_STEEL * sec.second_moment(axis), sec.length
    bL = _cantilever_bL(EI, m, L, Y.mass, (R @ Y.lever)[0], J)
    exact = bL**2 * np.sqrt(EI / m) / L**2 / (2 * np.pi)
    assert lumped == pytest.approx(exact, rel=CANTILEVER_REL)
    if k in (2, 3):  # mostly a tip moment: the tip-force spring 3EI/(4L) would miss
        tip_force_only = lumped * np.sqrt(0.75 / sec.stiffness_factor(axis))
        assert abs(tip_force_only / exact - 1) > CANTILEVER_REL


def test_modes_are_realistic_and_mass_normalised(flex):
    m0 = flex.modes(np.zeros(7))
    assert 0.5 < m0.frequencies_hz[0] < 5.0  # a 15 m steel arm: lowest modes of a few Hz
    assert np.all(np.diff(m0.frequencies_hz) >= 0)
    shapes = m0.shapes
    M = flex.mass_matrix(m0.q)[np.ix_(flex.elastic_index, flex.elastic_index)]
    np.testing.assert_allclose(shapes.T @ M @ shapes, np.eye(flex.n_elastic), atol=1e-9)


def test_modal_damping_is_the_stated_ratio_along_the_path(arm, flex):
    """The damping the simulation applies (interpolated between its 10 ms solves, checked
    half-way between two of them) damps the lowest modes at the stated ratio at configurations
    along the paper's path; a matrix built once at q = 0 would not."""
    jt = arm.joint_trajectory(make_path("quartic").sample(1e-3), 0.0)
    track = reference_track(flex, jt.t, jt.q)
    half = (track.solved[:-1] + track.solved[1:]) // 2
    at_zero = flex.damping_matrix(np.zeros(7))
    worst_at_zero = 0.0
    for i in half[:: max(1, half.size // 12)]:
        q = flex.configuration(jt.q[i], flex.static_deflection(jt.q[i]))
        zeta = flex.damping_ratios(q, track.damping[i])[:LOW_MODES]
        np.testing.assert_allclose(zeta, DEFAULT_DAMPING_RATIO, atol=DAMPING_TOL)
        off = flex.damping_ratios(q, at_zero)[:LOW_MODES] - DEFAULT_DAMPING_RATIO
        worst_at_zero = max(worst_at_zero, float(np.abs(off).max()))
    assert worst_at_zero > 5 * DAMPING_TOL  # built at q = 0: 1.6-3.3 % here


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
    with pytest.raises(InputError, match="JointTrajectory"):
        simulate(flex, object())
    with pytest.raises(InputError, match="settle"):
        simulate(flex, move, settle=-1.0)


def test_joint_reference_names_the_bad_field_and_value():
    good = _smooth_move(Q_START, MOVE, 0.1)
    t, q = good.t, good.q
    with pytest.raises(InputError, match=r"t must be increasing, got t\[3\]") as info:
        JointReference(np.r_[t[:4], t[3], t[5:]], q, good.dq, good.ddq)
    assert info.value.field == "t"
    with pytest.raises(InputError, match=r"q must have shape \(101, 7\).*got \(101, 6\)"):
        JointReference(t, q[:, :6], good.dq, good.ddq)
    bad = good.ddq.copy()
    bad[7, 2] = np.nan
    with pytest.raises(
        InputError, match="ddq must be finite, got nan at sample 7, joint 3"
    ) as info:
        JointReference(t, q, good.dq, bad)
    assert info.value.field == "ddq"
    with pytest.raises(InputError, match="N >= 2"):
        JointReference(t[:1], q[:1], good.dq[:1], good.ddq[:1])
