"""Rotations and quaternion orders (wxyz in the API), SO(3) exp/log and Jacobians, SE(3) helpers."""

from longarm.geometry.se3 import pose_error

__all__ = ["pose_error"]
