"""The paper's orientation method (§3.2): every target as an angle and an axis (Eqs. 14-17).

Each target ``q_world_tool`` becomes ``[theta, v]`` (angle [rad], unit axis in world axes,
:func:`axis_angle_targets`); the four numbers are splined like the position; at each time the
axis ``a(t)`` is renormalised and Eq. 14 converts back (:func:`axis_angle_eval`), with the tool's
true angular velocity and acceleration. The method depends on the world frame and fails where
the interpolated axis passes through zero (:func:`check_axis_norm`).
"""

from __future__ import annotations

import numpy as np

from longarm.errors import WaypointError
from longarm.geometry.rotations import canonical_axis_sign, cross_rows

__all__ = ["ANGLE_EPS", "AXIS_NORM_MIN", "axis_angle_eval", "axis_angle_targets", "check_axis_norm"]

#: The interpolated axis of the paper's method may not shrink below this length.
AXIS_NORM_MIN = 1e-3
#: [rad] an angle this small is "no rotation" (the axis is undefined).
ANGLE_EPS = 1e-12


def axis_angle_targets(quat_wxyz: np.ndarray) -> np.ndarray:
    """(M, 4) unit ``q_world_tool`` -> (M, 4) ``[theta, vx, vy, vz]`` (Eqs. 15-17), continuous.

    Each axis takes the sign that keeps it within 90 deg of the previous one (``(theta, v)`` and
    ``(-theta, -v)`` are the same rotation), each angle [rad] is unwrapped by 2 pi to the one
    nearest the previous angle, and a target with no rotation borrows its neighbour's axis.
    """
    quats = np.asarray(quat_wxyz, dtype=np.float64).reshape(-1, 4)
    q = np.where(quats[:, :1] < 0, -quats, quats)
    s = np.linalg.norm(q[:, 1:], axis=1)
    theta = 2.0 * np.arctan2(s, q[:, 0])
    rotating = theta > ANGLE_EPS
    out = np.zeros((q.shape[0], 4))
    if not np.any(rotating):
        out[:, 3] = 1.0
        return out
    k0 = int(np.flatnonzero(rotating)[0])
    axes = q[:, 1:] / np.where(rotating, s, 1.0)[:, None]
    half_turn = np.abs(theta - np.pi) < ANGLE_EPS  # q = [0, v] and [0, -v]: v's sign is free
    if np.any(half_turn):
        axes[half_turn] = canonical_axis_sign(axes[half_turn])
    prev_v, prev_th = axes[k0], 0.0
    for i in range(q.shape[0]):
        if rotating[i]:
            v, th = axes[i], theta[i]
            if v @ prev_v < -ANGLE_EPS:
                v, th = -v, -th
        else:
            v, th = prev_v, 0.0
        th += 2.0 * np.pi * np.floor((prev_th - th) / (2.0 * np.pi) + 0.5)
        out[i, 0], out[i, 1:] = th, v
        prev_v, prev_th = v, th
    return out


def axis_angle_eval(
    c: np.ndarray, cd: np.ndarray, cdd: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eq. 14 with the axis renormalised, and the tool's true angular rates (world axes).

    ``c, cd, cdd`` (4, N): the splined ``[theta, a]`` (``a`` the unnormalised axis) and its first
    two time derivatives, one row per channel. With ``n = a/|a|`` and ``R = exp(theta [n]x)``:

    * ``omega = theta' n + sin(theta) n' + (1 - cos(theta)) n x n'``,
    * ``alpha = theta'' n + (1 + cos(theta)) theta' n' + sin(theta) n''
      + sin(theta) theta' n x n' + (1 - cos(theta)) n x n''``,

    expanded in ``n, a', a'', n x a', n x a''`` so that most of the work is on scalars (the
    unexpanded form is the reference in the tests). Returns ``quat_wxyz`` (4, N), ``omega``
    (3, N) [rad/s] and ``alpha`` (3, N) [rad/s^2].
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
    c1 = cross_rows(n, ad)
    c2 = cross_rows(n, add)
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


def check_axis_norm(t: np.ndarray, axis: np.ndarray) -> None:
    """Refuse an interpolated axis ``axis`` (N, 3) at times ``t`` (N,) [s] that shrinks below
    :data:`AXIS_NORM_MIN` (there Eq. 14's renormalisation, and the rates, blow up).

    Raises:
        WaypointError: ``field="waypoints"``, with the shortest length and where it occurs.
    """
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
