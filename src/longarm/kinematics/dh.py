"""The DH reference product: the chain of standard DH matrices straight from the data file.

Independent of the URDF and of Pinocchio on purpose: it is the first of the three forward
kinematics that :mod:`longarm.kinematics.validation` compares.
"""

from __future__ import annotations

import math

import numpy as np

from longarm.robot.data import RobotData

__all__ = ["dh_chain", "dh_transform"]


def dh_transform(theta: np.ndarray, d: float, a: float, alpha: float) -> np.ndarray:
    """``Rz(theta) Tz(d) Tx(a) Rx(alpha)`` for a batch of angles ``theta`` (N,) -> (N, 4, 4)."""
    theta = np.asarray(theta, dtype=np.float64)
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = math.cos(alpha), math.sin(alpha)
    T = np.zeros((*theta.shape, 4, 4))
    T[..., 0, 0] = ct
    T[..., 0, 1] = -st * ca
    T[..., 0, 2] = st * sa
    T[..., 0, 3] = a * ct
    T[..., 1, 0] = st
    T[..., 1, 1] = ct * ca
    T[..., 1, 2] = -ct * sa
    T[..., 1, 3] = a * st
    T[..., 2, 1] = sa
    T[..., 2, 2] = ca
    T[..., 2, 3] = d
    T[..., 3, 3] = 1.0
    return T


def dh_chain(data: RobotData, q: np.ndarray) -> np.ndarray:
    """Every DH frame in the world by the product of DH matrices (plain numpy).

    This is the independent, textbook forward kinematics used to cross-check Pinocchio.

    Args:
        q: joint angles (N, 7) [rad].

    Returns:
        ``T_world_frame_i`` for i = 0..7, shape (N, 8, 4, 4); index 7 is the tool (TCP).
    """
    q = np.asarray(q, dtype=np.float64)
    n = q.shape[0]
    out = np.empty((n, len(data.dh) + 1, 4, 4))
    out[:, 0] = np.eye(4)
    for i, row in enumerate(data.dh):
        out[:, i + 1] = out[:, i] @ dh_transform(
            q[:, i] + row.theta_offset, row.d, row.a, row.alpha
        )
    return out
