"""The 6-DoF tool path of the paper (§3): a B-spline for the position and one of two methods for
the orientation, sampled with analytic derivatives.

* ``through=False`` (the paper): the waypoints are control points, the ends repeated ``p``
  times (Eq. 8), uniform segments, evaluated by the basis matrix (Eqs. 5-13, Eq. 10 corrected).
  The path starts at the first waypoint and ends at the last one, at rest, and passes near
  (not through) the others.
* ``through=True``: the path passes exactly through every waypoint at its time, at rest at both
  ends, C^(p-1) (C3 for the default quartic); see :func:`longarm.path.bspline.interpolate_rest_to_rest`.

Orientation (``q_world_tool``, scalar-first ``quat_wxyz``):

* ``"axis-angle"`` (paper §3.2): each target becomes an angle and an axis (Eq. 14); the four
  numbers are splined like the position, the axis renormalised, and Eq. 14 converts back. Angles
  are unwrapped and axis signs kept continuous between targets; the method depends on the world
  frame and fails where the interpolated axis passes through zero (an error is raised).
* ``"so3"``: a cumulative B-spline on the rotation group, ``R(t) = C_0 prod_j exp(~B_j(t) Omega_j)``
  (Kim, Kim & Shin 1995), unit by construction, independent of the world frame, C^(p-1), at rest
  at both ends, blind to ``q`` versus ``-q``. Through the targets its increments ``Omega_j`` are
  solved by Newton's method, from the approximating spline, by continuation when needed.

Angular velocity and acceleration are the tool's true ones, in world axes:
``omega = 2 vec(dq/dt ⊗ q*)``, ``alpha = 2 vec(d2q/dt2 ⊗ q*)``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from longarm.path import bspline
from longarm._util.checks import as_finite_array
from longarm.errors import InputError, WaypointError
from longarm.geometry.rotations import (
    _canonical_sign,
    _cross_rows,
    _exp_so3,
    _matrix_to_quat,
    _qconj,
    _qmul,
    _quat_to_matrix,
    _quat_to_rotvec,
    _right_jacobian,
    _right_jacobian_inv,
    _rotvec_to_quat,
)
from longarm.path.waypoints import (
    MAX_PATH_DEGREE,
    MIN_PATH_DEGREE,
    ORIENTATION_MODES,
    Waypoint,
    _check_duration,
    _check_times,
    _resolve_times,
    paper_waypoints,
)

__all__ = [
    "AXIS_NORM_MIN",
    "BSplinePath",
    "PathSamples",
    "Waypoint",
    "paper_waypoints",
]

#: The interpolated axis of the paper's method may not shrink below this length.
AXIS_NORM_MIN = 1e-3
_ANGLE_EPS = 1e-12  # [rad] an angle this small is "no rotation" (the axis is undefined)
_NEWTON_TOL = 1e-13  # [rad] residual at which the SO(3) through-targets solve stops
_NEWTON_MAX_ITER = 60
_CHUNK = 4096  # samples evaluated at a time (keeps temporaries in cache)


# ---------------------------------------------------------------------------------------------
# Samples
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class PathSamples:
    """The tool path at N times; every vector in world axes.

    Attributes:
        t: (N,) times [s].
        position: (N, 3) [m]; velocity (N, 3) [m/s]; acceleration (N, 3) [m/s^2];
            jerk (N, 3) [m/s^3].
        quat_wxyz: (N, 4) unit ``q_world_tool``, continuous in time (no sign flips); its sign at
            t = 0 is the first waypoint's.
        angular_velocity: (N, 3) [rad/s]; angular_acceleration: (N, 3) [rad/s^2], the tool's
            (``dR/dt = [omega]x R``), not derivatives of any angle.
    """

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    quat_wxyz: np.ndarray
    angular_velocity: np.ndarray
    angular_acceleration: np.ndarray

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def R_world_tool(self) -> np.ndarray:
        """(N, 3, 3) tool orientation matrices; column 2 is the tool z axis in world axes."""
        return _quat_to_matrix(self.quat_wxyz)

    @property
    def T_world_tool(self) -> np.ndarray:
        """(N, 4, 4) tool poses in the world [m] (what the IK takes)."""
        T = np.zeros((len(self), 4, 4))
        T[:, :3, :3] = self.R_world_tool
        T[:, :3, 3] = self.position
        T[:, 3, 3] = 1.0
        return T


# ---------------------------------------------------------------------------------------------
# Orientation: the paper's angle/axis method
# ---------------------------------------------------------------------------------------------


def _axis_angle_targets(quats: np.ndarray) -> np.ndarray:
    """(M, 4) unit quaternions -> (M, 4) ``[theta, vx, vy, vz]`` (Eqs. 15-17), made continuous:
    each axis takes the sign that keeps it within 90 deg of the previous one (``(theta, v)`` and
    ``(-theta, -v)`` are the same rotation), each angle is unwrapped by 2 pi to the one nearest
    the previous angle, and a target with no rotation borrows its neighbour's axis."""
    q = np.where(quats[:, :1] < 0, -quats, quats)
    s = np.linalg.norm(q[:, 1:], axis=1)
    theta = 2.0 * np.arctan2(s, q[:, 0])
    rotating = theta > _ANGLE_EPS
    out = np.zeros((q.shape[0], 4))
    if not np.any(rotating):
        out[:, 3] = 1.0
        return out
    k0 = int(np.flatnonzero(rotating)[0])
    axes = q[:, 1:] / np.where(rotating, s, 1.0)[:, None]
    half_turn = np.abs(theta - np.pi) < _ANGLE_EPS  # q = [0, v] and [0, -v]: v's sign is free
    axes[half_turn] = _canonical_sign(axes[half_turn])
    prev_v, prev_th = axes[k0], 0.0
    for i in range(q.shape[0]):
        if rotating[i]:
            v, th = axes[i], theta[i]
            if v @ prev_v < -_ANGLE_EPS:
                v, th = -v, -th
        else:
            v, th = prev_v, 0.0
        th += 2.0 * np.pi * np.floor((prev_th - th) / (2.0 * np.pi) + 0.5)
        out[i, 0], out[i, 1:] = th, v
        prev_v, prev_th = v, th
    return out


