"""FK residuals of the IK's solutions, batched, factored along the arm's structure.

The residual of a solution q against its pose T is the pose error of FK(q): the distance of the
tool points [m] and the angle of ``R_fk^T R`` [rad] (the formula of
:func:`longarm.geometry.rotations.matrix_angle_between`). It is evaluated here in DH frame 4, an isometry
away from the world, so that the work splits along the chain::

    position:  R_04^T (A(q1..q4) - p) + d7 R_47(q5, q6, q7) e_z
    rotation:  angle of R_47^T M,  M = R_04(q1..q4)^T R

with A the FK's wrist centre and ``R_47 = Rz(t5) Ry(t6) Rz(t7)`` (t = q + theta offset). The
angle is taken on ``Ry(-t6) Rz(-t5) M Rz(-t7)``, ``R_47^T M`` conjugated by ``Rz(t7)`` (same trace,
same norm of the skew part). The terms of joint 1 are computed once for the slots that hold the
same q1 floats, those of joints 1..4 once for the slots that hold the same q1..q4 (the IK's 8
slots share q1 by 4 and q1..q4 by 2); only the wrist is per slot. Every slot's own returned
angles enter, so a wrong joint value shows up as the FK error it causes (the tests check this
against Pinocchio).
"""

from __future__ import annotations

import numpy as np

__all__ = ["fk_residual"]

#: Poses per chunk (keeps the temporaries in cache).
_CHUNK = 4096


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    """The same floats, bit for bit (NaN included)."""
    return a is b or np.array_equal(a.view(np.int64), b.view(np.int64))


def fk_residual(ik, qj: np.ndarray, T: np.ndarray, out_m: np.ndarray, out_rad: np.ndarray) -> None:
    """FK error of the solutions ``qj`` (7, S, N) (joint-major, S slots, NaN where none) against
    the poses ``T`` (N, 4, 4), written into ``out_m``, ``out_rad`` (S, N) (NaN where q is NaN).

    ``ik`` is the :class:`longarm.ik.PieperIK` (its DH lengths and offsets).
    """
    n = T.shape[0]
    for i in range(0, n, _CHUNK):
        c = slice(i, min(i + _CHUNK, n))
        _chunk(ik, qj[:, :, c], T[c], out_m[:, c], out_rad[:, c])


def _chunk(ik, qj, T, out_m, out_rad) -> None:
    off = ik.offsets
    d1, L2, L3, L4, d7 = ik.d1, ik.L2, ik.L3, ik.L4, ik.d7
    cos, sin, sqrt, arctan2 = np.cos, np.sin, np.sqrt, np.arctan2
    # the 16 entries as contiguous rows
    (r00, r01, r02, px, r10, r11, r12, py, r20, r21, r22, pz, *_) = np.ascontiguousarray(
        T.reshape(-1, 16).T
    )
    n_slots = qj.shape[1]
    shoulder = None  # (q1 row, its terms)
    arm = None  # ((q1, q2, q3, q4) rows, their terms)
    for k in range(n_slots):
        q1, q2, q3, q4, q5, q6, q7 = qj[:, k]
        if shoulder is None or not _same(shoulder[0], q1):
            t = q1 + off[0]
            C1, S1 = cos(t), sin(t)
            g = (C1 * r00 + S1 * r10, C1 * r01 + S1 * r11, C1 * r02 + S1 * r12)
            h = (C1 * r10 - S1 * r00, C1 * r11 - S1 * r01, C1 * r12 - S1 * r02)
            u0 = C1 * px + S1 * py
            v = S1 * px - C1 * py
            shoulder = (q1, (g, h, u0, v))
            arm = None
        g, h, u0, v = shoulder[1]
        if arm is None or not all(_same(a, b) for a, b in zip(arm[0], (q2, q3, q4), strict=True)):
            t2 = q2 + off[1]
            t23 = t2 + (q3 + off[2])
            t = t23 + (q4 + off[3])
            cf, sf = cos(t), sin(t)
            u = ((L2 * cos(t2) + L3 * cos(t23)) + L4 * cf) - u0
            dz = (d1 - ((L2 * sin(t2) + L3 * sin(t23)) + L4 * sf)) - pz
            e0, e1 = cf * u - sf * dz, -sf * u - cf * dz
            M0 = tuple(cf * gj - sf * rj for gj, rj in zip(g, (r20, r21, r22), strict=True))
            M1 = tuple(-sf * gj - cf * rj for gj, rj in zip(g, (r20, r21, r22), strict=True))
            arm = ((q2, q3, q4), (e0, e1, M0, M1))
        e0, e1, (M00, M01, M02), (M10, M11, M12) = arm[1]
        h0, h1, h2 = h
        t = q5 + off[4]
        c5, s5 = cos(t), sin(t)
        t = q6 + off[5]
        c6, s6 = cos(t), sin(t)
        t = q7 + off[6]
        c7, s7 = cos(t), sin(t)
        ex = e0 + d7 * (c5 * s6)
        ey = e1 + d7 * (s5 * s6)
        ez = v + d7 * c6
        ex *= ex
        ey *= ey
        ez *= ez
        ex += ey
        ex += ez
        sqrt(ex, out=out_m[k])
        a0, a1, a2 = c5 * M00 + s5 * M10, c5 * M01 + s5 * M11, c5 * M02 + s5 * M12
        b0, b1, b2 = c5 * M10 - s5 * M00, c5 * M11 - s5 * M01, c5 * M12 - s5 * M02
        N00, N01 = a0 * c7 - a1 * s7, a0 * s7 + a1 * c7
        N10, N11 = b0 * c7 - b1 * s7, b0 * s7 + b1 * c7
        N20, N21 = h0 * c7 - h1 * s7, h0 * s7 + h1 * c7
        x = s6 * N01 + c6 * N21 - b2
        d = a2 - N20
        y = c6 * d - s6 * (h2 + N00)
        z = N10 - c6 * N01 + s6 * N21
        tr = c6 * (N00 + h2) + s6 * d + N11
        x *= x
        y *= y
        z *= z
        x += y
        x += z
        sqrt(x, out=x)
        x *= 0.5
        tr -= 1.0
        tr *= 0.5
        arctan2(x, tr, out=out_rad[k])
