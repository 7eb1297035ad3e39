"""Does a smoother tool path keep the long arm from oscillating? The comparison of issue 7.

The same waypoints (the paper's three targets by default) and the same duration, timed by
profiles of increasing smoothness (:data:`PROFILES`): linear segments with parabolic blends (C1),
cubic (C2), quartic (C3, the paper's) and quintic (C4) B-splines, and the quartic through the
targets. Each is turned into a joint trajectory (analytic IK, joint 2 locked), followed by the
flexible arm of :mod:`longarm.dynamics.flexible` under the controller of :mod:`longarm.dynamics.simulation`, and
held for a settling window after the stop.

Metrics (:class:`VibrationMetrics`) are on the **dynamic TCP deviation**: the distance between
the simulated TCP and the TCP of the arm at static equilibrium on the reference (the rigid path
plus the static gravity sag, which a deflection-compensating controller would remove and which is
the same for every timing of a path). The static sag itself is reported once.

``longarm vibration`` (:func:`main`) prints :func:`format_table` and writes :func:`write_plots`.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from longarm.dynamics.flexible import DEFAULT_DAMPING_RATIO, FlexibleArm, Modes
from longarm.dynamics.simulation import (
    CONTROLLERS,
    DEFAULT_BANDWIDTH_HZ,
    Gains,
    Simulation,
    simulate,
)
from longarm.errors import InputError, LongArmError, SingularityError
from longarm.path.lspb import LSPBPath
from longarm.path.tool_path import BSplinePath, PathSamples, paper_waypoints
from longarm.planning.arm import LongArm

__all__ = [
    "DEFAULT_SETTLE",
    "PROFILES",
    "SETTLING_THRESHOLD",
    "JointReference",
    "ProfileResult",
    "VibrationMetrics",
    "VibrationTable",
    "deviation_metrics",
    "format_table",
    "joint_reference",
    "main",
    "make_path",
    "run_comparison",
    "write_plots",
]

#: Profile name -> (label, continuity of the motion from rest to rest).
PROFILES: dict[str, tuple[str, str]] = {
    "lspb": ("linear + parabolic blends", "C1"),
    "cubic": ("cubic B-spline", "C2"),
    "quartic": ("quartic B-spline (paper)", "C3"),
    "quintic": ("quintic B-spline", "C4"),
    "through": ("quartic through targets", "C3"),
}
#: [m] the deviation a settled arm stays below.
SETTLING_THRESHOLD = 1e-3
#: [s] simulated after the stop (about 2.5 time constants 1 / (zeta omega) of the first mode).
DEFAULT_SETTLE = 8.0


@dataclass(frozen=True, eq=False)
class JointReference:
    """A joint trajectory to follow.

    Attributes:
        t: (N,) [s]; q: (N, 7) [rad]; dq: (N, 7) [rad/s]; ddq: (N, 7) [rad/s^2].
        method: how dq and ddq were obtained.
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    method: str


@dataclass(frozen=True)
class VibrationMetrics:
    """Vibration metrics of one run; deviations are the dynamic TCP deviation.

    Attributes:
        peak_motion, rms_motion: during the motion, ``t <= t_stop`` [m].
        residual: the residual vibration amplitude, the peak deviation after the stop [m].
        rms_after: RMS deviation over the settling window after the stop [m].
        settling_time: time after the stop until the deviation stays below ``threshold`` [s]
            (0 if it already is at the stop; ``inf`` if not within the window).
        threshold: [m].
    """

    peak_motion: float
    rms_motion: float
    residual: float
    rms_after: float
    settling_time: float
    threshold: float


@dataclass(frozen=True, eq=False)
class ProfileResult:
    """One profile of the comparison.

    Attributes:
        name, label, continuity: the profile (:data:`PROFILES`).
        metrics: :class:`VibrationMetrics`.
        peak_torque: (7,) peak |tau| per actuated joint [N m].
        peak_acceleration: peak planned TCP acceleration [m/s^2]; ``peak_speed`` [m/s].
        peak_wrist_rate: peak |dq| of joints 5-7 [rad/s] (the path passes near the wrist
            singularity).
        static_sag: peak TCP gravity sag of the flexible arm on the path [m].
        simulation: the full run (:class:`~longarm.dynamics.simulation.Simulation`).
        tcp_acceleration: (N,) planned |a_tcp| [m/s^2] at the reference times.
    """

    name: str
    label: str
    continuity: str
    metrics: VibrationMetrics
    peak_torque: np.ndarray
    peak_acceleration: float
    peak_speed: float
    peak_wrist_rate: float
    static_sag: float
    simulation: Simulation
    tcp_acceleration: np.ndarray


