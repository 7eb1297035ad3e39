"""longarm's planning: the :class:`LongArm` facade and the job users run.

* :mod:`~longarm.planning.arm`: :class:`LongArm` (kinematics, ik, ik_path, joint_trajectory,
  retime on one object).
* :mod:`~longarm.planning.plan`: waypoints -> path -> trajectory -> files (CSV, NPZ, JSON,
  figures) written as one set.
* :mod:`~longarm.planning.validation`: the IK round trip of ``longarm validate``.
"""

from longarm.planning.arm import LongArm

__all__ = ["LongArm"]
