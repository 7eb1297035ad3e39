"""numba code of :mod:`longarm.ik.jit` (imported by it on the first IK call, never with longarm).

The functions are compiled on their first call and cached on disk (``cache=True``); when numba
finds no writable cache location it raises at decoration, and they are compiled in memory.
"""

from __future__ import annotations

import math

import numba

from longarm.ik.branches import (
    _TWO_PI,
    SINGULAR_SIN_TOL,
    IKFailure,
    Singularity,
)

__all__ = ["batch", "one"]

_OK = int(IKFailure.OK)
_FAR = int(IKFailure.WRIST_TOO_FAR)
_CLOSE = int(IKFailure.WRIST_TOO_CLOSE)
_OUTSIDE = int(IKFailure.OUTSIDE_LIMITS)
_F_SHOULDER = int(Singularity.SHOULDER)
_F_ELBOW = int(Singularity.ELBOW)
_F_WRIST = int(Singularity.WRIST)


def _jit(f):
    try:
        return numba.njit(cache=True, nogil=True)(f)
    except RuntimeError:  # no writable cache location (read-only package, no user cache)
        return numba.njit(cache=False, nogil=True)(f)


@_jit
def _pose(T, c, q2, ref0, ref4, enforce, residual, q, f, u):
    """The scalar kernel (:meth:`longarm.ik.scalar.ScalarKernel.solve`) on one pose, written
    into q (8, 7), f (3, 8), u (4, 8). ``c``: offsets (0-6), d1, L2, L3, L4, d7 (7-11), the
    reach, shoulder and shoulder-lock tolerances (12-14), lower (15-21) and upper (22-28)
    limits with the margin of the within-limits test, the wrist lock (29). Returns the number of
    valid slots."""
    pi = math.pi
    two_pi = _TWO_PI
    nan = math.nan
    off0, off1, off2, off3, off4, off5, off6 = c[0], c[1], c[2], c[3], c[4], c[5], c[6]
    d1, L2, L3, L4, d7 = c[7], c[8], c[9], c[10], c[11]
    reach_tol, shoulder_tol, shoulder_lock = c[12], c[13], c[14]
    wrist_lock = c[29]
    r00, r01, r02, px = T[0, 0], T[0, 1], T[0, 2], T[0, 3]
    r10, r11, r12, py = T[1, 0], T[1, 1], T[1, 2], T[1, 3]
    r20, r21, r22, pz = T[2, 0], T[2, 1], T[2, 2], T[2, 3]
    ax, ay, az = px - d7 * r02, py - d7 * r12, pz - d7 * r22
    r = math.sqrt(ax * ax + ay * ay)
    if r < shoulder_lock:
        th1f = ref0 + off0
        c1f, s1f = math.cos(th1f), math.sin(th1f)
    else:
        th1f, c1f, s1f = math.atan2(ay, ax), ax / r, ay / r
    sflag = _F_SHOULDER if r < shoulder_tol else 0
    th2 = q2 + off1
    L2c2, L2s2 = L2 * math.cos(th2), L2 * math.sin(th2)
    q2_in = c[16] <= q2 <= c[23]
    dy = (d1 - az) - L2s2
    L34, two34 = L3 + L4, 2.0 * L3 * L4
    dL = abs(L3 - L4)
    # residual terms, set where used (typed here for numba)
    g0 = g1 = g2 = h0 = h1 = h2 = u0 = v = 0.0
    e0 = e1 = M00 = M01 = M02 = M10 = M11 = M12 = 0.0
    n_valid = 0
    for shoulder in range(2):
        if shoulder:
            th1, c1, s1 = th1f + pi, -c1f, -s1f
        else:
            th1, c1, s1 = th1f, c1f, s1f
        dx = (ax * c1 + ay * s1) - L2c2
        D = math.sqrt(dx * dx + dy * dy)
        far = D - L34
        close = dL - D
        exc = far if far > close else close
        if exc < 0.0:
            exc = 0.0
        k0 = 4 * shoulder
        if not exc <= reach_tol:
            why = _FAR if far > 0 else _CLOSE
            for k in range(k0, k0 + 4):
                for j in range(7):
                    q[k, j] = nan
                f[0, k] = f[1, k] = nan
                f[2, k] = exc
                u[0, k] = 0
                u[1, k] = why
                u[2, k] = 0
                u[3, k] = 0
            continue
        t = L34 - D
        heron = (D + L3 + L4) * (t if t > 0.0 else 0.0)
        t = D - L3 + L4
        heron *= t if t > 0.0 else 0.0
        t = D + L3 - L4
        heron *= t if t > 0.0 else 0.0
        s4 = math.sqrt(heron) / two34
        c4 = (D * D - L3 * L3 - L4 * L4) / two34
        c4 = -1.0 if c4 < -1.0 else 1.0 if c4 > 1.0 else c4
        h4 = math.sqrt(s4 * s4 + c4 * c4)
        Ds = D if D > 1e-300 else 1e-300
        psi, cpsi, spsi = math.atan2(dy, dx), dx / Ds, dy / Ds
        th4_abs, s4, c4 = math.atan2(s4, c4), s4 / h4, c4 / h4
        eflag = sflag | (_F_ELBOW if s4 < SINGULAR_SIN_TOL else 0)
        m00, m02 = c1 * r00 + s1 * r10, c1 * r02 + s1 * r12
        m10, m12 = c1 * r10 - s1 * r00, c1 * r12 - s1 * r02
        q1 = th1 - off0
        if not -3.0 < q1 < 3.0:
            q1 -= two_pi * math.ceil((q1 - pi) / two_pi)
        in1 = q2_in and c[15] <= q1 <= c[22]
        if residual:
            t = q1 + off0
            C1, S1 = math.cos(t), math.sin(t)
            g0, g1, g2 = C1 * r00 + S1 * r10, C1 * r01 + S1 * r11, C1 * r02 + S1 * r12
            h0, h1, h2 = C1 * r10 - S1 * r00, C1 * r11 - S1 * r01, C1 * r12 - S1 * r02
            u0 = C1 * px + S1 * py
            v = S1 * px - C1 * py
        bx, by_abs = L3 + L4 * c4, L4 * s4
        hb = math.sqrt(bx * bx + by_abs * by_abs)
        cb, sb_, cs, ss = cpsi * bx, spsi * bx, cpsi * by_abs, spsi * by_abs
        for elbow in range(2):  # elbow up, down
            sign = 1.0 if (elbow == 0) == (shoulder == 0) else -1.0
            th4 = sign * th4_abs
            if sign > 0.0:
                q3 = ((psi - math.atan2(by_abs, bx)) - th2) - off2
                ux, uy = (cb + ss) / hb, (sb_ - cs) / hb
                cp, sp = ux * c4 - uy * s4, uy * c4 + ux * s4
            else:
                q3 = ((psi - math.atan2(-by_abs, bx)) - th2) - off2
                ux, uy = (cb - ss) / hb, (sb_ + cs) / hb
                cp, sp = ux * c4 + uy * s4, uy * c4 - ux * s4
            w02, w12, w22 = cp * m02 - sp * r22, -sp * m02 - cp * r22, m12
            w00, w10, w20 = cp * m00 - sp * r20, -sp * m00 - cp * r20, m10
            sb = math.sqrt(w02 * w02 + w12 * w12)
            if sb < wrist_lock:  # held: q6 is the tilt along the reference q5, signed
                a = ref4 + off4
                ca, sa = math.cos(a), math.sin(a)
                sh6 = ca * w02 + sa * w12
            else:
                a, ca, sa, sh6 = math.atan2(w12, w02), w02 / sb, w12 / sb, sb
            b = math.atan2(sh6, w22)
            cc = math.atan2(ca * w10 - sa * w00, w22 * (ca * w00 + sa * w10) - sh6 * w20)
            q4 = th4 - off3
            if not -3.0 < q3 < 3.0:
                q3 -= two_pi * math.ceil((q3 - pi) / two_pi)
            if not -3.0 < q4 < 3.0:
                q4 -= two_pi * math.ceil((q4 - pi) / two_pi)
            in4 = in1 and c[17] <= q3 <= c[24] and c[18] <= q4 <= c[25]
            flag = eflag | (_F_WRIST if sb < SINGULAR_SIN_TOL else 0)
            if residual:
                t23 = (q2 + off1) + (q3 + off2)
                t = t23 + (q4 + off3)
                cf, sf = math.cos(t), math.sin(t)
                uu = ((L2 * math.cos(q2 + off1) + L3 * math.cos(t23)) + L4 * cf) - u0
                dz = (d1 - ((L2 * math.sin(q2 + off1) + L3 * math.sin(t23)) + L4 * sf)) - pz
                e0, e1 = cf * uu - sf * dz, -sf * uu - cf * dz
                M00, M01, M02 = cf * g0 - sf * r20, cf * g1 - sf * r21, cf * g2 - sf * r22
                M10, M11, M12 = -sf * g0 - cf * r20, -sf * g1 - cf * r21, -sf * g2 - cf * r22
            for wrist in range(2):
                k = k0 + 2 * elbow + wrist
                if wrist == 0:
                    q5, q6, q7 = a - off4, b - off5, cc - off6
                else:
                    q5, q6, q7 = a + (pi - off4), -b - off5, cc + (pi - off6)
                if not -3.0 < q5 < 3.0:
                    q5 -= two_pi * math.ceil((q5 - pi) / two_pi)
                if not -3.0 < q6 < 3.0:
                    q6 -= two_pi * math.ceil((q6 - pi) / two_pi)
                if not -3.0 < q7 < 3.0:
                    q7 -= two_pi * math.ceil((q7 - pi) / two_pi)
                inside = (
                    in4 and c[19] <= q5 <= c[26] and c[20] <= q6 <= c[27] and c[21] <= q7 <= c[28]
                )
                f[2, k] = exc
                u[2, k] = flag
                u[3, k] = 1 if inside else 0
                if enforce and not inside:
                    for j in range(7):
                        q[k, j] = nan
                    f[0, k] = f[1, k] = nan
                    u[0, k] = 0
                    u[1, k] = _OUTSIDE
                    continue
                q[k, 0], q[k, 1], q[k, 2], q[k, 3] = q1, q2, q3, q4
                q[k, 4], q[k, 5], q[k, 6] = q5, q6, q7
                u[0, k] = 1
                u[1, k] = _OK
                n_valid += 1
                if not residual:
                    f[0, k] = f[1, k] = nan
                    continue
                t = q5 + off4
                c5, s5 = math.cos(t), math.sin(t)
                t = q6 + off5
                c6, s6 = math.cos(t), math.sin(t)
                t = q7 + off6
                c7, s7 = math.cos(t), math.sin(t)
                ex, ey, ez = e0 + d7 * (c5 * s6), e1 + d7 * (s5 * s6), v + d7 * c6
                f[0, k] = math.sqrt(ex * ex + ey * ey + ez * ez)
                a0, a1, a2 = c5 * M00 + s5 * M10, c5 * M01 + s5 * M11, c5 * M02 + s5 * M12
                b0, b1, b2 = c5 * M10 - s5 * M00, c5 * M11 - s5 * M01, c5 * M12 - s5 * M02
                N00, N01 = a0 * c7 - a1 * s7, a0 * s7 + a1 * c7
                N10, N11 = b0 * c7 - b1 * s7, b0 * s7 + b1 * c7
                N20, N21 = h0 * c7 - h1 * s7, h0 * s7 + h1 * c7
                x = s6 * N01 + c6 * N21 - b2
                y = c6 * (a2 - N20) - s6 * (h2 + N00)
                z = N10 - c6 * N01 + s6 * N21
                tr = c6 * (N00 + h2) + s6 * (a2 - N20) + N11
                f[1, k] = math.atan2(0.5 * math.sqrt(x * x + y * y + z * z), 0.5 * (tr - 1.0))
    return n_valid


