"""Simulate the flexible arm following a joint trajectory: a joint controller on the seven drives,
a fixed-step fourth-order Runge-Kutta integrator on Pinocchio's articulated-body algorithm.

Two controllers (:data:`CONTROLLERS`):

* ``"pd"`` (default): what a real drive system does. The torque is the rigid model's inverse
  dynamics along the reference (feedforward) plus a decentralised PD on each joint's error, run
  at the control rate ``1/dt`` (1 kHz, the paper's sampling) and held over the step
  (zero-order hold)::

      tau = rnea_rigid(q_d, dq_d, ddq_d) + dg(t) + Kp (q_d - q_a) + Kd (dq_d - dq_a)

  ``dg`` is the known static correction of the gravity torque for the sagged arm (the flexible
  model's gravity torque at its static equilibrium minus the rigid one), so the arm at rest on
  the reference is exactly in equilibrium (otherwise it would start with a jolt that has nothing
  to do with the trajectory). Gains (:func:`pd_gains`): ``Kp = w^2 M_ii``, ``Kd = 2 zeta w
  M_ii`` on the rigid inertia at the start, ``w = 2 pi * 1.5 Hz``, ``zeta = 0.7``; ``Kd`` is
  capped at ``KD_CAP * m_i / dt`` with ``m_i`` the inertia the drive feels at high frequency
  (:func:`drive_inertia`: the outer half of a flexible link hangs on a spring, so joint 3 feels
  about 1/50 of its rigid inertia), which keeps the fastest pole of the sampled loop inside the
  1 kHz stability limit. Rigid computed torque (``M_rigid(q)`` times the PD) puts that pole at
  ``-Kd M_rigid / m`` and diverges on this arm at 1 kHz even at 0.5 Hz bandwidth (measured: at
  t = 8.6 s on the paper's quartic path): the classic limit of rigid computed torque on a
  flexible arm, which is why it is not offered.
* ``"ideal"``: the drives impose the reference exactly (an infinitely stiff servo); the bending
  joints respond to the imposed motion. The vibration is then the trajectory's alone, whatever
  the controller.

The bending joints are passive: their torque is the spring-damper ``-K q_e - C(t) dq_e``, with
the modal damping matrix ``C`` of the reference's configuration (:meth:`FlexibleArm.damping_matrix`
at the static equilibrium on the reference, rebuilt every :data:`SAG_STEP` and interpolated
between: the modes change as the arm moves, and a matrix built once at ``q = 0`` damps the
modes along the paper's path at 1.6-5.6 %, the four lowest at 1.6-3.3 %, instead of the stated
2 %). The
plant is integrated with classical RK4 at ``dt / substeps`` (four ``pin.aba`` calls per step);
with no control and no damping it conserves the mechanical energy to the tolerance stated in
``tests/test_flexible.py``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from longarm.dynamics.flexible import FlexibleArm
from longarm.errors import InputError
from longarm.trajectory.joint_trajectory import JointTrajectory

__all__ = [
    "CONTROLLERS",
    "DEFAULT_BANDWIDTH_HZ",
    "DEFAULT_DT",
    "DEFAULT_PD_DAMPING",
    "KD_CAP",
    "SAG_STEP",
    "Gains",
    "JointReference",
    "ReferenceTrack",
    "Simulation",
    "drive_inertia",
    "pd_gains",
    "reference_track",
    "simulate",
    "simulate_free",
]

#: [s] control and integration step (1 kHz, the paper's sampling step).
DEFAULT_DT = 1e-3
#: [Hz] bandwidth of each joint's PD on its rigid inertia (a hydraulic position loop: 1-2 Hz).
DEFAULT_BANDWIDTH_HZ = 1.5
#: Damping ratio of each joint's PD on its rigid inertia.
DEFAULT_PD_DAMPING = 0.7
#: ``Kd <= KD_CAP * m_drive / dt``: the sampled derivative loop's pole ``1 - Kd dt / m`` stays in
#: [0.5, 1] (stable, not ringing at the sampling frequency).
KD_CAP = 0.5
#: The joint controllers of :func:`simulate`.
CONTROLLERS = ("pd", "ideal")
#: [s] the static deflection and the damping matrix of the reference are computed this often
#: and interpolated between.
SAG_STEP = 0.01


@dataclass(frozen=True, eq=False)
class JointReference:
    """The joint trajectory the drives follow, validated on construction.

    Attributes:
        t: (N,) increasing, finite times [s], N >= 2.
        q: (N, 7) [rad]; dq: (N, 7) [rad/s]; ddq: (N, 7) [rad/s^2]; all finite.

    Raises:
        InputError: naming the field, its shape or the first bad value, and what was expected.
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float)
        if t.ndim != 1 or t.shape[0] < 2:
            raise InputError(
                f"t must be (N,) times [s] with N >= 2, got shape {t.shape}", value=t, field="t"
            )
        bad: np.ndarray = np.flatnonzero(~np.isfinite(t))
        if bad.size:
            raise InputError(
                f"t must be finite, got {float(t[bad[0]])!r} at sample {bad[0]}", value=t, field="t"
            )
        step = np.flatnonzero(np.diff(t) <= 0)
        if step.size:
            k = int(step[0])
            raise InputError(
                f"t must be increasing, got t[{k}] = {float(t[k])!r} s then "
                f"t[{k + 1}] = {float(t[k + 1])!r} s",
                value=t,
                field="t",
            )
        object.__setattr__(self, "t", t)
        for name in ("q", "dq", "ddq"):
            a = np.asarray(getattr(self, name), dtype=float)
            if a.shape != (t.shape[0], 7):
                raise InputError(
                    f"{name} must have shape ({t.shape[0]}, 7) (one row per time), got {a.shape}",
                    value=a,
                    field=name,
                )
            bad = np.argwhere(~np.isfinite(a))
            if bad.size:
                i, j = bad[0]
                raise InputError(
                    f"{name} must be finite, got {float(a[i, j])!r} at sample {i}, joint {j + 1}",
                    value=a,
                    field=name,
                )
            object.__setattr__(self, name, a)

    @classmethod
    def of(cls, trajectory: JointTrajectory | JointReference) -> JointReference:
        """The reference of a :class:`~longarm.trajectory.joint_trajectory.JointTrajectory` (its
        ``t, q, dq, ddq``), or ``trajectory`` itself if it already is one."""
        if isinstance(trajectory, JointReference):
            return trajectory
        if isinstance(trajectory, JointTrajectory):
            return cls(trajectory.t, trajectory.q, trajectory.dq, trajectory.ddq)
        raise InputError(
            "trajectory must be a JointTrajectory (LongArm.joint_trajectory, LongArm.retime) or a "
            f"JointReference, got {type(trajectory).__name__}",
            value=trajectory,
            field="trajectory",
        )


