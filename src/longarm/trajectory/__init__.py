"""longarm's joint trajectories: from a tool path to what the joints do, and when.

* :mod:`~longarm.trajectory.rates`: joint rates from the TCP twist by 3x3 blocks.
* :mod:`~longarm.trajectory.joint_trajectory`: q, dq, ddq, dddq along sampled poses.
* :mod:`~longarm.trajectory.report`: limits, singular passages, ``feasible`` and advice.
* :mod:`~longarm.trajectory.timing`, :mod:`~longarm.trajectory.timing_reach`: the
  time-optimal jerk-limited timing law of a joint path.
* :mod:`~longarm.trajectory.retime`: that timing for a tool path through the IK.
"""

from longarm.trajectory.joint_trajectory import JointTrajectory, joint_trajectory
from longarm.trajectory.report import LimitViolation, SingularApproach, TrajectoryReport
from longarm.trajectory.retime import retime
from longarm.trajectory.timing import TimingLaw, retime_joint_path

__all__ = [
    "JointTrajectory",
    "LimitViolation",
    "SingularApproach",
    "TimingLaw",
    "TrajectoryReport",
    "joint_trajectory",
    "retime",
    "retime_joint_path",
]
