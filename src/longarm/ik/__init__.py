"""longarm's inverse kinematics: poses -> joint angles.

* :mod:`~longarm.ik.branches`: slot labels, why a slot is empty, singular cases, tolerances.
* :mod:`~longarm.ik.pieper`: :class:`PieperIK`, all 8 branches in closed form, batched.
* :mod:`~longarm.ik.scalar`, :mod:`~longarm.ik.residual`, :mod:`~longarm.ik.jit`: the one-pose
  kernel, the exact FK residuals, the compiled (numba) kernels and when they load.
* :mod:`~longarm.ik.path_following`: one continuous branch along a pose sequence, refined
  locally near singular passages.
* :mod:`~longarm.ik.reachability`: why a path cannot be followed (which family, when, how far).
* :mod:`~longarm.ik.numerical`: the one numerical IK (damped least squares) for other robots.
"""

from longarm.ik.branches import BRANCH_LABELS, IKFailure, Singularity, branch_index, wrap_angle
from longarm.ik.path_following import IKPathResult, solve_path, solve_path_refined
from longarm.ik.pieper import IKResult, PieperIK

__all__ = [
    "BRANCH_LABELS",
    "IKFailure",
    "IKPathResult",
    "IKResult",
    "PieperIK",
    "Singularity",
    "branch_index",
    "solve_path",
    "solve_path_refined",
    "wrap_angle",
]
