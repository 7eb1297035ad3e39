"""From a tool path to a joint trajectory: q through the IK, dq and ddq through the Jacobian.

- ``q`` from :meth:`LongArm.ik_path` (one continuous branch, nearest-solution steps);
- ``dq = J^-1 [v; omega]`` and ``ddq = J^-1 ([a; alpha] - Jdot dq)`` with ``J`` the 6x6 TCP
  Jacobian of the six free joints (joint 2's column removed: it is locked);
- ``dddq`` (jerk) by central differences of ``ddq`` in time (second order).

Along with it, a :class:`TrajectoryReport`: the TCP error of FK(q) against the path, the peak
joint rates against the robot's limits (which joint, when, by how much), the uniform time
scaling that meets every limit, the smallest singular value of J and when, the nearest approach
to each singularity and which joints spin up there, and any branch switch. Nothing is clipped or
smoothed: where the path passes close to a singularity the rates are what they are, and the
report says so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np

from longarm.errors import InputError
from longarm.geometry.se3 import pose_error
from longarm.ik.path_following import DEFAULT_MAX_STEP, solve_path
from longarm.robot.urdf import TOOL_FRAME
from longarm.trajectory.rates import WristRates

if TYPE_CHECKING:
    from longarm.ik.pieper import PieperIK
    from longarm.kinematics.model import ArmModel
    from longarm.path.tool_path import PathSamples

__all__ = [
    "FREE_JOINTS",
    "JointTrajectory",
    "LimitViolation",
    "SingularApproach",
    "TrajectoryReport",
    "joint_trajectory",
    "time_scale_factor",
]

#: Indices of the six joints the IK solves (joint 2, index 1, is locked).
FREE_JOINTS = (0, 2, 3, 4, 5, 6)
#: The arm joints (1, 3, 4) and the wrist joints (5, 6, 7, axes meeting at the wrist centre).
ARM_JOINTS = (0, 2, 3)
WRIST_JOINTS = (4, 5, 6)
#: Joint speed above which a step between samples counts as a jump, not motion [rad/s]: with
#: coarse sampling the allowed step grows with dt (from ik_path's 0.2 rad, up to 1 rad).
MAX_JOINT_RATE = 100.0
#: Approaches closer than these count as close to a singularity, and the joints that spin up
#: there are named: angle to the singular configuration [rad], wrist centre to the axis [m].
CLOSE_RAD = 0.1
CLOSE_M = 0.5
#: Smallest singular value of the 6x6 Jacobian below which the report calls it near-singular.
#: J mixes [m/rad] and [1] entries; for a 15 m arm its largest singular values are ~10 m/rad.
SIGMA_MIN_WARN = 0.05
#: A joint "spins up" near a singularity when its peak speed there exceeds this many times its
#: median speed along the whole trajectory (and its limit, or 0.05 rad/s, whichever is smaller).
SPIN_UP_FACTOR = 5.0


@dataclass(frozen=True)
class LimitViolation:
    """A joint rate beyond its limit.

    Attributes:
        joint: 1-based joint number.
        kind: ``"position"`` [rad], ``"velocity"`` [rad/s], ``"acceleration"`` [rad/s^2] or
            ``"jerk"`` [rad/s^3].
        peak: the largest absolute value (for a position: the value farthest outside);
            ``limit``: the robot's limit (the bound crossed); ``ratio``: peak / limit (for a
            position: how far outside [rad]).
        t_peak: when the peak happens [s]; ``t_first``, ``t_last``: the first and last time
            the limit is exceeded [s].
    """

    joint: int
    kind: str
    peak: float
    limit: float
    ratio: float
    t_peak: float
    t_first: float
    t_last: float

    def __str__(self) -> str:
        if self.kind == "position":
            return (
                f"joint {self.joint} position: reaches {self.peak:.4g} rad at t = {self.t_peak:.3f} s, "
                f"{self.ratio:.3g} rad beyond its limit {self.limit:.4g} rad (outside from {self.t_first:.3f} to "
                f"{self.t_last:.3f} s; the continuous path cannot be wrapped back into the limits)"
            )
        unit = {"velocity": "rad/s", "acceleration": "rad/s^2", "jerk": "rad/s^3"}[self.kind]
        return (
            f"joint {self.joint} {self.kind}: peak {self.peak:.4g} {unit} at t = {self.t_peak:.3f} s, "
            f"{self.ratio:.3g}x the limit {self.limit:g} {unit} (exceeded from {self.t_first:.3f} to {self.t_last:.3f} s)"
        )


@dataclass(frozen=True)
class SingularApproach:
    """The nearest approach to one kind of singularity.

    Attributes:
        kind: ``"wrist"`` (joint 5 and 7 axes aligned; distance = |sin theta6|, shown as the
            angle to alignment [rad]), ``"elbow"`` (arm stretched or folded; |sin theta4|) or
            ``"shoulder"`` (wrist centre on the joint-1 axis; distance [m]).
        distance: how close it comes (angle [rad] for wrist and elbow, [m] for the shoulder).
        t: when [s].
        spinning_joints: 1-based joints whose speed spikes there (see :data:`SPIN_UP_FACTOR`),
            with their peak speed [rad/s] in that window; empty unless the approach is closer
            than :data:`CLOSE_RAD` (wrist, elbow) or :data:`CLOSE_M` (shoulder).
    """

    kind: str
    distance: float
    t: float
    spinning_joints: tuple[tuple[int, float], ...]

    def __str__(self) -> str:
        unit = "m" if self.kind == "shoulder" else "rad"
        what = {
            "wrist": "from joint 5/7 alignment",
            "elbow": "from stretched/folded",
            "shoulder": "from the joint-1 axis",
        }
        spin = (
            ", ".join(f"joint {j} peaks at {v:.3g} rad/s" for j, v in self.spinning_joints)
            or "no joint spins up"
        )
        return f"{self.kind}: closest at t = {self.t:.3f} s, {self.distance:.3g} {unit} {what[self.kind]}; {spin}"


@dataclass(frozen=True)
class TrajectoryReport:
    """The checks of a joint trajectory (see the module docstring).

    Per-joint arrays are (7,), joint 1 first. ``time_scale`` is the uniform duration factor
    that meets every limit (1.0 when none is exceeded): the duration times it.
    """

    tcp_error_m: float
    tcp_error_rad: float
    peak_dq: np.ndarray
    peak_ddq: np.ndarray
    peak_dddq: np.ndarray
    t_peak_dq: np.ndarray
    velocity_limits: np.ndarray
    acceleration_limits: np.ndarray
    jerk_limits: np.ndarray
    violations: tuple[LimitViolation, ...]
    time_scale: float
    sigma_min: float
    t_sigma_min: float
    near_singular_times: tuple[float, float] | None
    singularities: tuple[SingularApproach, ...]
    branch_start: str
    branch_switches: tuple[tuple[float, str, str], ...]
    duration: float
    n_samples: int

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready summary."""
        return {
            "n_samples": self.n_samples,
            "duration_s": self.duration,
            "tcp_error_m": self.tcp_error_m,
            "tcp_error_rad": self.tcp_error_rad,
            "peak_dq_rad_s": self.peak_dq.tolist(),
            "peak_ddq_rad_s2": self.peak_ddq.tolist(),
            "peak_dddq_rad_s3": self.peak_dddq.tolist(),
            "velocity_limits_rad_s": self.velocity_limits.tolist(),
            "acceleration_limits_rad_s2": self.acceleration_limits.tolist(),
            "jerk_limits_rad_s3": self.jerk_limits.tolist(),
            "limit_violations": [v.__dict__ for v in self.violations],
            "time_scale_to_meet_limits": self.time_scale,
            "jacobian_sigma_min": self.sigma_min,
            "jacobian_sigma_min_t_s": self.t_sigma_min,
            "near_singular_interval_s": list(self.near_singular_times)
            if self.near_singular_times
            else None,
            "singularities": [
                {
                    "kind": s.kind,
                    "distance": s.distance,
                    "t_s": s.t,
                    "spinning_joints": [list(j) for j in s.spinning_joints],
                }
                for s in self.singularities
            ],
            "branch_start": self.branch_start,
            "branch_switches": [list(s) for s in self.branch_switches],
        }

    def format(self) -> str:
        """A short human-readable summary."""
        lines = [
            f"Joint trajectory: {self.n_samples} samples over {self.duration:.3f} s, branch {self.branch_start}",
            f"  TCP error of FK(q) vs the path: {self.tcp_error_m:.2e} m, {self.tcp_error_rad:.2e} rad",
            "  peak |dq|  [rad/s]  : " + " ".join(f"{x:8.3g}" for x in self.peak_dq),
            "  limits     [rad/s]  : " + " ".join(f"{x:8.3g}" for x in self.velocity_limits),
            "  peak |ddq| [rad/s^2]: " + " ".join(f"{x:8.3g}" for x in self.peak_ddq),
            "  limits     [rad/s^2]: " + " ".join(f"{x:8.3g}" for x in self.acceleration_limits),
            f"  smallest singular value of J: {self.sigma_min:.3g} at t = {self.t_sigma_min:.3f} s"
            + (
                f"  (NEAR-SINGULAR, below {SIGMA_MIN_WARN:g}, from {self.near_singular_times[0]:.3f} to {self.near_singular_times[1]:.3f} s)"
                if self.near_singular_times
                else ""
            ),
        ]
        lines += [f"  singularity {s}" for s in self.singularities]
        if self.branch_switches:
            lines += [
                f"  branch switch at t = {t:.3f} s: {a} -> {b}" for t, a, b in self.branch_switches
            ]
        else:
            lines.append("  no branch switch")
        if self.violations:
            lines.append(f"  LIMITS EXCEEDED ({len(self.violations)}):")
            lines += [f"    {v}" for v in self.violations]
            lines.append(
                f"  uniform time scaling that meets every rate limit (velocity, acceleration, jerk): duration x {self.time_scale:.4g}"
            )
        else:
            lines.append(
                "  every joint within its position, velocity, acceleration and jerk limits"
            )
        return "\n".join(lines)