@dataclass(frozen=True, eq=False)
class ReferenceTrack:
    """What the flexible arm needs along a reference, on the control grid.

    Attributes:
        q_e: (K, n_e) static deflection under gravity [rad].
        dg: (K, 7) gravity torque of the sagged arm minus the rigid one [N m].
        damping: (K, n_e, n_e) modal damping matrix at the static equilibrium [N m s/rad].
        solved: (M,) indices of the samples where these are set (every :data:`SAG_STEP` up to
            the stop, and the last); linear interpolation between.
    """

    q_e: np.ndarray
    dg: np.ndarray
    damping: np.ndarray
    solved: np.ndarray


@dataclass(frozen=True)
class Gains:
    """Joint PD design: error dynamics ``e'' + 2 zeta w e' + w^2 e = 0`` on each joint's rigid
    inertia (see :func:`pd_gains`).

    Attributes:
        bandwidth_hz: ``w / 2 pi`` [Hz].
        damping_ratio: ``zeta`` [-].
    """

    bandwidth_hz: float = DEFAULT_BANDWIDTH_HZ
    damping_ratio: float = DEFAULT_PD_DAMPING

    def __post_init__(self) -> None:
        for name in ("bandwidth_hz", "damping_ratio"):
            value = getattr(self, name)
            if not (
                isinstance(value, int | float | np.number) and np.isfinite(value) and value > 0
            ):
                raise InputError(f"{name} must be > 0, got {value!r}", value=value, field=name)

    @property
    def omega(self) -> float:
        """``w`` [rad/s]"""
        return 2 * np.pi * self.bandwidth_hz