@dataclass(frozen=True, eq=False)
class VibrationTable:
    """The comparison: one row per profile and the settings it ran with.

    Attributes:
        rows: the :class:`ProfileResult` s.
        modes: ``(label, Modes)`` of the flexible arm at the path's start, middle and end.
        duration: [s]; orientation: path orientation mode; controller: ``"pd"``/``"ideal"``.
        bandwidth_hz: PD bandwidth [Hz]; damping_ratio: modal damping [-]; settle: [s].
        joint_method: how the joint velocities and accelerations were obtained.
        runtime: wall-clock time of the whole comparison [s].
        effort_limits: (7,) the data file's joint effort limits [N m].
    """

    rows: tuple[ProfileResult, ...]
    modes: tuple[tuple[str, Modes], ...]
    duration: float
    orientation: str
    controller: str
    bandwidth_hz: float
    damping_ratio: float
    settle: float
    joint_method: str
    runtime: float
    effort_limits: np.ndarray

    def row(self, name: str) -> ProfileResult:
        """The row of profile ``name``."""
        for r in self.rows:
            if r.name == name:
                return r
        raise InputError(f"no profile {name!r} in the table", value=name, field="name")


# ---------------------------------------------------------------------------------------------
# Profiles and joint trajectories
# ---------------------------------------------------------------------------------------------


def make_path(
    name: str,
    waypoints: Sequence[Any] | None = None,
    duration: float = 12.0,
    orientation: str = "so3",
    blend: float | None = None,
) -> BSplinePath | LSPBPath:
    """The tool path of profile ``name`` (:data:`PROFILES`), same waypoints and duration [s].

    ``orientation`` applies to the B-splines (``"so3"`` or the paper's ``"axis-angle"``); the
    LSPB turns about constant axes between the waypoints; ``blend`` [s] is its blend time
    (default a sixth of the duration).
    """
    wps = paper_waypoints() if waypoints is None else list(waypoints)
    if name == "lspb":
        return LSPBPath(wps, duration, blend)
    degrees = {"cubic": 3, "quartic": 4, "quintic": 5, "through": 4}
    if name not in degrees:
        raise InputError(
            f"profile must be one of {', '.join(PROFILES)}, got {name!r}", value=name, field="name"
        )
    return BSplinePath(
        wps, duration, through=name == "through", orientation=orientation, degree=degrees[name]
    )


def _poses(samples: PathSamples) -> np.ndarray:
    T = np.zeros((len(samples), 4, 4))
    T[:, :3, :3] = samples.R_world_tool
    T[:, :3, 3] = samples.position
    T[:, 3, 3] = 1.0
    return T


def joint_reference(arm: LongArm, samples: PathSamples, q2: float = 0.0) -> JointReference:
    """The joint trajectory of a sampled tool path, joint 2 locked at ``q2`` [rad].

    Uses ``arm.joint_trajectory`` (Jacobian-based rates) when the model has it and the path
    allows it; otherwise (or if the Jacobian is singular on the path, as at the paper's first
    target) q from :meth:`LongArm.ik_path` and second-order central differences for dq, ddq.
    """
    if hasattr(arm, "joint_trajectory"):
        try:
            jt = arm.joint_trajectory(samples, q2)
            return JointReference(
                np.asarray(jt.t), np.asarray(jt.q), np.asarray(jt.dq), np.asarray(jt.ddq),
                "Jacobian (LongArm.joint_trajectory)",
            )  # fmt: skip
        except SingularityError as exc:
            why = f"finite differences (joint_trajectory: {exc})"
    else:
        why = "finite differences of the IK"
    q = arm.ik_path(_poses(samples), q2)
    t = samples.t
    dq = np.gradient(q, t, axis=0, edge_order=2)
    ddq = np.gradient(dq, t, axis=0, edge_order=2)
    return JointReference(t, q, dq, ddq, why)