@dataclass(frozen=True)
class JointTrajectory:
    """A joint trajectory and its report.

    Attributes:
        t: (N,) [s]; q (N, 7) [rad] (continuous, unwrapped); dq (N, 7) [rad/s]; ddq (N, 7)
            [rad/s^2]; dddq (N, 7) [rad/s^3] (central differences of ddq).
        q2: the locked joint-2 angle [rad].
        branch: (N,) IK slot taken at each sample; labels in ``longarm.ik.pieper.BRANCH_LABELS``.
        rates: the Jacobian of the free joints solved by blocks (``longarm.trajectory.rates``); the
            ``jacobian`` property gives it as (N, 6, 6) (rows [v; omega], world axes).
        samples: the tool path it was computed from.
        report: the checks.
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    dddq: np.ndarray
    q2: float
    branch: np.ndarray
    rates: WristRates = field(repr=False)
    samples: PathSamples = field(repr=False)
    report: TrajectoryReport = field(repr=False)

    @cached_property
    def jacobian(self) -> np.ndarray:
        """(N, 6, 6) TCP Jacobian of the six free joints (rows [v; omega], world axes)."""
        return self.rates.jacobian(FREE_JOINTS)

    @cached_property
    def sigma_min(self) -> np.ndarray:
        """(N,) smallest singular value of the 6x6 Jacobian at every sample (SVD, computed on
        first use: the report finds its minimum without it)."""
        return np.linalg.svd(self.jacobian, compute_uv=False)[:, -1]


def _sigma_min_search(rates: WristRates, F: np.ndarray) -> tuple[int, float, np.ndarray]:
    """The sample of the smallest sigma_min(J), its value, and the samples below
    :data:`SIGMA_MIN_WARN`, exactly, with SVDs of only the samples that can matter.

    With F = |J^-1|_F (Frobenius), 1/F <= sigma_min <= sqrt(6)/F. The global minimum is at most
    U = min sqrt(6)/F, so only samples with 1/F <= U can hold it; only samples with
    1/F < SIGMA_MIN_WARN can be below the warning level. Those alone get an SVD.
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        lower, upper = 1.0 / F, np.sqrt(6.0) / F
    lower = np.nan_to_num(lower, nan=0.0)
    cand = np.flatnonzero((lower <= np.nanmin(upper)) | (lower < SIGMA_MIN_WARN))
    sig = np.linalg.svd(rates.jacobian(FREE_JOINTS, cand), compute_uv=False)[:, -1]
    k = int(np.argmin(sig))
    return int(cand[k]), float(sig[k]), cand[sig < SIGMA_MIN_WARN]