@dataclass(frozen=True, eq=False)
class Simulation:
    """A simulated run, sampled at every control step.

    Attributes:
        t: (K,) times [s]; the reference ends at ``t_stop`` and is held after it.
        t_stop: end of the reference motion [s].
        q, v: (K, nq) flexible configuration [rad] and velocity [rad/s].
        tau: (K, 7) actuated joint torques [N m] (held over each step).
        q_ref, dq_ref, ddq_ref: (K, 7) the reference [rad, rad/s, rad/s^2].
        q_static: (K, nq) the reference's quasi-static flexible configuration (actuated joints at
            ``q_ref``, bending joints at their static deflection under gravity) [rad].
        p_tcp: (K, 3) simulated TCP position [m]; ``p_tcp_static`` (K, 3) the TCP of
            ``q_static`` (the rigid path plus the static gravity sag) [m]; ``p_tcp_rigid`` (K, 3)
            the rigid model's TCP at ``q_ref`` (the planned path) [m].
        dt: control step [s]; ``substeps``: integrator steps per control step.
        controller: ``"pd"`` or ``"ideal"``.
    """

    t: np.ndarray
    t_stop: float
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    q_ref: np.ndarray
    dq_ref: np.ndarray
    ddq_ref: np.ndarray
    q_static: np.ndarray
    p_tcp: np.ndarray
    p_tcp_static: np.ndarray
    p_tcp_rigid: np.ndarray
    dt: float
    substeps: int
    controller: str

    @property
    def deviation(self) -> np.ndarray:
        """(K,) dynamic TCP deviation ``|p_tcp - p_tcp_static|`` [m]: the distance from the path
        the arm would follow if moved infinitely slowly (static sag removed)."""
        return np.linalg.norm(self.p_tcp - self.p_tcp_static, axis=1)

    @property
    def deviation_from_rigid(self) -> np.ndarray:
        """(K,) ``|p_tcp - p_tcp_rigid|`` [m]: from the planned path, static sag included."""
        return np.linalg.norm(self.p_tcp - self.p_tcp_rigid, axis=1)


