"""SE(3) helpers on homogeneous transforms ``T_a_b`` (4, 4) [m]."""

from __future__ import annotations

import numpy as np

from longarm.geometry.rotations import matrix_angle_between

__all__ = ["pose_error"]


def pose_error(T_a: np.ndarray, T_b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance between poses: position error [m] and rotation angle [rad], shape (...,).

    Args:
        T_a, T_b: homogeneous transforms (..., 4, 4).
    """
    dp = np.linalg.norm(T_a[..., :3, 3] - T_b[..., :3, 3], axis=-1)
    return dp, matrix_angle_between(T_a[..., :3, :3], T_b[..., :3, :3])
