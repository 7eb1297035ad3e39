"""Batched kinematics of a serial chain of z-revolute joints, as structure of arrays.

Private to :mod:`longarm.kinematics.model`. The chain ``T_i = T_{i-1} P_i Rz(q_i)`` is held as twelve
vectors of length N (the entries of R and p), processed in cache-sized chunks; products with
the constant placements P_i skip their zero and unit entries. This is several times faster than
stacked 4x4 products for the 12,001-sample paths longarm works on, and every array operation is
on a contiguous vector.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

__all__ = [
    "CHUNK",
    "ChainChunk",
    "SoAChain",
    "Vec3",
    "chunk_frames",
    "cross",
    "jacobian_columns",
    "jacobian_dot_columns",
]

#: Configurations per chunk (keeps the vectors in cache).
CHUNK = 8192

Vec3 = list  # three entries, each a float or an (m,) array


def _lin(row: Vec3, coeffs: list[float]):
    acc = None
    for x, a in zip(row, coeffs, strict=True):
        if a == 0.0:
            continue
        term = x if a == 1.0 else (-x if a == -1.0 else a * x)
        acc = term if acc is None else acc + term
    return 0.0 if acc is None else acc


def _compose(R: list[Vec3], p: Vec3, P: np.ndarray) -> tuple[list[Vec3], Vec3]:
    """``[R p] @ P`` for a constant 4x4 transform P."""
    Pr = P[:3, :3].tolist()
    cols = [[Pr[0][k], Pr[1][k], Pr[2][k]] for k in range(3)]
    t = P[:3, 3].tolist()
    return [[_lin(row, cols[k]) for k in range(3)] for row in R], [
        p[r] + _lin(R[r], t) for r in range(3)
    ]


def cross(a: Vec3, b: Vec3) -> Vec3:
    """``a x b`` for 3-vectors given as lists of three floats or (m,) arrays."""
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


@dataclass
class ChainChunk:
    """One chunk of configurations: rows ``sl`` of the batch.

    Attributes:
        z, p: per joint, its axis z_i and origin p_i in the world (lists of 3 vectors).
        R: per joint, the rotation of its frame in the world (3 rows of 3 vectors).
        frames: per extra frame name, its rotation (3 rows of 3) and origin.
    """

    sl: slice
    z: list[Vec3]
    p: list[Vec3]
    R: list[list[Vec3]]
    frames: dict[str, tuple[list[Vec3], Vec3]]


class SoAChain:
    """A chain of z-revolute joints with constant placements, plus fixed frames on its links.

    Args:
        joint_placements: (n_joints, 4, 4), joint i's placement in joint i-1's frame.
        frames: name -> (0-based index of the parent joint, 4x4 placement in that joint frame).
    """

    def __init__(
        self, joint_placements: np.ndarray, frames: dict[str, tuple[int, np.ndarray]]
    ) -> None:
        self.placements = [np.asarray(P, dtype=np.float64) for P in joint_placements]
        self.frames = frames

    def chunks(self, q: np.ndarray, chunk: int = CHUNK) -> Iterator[ChainChunk]:
        """Evaluate the chain on q (N, n_joints), ``chunk`` configurations at a time."""
        n = q.shape[0]
        for i0 in range(0, n, max(chunk, 1)):
            sl = slice(i0, min(i0 + chunk, n))
            qc = q[sl].T
            c, s = np.cos(qc), np.sin(qc)
            R: list[Vec3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
            p: Vec3 = [0.0, 0.0, 0.0]
            zs, ps, Rs, frames = [], [], [], {}
            for i, P in enumerate(self.placements):
                R, p = _compose(R, p, P)
                ci, si = c[i], s[i]
                for row in R:  # Rz(q_i) mixes columns 0 and 1
                    x, y = row[0], row[1]
                    row[0], row[1] = ci * x + si * y, ci * y - si * x
                zs.append([R[0][2], R[1][2], R[2][2]])
                ps.append(list(p))
                Rs.append(R)
                for name, (parent, F) in self.frames.items():
                    if parent == i:
                        frames[name] = _compose(R, p, F)
            yield ChainChunk(sl, zs, ps, Rs, frames)

    def frame(self, q: np.ndarray, name: str) -> np.ndarray:
        """``T_world_frame`` (N, 4, 4)."""
        out = np.empty((q.shape[0], 4, 4))
        for ch in self.chunks(q):
            _write_frame(out[ch.sl], ch, name)
        return out

    def joint_frames(self, q: np.ndarray) -> np.ndarray:
        """``T_world_joint_i`` for every joint i (N, n_joints, 4, 4)."""
        n_j = len(self.placements)
        out = np.empty((q.shape[0], n_j, 4, 4))
        for ch in self.chunks(q):
            block = out[ch.sl]
            block[:, :, 3] = (0.0, 0.0, 0.0, 1.0)
            for i in range(n_j):
                for r in range(3):
                    for k in range(3):
                        block[:, i, r, k] = ch.R[i][r][k]
                    block[:, i, r, 3] = ch.p[i][r]
        return out

    def frame_position(self, q: np.ndarray, name: str) -> np.ndarray:
        """Origin of a frame in the world (N, 3)."""
        out = np.empty((q.shape[0], 3))
        for ch in self.chunks(q):
            p = ch.frames[name][1]
            for r in range(3):
                out[ch.sl, r] = p[r]
        return out

    def jacobian(self, q: np.ndarray, frame: str) -> np.ndarray:
        """Jacobian of a frame's origin, LOCAL_WORLD_ALIGNED rows [v; omega] (N, 6, n_joints)."""
        out = np.empty((q.shape[0], 6, len(self.placements)))
        for ch in self.chunks(q):
            _write_jacobian(out[ch.sl], ch, frame)
        return out

    def jacobian_dot(self, q: np.ndarray, dq: np.ndarray, frame: str) -> np.ndarray:
        """d/dt of :meth:`jacobian` along the joint velocity dq (N, n_joints) (N, 6, n_joints)."""
        out = np.empty((q.shape[0], 6, len(self.placements)))
        for ch in self.chunks(q):
            _write_jacobian_dot(out[ch.sl], ch, dq[ch.sl], frame)
        return out