def _axis_angle_eval(
    c: np.ndarray, cd: np.ndarray, cdd: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eq. 14 with the axis renormalised, and the tool's true angular rates.

    ``c, cd, cdd`` (4, N): the splined ``[theta, a]`` (``a`` the unnormalised axis) and its first
    two time derivatives, one row per channel. With ``n = a/|a|`` and ``R = exp(theta [n]x)``:

    * ``omega = theta' n + sin(theta) n' + (1 - cos(theta)) n x n'`` (world axes),
    * ``alpha = theta'' n + (1 + cos(theta)) theta' n' + sin(theta) n''
      + sin(theta) theta' n x n' + (1 - cos(theta)) n x n''``,

    expanded in ``n, a', a'', n x a', n x a''`` so that most of the work is on scalars.
    Returns ``q`` (4, N), ``omega`` (3, N) [rad/s] and ``alpha`` (3, N) [rad/s^2].
    """
    th, thd, thdd = c[0], cd[0], cdd[0]
    a, ad, add = c[1:], cd[1:], cdd[1:]
    inv_r = 1.0 / np.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
    n = a * inv_r
    rd = n[0] * ad[0] + n[1] * ad[1] + n[2] * ad[2]  # d|a|/dt
    n_add = n[0] * add[0] + n[1] * add[1] + n[2] * add[2]
    ad2 = ad[0] * ad[0] + ad[1] * ad[1] + ad[2] * ad[2]
    rdd = (ad2 - rd * rd) * inv_r + n_add  # d2|a|/dt2
    half = 0.5 * th
    ch, sh = np.cos(half), np.sin(half)
    sn = 2.0 * sh * ch  # sin(theta)
    omc = 2.0 * sh * sh  # 1 - cos(theta)
    rho = rd * inv_r
    # omega = k1 n + k2 a' + k3 (n x a')
    k2 = sn * inv_r
    k3 = omc * inv_r
    k1 = thd - k2 * rd
    # alpha = A n + B a' + k2 a'' + E1 (n x a') + k3 (n x a'')
    opc_thd = (2.0 - omc) * thd
    A = thdd - opc_thd * rho + k2 * (2.0 * rd * rho - rdd)
    B = (opc_thd - 2.0 * sn * rho) * inv_r
    E1 = (sn * thd - 2.0 * omc * rho) * inv_r
    c1 = _cross_rows(n, ad)
    c2 = _cross_rows(n, add)
    w = k1 * n
    w += k2 * ad
    w += k3 * c1
    al = A * n
    al += B * ad
    al += k2 * add
    al += E1 * c1
    al += k3 * c2
    q = np.empty((4, th.size))
    q[0] = ch
    np.multiply(sh, n, out=q[1:])
    return q, w, al


# ---------------------------------------------------------------------------------------------
# Orientation: cumulative B-spline on SO(3)
# ---------------------------------------------------------------------------------------------


def _so3_increments(quats: np.ndarray) -> np.ndarray:
    """(n, 4) -> (n, 3): ``Omega_0 = 0``, ``Omega_j = log(C_{j-1}^T C_j)`` (principal, so blind to
    the sign of q); at exactly 180 deg the axis sign follows the previous increment."""
    rel = _qmul(_qconj(quats[:-1]), quats[1:])
    om = np.zeros((quats.shape[0], 3))
    prev = np.zeros(3)
    for j, qr in enumerate(rel, start=1):
        w = _quat_to_rotvec(qr)
        if abs(qr[0]) < _ANGLE_EPS:  # a half turn: +pi and -pi about the axis are equal
            w = _canonical_sign(w[None])[0]
            if w @ prev < -_ANGLE_EPS:
                w = -w
        om[j] = w
        if w @ w > 0:
            prev = w
    return om


class _SO3Spline:
    """``R(t) = C_{i-p} prod_l exp(~B_{i-p+1+l}(t) Omega_{i-p+1+l})`` on each span."""

    def __init__(self, knots: np.ndarray, degree: int, omegas: np.ndarray, q0: np.ndarray) -> None:
        self.cum, first = bspline.cumulative_basis_polynomial(knots, degree)
        self.stack = self.cum.derivative_stack(2)
        qc = [q0]
        for om in omegas[1:]:
            qc.append(_qmul(qc[-1], _rotvec_to_quat(om)))
        self.base = np.array(qc)[first].T.copy()  # (4, S)
        om = omegas[first[:, None] + 1 + np.arange(degree)]  # (S, p, 3)
        angle = np.linalg.norm(om, axis=2)  # (S, p)
        axis = om / np.where(angle > 0, angle, 1.0)[..., None]
        # per level l: Omega (3, S), its angle (S,) and unit axis (3, S), for gathers by span
        self.omega = np.ascontiguousarray(om.transpose(1, 2, 0))
        self.angle = np.ascontiguousarray(angle.T)
        self.axis = np.ascontiguousarray(axis.transpose(1, 2, 0))

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``q`` (4, N), ``omega`` (3, N) [rad/s], ``alpha`` (3, N) [rad/s^2], world axes."""
        b, bd, bdd = self.cum.evaluate_rows(t, 2, self.stack)
        s = self.cum.span_index(t)
        q = self.base[:, s]
        w = np.zeros((3, t.size))
        al = np.zeros((3, t.size))
        for lev in range(self.omega.shape[0]):
            om = self.omega[lev][:, s]
            u = q[1:]
            # Omega in world axes: rotated by the product so far
            tq = _cross_rows(u, om)
            tq *= 2.0
            v = _cross_rows(u, tq)
            v += om
            v += q[0] * tq
            vd = bd[lev] * v
            al += bdd[lev] * v
            al += _cross_rows(w, vd)
            w += vd
            half = (0.5 * b[lev]) * self.angle[lev][s]
            ec, es = np.cos(half), np.sin(half)
            e = self.axis[lev][:, s]
            e *= es
            qn = np.empty_like(q)
            qn[0] = q[0] * ec - (u[0] * e[0] + u[1] * e[1] + u[2] * e[2])
            qv = _cross_rows(u, e)
            qv += q[0] * e
            qv += ec * u
            qn[1:] = qv
            q = qn
        return q, w, al


def _so3_through(
    knots: np.ndarray, degree: int, rest: int, tau: np.ndarray, quats: np.ndarray
) -> np.ndarray:
    """Increments ``Omega`` (n, 3) of a cumulative SO(3) spline on ``knots`` through ``quats``
    (M, 4) at ``tau`` (M,), at rest to order ``rest`` at both ends.

    Unknowns: ``Omega_{rest+1} .. Omega_{n-1-rest}`` (M - 1 of them); equations: the M - 1 targets
    after the first, ``log(R_i^T R(tau_i)) = 0``, solved by damped Newton iteration with the
    analytic Jacobian. The start is the approximating spline whose controls are the targets
    (ends repeated). If Newton fails from there, the targets are approached by continuation:
    ``R_i(s) = R_start(tau_i) exp(s log(R_start(tau_i)^T R_i))`` for s rising from 0 to 1.
    """
    n = tau.size + 2 * rest
    m = tau.size - 1
    N = bspline.basis_functions(knots, degree, tau[1:])
    Bt = np.cumsum(N[:, ::-1], axis=1)[:, ::-1]  # ~B_j at the sites, (m, n)
    R0 = _quat_to_matrix(quats[0])
    free = np.arange(rest + 1, n - rest)
    col = {j: k for k, j in enumerate(free)}

    def curve(om: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        phi = Bt[:, 1:, None] * om[None, 1:, :]
        E = _exp_so3(phi)
        R = np.broadcast_to(R0, (m, 3, 3))
        for j in range(n - 1):
            R = R @ E[:, j]
        return R, E, phi

    def residual(om: np.ndarray, Rt_T: np.ndarray, jac: bool) -> tuple[np.ndarray, np.ndarray]:
        R, E, phi = curve(om)
        e = _quat_to_rotvec(_matrix_to_quat(Rt_T @ R))
        J = np.zeros((m, 3, free.size, 3))
        if jac:
            lhs = _right_jacobian_inv(e)
            S = np.broadcast_to(np.eye(3), (m, 3, 3))
            for j in range(n - 1, 0, -1):
                if j in col:
                    Jr = _right_jacobian(phi[:, j - 1], -1.0) * Bt[:, j, None, None]
                    J[:, :, col[j], :] = lhs @ np.swapaxes(S, 1, 2) @ Jr
                S = E[:, j - 1] @ S
        return e, J.reshape(3 * m, 3 * free.size)

    def newton(om: np.ndarray, Rt_T: np.ndarray) -> tuple[np.ndarray, float]:
        e, J = residual(om, Rt_T, True)
        for _ in range(_NEWTON_MAX_ITER):
            if np.abs(e).max() < _NEWTON_TOL:
                break
            try:
                step = np.linalg.solve(J, -e.ravel()).reshape(-1, 3)
            except np.linalg.LinAlgError:
                break
            lam, e_norm = 1.0, np.linalg.norm(e)
            while lam > 1e-3:
                trial = om.copy()
                trial[free] += lam * step
                e_new, _ = residual(trial, Rt_T, False)
                if np.linalg.norm(e_new) < e_norm:
                    break
                lam *= 0.5
            else:
                break
            om = trial
            e, J = residual(om, Rt_T, True)
        return om, float(np.abs(e).max())

    ctrl = np.concatenate([np.repeat(quats[:1], rest, 0), quats, np.repeat(quats[-1:], rest, 0)])
    start = _so3_increments(ctrl)
    target_T = np.swapaxes(_quat_to_matrix(quats[1:]), 1, 2)
    om, err = newton(start, target_T)
    if err > _NEWTON_TOL:  # continuation from the start curve, with an adaptive step
        R_s = curve(start)[0]
        gap = _quat_to_rotvec(_matrix_to_quat(target_T @ R_s))  # R_s^T R_i = exp(-gap)
        om, s, ds = start, 0.0, 0.25
        while s < 1.0 and ds > 1.0 / 512:
            s_try = min(1.0, s + ds)
            Rs_T = np.swapaxes(R_s @ _exp_so3(-s_try * gap), 1, 2)
            om_try, err = newton(om, Rs_T)
            if err < _NEWTON_TOL:
                om, s, ds = om_try, s_try, ds * 1.5
            else:
                ds *= 0.5
        err = float(np.abs(residual(om, target_T, False)[0]).max()) if s >= 1.0 else np.inf
    if err > 1e-10:
        raise WaypointError(
            "the SO(3) path could not be made to pass through the orientations; add "
            "intermediate waypoints or use orientation='axis-angle'",
            field="waypoints",
            value=err,
        )
    return om


# ---------------------------------------------------------------------------------------------
# The path
# ---------------------------------------------------------------------------------------------


def _check_waypoints(waypoints: Any) -> tuple[Waypoint, ...]:
    if isinstance(waypoints, str | bytes) or not isinstance(waypoints, Sequence):
        raise WaypointError(
            f"expected a list of Waypoint, got {type(waypoints).__name__}",
            field="waypoints",
            value=waypoints,
        )
    for i, w in enumerate(waypoints):
        if not isinstance(w, Waypoint):
            raise WaypointError(
                f"expected a Waypoint, got {type(w).__name__} {w!r}",
                field=f"waypoints[{i}]",
                value=w,
            )
    if len(waypoints) < 2:
        raise WaypointError(
            f"a path needs at least two waypoints, got {len(waypoints)}",
            field="waypoints",
            value=len(waypoints),
        )
    return tuple(waypoints)


def _check_choice(value: Any, name: str, choices: Sequence[Any]) -> Any:
    if isinstance(value, bool) != isinstance(choices[0], bool) or value not in choices:
        raise InputError(
            f"{name} must be one of {', '.join(repr(c) for c in choices)}, got {value!r}",
            value=value,
            field=name,
        )
    return value


class BSplinePath:
    """The 6-DoF tool path through (``through=True``) or near (the paper) the waypoints.

    Args:
        waypoints: at least two :class:`Waypoint` (positions [m], ``q_world_tool``).
        duration: T_end [s]; default 12 s, or the last waypoint's time when times are given.
        through: pass exactly through every waypoint at its time (times spread by the
            centripetal rule of distance and rotation angle where not given), instead of the
            paper's approximating spline.
        orientation: ``"axis-angle"`` (paper §3.2) or ``"so3"`` (cumulative B-spline on SO(3)).
        degree: spline degree, 2 to 7 (the paper: 4). The path is C^(degree-1); at both ends the
            velocity and acceleration (and the jerk for degree >= 4) are zero.

    Raises:
        WaypointError: bad waypoints or times; InputError: bad arguments.
    """

    def __init__(
        self,
        waypoints: Sequence[Waypoint],
        duration: float | None = None,
        through: bool = False,
        orientation: str = "axis-angle",
        degree: int = 4,
    ) -> None:
        wps = _check_waypoints(waypoints)
        self._through = bool(_check_choice(through, "through", (False, True)))
        self._orientation = str(_check_choice(orientation, "orientation", ORIENTATION_MODES))
        if isinstance(degree, bool) or not isinstance(degree, int | np.integer):
            raise InputError(
                f"degree must be an integer, got {degree!r}", value=degree, field="degree"
            )
        self._degree = p = int(
            _check_choice(int(degree), "degree", range(MIN_PATH_DEGREE, MAX_PATH_DEGREE + 1))
        )
        self._duration = T = _check_times(wps, _check_duration(duration), self._through)
        self._waypoints = wps
        pos = np.array([w.position for w in wps])
        quats = np.array([w.quat_wxyz for w in wps])
        so3 = self._orientation == "so3"
        rest = min(p - 1, 3)
        chans = pos if so3 else np.hstack([pos, _axis_angle_targets(quats)])
        if self._through:
            self._times: np.ndarray | None = _resolve_times(wps, T, pos, quats)
            knots, ctrl = bspline.interpolate_rest_to_rest(self._times, chans, p, rest)
            self._pp = bspline.PiecewisePolynomial.from_bspline(knots, ctrl, p)
        else:
            self._times = None
            ctrl = bspline.repeat_end_points(chans, p)
            knots = bspline.uniform_knots(ctrl.shape[0], p, T)
            self._pp = bspline.PiecewisePolynomial.from_matrix_form(ctrl, p, T)
        self._knots, self._ctrl = knots, ctrl
        self._stack = self._pp.derivative_stack(3)
        # the columns sampling needs: position derivatives 0-3, then orientation channels 0-2
        D = chans.shape[1]
        cols = [k * D + d for k in range(4) for d in range(3)]
        cols += [k * D + d for k in range(3) for d in range(3, D)]
        self._sample_stack = np.ascontiguousarray(self._stack[:, :, cols])
        if so3:
            if self._through:
                om = _so3_through(knots, p, rest, self._times, quats)
            else:
                om = _so3_increments(bspline.repeat_end_points(quats, p))
            self._so3: _SO3Spline | None = _SO3Spline(knots, p, om, quats[0])
            self._sign = 1.0
        else:
            self._so3 = None
            self._check_axis()
            c0 = ctrl[0, 3:]
            q0 = np.concatenate([[np.cos(c0[0] / 2)], np.sin(c0[0] / 2) * c0[1:]])
            self._sign = 1.0 if q0 @ quats[0] >= 0 else -1.0

    def _check_axis(self) -> None:
        u = np.linspace(0.0, 1.0, 65)
        b = self._pp.breaks
        t = (b[:-1, None] + (b[1:] - b[:-1])[:, None] * u[None, :]).ravel()
        axis = self._pp.evaluate(t, 0)[0][:, 4:]
        norm = np.linalg.norm(axis, axis=1)
        k = int(np.argmin(norm))
        if norm[k] < AXIS_NORM_MIN:
            raise WaypointError(
                f"with orientation='axis-angle' the interpolated rotation axis shrinks to "
                f"{norm[k]:.3g} at t = {t[k]:.4g} s (the targets' axes oppose each other): use "
                "orientation='so3' or add waypoints",
                field="waypoints",
                value=float(norm[k]),
            )

    # -- properties -------------------------------------------------------------------------

    @property
    def waypoints(self) -> tuple[Waypoint, ...]:
        return self._waypoints

    @property
    def duration(self) -> float:
        """T_end [s]."""
        return self._duration

    @property
    def through(self) -> bool:
        return self._through

    @property
    def orientation(self) -> str:
        return self._orientation

    @property
    def degree(self) -> int:
        return self._degree

    @property
    def waypoint_times(self) -> np.ndarray | None:
        """(M,) when the path passes each waypoint [s] (``through=True``), else ``None``."""
        return None if self._times is None else self._times.copy()

    @property
    def knots(self) -> np.ndarray:
        """The knot vector [s]: uniform (matrix form) or clamped (``through=True``)."""
        return self._knots.copy()

    @property
    def control_points(self) -> np.ndarray:
        """(n, 3) position control points [m], world axes (Eq. 8 for the paper)."""
        return self._ctrl[:, :3].copy()

    @property
    def n_segments(self) -> int:
        """Number of polynomial spans (the paper's N_G = 5)."""
        return int(self._pp.coeffs.shape[0])

    def __repr__(self) -> str:
        return (
            f"BSplinePath({len(self._waypoints)} waypoints, duration={self._duration:g} s, "
            f"through={self._through}, orientation={self._orientation!r}, degree={self._degree})"
        )

    # -- sampling ---------------------------------------------------------------------------

    def sample(self, dt: float = 1e-3) -> PathSamples:
        """The path every ``dt`` [s] from 0 to the duration, both ends included (Eq. 11: 12,001
        samples for the paper). If ``dt`` does not divide the duration the last step is shorter."""
        if (
            isinstance(dt, bool)
            or not isinstance(dt, int | float | np.number)
            or not np.isfinite(dt)
            or dt <= 0
        ):
            raise InputError(
                f"dt must be a finite number > 0 [s], got {dt!r}", value=dt, field="dt"
            )
        T = self._duration
        n = int(np.floor(T / dt + 1e-9))
        t = np.arange(n + 1) * float(dt)
        if T - t[-1] > 1e-9 * T:
            t = np.append(t, T)
        else:
            t[-1] = T
        return self._evaluate(t)

    def at(self, times: Any) -> PathSamples:
        """The path at ``times`` [s] (scalar or (N,), any order, within [0, duration]); a scalar
        gives N = 1."""
        t = as_finite_array(times, "times").reshape(-1)
        T = self._duration
        slack = 1e-9 * T
        bad = np.flatnonzero((t < -slack) | (t > T + slack))
        if bad.size:
            raise InputError(
                f"times must lie in [0, {T:g}] s, got {t[int(bad[0])]:g}",
                value=times,
                field="times",
            )
        return self._evaluate(np.clip(t, 0.0, T))

    def _evaluate(self, t: np.ndarray) -> PathSamples:
        # rows: position, velocity, acceleration, jerk (4 x 3), quat_wxyz (4), omega, alpha (3 + 3),
        # filled in chunks so that the temporaries stay small and in cache
        out = np.empty((22, t.size))
        for a in range(0, t.size, _CHUNK):
            tc = t[a : a + _CHUNK]
            b = a + tc.size
            raw = self._pp.evaluate_stack(tc, self._sample_stack)
            out[:12, a:b] = raw[:12]
            if self._so3 is not None:
                q, w, al = self._so3.evaluate(tc)
            else:
                q, w, al = _axis_angle_eval(raw[12:16], raw[16:20], raw[20:24])
                q *= self._sign
            out[12:16, a:b] = q
            out[16:19, a:b] = w
            out[19:22, a:b] = al
        return PathSamples(
            t=t,
            position=out[0:3].T,
            velocity=out[3:6].T,
            acceleration=out[6:9].T,
            jerk=out[9:12].T,
            quat_wxyz=out[12:16].T,
            angular_velocity=out[16:19].T,
            angular_acceleration=out[19:22].T,
        )
