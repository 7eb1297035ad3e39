"""The orientation as a cumulative B-spline on SO(3), and its through-the-targets solve.

``R(t) = C_0 prod_j exp(~B_j(t) Omega_j)`` (Kim, Kim & Shin 1995), with ``~B_j`` the cumulative
basis (:func:`longarm.path.bspline.cumulative_basis_polynomial`) and ``Omega_j`` the increments
between consecutive control orientations. Unit by construction, independent of the world frame,
C^(p-1), at rest where the basis is, blind to ``q`` versus ``-q``.

* :func:`so3_increments`: the increments of given control orientations (the approximating
  spline, the paper's targets with repeated ends).
* :func:`so3_through`: the increments that make the spline pass through targets at given times,
  by damped Newton iteration with the analytic Jacobian (continuation when needed).
* :class:`SO3Spline`: evaluation with the tool's angular velocity and acceleration (world axes),
  span by span; increments that are exactly zero (the repeated end orientations) are skipped,
  which is exact (``exp(0) = I``) and, for the paper's path, skips 12 of 20 factors.
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import BSpline

from longarm.errors import WaypointError
from longarm.geometry.rotations import (
    canonical_axis_sign,
    cross_rows,
    exp_so3,
    matrix_to_quat_wxyz,
    quat_wxyz_conjugate,
    quat_wxyz_multiply,
    quat_wxyz_rotate,
    quat_wxyz_to_matrix,
    quat_wxyz_to_rotvec,
    right_jacobian_so3,
    right_jacobian_so3_inv,
    rotvec_to_quat_wxyz,
)
from longarm.path import bspline
from longarm.path.orientation import ANGLE_EPS

__all__ = ["NEWTON_MAX_ITER", "NEWTON_TOL", "SO3Spline", "so3_increments", "so3_through"]

#: [rad] residual at which the through-targets solve stops.
NEWTON_TOL = 1e-13
NEWTON_MAX_ITER = 60
#: [rad] a through-targets solve that ends above this residual is refused.
THROUGH_FAIL_TOL = 1e-10


def so3_increments(quat_wxyz: np.ndarray) -> np.ndarray:
    """(n, 4) control orientations -> (n, 3) increments [rad]: ``Omega_0 = 0``,
    ``Omega_j = log(C_{j-1}^T C_j)`` (principal, so blind to the sign of q); at exactly 180 deg
    the axis sign follows the previous increment."""
    rel = quat_wxyz_multiply(quat_wxyz_conjugate(quat_wxyz[:-1]), quat_wxyz[1:]).reshape(-1, 4)
    om = np.zeros((quat_wxyz.shape[0], 3))
    prev = np.zeros(3)
    for j, qr in enumerate(rel, start=1):
        w = quat_wxyz_to_rotvec(qr)
        if abs(qr[0]) < ANGLE_EPS:  # a half turn: +pi and -pi about the axis are equal
            w = canonical_axis_sign(w)[0]
            if w @ prev < -ANGLE_EPS:
                w = -w
        om[j] = w
        if w @ w > 0:
            prev = w
    return om


class SO3Spline:
    """``R(t) = C_{i-p} prod_l exp(~B_{i-p+1+l}(t) Omega_{i-p+1+l})`` on each span.

    Args:
        knots: the knot vector [s]; degree: ``p``.
        omegas: (n, 3) increments [rad] (``omegas[0]`` unused); q0_wxyz: ``C_0``.
    """

    def __init__(
        self, knots: np.ndarray, degree: int, omegas: np.ndarray, q0_wxyz: np.ndarray
    ) -> None:
        self.cum, first = bspline.cumulative_basis_polynomial(knots, degree)
        self.degree = p = int(degree)
        self.stack = self.cum.derivative_stack(2)  # (S, p+1, 3p): ~B, ~B', ~B'' of the p levels
        qc = [np.asarray(q0_wxyz, dtype=np.float64)]
        for om in omegas[1:]:
            qc.append(quat_wxyz_multiply(qc[-1], rotvec_to_quat_wxyz(om)))
        base = np.array(qc)[first]  # (S, 4): C_{i-p} of each span
        # per span: its base and its non-zero levels (l, Omega, |Omega|, unit axis); for the
        # first level, Omega in world axes and base ⊗ [0, axis], both constant on the span
        self._spans: list[tuple[np.ndarray, list[tuple[int, np.ndarray, float, np.ndarray]]]] = []
        self._first: list[tuple[np.ndarray, np.ndarray] | None] = []
        for s in range(first.size):
            levels = []
            for lev in range(p):
                om = np.asarray(omegas[first[s] + 1 + lev], dtype=np.float64)
                angle = float(np.sqrt(om @ om))
                if angle > 0.0:
                    levels.append((lev, om, angle, om / angle))
            self._spans.append((base[s], levels))
            if levels:
                _, om, _, axis = levels[0]
                qa = quat_wxyz_multiply(base[s], np.concatenate([[0.0], axis]))
                self._first.append((quat_wxyz_rotate(base[s], om), qa))
            else:
                self._first.append(None)

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """At sorted times ``t`` (N,) [s]: ``quat_wxyz`` (4, N), ``omega`` (3, N) [rad/s] and
        ``alpha`` (3, N) [rad/s^2], world axes.

        With ``v_l`` the increment ``Omega_l`` in world axes (rotated by the product of the
        factors before it): ``omega = sum_l ~B_l' v_l`` and
        ``alpha = sum_l (~B_l'' v_l + omega_{<l} x ~B_l' v_l)``.
        """
        p = self.degree
        vals = self.cum.evaluate_stack(t, self.stack)
        b, bd, bdd = vals[:p], vals[p : 2 * p], vals[2 * p :]
        bounds = self.cum.span_bounds(t)
        q = np.empty((4, t.size))
        w = np.zeros((3, t.size))
        al = np.zeros((3, t.size))
        for s, (base, levels) in enumerate(self._spans):
            lo, hi = bounds[s], bounds[s + 1]
            if lo == hi:
                continue
            first = self._first[s]
            if first is None:
                q[:, lo:hi] = base[:, None]
                continue
            lev, _, angle, _ = levels[0]
            v, qa = first
            half = (0.5 * angle) * b[lev, lo:hi]
            Q = np.multiply.outer(base, np.cos(half))
            Q += np.multiply.outer(qa, np.sin(half))
            W = np.multiply.outer(v, bd[lev, lo:hi])
            A = np.multiply.outer(v, bdd[lev, lo:hi])
            for lev, om, angle, axis in levels[1:]:
                q0, u = Q[0], Q[1:]
                col = om[:, None]
                tq = cross_rows(u, col)
                tq *= 2.0
                vv = cross_rows(u, tq)
                vv += col
                vv += q0 * tq
                vd = bd[lev, lo:hi] * vv
                A += bdd[lev, lo:hi] * vv
                A += cross_rows(W, vd)
                W += vd
                half = (0.5 * angle) * b[lev, lo:hi]
                ec, es = np.cos(half), np.sin(half)
                ax = axis[:, None]
                u_ax = u[0] * axis[0] + u[1] * axis[1] + u[2] * axis[2]
                Qn = np.empty_like(Q)
                Qn[0] = q0 * ec - u_ax * es
                qv = cross_rows(u, ax)
                qv += q0 * ax
                qv *= es
                qv += ec * u
                Qn[1:] = qv
                Q = Qn
            q[:, lo:hi] = Q
            w[:, lo:hi] = W
            al[:, lo:hi] = A
        return q, w, al


def so3_through(
    knots: np.ndarray, degree: int, rest: int, tau: np.ndarray, quat_wxyz: np.ndarray
) -> np.ndarray:
    """Increments ``Omega`` (n, 3) [rad] of a cumulative SO(3) spline on ``knots`` through the
    targets ``quat_wxyz`` (M, 4) at the times ``tau`` (M,) [s], at rest to order ``rest`` at both
    ends.

    Unknowns: ``Omega_{rest+1} .. Omega_{n-1-rest}`` (M - 1 of them); equations: the M - 1 targets
    after the first, ``log(R_i^T R(tau_i)) = 0``, solved by damped Newton iteration with the
    analytic Jacobian. The start is the approximating spline whose controls are the targets
    (ends repeated). If Newton fails from there, the targets are approached by continuation:
    ``R_i(s) = R_start(tau_i) exp(s log(R_start(tau_i)^T R_i))`` for s rising from 0 to 1.

    Raises:
        WaypointError: the solve does not converge (``field="waypoints"``).
    """
    n = tau.size + 2 * rest
    m = tau.size - 1
    N = BSpline.design_matrix(tau[1:], knots, degree).toarray()  # (m, n)
    Bt = np.cumsum(N[:, ::-1], axis=1)[:, ::-1]  # ~B_j at the sites, (m, n)
    R0 = quat_wxyz_to_matrix(quat_wxyz[0])
    free = np.arange(rest + 1, n - rest)
    col = {int(j): k for k, j in enumerate(free)}

    def log_rows(R: np.ndarray) -> np.ndarray:
        return quat_wxyz_to_rotvec(matrix_to_quat_wxyz(R)).reshape(-1, 3)

    def curve(om: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        phi = Bt[:, 1:, None] * om[None, 1:, :]
        E = exp_so3(phi.reshape(-1, 3)).reshape(m, n - 1, 3, 3)
        R = np.broadcast_to(R0, (m, 3, 3))
        for j in range(n - 1):
            R = R @ E[:, j]
        return R, E, phi

    def residual(om: np.ndarray, Rt_T: np.ndarray, jac: bool) -> tuple[np.ndarray, np.ndarray]:
        R, E, phi = curve(om)
        e = log_rows(Rt_T @ R)
        J = np.zeros((m, 3, free.size, 3))
        if jac:
            lhs = right_jacobian_so3_inv(e).reshape(m, 3, 3)
            S = np.broadcast_to(np.eye(3), (m, 3, 3))
            for j in range(n - 1, 0, -1):
                if j in col:
                    Jr = right_jacobian_so3(phi[:, j - 1]).reshape(m, 3, 3) * Bt[:, j, None, None]
                    J[:, :, col[j], :] = lhs @ np.swapaxes(S, 1, 2) @ Jr
                S = E[:, j - 1] @ S
        return e, J.reshape(3 * m, 3 * free.size)

    def newton(om: np.ndarray, Rt_T: np.ndarray) -> tuple[np.ndarray, float]:
        e, J = residual(om, Rt_T, True)
        for _ in range(NEWTON_MAX_ITER):
            if np.abs(e).max() < NEWTON_TOL:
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

    ends = (np.repeat(quat_wxyz[:1], rest, 0), quat_wxyz, np.repeat(quat_wxyz[-1:], rest, 0))
    start = so3_increments(np.concatenate(ends))
    target_T = np.swapaxes(quat_wxyz_to_matrix(quat_wxyz[1:]).reshape(m, 3, 3), 1, 2)
    om, err = newton(start, target_T)
    if err > NEWTON_TOL:  # continuation from the start curve, with an adaptive step
        R_s = curve(start)[0]
        gap = log_rows(target_T @ R_s)  # R_s^T R_i = exp(-gap)
        om, s, ds = start, 0.0, 0.25
        while s < 1.0 and ds > 1.0 / 512:
            s_try = min(1.0, s + ds)
            Rs_T = np.swapaxes(R_s @ exp_so3(-s_try * gap).reshape(m, 3, 3), 1, 2)
            om_try, err = newton(om, Rs_T)
            if err < NEWTON_TOL:
                om, s, ds = om_try, s_try, ds * 1.5
            else:
                ds *= 0.5
        err = float(np.abs(residual(om, target_T, False)[0]).max()) if s >= 1.0 else np.inf
    if err > THROUGH_FAIL_TOL:
        raise WaypointError(
            f"orientation='so3' with through=True: the path could not be made to pass through "
            f"the waypoints' orientations (residual {err:.3g} rad); add intermediate waypoints or "
            "use orientation='axis-angle'",
            field="waypoints",
            value=err,
        )
    return om
