"""Pieper's analytic inverse kinematics of the long arm (paper Section 2), batched.

Joint 2 is locked by the user to one of the robot's discrete angles; the other six joints are
solved in closed form, for every branch at once and for a whole batch of poses:

1. the wrist centre A is ``p_world_tool - L_tool * z_world_tool`` (joints 5, 6, 7 meet at A);
2. q1 from ``atan2`` (shoulder *front*: link plane towards A; *back*: turned by pi);
3. q3 and q4 from the planar two-link problem in the plane of joints 2..4 (elbow *up*/*down*);
4. q5, q6, q7 from the wrist rotation ``R_4_7 = R_world_4^T R_world_tool``, which for this arm is
   ``Rz(theta5) Ry(theta6) Rz(theta7)``: ZYZ Euler angles (wrist *noflip*: sin theta6 > 0, or
   *flip*).

Eight slots, index ``4 * shoulder + 2 * elbow + wrist``; labels in :data:`BRANCH_LABELS`.

Numerics (tolerances scaled to a 15 m arm): the elbow's sine by Heron's formula (no ``acos``
near the stretched or folded arm); q7 from the residual rotation once q5 and q6 are known, so the
pose is met to rounding even within 1e-7 rad of the wrist singularity. At a singularity the free
angle (q1 with A on the joint-1 axis, q5 with the wrist aligned; then q6 is the signed tilt along
that q5) comes from a reference (within the wider locks of ``holding`` in path following).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from longarm._util.checks import ORTHONORMAL_TOL, as_batch, as_transform
from longarm.errors import InputError, RobotDataError
from longarm.ik import jit as _jit
from longarm.ik.residual import fk_residual

if TYPE_CHECKING:
    from longarm.kinematics.model import ArmModel

__all__ = [
    "BRANCH_LABELS",
    "IKFailure",
    "IKResult",
    "PieperIK",
    "Singularity",
    "branch_index",
    "wrap_angle",
]

from longarm.ik.branches import (
    _SHOULDER_LOCK_M,
    _TINY,
    _TWO_PI,
    _WRIST_LOCK_SIN,
    BRANCH_LABELS,
    HOLD_SHOULDER_M,
    HOLD_WRIST_SIN,
    Q2_TOL,
    REACH_TOL_M,
    SHOULDER_TOL_M,
    SINGULAR_SIN_TOL,
    IKFailure,
    Singularity,
    _shoulder_rotation,
    branch_index,
    unreachable_error,
    wrap_angle,
)
from longarm.robot.data import angle_text

#: Poses per chunk of the batch kernel (keeps its temporaries in cache).
_CHUNK = 4096


@dataclass(frozen=True)
class IKResult:
    """All eight IK branches for one pose or a batch.

    Shapes are given for a batch of N poses; for a single pose the leading N is absent.

    Attributes:
        q: joint angles (N, 8, 7) [rad], wrapped to (-pi, pi]; NaN where the branch does not
            exist (or is outside the limits, when they were enforced).
        valid: (N, 8) bool, the slot holds a solution.
        reason: (N, 8) :class:`IKFailure` codes.
        singularity: (N, 8) :class:`Singularity` bit sets.
        within_limits: (N, 8) bool, the solution respects every joint position limit.
        residual_m, residual_rad: (N, 8) FK error of each solution against the pose
            (position [m], rotation angle [rad]); NaN where invalid or not computed.
        reach_excess_m: (N, 8) how far the wrist centre is outside the reachable annulus of
            that shoulder branch [m]; 0 when reachable.
        q2: the locked joint-2 angle [rad].
        labels: the slot labels, :data:`BRANCH_LABELS`.
    """

    q: np.ndarray
    valid: np.ndarray
    reason: np.ndarray
    singularity: np.ndarray
    within_limits: np.ndarray
    residual_m: np.ndarray
    residual_rad: np.ndarray
    reach_excess_m: np.ndarray
    q2: float
    labels: tuple[str, ...] = BRANCH_LABELS

    @classmethod
    def _lazy(cls, single: bool, q2: float, lists: tuple) -> IKResult:
        """A result of one pose whose arrays are made from the kernel's Python lists (see
        :mod:`longarm.ik_scalar`) when a field is first read; the values are all computed."""
        self = object.__new__(cls)
        object.__setattr__(self, "q2", q2)
        object.__setattr__(self, "_pending", (single, lists))
        return self

    @classmethod
    def _of(cls, single: bool, q2: float, arrays: tuple) -> IKResult:
        """A result from the compiled kernels' arrays (q, f, u) (see :mod:`longarm.ik.jit`),
        whose fields (views of them) are made when first read; the values are all computed."""
        self = object.__new__(cls)
        self.__dict__["q2"] = q2
        self.__dict__["_arrays"] = (single, arrays)
        return self

    def __getattr__(self, name: str):
        # reached only for a field of a _lazy result not read yet: build it, keep it
        index = _LAZY_FIELDS.get(name)
        d = object.__getattribute__(self, "__dict__")
        if index is not None and "_arrays" in d:
            single, (q, f, u) = d["_arrays"]
            value = (
                q if index == 0 else f[..., index - 5, :] if index >= 5 else u[..., index - 1, :]
            )
            if index in (1, 4):
                value = value.view(bool)
            if not single and value.ndim == (2 if index == 0 else 1):
                value = value[None]
            d[name] = value
            return value
        try:
            single, lists = object.__getattribute__(self, "_pending")
        except AttributeError:
            index = None
        if index is None:
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        dtype = _LAZY_DTYPES[index]
        value = np.array(lists[index], dtype=dtype)
        shape = (8, 7) if index == 0 else (8,)
        value = value.reshape(shape if single else (1, *shape))
        object.__setattr__(self, name, value)
        return value

    def branch(self, label: str) -> np.ndarray:
        """The solution(s) of one branch: (7,) or (N, 7) [rad]."""
        return self.q[..., branch_index(label), :]

    @property
    def n_valid(self) -> np.ndarray:
        """Number of valid slots per pose: () or (N,)."""
        return self.valid.sum(axis=-1)


#: The fields of IKResult._lazy, in the order of ScalarKernel.solve's lists, and their dtypes.
_LAZY_FIELDS = {
    name: k
    for k, name in enumerate(
        "q valid reason singularity within_limits residual_m residual_rad reach_excess_m".split()
    )
}
_LAZY_DTYPES = (np.float64, bool, np.uint8, np.uint8, bool, np.float64, np.float64, np.float64)


class PieperIK:
    """The analytic IK of an arm with this paper's structure (built by :class:`LongArm`).

    The structure is checked from the DH table: alpha = (-pi/2, 0, 0, 0, -pi/2, pi/2, 0),
    a1 = d2 = d3 = d4 = 0, and joints 5-7 meeting at one point (d5 = a5 = d6 = a6 = a7 = 0).
    Lengths and theta offsets are free.
    """

    def __init__(self, arm: ArmModel) -> None:
        self.arm = arm
        data = arm.robot_data
        # the distance tolerances [m] were set for the built-in arm: scaled to this one's reach
        scale = data.length_scale
        self.reach_tol_m = REACH_TOL_M * scale
        self.shoulder_tol_m = SHOULDER_TOL_M * scale
        self.shoulder_lock_m, self.wrist_lock_sin = _SHOULDER_LOCK_M * scale, _WRIST_LOCK_SIN
        self._held: dict[float, PieperIK] = {}  # made by holding(), shared by the copies
        dh = data.dh_array
        half = np.pi / 2
        alpha_ok = np.allclose(dh[:, 3], [-half, 0.0, 0.0, 0.0, -half, half, 0.0], atol=1e-15)
        zero_ok = np.allclose(dh[[0, 4, 5, 6], 2], 0.0, atol=0.0) and np.allclose(
            dh[[1, 2, 3, 4, 5], 1], 0.0, atol=0.0
        )
        if not (alpha_ok and zero_ok):
            raise RobotDataError(
                "the analytic IK needs the paper's structure: alpha = (-pi/2, 0, 0, 0, -pi/2, "
                "pi/2, 0), a1 = a5 = a6 = a7 = 0, d2..d6 = 0",
                path=data.source,
                field="dh",
                value=dh,
            )
        self.offsets = dh[:, 0].copy()
        self.d1, self.d7 = float(dh[0, 1]), float(dh[6, 1])
        self.L2, self.L3, self.L4 = (float(x) for x in dh[1:4, 2])
        self.joint2_angles = tuple(data.joint2_angles)
        self.q_lower, self.q_upper = data.q_lower, data.q_upper
        from longarm.ik.scalar import ScalarKernel  # it imports this module's constants

        self._scalar = ScalarKernel(self)
        self._q2_canonical = {a: a for a in self.joint2_angles}
        self._jit_c = _jit.constants(self)  # the compiled kernels' constants (ik.jit)

    def holding(self, wrist_lock_sin: float = HOLD_WRIST_SIN) -> PieperIK:
        """This solver with the path follower's locks (``branches.HOLD_SHOULDER_M``, and
        ``wrist_lock_sin``): a path meant to reach a singularity, which misses it by rounding,
        holds the free joint still. ``wrist_lock_sin`` > 1 holds q5 at its reference always."""
        held = self._held.get(wrist_lock_sin)
        if held is None:
            held = copy.copy(self)
            held.shoulder_lock_m = HOLD_SHOULDER_M * self.arm.robot_data.length_scale
            held.wrist_lock_sin = wrist_lock_sin
            held._scalar, held._jit_c = type(self._scalar)(held), _jit.constants(held)
            self._held[wrist_lock_sin] = held
        return held

    def check_q2(self, q2: float) -> float:
        """The robot's joint-2 angle within :data:`~longarm.ik.branches.Q2_TOL` of ``q2`` [rad]
        (so 0.523599 is pi/6); else an error listing the allowed angles exactly."""
        try:
            q2f = float(q2)
        except (TypeError, ValueError):
            raise InputError(
                f"q2 must be a number [rad], got {q2!r}", value=q2, field="q2"
            ) from None
        for angle in self.joint2_angles:
            if abs(angle - q2f) <= Q2_TOL:
                return angle
        allowed = ", ".join(angle_text(a) for a in self.joint2_angles)
        raise InputError(
            f"q2 = {q2f!r} rad is not one of the robot's joint-2 angles [{allowed}] rad (to "
            f"within {Q2_TOL:g} rad)",
            value=q2,
            field="q2",
        )

    # -------------------------------------------------------------- the closed form
    def solve(
        self,
        T_world_tool: np.ndarray,
        q2: float,
        *,
        q_ref: np.ndarray | None = None,
        enforce_limits: bool = False,
        residual: bool = True,
        on_unreachable: str = "raise",
        _checked: bool = False,
    ) -> IKResult:
        """Every branch for a pose (4, 4) or a batch (N, 4, 4); see :meth:`LongArm.ik`."""
        if (  # the common single call: one float64 pose, no reference (a few us, see ik_scalar)
            type(T_world_tool) is np.ndarray
            and T_world_tool.shape == (4, 4)
            and T_world_tool.dtype == np.float64
            and q_ref is None
            and isinstance(q2, float)
            and (on_unreachable == "raise" or on_unreachable == "nan")
        ):
            q2c = self._q2_canonical.get(q2)
            jk = _jit.kernels()
            if q2c is not None and jk is not None:  # compiled (ik.jit)
                out = self._jit_one(
                    jk, T_world_tool, q2c, 0.0, 0.0, enforce_limits, residual, on_unreachable
                )
                if out is not None:
                    return out
            rows = T_world_tool.tolist()
            if q2c is not None and self._scalar.accept(rows, ORTHONORMAL_TOL):
                _jit.charge(_jit.SINGLE_S)
                lists = self._scalar.solve(rows, q2c, 0.0, 0.0, enforce_limits, residual)
                if on_unreachable == "raise" and not any(lists[1]):
                    raise unreachable_error(
                        0,
                        T_world_tool[None],
                        np.array([lists[2]], dtype=np.uint8),
                        np.array([lists[7]]),
                        True,
                        enforce_limits,
                    )
                return IKResult._lazy(True, q2c, lists)
        if on_unreachable not in ("raise", "nan"):
            raise InputError(
                f"on_unreachable must be 'raise' or 'nan', got {on_unreachable!r}",
                value=on_unreachable,
                field="on_unreachable",
            )
        if _checked:  # internal: the caller has validated a batch (N, 4, 4) already
            T, single = np.asarray(T_world_tool, dtype=np.float64), False
        else:
            T, single = as_transform(T_world_tool, "T_world_tool")
        q2 = self.check_q2(q2)
        n = T.shape[0]
        if n == 1:
            return self._solve_one(T, single, q2, q_ref, enforce_limits, residual, on_unreachable)
        if q_ref is None:
            ref = np.zeros((n, 7))
        else:
            ref, _ = as_batch(q_ref, "q_ref", (7,))
            ref = np.broadcast_to(ref, (n, 7))
        jk = _jit.kernels()
        if jk is not None:  # compiled (ik.jit)
            arrays = _jit.batch(
                jk, self._jit_c, T, q2, ref, q_ref is None, enforce_limits, residual
            )
            result = IKResult._of(False, q2, arrays)
            if on_unreachable == "raise":
                none = ~result.valid.any(axis=1)
                if none.any():
                    raise unreachable_error(
                        int(np.flatnonzero(none)[0]),
                        T,
                        result.reason,
                        result.reach_excess_m,
                        single,
                        enforce_limits,
                    )
            return result
        _jit.charge(_jit.BATCH_POSE_S * n)
        q, valid, reason, sing, excess = self._closed_form(T, q2, ref)
        within = np.all((q >= self.q_lower - 1e-12) & (q <= self.q_upper + 1e-12), axis=-1) & valid
        if enforce_limits:
            outside = valid & ~within
            q[outside] = np.nan
            reason[outside] = IKFailure.OUTSIDE_LIMITS
            valid = valid & within
        res_m = np.full((8, n), np.nan)  # slot-major, as the kernel's arrays; returned as (n, 8)
        res_r = np.full((8, n), np.nan)
        if residual and valid.any():  # NaN q (no solution) gives NaN residuals
            fk_residual(self, q.transpose(2, 1, 0), T, res_m, res_r)
        res_m, res_r = res_m.T, res_r.T
        if on_unreachable == "raise":
            none = ~valid.any(axis=1)
            if none.any():
                raise unreachable_error(
                    int(np.flatnonzero(none)[0]), T, reason, excess, single, enforce_limits
                )
        result = IKResult(
            q=q,
            valid=valid,
            reason=reason,
            singularity=sing,
            within_limits=within,
            residual_m=res_m,
            residual_rad=res_r,
            reach_excess_m=excess,
            q2=q2,
        )
        return result

    def _solve_one(self, T, single, q2, q_ref, enforce_limits, residual, on_unreachable):
        """One pose (T of shape (1, 4, 4)) by the scalar kernel, :mod:`longarm.ik_scalar`."""
        if q_ref is None:
            ref0 = ref4 = 0.0
        else:
            ref, _ = as_batch(q_ref, "q_ref", (7,))
            if ref.shape[0] != 1:
                ref = np.broadcast_to(ref, (1, 7))  # the batch path's error for a mismatch
            ref0, ref4 = float(ref[0, 0]), float(ref[0, 4])
        jk = _jit.kernels()
        if jk is not None:  # compiled (ik.jit)
            args = (q2, ref0, ref4, enforce_limits, residual, on_unreachable, single)
            out = self._jit_one(jk, T[0], *args)
            if out is not None:
                return out
        _jit.charge(_jit.SINGLE_S)
        lists = self._scalar.solve(T[0].tolist(), q2, ref0, ref4, enforce_limits, residual)
        if on_unreachable == "raise" and not any(lists[1]):
            reason = np.array([lists[2]], dtype=np.uint8)
            raise unreachable_error(0, T, reason, np.array([lists[7]]), single, enforce_limits)
        return IKResult._lazy(single, q2, lists)

    def _jit_one(self, jk, T, q2, ref0, ref4, enforce, residual, on_unreachable, single=True):
        """One pose (4, 4) by the compiled kernel; None if it did not accept T (see ik.jit)."""
        n, arrays = _jit.one(jk, self._jit_c, T, q2, ref0, ref4, enforce, residual)
        if n < 0:
            return None
        if n == 0 and on_unreachable == "raise":
            reason, excess = arrays[2][1].reshape(1, 8), arrays[1][2].reshape(1, 8)
            raise unreachable_error(0, T.reshape(1, 4, 4), reason, excess, single, enforce)
        return IKResult._of(single, q2, arrays)

    def _closed_form(self, T: np.ndarray, q2: float, ref: np.ndarray):
        """All 8 slots for a batch (n, 4, 4): q (n, 8, 7) and per-slot flags.

        Works through the batch in chunks of :data:`_CHUNK` poses, so that the temporaries of
        the elementwise kernel stay in cache.
        """
        n = T.shape[0]
        qj = np.empty((7, 8, n))  # joint-major, slot, pose: every write is contiguous
        valid = np.empty((8, n), dtype=bool)
        far = np.empty((8, n), dtype=bool)
        excess = np.empty((8, n))
        sing = np.empty((8, n), dtype=np.uint8)
        for i in range(0, n, _CHUNK):
            c = slice(i, min(i + _CHUNK, n))
            self._fill(
                T[c], q2, ref[c], qj[:, :, c], valid[:, c], far[:, c], excess[:, c], sing[:, c]
            )
        _wrap_inplace(qj[0])
        _wrap_inplace(qj[2:])  # q2 (row 1) is the locked angle itself
        q, valid, far, excess, sing = qj.transpose(2, 1, 0), valid.T, far.T, excess.T, sing.T
        reason = np.where(
            valid, IKFailure.OK, np.where(far, IKFailure.WRIST_TOO_FAR, IKFailure.WRIST_TOO_CLOSE)
        ).astype(np.uint8)
        if not valid.all():
            q[~valid] = np.nan
            sing[~valid] = 0
        return q, valid, reason, sing, excess

    def _fill(self, T, q2, ref, qj, valid, far, excess, sing) -> None:
        """The kernel on one chunk, written into the (…, 8, chunk) output slices."""
        pA = T[:, :3, 3] - self.d7 * T[:, :3, 2]
        R = T[:, :3, :3]
        rot = (R[:, 0, 0], R[:, 0, 2], R[:, 1, 0], R[:, 1, 2], R[:, 2, 0], R[:, 2, 2])
        r = _hypot(pA[:, 0], pA[:, 1])
        locked = r < self.shoulder_lock_m
        th1f = np.arctan2(pA[:, 1], pA[:, 0])
        with np.errstate(invalid="ignore", divide="ignore"):
            c1f, s1f = pA[:, 0] / r, pA[:, 1] / r
        if locked.any():  # the wrist centre on the joint-1 axis: q1 from the reference
            th1f[locked] = ref[locked, 0] + self.offsets[0]
            c1f[locked], s1f[locked] = np.cos(th1f[locked]), np.sin(th1f[locked])
        shoulder_flag = np.where(
            r < self.shoulder_tol_m, np.uint8(Singularity.SHOULDER), np.uint8(0)
        )
        a_ref = ref[:, 4] + self.offsets[4]
        if np.all(a_ref == a_ref[0]):  # one reference (the default): scalars, no trig per pose
            a0 = float(a_ref[0])
            ref5 = (a0, math.cos(a0), math.sin(a0))
        else:
            ref5 = (a_ref, np.cos(a_ref), np.sin(a_ref))
        for shoulder in (0, 1):
            sgn = 1.0 - 2.0 * shoulder
            sh = _shoulder(
                _NP,
                self,
                q2,
                th1f + shoulder * np.pi,
                sgn * c1f,
                sgn * s1f,
                pA[:, 0],
                pA[:, 1],
                pA[:, 2],
            )
            s4, (ok, exc, is_far) = sh[7], sh[-3:]
            m = _shoulder_rotation(sh[1], sh[2], rot)
            elbow_flag = shoulder_flag | np.where(
                s4 < SINGULAR_SIN_TOL, np.uint8(Singularity.ELBOW), np.uint8(0)
            )
            for elbow in (0, 1):
                q_a, q_b, sb = _elbow_wrist(_NP, self, q2, shoulder, elbow, ref5, sh, m)
                k = 4 * shoulder + 2 * elbow
                for j in range(7):
                    qj[j, k] = q_a[j]
                    qj[j, k + 1] = q_b[j]
                valid[k : k + 2] = ok
                excess[k : k + 2] = exc
                far[k : k + 2] = is_far
                sing[k : k + 2] = elbow_flag | np.where(
                    sb < SINGULAR_SIN_TOL, np.uint8(Singularity.WRIST), np.uint8(0)
                )


def _wrap_inplace(x: np.ndarray) -> None:
    """``x = wrap_angle(x)`` without temporaries (the same arithmetic)."""
    t = x - np.pi
    t /= _TWO_PI
    np.ceil(t, out=t)
    t *= _TWO_PI
    x -= t


def _hypot(x, y):
    """sqrt(x^2 + y^2) by its formula (no over/underflow at these magnitudes): correctly rounded
    operations only, so the scalar kernel (:mod:`longarm.ik_scalar`) gets the same floats."""
    return np.sqrt(x * x + y * y)


class _NumpyNS:
    """The same functions on numpy arrays (the batch path)."""

    atan2 = staticmethod(np.arctan2)
    hypot = staticmethod(_hypot)
    sqrt = staticmethod(np.sqrt)
    cos = staticmethod(np.cos)
    sin = staticmethod(np.sin)
    maximum = staticmethod(np.maximum)
    clip = staticmethod(np.clip)
    where = staticmethod(np.where)


_NP = _NumpyNS()


def _shoulder(xp, ik: PieperIK, q2, th1, c1, s1, px, py, pz):
    """Shoulder-level quantities of one shoulder branch, elementwise (numpy or floats).

    ``th1`` is theta1 of the branch, ``c1, s1`` its cosine and sine; ``p*`` the wrist centre
    [m]. Returns (th1, c1, s1, psi, cos psi, sin psi, |theta4|, s4, c4, reachable,
    reach excess [m], beyond-the-stretched-arm), with psi the direction from joint 3 to A in
    the arm's plane and s4, c4 the sine and cosine of the elbow angle.
    """
    L2, L3, L4 = ik.L2, ik.L3, ik.L4
    X = px * c1 + py * s1  # in-plane coordinates of A (x1 axis; y1 = -world z)
    Y = ik.d1 - pz
    th2 = q2 + ik.offsets[1]
    dx = X - L2 * math.cos(th2)
    dy = Y - L2 * math.sin(th2)
    D = xp.hypot(dx, dy)
    far = D - (L3 + L4)
    close = abs(L3 - L4) - D
    excess = xp.maximum(xp.maximum(far, close), 0.0)
    ok = excess <= ik.reach_tol_m
    # sin(theta4) by Heron's formula: accurate for the stretched and folded arm
    heron = (
        (D + L3 + L4)
        * xp.maximum(L3 + L4 - D, 0.0)
        * xp.maximum(D - L3 + L4, 0.0)
        * xp.maximum(D + L3 - L4, 0.0)
    )
    s4 = xp.sqrt(heron) / (2.0 * L3 * L4)
    c4 = xp.clip((D * D - L3 * L3 - L4 * L4) / (2.0 * L3 * L4), -1.0, 1.0)
    h4 = xp.hypot(s4, c4)  # 1 but for rounding and the clip at the edge of reach
    Ds = xp.maximum(D, _TINY)
    return (
        th1,
        c1,
        s1,
        xp.atan2(dy, dx),
        dx / Ds,
        dy / Ds,
        xp.atan2(s4, c4),
        s4 / h4,
        c4 / h4,
        ok,
        excess,
        far > 0,
    )


def _elbow_wrist(xp, ik: PieperIK, q2, shoulder, elbow, ref5, sh, rot):
    """One elbow branch of a shoulder branch and both wrist solutions, elementwise.

    Runs unchanged on numpy arrays (vectorised over poses) and on Python floats (one pose), so
    the batch and the single-pose paths are the same code. ``sh`` is :func:`_shoulder`'s
    output, ``ref5`` the reference theta5 with its cosine and sine (used where the wrist is
    numerically singular), ``rot`` the shoulder's :func:`_shoulder_rotation`. Returns
    (q noflip (7 items), q flip (7 items), sin(theta6)).

    Few transcendental functions: the cosine and sine of phi = theta2 + theta3 + theta4 come
    from products of unit complex numbers, those of theta5 from the wrist matrix itself.
    """
    off, L3, L4 = ik.offsets, ik.L3, ik.L4
    th1, _, _, psi, cpsi, spsi, th4_abs, s4, c4 = sh[:9]
    m00, m02, m10, m12, r20, r22 = rot  # Rz(-theta1) R_world_tool, see _shoulder_rotation
    sign = (1.0 if shoulder == 0 else -1.0) * (1.0 if elbow == 0 else -1.0)  # up: theta4 * X > 0
    th4 = sign * th4_abs
    bx, by = L3 + L4 * c4, sign * L4 * s4  # beta: the angle at joint 3 between link 3 and A
    phi3 = psi - xp.atan2(by, bx)  # absolute angle of link 3
    th3 = phi3 - (q2 + off[1])
    # e^{i phi} = e^{i psi} e^{-i beta} e^{i theta4}, phi = theta2 + theta3 + theta4
    hb = xp.hypot(bx, by)
    ux, uy = (cpsi * bx + spsi * by) / hb, (spsi * bx - cpsi * by) / hb
    cp, sp = ux * c4 - uy * sign * s4, uy * c4 + ux * sign * s4
    # W = R_4_tool = Rz(-phi) Rx(pi/2) Rz(-theta1) R_world_tool = Rz(t5) Ry(t6) Rz(t7)
    w02, w12, w22 = cp * m02 - sp * r22, -sp * m02 - cp * r22, m12
    w00, w10, w20 = cp * m00 - sp * r20, -sp * m00 - cp * r20, m10
    sb = xp.hypot(w02, w12)
    locked = sb < ik.wrist_lock_sin
    a_ref, ca_ref, sa_ref = ref5
    sbs = xp.maximum(sb, _TINY)
    a = xp.where(locked, a_ref, xp.atan2(w12, w02))
    ca, sa = xp.where(locked, ca_ref, w02 / sbs), xp.where(locked, sa_ref, w12 / sbs)
    sh6 = xp.where(locked, ca * w02 + sa * w12, sb)  # held: the tilt along theta5, signed
    b = xp.atan2(sh6, w22)
    # theta7 from the residual rotation Ry(-b) Rz(-a) W: exact pose even when sin(b) is tiny
    c = xp.atan2(ca * w10 - sa * w00, w22 * (ca * w00 + sa * w10) - sh6 * w20)
    q_a = (th1 - off[0], q2, th3 - off[2], th4 - off[3], a - off[4], b - off[5], c - off[6])
    q_b = (q_a[0], q2, q_a[2], q_a[3], a + (math.pi - off[4]), -b - off[5], c + (math.pi - off[6]))
    return q_a, q_b, sb