def time_scale_factor(peak_dq, peak_ddq, peak_dddq, vel_lim, acc_lim, jerk_lim) -> float:
    """Uniform duration factor meeting every limit, in closed form.

    Stretching time by k divides velocities by k, accelerations by k^2 and jerks by k^3, so
    ``k = max(1, max(dq/v), sqrt(max(ddq/a)), cbrt(max(dddq/j)))``.
    """
    rv = float(np.max(np.asarray(peak_dq) / vel_lim))
    ra = float(np.max(np.asarray(peak_ddq) / acc_lim))
    rj = float(np.max(np.asarray(peak_dddq) / jerk_lim))
    return max(1.0, rv, math.sqrt(ra), rj ** (1.0 / 3.0))


def _violations(
    t: np.ndarray, values: np.ndarray, limits: np.ndarray, kind: str
) -> list[LimitViolation]:
    out = []
    mag = np.abs(values)
    for j in range(values.shape[1]):
        over = np.flatnonzero(mag[:, j] > limits[j])
        if over.size:
            k = int(np.argmax(mag[:, j]))
            out.append(
                LimitViolation(
                    joint=j + 1,
                    kind=kind,
                    peak=float(mag[k, j]),
                    limit=float(limits[j]),
                    ratio=float(mag[k, j] / limits[j]),
                    t_peak=float(t[k]),
                    t_first=float(t[over[0]]),
                    t_last=float(t[over[-1]]),
                )
            )
    return out