# ---------------------------------------------------------------------------------------------
# Metrics
# ---------------------------------------------------------------------------------------------


def deviation_metrics(
    t: np.ndarray, deviation: np.ndarray, t_stop: float, threshold: float = SETTLING_THRESHOLD
) -> VibrationMetrics:
    """Peak and RMS of ``deviation`` (N,) [m] at times ``t`` (N,) [s] before and after
    ``t_stop`` [s], and the settling time to ``threshold`` [m] (see :class:`VibrationMetrics`)."""
    t = np.asarray(t, dtype=float)
    d = np.asarray(deviation, dtype=float)
    if t.shape != d.shape or t.ndim != 1:
        raise InputError("t and deviation must be (N,) arrays", value=d.shape, field="deviation")
    during, after = t <= t_stop, t > t_stop
    if not during.any() or not after.any():
        raise InputError(
            f"t_stop = {t_stop:g} s must lie inside the samples", value=t_stop, field="t_stop"
        )
    above = np.flatnonzero(after & (d > threshold))
    if above.size == 0:
        settling = 0.0
    elif above[-1] == t.size - 1:
        settling = float("inf")
    else:
        settling = float(t[above[-1] + 1] - t_stop)
    return VibrationMetrics(
        peak_motion=float(d[during].max()),
        rms_motion=float(np.sqrt(np.mean(d[during] ** 2))),
        residual=float(d[after].max()),
        rms_after=float(np.sqrt(np.mean(d[after] ** 2))),
        settling_time=settling,
        threshold=float(threshold),
    )


# ---------------------------------------------------------------------------------------------
# The comparison
# ---------------------------------------------------------------------------------------------


def run_comparison(
    arm: LongArm | None = None,
    *,
    profiles: Sequence[str] = tuple(PROFILES),
    waypoints: Sequence[Any] | None = None,
    duration: float = 12.0,
    orientation: str = "so3",
    q2: float = 0.0,
    controller: str = "pd",
    bandwidth_hz: float = DEFAULT_BANDWIDTH_HZ,
    damping_ratio: float = DEFAULT_DAMPING_RATIO,
    settle: float = DEFAULT_SETTLE,
    threshold: float = SETTLING_THRESHOLD,
    flex: FlexibleArm | None = None,
) -> VibrationTable:
    """Run every profile on the flexible arm and measure it.

    Args:
        arm: the rigid arm (default :meth:`LongArm.load`).
        profiles: names from :data:`PROFILES`.
        waypoints: default the paper's three targets.
        duration: motion time T [s], the same for every profile.
        orientation: B-spline orientation mode, ``"so3"`` (default: keeps the wrist rates near
            the joint limits) or the paper's ``"axis-angle"`` (near the wrist singularity its
            wrist joints spin up to tens of rad/s).
        q2: joint 2's locked angle [rad].
        controller: ``"pd"`` or ``"ideal"`` (:func:`longarm.dynamics.simulation.simulate`).
        bandwidth_hz: PD bandwidth [Hz]; damping_ratio: modal damping of the arm [-].
        settle: simulated time after the stop [s]; threshold: settling threshold [m].
        flex: a ready :class:`FlexibleArm` (overrides ``damping_ratio``).
    """
    start = time.perf_counter()
    arm = arm or LongArm.load()
    flex = flex or FlexibleArm(arm, damping_ratio=damping_ratio)
    gains = Gains(bandwidth_hz)
    rows = []
    methods = set()
    for name in profiles:
        samples = make_path(name, waypoints, duration, orientation).sample(1e-3)
        ref = joint_reference(arm, samples, q2)
        methods.add(ref.method)
        sim = simulate(flex, ref, settle=settle, controller=controller, gains=gains)
        label, cont = PROFILES[name]
        rows.append(
            ProfileResult(
                name=name,
                label=label,
                continuity=cont,
                metrics=deviation_metrics(sim.t, sim.deviation, sim.t_stop, threshold),
                peak_torque=np.abs(sim.tau).max(axis=0),
                peak_acceleration=float(np.linalg.norm(samples.acceleration, axis=1).max()),
                peak_speed=float(np.linalg.norm(samples.velocity, axis=1).max()),
                peak_wrist_rate=float(np.abs(ref.dq[:, 4:]).max()),
                static_sag=float(np.linalg.norm(sim.p_tcp_static - sim.p_tcp_rigid, axis=1).max()),
                simulation=sim,
                tcp_acceleration=np.linalg.norm(samples.acceleration, axis=1),
            )
        )
    ref_q = rows[0].simulation.q_ref if rows else None
    modes = ()
    if ref_q is not None:
        mid = int(np.searchsorted(rows[0].simulation.t, rows[0].simulation.t_stop / 2))
        modes = tuple(
            (label, flex.modes(ref_q[i]))
            for label, i in (("start", 0), ("middle", mid), ("end", -1))
        )
    return VibrationTable(
        rows=tuple(rows),
        modes=modes,
        duration=float(duration),
        orientation=orientation,
        controller=controller,
        bandwidth_hz=float(bandwidth_hz),
        damping_ratio=flex.damping_ratio,
        settle=float(settle),
        joint_method="; ".join(sorted(methods)),
        runtime=time.perf_counter() - start,
        effort_limits=np.array([j.effort for j in arm.robot_data.joints]),
    )