@_jit
def one(T, tol, c, q2, ref0, ref4, enforce, residual, q, f, u):
    """One pose T (4, 4): the number of valid slots, or -1 (nothing written) if T is not
    certainly a valid pose (the checks of ``ScalarKernel.accept``)."""
    a, b, cc, x = T[0, 0], T[0, 1], T[0, 2], T[0, 3]
    d, e, ff, y = T[1, 0], T[1, 1], T[1, 2], T[1, 3]
    g, h, i, z = T[2, 0], T[2, 1], T[2, 2], T[2, 3]
    s = a + b + cc + x + d + e + ff + y + g + h + i + z + T[3, 0] + T[3, 1] + T[3, 2] + T[3, 3]
    if not math.isfinite(s):
        return -1
    if not (
        -tol <= T[3, 0] <= tol
        and -tol <= T[3, 1] <= tol
        and -tol <= T[3, 2] <= tol
        and -tol <= T[3, 3] - 1.0 <= tol
        and -tol <= a * a + d * d + g * g - 1.0 <= tol
        and -tol <= b * b + e * e + h * h - 1.0 <= tol
        and -tol <= cc * cc + ff * ff + i * i - 1.0 <= tol
        and -tol <= a * b + d * e + g * h <= tol
        and -tol <= a * cc + d * ff + g * i <= tol
        and -tol <= b * cc + e * ff + h * i <= tol
        and a * (e * i - ff * h) - b * (d * i - ff * g) + cc * (d * h - e * g) >= 0.0
    ):
        return -1
    return _pose(T, c, q2, ref0, ref4, enforce, residual, q, f, u)


@_jit
def batch(T, c, q2, ref0, ref4, enforce, residual, q, f, u):
    """Every pose of T (N, 4, 4); ref0, ref4 (N,) or (1,) (one reference for all)."""
    step = 1 if ref0.shape[0] > 1 else 0
    for k in range(T.shape[0]):
        _pose(T[k], c, q2, ref0[k * step], ref4[k * step], enforce, residual, q[k], f[k], u[k])