def _reference(
    ref: JointReference, dt: float, settle: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
    """The reference on the control grid: ``(t (K,), q, dq, ddq (K, 7), t_stop)``, held at rest
    after its end."""
    if isinstance(settle, bool) or not (
        isinstance(settle, int | float | np.number) and np.isfinite(settle) and settle >= 0
    ):
        raise InputError(f"settle must be >= 0 [s], got {settle!r}", value=settle, field="settle")
    t = ref.t
    t0, t_stop = float(t[0]), float(t[-1])
    k = int(np.floor((t_stop - t0 + settle) / dt + 1e-9))
    ts = t0 + dt * np.arange(k + 1)
    moving = ts <= t_stop + 1e-12
    out = []
    for j, a in enumerate((ref.q, ref.dq, ref.ddq)):
        r = np.empty((ts.size, 7))
        for i in range(7):
            r[moving, i] = np.interp(ts[moving], t, a[:, i])
        r[~moving] = a[-1] if j == 0 else 0.0
        out.append(r)
    return ts, out[0], out[1], out[2], t_stop


def reference_track(flex: FlexibleArm, ts: np.ndarray, q_ref: np.ndarray) -> ReferenceTrack:
    """Static deflection, gravity-torque correction and modal damping matrix along the reference
    ``q_ref`` (K, 7) [rad] at times ``ts`` (K,) [s], solved every :data:`SAG_STEP` and
    interpolated linearly between (:class:`ReferenceTrack`)."""
    ts = np.asarray(ts, dtype=float)
    stride = max(1, round(SAG_STEP / (ts[1] - ts[0]))) if ts.size > 1 else 1
    # the reference held at its end (the settling window): one solve covers the whole hold
    moving = np.flatnonzero(np.any(q_ref != q_ref[-1], axis=1))
    first_held = int(moving[-1]) + 1 if moving.size else 0
    idx = np.unique(np.r_[np.arange(0, first_held, stride), first_held, ts.size - 1])
    n_e = flex.n_elastic
    qe = np.empty((idx.size, n_e))
    dg = np.empty((idx.size, 7))
    C = np.empty((idx.size, n_e * n_e))
    prev = None
    rdata = flex.rigid_model.createData()
    for j, i in enumerate(idx):
        if i > first_held:
            qe[j], dg[j], C[j] = qe[j - 1], dg[j - 1], C[j - 1]
            continue
        prev = qe[j] = flex.static_deflection(q_ref[i], prev)
        g_flex = pin.computeGeneralizedGravity(
            flex.model, flex.data, flex.configuration(q_ref[i], prev)
        )
        g_rigid = pin.computeGeneralizedGravity(flex.rigid_model, rdata, q_ref[i])
        dg[j] = g_flex[flex.actuated_index] - g_rigid
        C[j] = flex.damping_matrix(q_ref[i], prev).ravel()
    out = []
    for arr in (qe, dg, C):
        full = np.empty((ts.size, arr.shape[1]))
        for c in range(arr.shape[1]):
            full[:, c] = np.interp(ts, ts[idx], arr[:, c])
        out.append(full)
    return ReferenceTrack(out[0], out[1], out[2].reshape(ts.size, n_e, n_e), idx)


def _check_step(dt: float, substeps: int) -> None:
    if not (isinstance(dt, int | float | np.number) and np.isfinite(dt) and 0 < dt <= 1e-3):
        raise InputError(f"dt must be in (0, 1e-3] s, got {dt!r}", value=dt, field="dt")
    if isinstance(substeps, bool) or not isinstance(substeps, int | np.integer) or substeps < 1:
        raise InputError(
            f"substeps must be an integer >= 1, got {substeps!r}", value=substeps, field="substeps"
        )


def _rk4(
    acc: Acceleration, q: np.ndarray, v: np.ndarray, h: float
) -> tuple[np.ndarray, np.ndarray]:
    """One classical RK4 step of ``q' = v, v' = acc(stage, q, v)`` of length ``h`` [s]; ``stage``
    is 0 (start), 1 (middle) or 2 (end) of the step."""
    a1 = acc(0, q, v)
    v2 = v + 0.5 * h * a1
    a2 = acc(1, q + 0.5 * h * v, v2)
    v3 = v + 0.5 * h * a2
    a3 = acc(1, q + 0.5 * h * v2, v3)
    v4 = v + h * a3
    a4 = acc(2, q + h * v3, v4)
    return q + (h / 6.0) * (v + 2.0 * v2 + 2.0 * v3 + v4), v + (h / 6.0) * (
        a1 + 2.0 * a2 + 2.0 * a3 + a4
    )


Acceleration = Callable[[int, np.ndarray, np.ndarray], np.ndarray]


def _forward(flex: FlexibleArm, tau: np.ndarray, C: np.ndarray) -> Acceleration:
    """``acc(stage, q, v)`` of the arm under actuated torques held in ``tau[actuated]`` and the
    bending joints' damping matrix held in ``C`` (n_e, n_e), both updated in place by the
    caller."""
    model, data = flex.model, flex.data
    e_idx, K = flex.elastic_index, flex.stiffness

    def acc(_stage: int, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        tau[e_idx] = -K * q[e_idx] - C @ v[e_idx]
        return pin.aba(model, data, q, v, tau)

    return acc


def _prescribed(flex: FlexibleArm, ddq_a: list[np.ndarray], C: np.ndarray) -> Acceleration:
    """``acc(stage, q, v)`` with the actuated accelerations prescribed (``ddq_a[stage]``) and the
    bending joints free: ``ddq_e = M_ee^-1 (tau_e - b_e - M_ea ddq_a)``; damping matrix held in
    ``C`` (n_e, n_e), updated in place by the caller."""
    model, data = flex.model, flex.data
    a_idx, e_idx, K = flex.actuated_index, flex.elastic_index, flex.stiffness
    a = np.zeros(model.nv)
    ee = np.ix_(e_idx, e_idx)

    def acc(stage: int, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        a[a_idx] = ddq_a[stage]
        a[e_idx] = 0.0
        rhs = -K * q[e_idx] - C @ v[e_idx] - pin.rnea(model, data, q, v, a)[e_idx]
        M = pin.crba(model, data, q)  # upper triangle; the e-block of it suffices
        Mee = np.triu(M[ee]) + np.triu(M[ee], 1).T
        out = a.copy()
        out[e_idx] = np.linalg.solve(Mee, rhs)
        return out

    return acc


def _check_controller(controller: str) -> str:
    if controller not in CONTROLLERS:
        raise InputError(
            f"controller must be one of {', '.join(map(repr, CONTROLLERS))}, got {controller!r}",
            value=controller,
            field="controller",
        )
    return controller


def drive_inertia(flex: FlexibleArm, q: np.ndarray) -> np.ndarray:
    """The inertia each drive feels at high frequency (7,) [kg m^2]: the diagonal of the Schur
    complement ``M_aa - M_ae M_ee^-1 M_ea`` (bending joints free) at the flexible ``q`` (nq,)."""
    M = flex.mass_matrix(q)
    a, e = flex.actuated_index, flex.elastic_index
    S = M[np.ix_(a, a)]
    if e.size:
        S = S - M[np.ix_(a, e)] @ np.linalg.solve(M[np.ix_(e, e)], M[np.ix_(e, a)])
    return np.diag(S).copy()


def pd_gains(
    flex: FlexibleArm, q: np.ndarray, gains: Gains, dt: float = DEFAULT_DT
) -> tuple[np.ndarray, np.ndarray]:
    """Per-joint ``(Kp [N m/rad], Kd [N m s/rad])`` (7,) each at the flexible ``q`` (nq,):
    ``Kp = w^2 M_ii``, ``Kd = min(2 zeta w M_ii, KD_CAP m_i / dt)`` with ``M_ii`` the rigid
    model's inertia and ``m_i`` the drive inertia (:func:`drive_inertia`)."""
    qa = np.asarray(q, dtype=float)[flex.actuated_index]
    M = pin.crba(flex.rigid_model, flex.rigid_model.createData(), qa)
    m_rigid = np.diag(M).copy()
    kp = gains.omega**2 * m_rigid
    kd = np.minimum(
        2 * gains.damping_ratio * gains.omega * m_rigid, KD_CAP * drive_inertia(flex, q) / dt
    )
    return kp, kd


def simulate(
    flex: FlexibleArm,
    trajectory: JointTrajectory | JointReference,
    *,
    settle: float = 8.0,
    dt: float = DEFAULT_DT,
    substeps: int = 1,
    controller: str = "pd",
    gains: Gains | None = None,
) -> Simulation:
    """Follow a joint trajectory with the flexible arm, then hold its end for ``settle`` [s].

    Args:
        flex: the flexible arm.
        trajectory: a :class:`~longarm.trajectory.joint_trajectory.JointTrajectory`
            (``LongArm.joint_trajectory``, ``LongArm.retime``) or a :class:`JointReference`;
            its ``t, q, dq, ddq`` are interpolated linearly onto the control grid.
        settle: time simulated after the end of the motion [s].
        dt: control and integrator step [s] (at most 1 ms).
        substeps: RK4 steps per control step (for very stiff models).
        controller: ``"pd"`` or ``"ideal"`` (see the module docstring).
        gains: PD gains (default :class:`Gains`).

    The arm starts at rest at the static equilibrium of the trajectory's first configuration.

    Raises:
        InputError: a trajectory of another type or with bad arrays (:class:`JointReference`),
            a bad step, controller or settling time.
    """
    _check_step(dt, substeps)
    _check_controller(controller)
    ref = JointReference.of(trajectory)
    gains = gains or Gains()
    ts, q_ref, dq_ref, ddq_ref, t_stop = _reference(ref, float(dt), settle)
    track = reference_track(flex, ts, q_ref)
    qe_static = track.q_e
    # the damping matrix held over [t_k, t_k+1]: that of the middle of the step
    C_steps = track.damping.copy()
    C_steps[:-1] = 0.5 * (C_steps[:-1] + C_steps[1:])
    C = np.zeros((flex.n_elastic, flex.n_elastic))
    a_idx, e_idx = flex.actuated_index, flex.elastic_index
    n, nq = ts.size, flex.nq
    Q, V, TAU = np.empty((n, nq)), np.empty((n, nq)), np.empty((n, 7))
    q = flex.configuration(q_ref[0], qe_static[0])
    v = np.zeros(nq)
    h = float(dt) / substeps
    if controller == "pd":
        rigid, rdata = flex.rigid_model, flex.rigid_model.createData()
        tau_ff = track.dg + np.array(
            [pin.rnea(rigid, rdata, *x) for x in zip(q_ref, dq_ref, ddq_ref, strict=True)]
        )
        # held over [t_k, t_k+1]: the torque of the middle of the step (a zero-order hold of
        # tau(t_k) would lag the motion by half a step, 0.6 mm at the TCP at 1.2 m/s)
        tau_ff[:-1] = 0.5 * (tau_ff[:-1] + tau_ff[1:])
        kp, kd = pd_gains(flex, q, gains, float(dt))
        tau = np.zeros(nq)
        acc = _forward(flex, tau, C)
        for k in range(n):
            Q[k], V[k] = q, v
            TAU[k] = tau_ff[k] + kp * (q_ref[k] - q[a_idx]) + kd * (dq_ref[k] - v[a_idx])
            tau[a_idx] = TAU[k]
            C[:] = C_steps[k]
            if k + 1 < n:
                for _ in range(substeps):
                    q, v = _rk4(acc, q, v, h)
    else:
        stages = [ddq_ref[0]] * 3
        acc = _prescribed(flex, stages, C)
        full = np.zeros(nq)
        for k in range(n):
            Q[k], V[k] = q, v
            stages[0] = ddq_ref[k]
            C[:] = track.damping[k]
            full[:] = acc(0, q, v)
            TAU[k] = pin.rnea(flex.model, flex.data, q, v, full)[a_idx]
            C[:] = C_steps[k]
            if k + 1 < n:
                d = ddq_ref[k + 1] - ddq_ref[k]
                for j in range(substeps):
                    stages[0] = ddq_ref[k] + d * (j / substeps)
                    stages[1] = ddq_ref[k] + d * ((j + 0.5) / substeps)
                    stages[2] = ddq_ref[k] + d * ((j + 1) / substeps)
                    q, v = _rk4(acc, q, v, h)
                # the drives impose the reference: no drift of the integrated joint states
                q[a_idx], v[a_idx] = q_ref[k + 1], dq_ref[k + 1]
    q_static = np.zeros((n, nq))
    q_static[:, a_idx] = q_ref
    q_static[:, e_idx] = qe_static
    return Simulation(
        t=ts,
        t_stop=t_stop,
        q=Q,
        v=V,
        tau=TAU,
        q_ref=q_ref,
        dq_ref=dq_ref,
        ddq_ref=ddq_ref,
        q_static=q_static,
        p_tcp=flex.tool_position(Q),
        p_tcp_static=flex.tool_position(q_static),
        p_tcp_rigid=flex.arm.fk(q_ref)[:, :3, 3],
        dt=float(dt),
        substeps=int(substeps),
        controller=controller,
    )


def simulate_free(
    flex: FlexibleArm,
    q0: np.ndarray,
    v0: np.ndarray,
    duration: float,
    *,
    dt: float = DEFAULT_DT,
    substeps: int = 1,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The uncontrolled arm (zero actuated torque) from ``(q0, v0)`` (nq,) for ``duration`` [s].

    The damping matrix is rebuilt every :data:`SAG_STEP` at the arm's current actuated angles.
    Returns ``(t (K,), q (K, nq), v (K, nq))``. With ``damping_ratio=0`` its mechanical energy
    (:meth:`FlexibleArm.energy`) is conserved up to the integration error.
    """
    _check_step(dt, substeps)
    q = np.array(q0, dtype=float)
    v = np.array(v0, dtype=float)
    if q.shape != (flex.nq,) or v.shape != (flex.nq,):
        raise InputError(
            f"q0 and v0 must have shape ({flex.nq},), got {q.shape} and {v.shape}",
            value=(q0, v0),
            field="q0",
        )
    if not (
        isinstance(duration, int | float | np.number) and np.isfinite(duration) and duration >= 0
    ):
        raise InputError(
            f"duration must be >= 0 [s], got {duration!r}", value=duration, field="duration"
        )
    n = int(np.floor(duration / dt + 1e-9)) + 1
    Q, V = np.empty((n, flex.nq)), np.empty((n, flex.nq))
    C = np.zeros((flex.n_elastic, flex.n_elastic))
    acc = _forward(flex, np.zeros(flex.nq), C)
    h = float(dt) / substeps
    stride = max(1, round(SAG_STEP / dt))
    for k in range(n):
        Q[k], V[k] = q, v
        if flex.damping_ratio > 0 and k % stride == 0:
            C[:] = flex.damping_matrix(q[flex.actuated_index])
        if k + 1 < n:
            for _ in range(substeps):
                q, v = _rk4(acc, q, v, h)
    return dt * np.arange(n), Q, V