# ---------------------------------------------------------------------------------------------
# Output
# ---------------------------------------------------------------------------------------------


def _mm(x: float) -> str:
    return f"{1e3 * x:8.3f}"


def format_table(table: VibrationTable) -> str:
    """The comparison as plain text: bending modes, the vibration table, the peak torques."""
    out = []
    for label, m in table.modes:
        freqs = ", ".join(
            f"{f:.2f} ({z * 100:.1f}%)"
            for f, z in zip(m.frequencies_hz, m.damping_ratios, strict=True)
        )
        out.append(f"bending modes at the {label:<6} [Hz (damping)]: {freqs}")
    if table.modes:
        out.append(f"  dominant joints at the start: {', '.join(table.modes[0][1].labels)}")
    ctrl = (
        f"PD + rigid feedforward, {table.bandwidth_hz:g} Hz"
        if table.controller == "pd"
        else "ideal (joints imposed)"
    )
    out.append(
        f"T = {table.duration:g} s, orientation {table.orientation}, controller {ctrl}, "
        f"damping {100 * table.damping_ratio:g} %, settle window {table.settle:g} s"
    )
    out.append("dynamic TCP deviation (static sag removed) [mm]; settling to "
               f"{1e3 * table.rows[0].metrics.threshold:g} mm after the stop [s]"
               if table.rows else "")  # fmt: skip
    head = (
        f"{'profile':<27} {'C':>3} {'peak':>8} {'RMS':>8} {'resid':>8} {'RMS aft':>8} "
        f"{'settle':>7} {'a_max':>6} {'wrist':>6}"
    )
    out += [head, "-" * len(head)]
    for r in table.rows:
        m = r.metrics
        st = "  never" if np.isinf(m.settling_time) else f"{m.settling_time:7.2f}"
        out.append(
            f"{r.label:<27} {r.continuity:>3} {_mm(m.peak_motion)} {_mm(m.rms_motion)} "
            f"{_mm(m.residual)} {_mm(m.rms_after)} {st} {r.peak_acceleration:6.3f} "
            f"{r.peak_wrist_rate:6.2f}"
        )
    out.append(
        "peak/RMS: during the motion; resid: residual amplitude (peak after the stop); "
        "a_max: planned TCP acceleration [m/s^2]; wrist: peak joint 5-7 rate [rad/s]"
    )
    if table.rows:
        out.append(f"static gravity sag at the TCP (not in the deviation): up to "
                   f"{1e3 * max(r.static_sag for r in table.rows):.1f} mm")  # fmt: skip
        out.append("")
        head = f"{'peak |tau| [kN m]':<27} " + " ".join(f"{'j' + str(i + 1):>7}" for i in range(7))
        out += [head, "-" * len(head)]
        for r in table.rows:
            out.append(f"{r.label:<27} " + " ".join(f"{x / 1e3:7.2f}" for x in r.peak_torque))
        out.append(
            f"{'effort limit':<27} " + " ".join(f"{x / 1e3:7.1f}" for x in table.effort_limits)
        )
    out.append(f"joint rates: {table.joint_method}; runtime {table.runtime:.1f} s")
    return "\n".join(out)


