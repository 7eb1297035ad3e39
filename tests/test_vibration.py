"""The vibration comparison: the LSPB profile, the metrics, a small comparison, table, plots, CLI."""

from __future__ import annotations

import numpy as np
import pytest

from longarm import InputError, paper_waypoints
from longarm.dynamics.vibration import (
    PROFILES,
    deviation_metrics,
    format_table,
    joint_reference,
    main,
    make_path,
    run_comparison,
    write_plots,
)
from longarm.geometry.rotations import quat_wxyz_to_matrix
from longarm.path.lspb import DEFAULT_BLEND_FRACTION, LSPBPath

#: Central differences (h = 1 ms) of the analytic derivatives, away from the acceleration jumps:
#: truncation h^2 |d3x/dt3| / 6 (measured up to 4e-9); the median ignores the samples at jumps.
FD_MEDIAN_TOL = 1e-7
#: At a jump the central difference is off by at most half the jump times h / h = the jump.
FD_JUMP_TOL = 1.0
#: Quaternions stay unit.
UNIT_TOL = 1e-12
#: Joint rates and accelerations by central differences of the IK against the Jacobian ones
#: (h = 1 ms, O(h^2) with joint jerks of a few rad/s^3).
JOINT_FD_TOL = 1e-4
#: Quartic residual vibration over the LSPB's on the small comparison (measured 0.15).
RESIDUAL_RATIO = 0.3
#: A small comparison: T = 3 s, 1.5 s of settling.
SMALL_T, SMALL_SETTLE = 3.0, 1.5


@pytest.fixture(scope="module")
def lspb() -> LSPBPath:
    return LSPBPath(paper_waypoints(), 12.0)


@pytest.fixture(scope="module")
def small_table(arm):
    return run_comparison(
        arm,
        profiles=("lspb", "quartic"),
        duration=SMALL_T,
        settle=SMALL_SETTLE,
        controller="ideal",
    )


def _fd(x: np.ndarray, t: np.ndarray) -> np.ndarray:
    return np.gradient(x, t, axis=0)[1:-1]


def test_lspb_rest_to_rest_through_the_ends(lspb):
    s = lspb.sample(1e-3)
    wps = paper_waypoints()
    np.testing.assert_allclose(s.position[0], wps[0].position, atol=1e-12)
    np.testing.assert_allclose(s.position[-1], wps[-1].position, atol=1e-12)
    np.testing.assert_allclose(s.quat_wxyz[0], wps[0].quat_wxyz, atol=1e-12)
    np.testing.assert_allclose(np.abs(s.quat_wxyz[-1] @ wps[-1].quat_wxyz), 1.0, atol=1e-12)
    for v in (s.velocity, s.angular_velocity):
        np.testing.assert_allclose(v[[0, -1]], 0.0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(s.quat_wxyz, axis=1), 1.0, atol=UNIT_TOL)
    assert lspb.blend == pytest.approx(DEFAULT_BLEND_FRACTION * 12.0)
    np.testing.assert_allclose(lspb.via_times[[0, -1]], [1.0, 11.0])


def test_lspb_derivatives_and_c1_continuity(lspb):
    s = lspb.sample(1e-3)
    t = s.t
    R = quat_wxyz_to_matrix(s.quat_wxyz)
    W = np.gradient(R, t, axis=0) @ np.swapaxes(R, 1, 2)
    w_fd = np.stack([W[:, 2, 1], W[:, 0, 2], W[:, 1, 0]], axis=1)[1:-1]
    pairs = [
        (_fd(s.position, t), s.velocity[1:-1]),
        (_fd(s.velocity, t), s.acceleration[1:-1]),
        (w_fd, s.angular_velocity[1:-1]),
        (_fd(s.angular_velocity, t), s.angular_acceleration[1:-1]),
    ]
    for fd, exact in pairs:
        err = np.abs(fd - exact).max(axis=1)
        assert np.median(err) < FD_MEDIAN_TOL
        assert err.max() < FD_JUMP_TOL
    # velocity continuous, acceleration piecewise constant with jumps at the blend ends (C1)
    assert np.abs(np.diff(s.velocity, axis=0)).max() < 1e-3
    jumps = np.flatnonzero(np.abs(np.diff(s.acceleration[:, 2])) > 1e-6)
    assert 4 <= jumps.size <= 8
    a_z = s.acceleration[:, 2]
    assert a_z[t < lspb.blend - 1e-9].std() < 1e-12  # constant over the first blend