def _position_violations(
    t: np.ndarray, q: np.ndarray, lower: np.ndarray, upper: np.ndarray
) -> list[LimitViolation]:
    out = []
    for j in range(q.shape[1]):
        above, below = q[:, j] - upper[j], lower[j] - q[:, j]
        excess = np.maximum(above, below)
        outside = np.flatnonzero(excess > 1e-12)
        if outside.size:
            k = int(np.argmax(excess))
            bound = upper[j] if above[k] >= below[k] else lower[j]
            out.append(
                LimitViolation(
                    joint=j + 1,
                    kind="position",
                    peak=float(q[k, j]),
                    limit=float(bound),
                    ratio=float(excess[k]),
                    t_peak=float(t[k]),
                    t_first=float(t[outside[0]]),
                    t_last=float(t[outside[-1]]),
                )
            )
    return out


def _spinning(
    speed: np.ndarray, median: np.ndarray, k: int, vel_lim: np.ndarray
) -> tuple[tuple[int, float], ...]:
    """Joints whose speed (N, 7) [rad/s] spikes in a window around sample k."""
    n = speed.shape[0]
    half = max(int(0.025 * n), 5)  # a window of 5 % of the motion
    w = slice(max(k - half, 0), min(k + half + 1, n))
    peak = speed[w].max(axis=0)
    floor = np.minimum(vel_lim, 0.05)
    out = [
        (j + 1, float(peak[j]))
        for j in range(speed.shape[1])
        if peak[j] > SPIN_UP_FACTOR * median[j] and peak[j] > floor[j]
    ]
    return tuple(out)


def _singular_approaches(arm: ArmModel, t, q, dq, p_wrist) -> tuple[SingularApproach, ...]:
    off = arm.robot_data.dh_array[:, 0]
    vel_lim = arm.robot_data.velocity_limits
    speed = np.abs(dq)
    median = np.median(speed, axis=0)
    out = []
    r = np.hypot(p_wrist[:, 0], p_wrist[:, 1])
    for kind, dist, close in (
        ("wrist", _angle_to_singular(q[:, 5] + off[5]), CLOSE_RAD),
        ("elbow", _angle_to_singular(q[:, 3] + off[3]), CLOSE_RAD),
        ("shoulder", r, CLOSE_M),
    ):
        k = int(np.argmin(dist))
        spinning = _spinning(speed, median, k, vel_lim) if dist[k] < close else ()
        out.append(SingularApproach(kind, float(dist[k]), float(t[k]), spinning))
    return tuple(out)


def _angle_to_singular(theta: np.ndarray) -> np.ndarray:
    """Angle from theta to the nearest multiple of pi (where sin(theta) = 0) [rad]."""
    return np.arcsin(np.clip(np.abs(np.sin(theta)), 0.0, 1.0))