def _save(fig: Any, path: Path) -> Path:
    """Write a figure atomically (the shared writer: temporary file, then rename)."""
    from longarm._util.io import atomic_write

    return atomic_write(path, lambda fh: fig.savefig(fh, format="png", dpi=110))


def write_plots(table: VibrationTable, out_dir: str | Path) -> list[Path]:
    """Write ``vibration_deviation.png`` (deviation over time, after-stop zoom on a log scale)
    and ``vibration_profiles.png`` (planned TCP acceleration, joint-2 torque) to ``out_dir``.
    Headless (matplotlib's Agg canvas, no pyplot state)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []

    fig = Figure(figsize=(11, 7.5), layout="constrained")
    FigureCanvasAgg(fig)
    ax1, ax2 = fig.subplots(2, 1)
    for r in table.rows:
        s = r.simulation
        ax1.plot(s.t, 1e3 * s.deviation, lw=1.0, label=f"{r.label} ({r.continuity})")
        after = s.t >= s.t_stop
        ax2.semilogy(s.t[after] - s.t_stop, np.maximum(1e3 * s.deviation[after], 1e-6), lw=1.0)
    stop = table.rows[0].simulation.t_stop if table.rows else table.duration
    ax1.axvline(stop, color="k", ls=":", lw=0.8)
    ax1.set(
        xlabel="t [s]", ylabel="dynamic TCP deviation [mm]", title="During and after the motion"
    )
    ax1.legend(fontsize=8)
    ax2.axhline(1e3 * SETTLING_THRESHOLD, color="k", ls=":", lw=0.8)
    ax2.set(xlabel="time after the stop [s]", ylabel="deviation [mm] (log)", title="After the stop")
    paths.append(_save(fig, out / "vibration_deviation.png"))

    fig = Figure(figsize=(11, 7.5), layout="constrained")
    FigureCanvasAgg(fig)
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    for r in table.rows:
        s = r.simulation
        n = r.tcp_acceleration.size
        ax1.plot(s.t[:n], r.tcp_acceleration, lw=1.0, label=f"{r.label} ({r.continuity})")
        ax2.plot(s.t, s.tau[:, 1] / 1e3, lw=1.0)
    ax1.set(ylabel="planned |a_tcp| [m/s^2]", title="The profiles")
    ax1.legend(fontsize=8)
    ax2.set(xlabel="t [s]", ylabel="joint 2 torque [kN m]")
    paths.append(_save(fig, out / "vibration_profiles.png"))
    return paths


def main(argv: list[str] | None = None) -> int:
    """``longarm vibration``: run the comparison, print the table, write the plots."""
    parser = argparse.ArgumentParser(
        prog="longarm vibration",
        description="Flexible-arm comparison of path profiles of different smoothness.",
    )
    parser.add_argument("--duration", type=float, default=12.0, help="motion time [s]")
    parser.add_argument("--orientation", choices=("so3", "axis-angle"), default="so3")
    parser.add_argument("--controller", choices=CONTROLLERS, default="pd")
    parser.add_argument("--bandwidth", type=float, default=DEFAULT_BANDWIDTH_HZ, help="[Hz]")
    parser.add_argument("--damping", type=float, default=DEFAULT_DAMPING_RATIO, help="ratio [-]")
    parser.add_argument("--settle", type=float, default=DEFAULT_SETTLE, help="[s] after the stop")
    parser.add_argument("--profiles", nargs="+", choices=tuple(PROFILES), default=list(PROFILES))
    parser.add_argument("--out", type=Path, default=Path("vibration"), help="folder for plots")
    parser.add_argument("--no-plots", action="store_true")
    args = parser.parse_args(argv)
    try:
        table = run_comparison(
            profiles=args.profiles,
            duration=args.duration,
            orientation=args.orientation,
            controller=args.controller,
            bandwidth_hz=args.bandwidth,
            damping_ratio=args.damping,
            settle=args.settle,
        )
        print(format_table(table))
        if not args.no_plots:
            for p in write_plots(table, args.out):
                print(f"wrote {p}")
    except LongArmError as exc:
        print(f"longarm vibration: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
