"""Joint rates of a spherical-wrist arm from the TCP twist, as structure of arrays.

Private to :mod:`longarm.trajectory.joint_trajectory`. With the six free joints split into the arm (joints 1, 3,
4) and the wrist (5, 6, 7, whose axes meet at the wrist centre A), the TCP Jacobian is

    J = S [[Jp, 0], [Ja, Jw]],   S = [[I, -[r]x], [0, I]],   r = p_tcp - p_A,

with ``Jp`` the arm joints' Jacobian of point A and ``Ja``, ``Jw`` the angular blocks (the joint
axes). So ``J x = [bv; bw]`` is two 3x3 solves: ``Jp x_a = bv + r x bw``, then
``Jw x_w = bw - Ja x_a``. Everything is computed entry by entry on vectors of length N
(lists of arrays), from the chain evaluated once (:class:`longarm.kinematics.chain.ChainChunk`); its columns and their derivative are
the chain kernel's (:func:`~longarm.kinematics.chain.jacobian_columns`,
:func:`~longarm.kinematics.chain.jacobian_dot_columns`): no (N, 6, 6)
matrices, no batched small matrix products. ``Jdot dq`` comes from the same recurrence as the
Jacobian's derivative, without forming it.
"""

from __future__ import annotations

from typing import cast

import numpy as np

from longarm.kinematics.chain import Vec3, cross, jacobian_columns, jacobian_dot_columns

__all__ = ["WristRates"]

Mat3 = list  # three rows of Vec3


def _sub(a: Vec3, b: Vec3) -> Vec3:
    return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]


def _inv3(m: Mat3) -> tuple[Mat3, np.ndarray]:
    """Inverse of a 3x3 matrix field by the adjugate (rows of rows of arrays), and det."""
    (a, b, c), (d, e, f), (g, h, i) = m
    A, B, C = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * A + b * B + c * C
    with np.errstate(divide="ignore", invalid="ignore"):
        inv_det = 1.0 / det
    rows = [
        [A, c * h - b * i, b * f - c * e],
        [B, a * i - c * g, c * d - a * f],
        [C, b * g - a * h, a * e - b * d],
    ]
    return [[x * inv_det for x in row] for row in rows], det


def _matvec(m: Mat3, v: Vec3) -> Vec3:
    return [row[0] * v[0] + row[1] * v[1] + row[2] * v[2] for row in m]


def _matmul(a: Mat3, b: Mat3) -> Mat3:
    return [
        [a[i][0] * b[0][k] + a[i][1] * b[1][k] + a[i][2] * b[2][k] for k in range(3)]
        for i in range(3)
    ]


def _times_skew(m: Mat3, r: Vec3) -> Mat3:
    """``m @ [r]x`` with ``[r]x = [[0, -r2, r1], [r2, 0, -r0], [-r1, r0, 0]]``."""
    return [
        [
            row[1] * r[2] - row[2] * r[1],
            row[2] * r[0] - row[0] * r[2],
            row[0] * r[1] - row[1] * r[0],
        ]
        for row in m
    ]


def _frob2(m: Mat3) -> np.ndarray:
    return cast(np.ndarray, sum(x * x for row in m for x in row))


class WristRates:
    """The TCP Jacobian of the free joints, solved by blocks; see the module docstring.

    Args:
        z, p: per joint, its axis and origin in the world (lists of 3 arrays of length N);
        p_tool: the TCP (3 arrays); arm, wrist: indices of the arm and wrist joints in z, p.
    """

    def __init__(
        self,
        z: list[Vec3],
        p: list[Vec3],
        p_tool: Vec3,
        arm: tuple[int, ...],
        wrist: tuple[int, ...],
    ) -> None:
        self.z, self.p, self.p_tool = z, p, p_tool
        self.arm, self.wrist = arm, wrist
        self._n = np.broadcast(*p_tool).shape[0]
        p_A = p[wrist[0]]  # the wrist axes meet at A
        self.r = _sub(p_tool, p_A)
        # columns -> rows: Jp[i][k] = (z_k x (p_A - p_k))_i, Ja, Jw[i][k] = z_k[i]
        jp_cols = [cross(z[k], _sub(p_A, p[k])) for k in arm]
        self.Jp = [[jp_cols[c][i] for c in range(3)] for i in range(3)]
        self.Ja = [[z[k][i] for k in arm] for i in range(3)]
        self.Jw = [[z[k][i] for k in wrist] for i in range(3)]
        self.P, self.det_p = _inv3(self.Jp)
        self.W, self.det_w = _inv3(self.Jw)

    def solve(self, bv: Vec3, bw: Vec3) -> list[np.ndarray]:
        """x (6 arrays, arm joints then wrist joints) with ``J x = [bv; bw]``."""
        x_a = _matvec(self.P, [bv[i] + c for i, c in enumerate(cross(self.r, bw))])
        ja = _matvec(self.Ja, x_a)
        x_w = _matvec(self.W, [bw[i] - ja[i] for i in range(3)])
        return [*x_a, *x_w]

    def inverse_frobenius(self) -> np.ndarray:
        """``|J^-1|_F`` (N,): ``J^-1 = [[P, P[r]x], [-M, W - M[r]x]]``, ``M = W Ja P``."""
        M = _matmul(_matmul(self.W, self.Ja), self.P)
        MR = _times_skew(M, self.r)
        bottom_right = [[self.W[i][k] - MR[i][k] for k in range(3)] for i in range(3)]
        return np.sqrt(
            _frob2(self.P) + _frob2(_times_skew(self.P, self.r)) + _frob2(M) + _frob2(bottom_right)
        )

    def jacobian(self, order: tuple[int, ...], rows: np.ndarray | None = None) -> np.ndarray:
        """The (N, 6, len(order)) Jacobian of the joints ``order`` (indices into z, p), or only
        at the samples ``rows``."""

        def pick(x):
            x = np.broadcast_to(x, self._n)
            return x if rows is None else x[rows]

        pt = [pick(x) for x in self.p_tool]
        m = self._n if rows is None else len(rows)
        cols = jacobian_columns(
            [[pick(x) for x in self.z[k]] for k in order],
            [[pick(x) for x in self.p[k]] for k in order],
            pt,
        )
        out = np.empty((m, 6, len(order)))
        for c, (lin, ang) in enumerate(cols):
            for i in range(3):
                out[:, i, c] = lin[i]
                out[:, 3 + i, c] = ang[i]
        return out

    def bias(self, dq: list[np.ndarray | float]) -> tuple[Vec3, Vec3]:
        """``Jdot dq`` (linear, angular parts; 3 arrays each) for joint speeds ``dq`` (one array
        per joint of z, p, in chain order).

        Joint i's axis and origin move with the links upstream of it: ``dz_i = w_{i-1} x z_i``,
        ``dp_i = v`` of that origin; the column ``[z_i x (p - p_i); z_i]`` changes at
        ``[dz_i x (p - p_i) + z_i x (dp - dp_i); dz_i]``.
        """
        lin: Vec3 = [0.0, 0.0, 0.0]
        ang: Vec3 = [0.0, 0.0, 0.0]
        for i, (dv, dw) in enumerate(jacobian_dot_columns(self.z, self.p, self.p_tool, dq)):
            lin = [lin[r] + dq[i] * dv[r] for r in range(3)]
            ang = [ang[r] + dq[i] * dw[r] for r in range(3)]
        return lin, ang