def test_lspb_rejects_a_blend_longer_than_a_segment():
    with pytest.raises(InputError, match="blend"):
        LSPBPath(paper_waypoints(), 12.0, blend=4.0)
    with pytest.raises(InputError, match="duration"):
        LSPBPath(paper_waypoints(), -1.0)


def test_profiles_share_the_end_points_and_duration():
    for name in PROFILES:
        s = make_path(name, duration=6.0).sample(1e-2)
        assert s.t[-1] == pytest.approx(6.0)
        np.testing.assert_allclose(s.position[[0, -1]], [[4, 0, 4], [4, 0, 14]], atol=1e-9)
    with pytest.raises(InputError, match="profile"):
        make_path("septic")


class _ArmWithoutJointTrajectory:
    """The arm as an older model: IK only, no ``joint_trajectory``."""

    def __init__(self, arm) -> None:
        self.ik_path = arm.ik_path


def test_joint_reference_jacobian_and_finite_differences_agree(arm):
    samples = make_path("quartic").sample(1e-3)
    exact = joint_reference(arm, samples)
    fd = joint_reference(_ArmWithoutJointTrajectory(arm), samples)
    assert "Jacobian" in exact.method and "finite differences" in fd.method
    np.testing.assert_allclose(fd.q, exact.q, atol=1e-12)
    np.testing.assert_allclose(fd.dq, exact.dq, atol=JOINT_FD_TOL)
    np.testing.assert_allclose(fd.ddq, exact.ddq, atol=JOINT_FD_TOL)


def test_deviation_metrics_on_a_decaying_oscillation():
    """d(t) = 2 mm during a 1 s motion, then 4 mm exp(-t/tau) |sin(2 pi t)| after it."""
    t = np.arange(0, 6.0 + 1e-9, 1e-3)
    tau, stop = 1.0, 1.0
    after = t - stop
    d = np.where(t <= stop, 2e-3, 4e-3 * np.exp(-after / tau) * np.abs(np.sin(2 * np.pi * after)))
    m = deviation_metrics(t, d, stop, threshold=1e-3)
    assert m.peak_motion == pytest.approx(2e-3) and m.rms_motion == pytest.approx(2e-3)
    assert m.residual == pytest.approx(d[t > stop].max())
    # the envelope crosses 1 mm at tau ln 4 = 1.39 s; the last lobe above it ends before that
    last = after[(t > stop) & (d > 1e-3)].max()
    assert m.settling_time == pytest.approx(last + 1e-3, abs=1e-9)
    assert 0.9 < m.settling_time < np.log(4.0) * tau
    assert deviation_metrics(t, d, stop, threshold=1.0).settling_time == 0.0
    never = deviation_metrics(t, np.where(t > stop, 5e-3, 0.0), stop)
    assert never.settling_time == float("inf")
    with pytest.raises(InputError, match="t_stop"):
        deviation_metrics(t, d, 10.0)


def test_small_comparison_smoother_profile_rings_less(small_table):
    lspb, quartic = small_table.row("lspb"), small_table.row("quartic")
    assert lspb.continuity == "C1" and quartic.continuity == "C3"
    # the paper's claim, on a fast 3 s move with the drives imposing the motion: the quartic
    # leaves far less residual vibration than the C1 profile
    assert quartic.metrics.residual < RESIDUAL_RATIO * lspb.metrics.residual
    for r in (lspb, quartic):
        assert r.metrics.peak_motion >= r.metrics.rms_motion > 0
        assert r.peak_torque.shape == (7,) and np.all(np.isfinite(r.peak_torque))
        assert r.simulation.t[-1] == pytest.approx(SMALL_T + SMALL_SETTLE)
    assert [label for label, _ in small_table.modes] == ["start", "middle", "end"]
    with pytest.raises(InputError, match="no profile"):
        small_table.row("quintic")


def test_table_and_plots(small_table, tmp_path):
    text = format_table(small_table)
    for word in ("bending modes", "linear + parabolic blends", "quartic B-spline (paper)", "kN m"):
        assert word in text
    paths = write_plots(small_table, tmp_path / "plots")
    assert [p.name for p in paths] == ["vibration_deviation.png", "vibration_profiles.png"]
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(x.name for x in (tmp_path / "plots").iterdir()) == sorted(p.name for p in paths)


def test_main_prints_and_reports_errors(capsys, tmp_path):
    argv = ["--duration", "3", "--settle", "0.5", "--profiles", "quartic", "--no-plots"]
    assert main(argv) == 0
    assert "quartic B-spline (paper)" in capsys.readouterr().out
    assert main(["--duration", "-1", "--no-plots"]) == 2
    assert "error" in capsys.readouterr().err