def _write_frame(block: np.ndarray, ch: ChainChunk, name: str) -> None:
    R, p = ch.frames[name]
    block[:, 3] = (0.0, 0.0, 0.0, 1.0)
    for r in range(3):
        for k in range(3):
            block[:, r, k] = R[r][k]
        block[:, r, 3] = p[r]


def jacobian_columns(z: list[Vec3], p: list[Vec3], pt: Vec3) -> list[tuple[Vec3, Vec3]]:
    """Per joint its Jacobian column ``(z_i x (pt - p_i), z_i)`` for the point ``pt``
    (LOCAL_WORLD_ALIGNED: linear part, angular part; world axes)."""
    return [
        (cross(zi, [pt[0] - pi[0], pt[1] - pi[1], pt[2] - pi[2]]), zi)
        for zi, pi in zip(z, p, strict=True)
    ]


def jacobian_dot_columns(
    z: list[Vec3], p: list[Vec3], pt: Vec3, dq: list
) -> list[tuple[Vec3, Vec3]]:
    """Per joint the time derivative of its Jacobian column along the joint speeds ``dq``
    (one float or (m,) array per joint) [1/s].

    Joint i's axis z_i and origin p_i move with the links upstream of it:
    ``dz_i = w_{i-1} x z_i`` and ``dp_i = sum_{j<i} dq_j z_j x (p_i - p_j)``, with
    ``w_{i-1} = sum_{j<i} dq_j z_j``; the column ``[z_i x (pt - p_i); z_i]`` differentiates to
    ``[dz_i x (pt - p_i) + z_i x (dpt - dp_i); dz_i]``. ``Jdot dq`` is ``sum_i dq_i`` times
    these columns.
    """
    arms = [[pt[r] - pi[r] for r in range(3)] for pi in p]
    w: Vec3 = [0.0, 0.0, 0.0]  # angular velocity of the link before joint i
    c: Vec3 = [0.0, 0.0, 0.0]  # sum_{j<i} dq_j z_j x p_j
    dzs, dps = [], []
    dpt: Vec3 = [0.0, 0.0, 0.0]  # velocity of the point
    for i, (zi, pi) in enumerate(zip(z, p, strict=True)):
        dzs.append(cross(w, zi))
        wp = cross(w, pi)
        dps.append([wp[r] - c[r] for r in range(3)])
        wz = [dq[i] * zi[r] for r in range(3)]
        zxp = cross(wz, pi)
        w = [w[r] + wz[r] for r in range(3)]
        c = [c[r] + zxp[r] for r in range(3)]
        va = cross(wz, arms[i])
        dpt = [dpt[r] + va[r] for r in range(3)]
    out = []
    for i in range(len(z)):
        a = cross(dzs[i], arms[i])
        b = cross(z[i], [dpt[r] - dps[i][r] for r in range(3)])
        out.append(([a[r] + b[r] for r in range(3)], dzs[i]))
    return out


def _write_columns(block: np.ndarray, cols: list[tuple[Vec3, Vec3]]) -> None:
    for i, (lin, ang) in enumerate(cols):
        for r in range(3):
            block[:, r, i] = lin[r]
            block[:, 3 + r, i] = ang[r]


def _write_jacobian(block: np.ndarray, ch: ChainChunk, frame: str) -> None:
    _write_columns(block, jacobian_columns(ch.z, ch.p, ch.frames[frame][1]))


def _write_jacobian_dot(block: np.ndarray, ch: ChainChunk, dq: np.ndarray, frame: str) -> None:
    """d/dt of the Jacobian along dq (chunk, n_joints): :func:`jacobian_dot_columns`."""
    _write_columns(block, jacobian_dot_columns(ch.z, ch.p, ch.frames[frame][1], list(dq.T)))


def chunk_frames(chunks: list[ChainChunk], n: int, name: str) -> np.ndarray:
    """``T_world_frame`` (N, 4, 4) from an evaluated chain."""
    out = np.empty((n, 4, 4))
    for ch in chunks:
        _write_frame(out[ch.sl], ch, name)
    return out