def joint_trajectory(
    arm: ArmModel,
    solver: PieperIK,
    samples: PathSamples,
    q2: float,
    q_start: np.ndarray | str | None = None,
    *,
    max_step: float | None = None,
) -> JointTrajectory:
    """Joint positions, velocities, accelerations and jerks along a sampled tool path.

    Args:
        arm: the kinematic model; solver: its analytic IK.
        samples: the tool path (``BSplinePath.sample()`` or ``.at()``), world axes; needs at
            least 3 samples, increasing in time.
        q2: the locked joint-2 angle [rad], one of the robot's joint-2 angles.
        q_start: start configuration or branch label for :meth:`LongArm.ik_path`.
        max_step: largest single-joint move between samples [rad]; default
            ``max(0.2, min(1, MAX_JOINT_RATE * dt))``.

    Raises:
        UnreachableError, PathContinuityError: from the IK, naming the sample.
    """
    t = np.asarray(samples.t, dtype=np.float64)
    if t.ndim != 1 or t.shape[0] < 3 or not np.all(np.diff(t) > 0):
        raise InputError(
            f"samples.t must be at least 3 increasing times [s], got shape {t.shape}",
            value=t,
            field="samples.t",
        )
    T = samples.T_world_tool
    if max_step is None:  # a jump guard that follows the sampling: see MAX_JOINT_RATE
        max_step = max(DEFAULT_MAX_STEP, min(1.0, MAX_JOINT_RATE * float(np.max(np.diff(t)))))
    path = solve_path(solver, T, q2, q_start, max_step=max_step)
    q = path.q
    n = t.shape[0]
    kin = arm.batch_kinematics(q)  # one pass of the chain, as vectors of length N
    z, p, frames = kin.chain_arrays()
    rates = WristRates(z, p, frames[TOOL_FRAME][1], ARM_JOINTS, WRIST_JOINTS)
    v, w = samples.velocity.T, samples.angular_velocity.T
    a, alpha = samples.acceleration.T, samples.angular_acceleration.T
    dq = np.zeros((n, 7))
    ddq = np.zeros((n, 7))
    with np.errstate(all="ignore"):  # near a singularity the rates are huge: reported, not hidden
        x = rates.solve(list(v), list(w))
        for col, j in enumerate(FREE_JOINTS):
            dq[:, j] = x[col]
        lin, ang = rates.bias(
            [x[FREE_JOINTS.index(j)] if j in FREE_JOINTS else 0.0 for j in range(7)]
        )
        x = rates.solve([a[i] - lin[i] for i in range(3)], [alpha[i] - ang[i] for i in range(3)])
        for col, j in enumerate(FREE_JOINTS):
            ddq[:, j] = x[col]
        inv_frobenius = rates.inverse_frobenius()
    dddq = np.gradient(ddq, t, axis=0, edge_order=2)

    data = arm.robot_data
    dp, dr = pose_error(kin.T_world_tool(), T)
    peak_dq, peak_ddq, peak_dddq = np.abs(dq).max(0), np.abs(ddq).max(0), np.abs(dddq).max(0)
    vel, acc, jerk = data.velocity_limits, data.acceleration_limits, data.jerk_limits
    violations = (
        _position_violations(t, q, data.q_lower, data.q_upper)
        + _violations(t, dq, vel, "velocity")
        + _violations(t, ddq, acc, "acceleration")
        + _violations(t, dddq, jerk, "jerk")
    )
    k_min, sigma_lowest, near = _sigma_min_search(rates, inv_frobenius)
    report = TrajectoryReport(
        tcp_error_m=float(dp.max()),
        tcp_error_rad=float(dr.max()),
        peak_dq=peak_dq,
        peak_ddq=peak_ddq,
        peak_dddq=peak_dddq,
        t_peak_dq=t[np.argmax(np.abs(dq), axis=0)],
        velocity_limits=vel,
        acceleration_limits=acc,
        jerk_limits=jerk,
        violations=tuple(violations),
        time_scale=time_scale_factor(peak_dq, peak_ddq, peak_dddq, vel, acc, jerk),
        sigma_min=sigma_lowest,
        t_sigma_min=float(t[k_min]),
        near_singular_times=(float(t[near[0]]), float(t[near[-1]])) if near.size else None,
        singularities=_singular_approaches(arm, t, q, dq, np.stack(p[WRIST_JOINTS[0]], axis=1)),
        branch_start=path.labels[int(path.branch[0])],
        branch_switches=tuple((float(t[k]), a, b) for k, a, b in path.switches),
        duration=float(t[-1] - t[0]),
        n_samples=n,
    )
    return JointTrajectory(
        t=t,
        q=q,
        dq=dq,
        ddq=ddq,
        dddq=dddq,
        q2=solver.check_q2(q2),
        branch=path.branch,
        rates=rates,
        samples=samples,
        report=report,
    )
