"""The Pieper IK of one pose on Python floats: the single-pose fast path of :mod:`longarm.ik`.

The operations are those of the batch kernel, in the same order, so that the results agree to
an ulp or so (``math.atan2`` and numpy's vectorised ``arctan2`` can differ in the last bit;
everything feeding an ill-conditioned step -- sqrt, products, quotients -- is correctly rounded
and bit for bit the same).

The batched numpy kernel (``PieperIK._closed_form``) is the reference; this is the same
arithmetic, written out for one pose with the ``math`` module (no numpy temporaries, constants
precomputed once per arm), and the FK residual of every solution evaluated from the returned
(wrapped) joint angles by the structured FK of :mod:`longarm.ik.residual`: the shoulder terms
once per shoulder, the arm terms once per elbow, only the wrist per slot.

Everything is computed in the call; :class:`~longarm.ik.IKResult` turns the Python lists into
numpy arrays when a field is first read (see ``IKResult._lazy``).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from longarm.ik.branches import (
    _TWO_PI,
    SINGULAR_SIN_TOL,
    IKFailure,
    Singularity,
)

if TYPE_CHECKING:
    from longarm.ik.pieper import PieperIK

__all__ = ["ScalarKernel"]

_PI = math.pi
_NAN = math.nan
_OK = int(IKFailure.OK)
_FAR = int(IKFailure.WRIST_TOO_FAR)
_CLOSE = int(IKFailure.WRIST_TOO_CLOSE)
_OUTSIDE = int(IKFailure.OUTSIDE_LIMITS)
_F_SHOULDER = int(Singularity.SHOULDER)
_F_ELBOW = int(Singularity.ELBOW)
_F_WRIST = int(Singularity.WRIST)
_NAN7 = (_NAN,) * 7
_NAN4 = (_NAN,) * 4
# Angles are wrapped as longarm.ik.wrap_angle does, x - 2 pi ceil((x - pi) / 2 pi), the same
# arithmetic; inside (-3, 3) that formula returns x itself, so it is skipped there.


class ScalarKernel:
    """The constants of one arm, :meth:`accept` (the input checks) and :meth:`solve`."""

    def __init__(self, ik: PieperIK) -> None:
        off = [float(x) for x in ik.offsets]
        self.off = off
        self.d1, self.L2, self.L3, self.L4, self.d7 = ik.d1, ik.L2, ik.L3, ik.L4, ik.d7
        self.reach_tol_m = ik.reach_tol_m
        self.shoulder_tol_m = ik.shoulder_tol_m
        self.shoulder_lock_m = ik.shoulder_lock_m
        self.wrist_lock_sin = ik.wrist_lock_sin
        # the margin of PieperIK.solve's within-limits test, applied the same way
        self.lo = tuple(float(x) for x in ik.q_lower - 1e-12)
        self.hi = tuple(float(x) for x in ik.q_upper + 1e-12)
        # per joint-2 angle: theta2, L2 e^{i theta2} (the kernel's), whether q2 is in the limits
        self.q2c = {
            q2: (
                q2 + off[1],
                ik.L2 * math.cos(q2 + off[1]),
                ik.L2 * math.sin(q2 + off[1]),
                self.lo[1] <= q2 <= self.hi[1],
            )
            for q2 in ik.joint2_angles
        }

    @staticmethod
    def accept(rows: list[list[float]], tol: float) -> bool:
        """Whether ``rows`` (``T.tolist()``) is certainly a valid pose: finite, last row
        [0, 0, 0, 1] and an orthonormal rotation with det +1, to ``tol`` (the checks of
        :func:`longarm._util.checks.as_transform`). False sends the pose through those checks,
        which raise the error, or accept it after all."""
        (a, b, c, x), (d, e, f, y), (g, h, i, z), (w0, w1, w2, w3) = rows
        if not math.isfinite(a + b + c + x + d + e + f + y + g + h + i + z + w0 + w1 + w2 + w3):
            return False
        return (
            -tol <= w0 <= tol
            and -tol <= w1 <= tol
            and -tol <= w2 <= tol
            and -tol <= w3 - 1.0 <= tol
            and -tol <= a * a + d * d + g * g - 1.0 <= tol
            and -tol <= b * b + e * e + h * h - 1.0 <= tol
            and -tol <= c * c + f * f + i * i - 1.0 <= tol
            and -tol <= a * b + d * e + g * h <= tol
            and -tol <= a * c + d * f + g * i <= tol
            and -tol <= b * c + e * f + h * i <= tol
            and a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g) >= 0.0
        )

    def solve(
        self,
        rows: list[list[float]],
        q2: float,
        ref0: float,
        ref4: float,
        enforce_limits: bool,
        residual: bool,
    ) -> tuple[list, list, list, list, list, list, list, list]:
        """Every slot for the pose ``rows`` (``T.tolist()``), q2 one of the robot's angles.

        Returns flat lists, slot-major: q (56 floats), valid, reason, singularity,
        within_limits, residual_m, residual_rad, reach_excess_m (8 each).

        The residual of each valid slot is the FK error of its returned (wrapped) angles,
        evaluated in DH frame 4 (an isometry away from the world): position
        ``R_04^T (A - p) + d7 R_47 e_z`` with A the wrist centre of the FK, and the angle of
        ``R_47^T M``, ``M = R_04^T R`` (as :func:`longarm.geometry.rotations.matrix_angle_between`:
        atan2 of half the skew part's norm and half the trace minus one, taken on
        ``Ry(-t6) Rz(-t5) M Rz(-t7)``, which is ``R_47^T M`` conjugated by ``Rz(t7)``). The
        shoulder's terms come from its q1, once; the arm's from q1..q4, once per elbow; the
        wrist's per slot: every slot's own angles enter, nothing is taken from the solver.
        """
        atan2, sqrt, cos, sin = math.atan2, math.sqrt, math.cos, math.sin
        ceil = math.ceil
        off0, off1, off2, off3, off4, off5, off6 = self.off
        d1, L2, L3, L4, d7 = self.d1, self.L2, self.L3, self.L4, self.d7
        lo0, _, lo2, lo3, lo4, lo5, lo6 = self.lo
        hi0, _, hi2, hi3, hi4, hi5, hi6 = self.hi
        (r00, r01, r02, px), (r10, r11, r12, py), (r20, r21, r22, pz), _ = rows
        ax, ay, az = px - d7 * r02, py - d7 * r12, pz - d7 * r22
        r = sqrt(ax * ax + ay * ay)
        if r < self.shoulder_lock_m:
            th1f = ref0 + off0
            c1f, s1f = cos(th1f), sin(th1f)
        else:
            th1f, c1f, s1f = atan2(ay, ax), ax / r, ay / r
        sflag = _F_SHOULDER if r < self.shoulder_tol_m else 0
        th2, L2c2, L2s2, q2_in = self.q2c[q2]
        # the FK's joint 2 (the stored q2 plus its offset: the same floats as th2 here)
        fk_c2, fk_s2 = L2 * cos(q2 + off1), L2 * sin(q2 + off1)
        dy = (d1 - az) - L2s2
        L34, two34 = L3 + L4, 2.0 * L3 * L4
        dL = abs(L3 - L4)
        q: list[float] = []
        valid: list[bool] = []
        reason: list[int] = []
        sing: list[int] = []
        within: list[bool] = []
        excess: list[float] = []
        res_m: list[float] = []
        res_r: list[float] = []
        for shoulder in (0, 1):
            if shoulder:
                th1, c1, s1 = th1f + _PI, -c1f, -s1f
            else:
                th1, c1, s1 = th1f, c1f, s1f
            dx = (ax * c1 + ay * s1) - L2c2
            D = sqrt(dx * dx + dy * dy)
            far = D - L34
            close = dL - D
            exc = far if far > close else close
            if exc < 0.0:
                exc = 0.0
            excess += (exc, exc, exc, exc)
            if not exc <= self.reach_tol_m:
                q += _NAN7 * 4
                valid += (False, False, False, False)
                within += (False, False, False, False)
                why = _FAR if far > 0 else _CLOSE
                reason += (why, why, why, why)
                sing += (0, 0, 0, 0)
                res_m += _NAN4
                res_r += _NAN4
                continue
            t = L34 - D
            heron = (D + L3 + L4) * (t if t > 0.0 else 0.0)
            t = D - L3 + L4
            heron *= t if t > 0.0 else 0.0
            t = D + L3 - L4
            heron *= t if t > 0.0 else 0.0
            s4 = sqrt(heron) / two34
            c4 = (D * D - L3 * L3 - L4 * L4) / two34
            c4 = -1.0 if c4 < -1.0 else 1.0 if c4 > 1.0 else c4
            h4 = sqrt(s4 * s4 + c4 * c4)
            Ds = D if D > 1e-300 else 1e-300
            psi, cpsi, spsi = atan2(dy, dx), dx / Ds, dy / Ds
            th4_abs, s4, c4 = atan2(s4, c4), s4 / h4, c4 / h4
            eflag = sflag | (_F_ELBOW if s4 < SINGULAR_SIN_TOL else 0)
            # Rz(-theta1) R_world_tool, the entries the wrist needs (shared by both elbows)
            m00, m02 = c1 * r00 + s1 * r10, c1 * r02 + s1 * r12
            m10, m12 = c1 * r10 - s1 * r00, c1 * r12 - s1 * r02
            q1 = th1 - off0
            if not -3.0 < q1 < 3.0:
                q1 -= _TWO_PI * ceil((q1 - _PI) / _TWO_PI)
            in1 = q2_in and lo0 <= q1 <= hi0
            if residual:  # FK, shoulder terms: from q1
                t = q1 + off0
                C1, S1 = cos(t), sin(t)
                g0, g1, g2 = C1 * r00 + S1 * r10, C1 * r01 + S1 * r11, C1 * r02 + S1 * r12
                h0, h1, h2 = C1 * r10 - S1 * r00, C1 * r11 - S1 * r01, C1 * r12 - S1 * r02
                u0 = C1 * px + S1 * py
                v = S1 * px - C1 * py
            # the two elbows differ in the sign of by (and of theta4): the products are shared,
            # the same floats as the batch kernel's (a negated factor negates a product exactly)
            bx, by_abs = L3 + L4 * c4, L4 * s4
            hb = sqrt(bx * bx + by_abs * by_abs)
            cb, sb_, cs, ss = cpsi * bx, spsi * bx, cpsi * by_abs, spsi * by_abs
            for sign in (1.0, -1.0) if shoulder == 0 else (-1.0, 1.0):  # elbow up, down
                th4 = sign * th4_abs
                if sign > 0.0:
                    q3 = ((psi - atan2(by_abs, bx)) - th2) - off2
                    ux, uy = (cb + ss) / hb, (sb_ - cs) / hb
                    cp, sp = ux * c4 - uy * s4, uy * c4 + ux * s4
                else:
                    q3 = ((psi - atan2(-by_abs, bx)) - th2) - off2
                    ux, uy = (cb - ss) / hb, (sb_ + cs) / hb
                    cp, sp = ux * c4 + uy * s4, uy * c4 - ux * s4
                w02, w12, w22 = cp * m02 - sp * r22, -sp * m02 - cp * r22, m12
                w00, w10, w20 = cp * m00 - sp * r20, -sp * m00 - cp * r20, m10
                sb = sqrt(w02 * w02 + w12 * w12)
                if sb < self.wrist_lock_sin:  # held: q6 is the tilt along the reference q5, signed
                    a = ref4 + off4
                    ca, sa = cos(a), sin(a)
                    sh6 = ca * w02 + sa * w12
                else:
                    a, ca, sa, sh6 = atan2(w12, w02), w02 / sb, w12 / sb, sb
                b = atan2(sh6, w22)
                c = atan2(ca * w10 - sa * w00, w22 * (ca * w00 + sa * w10) - sh6 * w20)
                q4 = th4 - off3
                if not -3.0 < q3 < 3.0:
                    q3 -= _TWO_PI * ceil((q3 - _PI) / _TWO_PI)
                if not -3.0 < q4 < 3.0:
                    q4 -= _TWO_PI * ceil((q4 - _PI) / _TWO_PI)
                in4 = in1 and lo2 <= q3 <= hi2 and lo3 <= q4 <= hi3
                wa = (a - off4, b - off5, c - off6)
                wb = (a + (_PI - off4), -b - off5, c + (_PI - off6))
                flag = eflag | (_F_WRIST if sb < SINGULAR_SIN_TOL else 0)
                valid += (True, True)
                reason += (_OK, _OK)
                sing += (flag, flag)
                if residual:  # FK, arm terms: from q1..q4
                    t23 = (q2 + off1) + (q3 + off2)
                    t = t23 + (q4 + off3)
                    cf, sf = cos(t), sin(t)
                    u = ((fk_c2 + L3 * cos(t23)) + L4 * cf) - u0
                    dz = (d1 - ((fk_s2 + L3 * sin(t23)) + L4 * sf)) - pz
                    e0, e1 = cf * u - sf * dz, -sf * u - cf * dz
                    M00, M01, M02 = cf * g0 - sf * r20, cf * g1 - sf * r21, cf * g2 - sf * r22
                    M10, M11, M12 = -sf * g0 - cf * r20, -sf * g1 - cf * r21, -sf * g2 - cf * r22
                for q5, q6, q7 in (wa, wb):
                    if not -3.0 < q5 < 3.0:
                        q5 -= _TWO_PI * ceil((q5 - _PI) / _TWO_PI)
                    if not -3.0 < q6 < 3.0:
                        q6 -= _TWO_PI * ceil((q6 - _PI) / _TWO_PI)
                    if not -3.0 < q7 < 3.0:
                        q7 -= _TWO_PI * ceil((q7 - _PI) / _TWO_PI)
                    q += (q1, q2, q3, q4, q5, q6, q7)
                    within.append(
                        in4 and lo4 <= q5 <= hi4 and lo5 <= q6 <= hi5 and lo6 <= q7 <= hi6
                    )
                    if not residual:
                        continue
                    t = q5 + off4
                    c5, s5 = cos(t), sin(t)
                    t = q6 + off5
                    c6, s6 = cos(t), sin(t)
                    t = q7 + off6
                    c7, s7 = cos(t), sin(t)
                    ex, ey, ez = e0 + d7 * (c5 * s6), e1 + d7 * (s5 * s6), v + d7 * c6
                    res_m.append(sqrt(ex * ex + ey * ey + ez * ez))
                    a0, a1, a2 = c5 * M00 + s5 * M10, c5 * M01 + s5 * M11, c5 * M02 + s5 * M12
                    b0, b1, b2 = c5 * M10 - s5 * M00, c5 * M11 - s5 * M01, c5 * M12 - s5 * M02
                    N00, N01 = a0 * c7 - a1 * s7, a0 * s7 + a1 * c7
                    N10, N11 = b0 * c7 - b1 * s7, b0 * s7 + b1 * c7
                    N20, N21 = h0 * c7 - h1 * s7, h0 * s7 + h1 * c7
                    x = s6 * N01 + c6 * N21 - b2
                    y = c6 * (a2 - N20) - s6 * (h2 + N00)
                    z = N10 - c6 * N01 + s6 * N21
                    tr = c6 * (N00 + h2) + s6 * (a2 - N20) + N11
                    res_r.append(atan2(0.5 * sqrt(x * x + y * y + z * z), 0.5 * (tr - 1.0)))
        if not residual:
            res_m, res_r = [_NAN] * 8, [_NAN] * 8
        if enforce_limits:
            for k in range(8):
                if valid[k] and not within[k]:
                    q[7 * k : 7 * k + 7] = _NAN7
                    valid[k] = False
                    reason[k] = _OUTSIDE
                    res_m[k] = res_r[k] = _NAN
        return q, valid, reason, sing, within, res_m, res_r, excess
