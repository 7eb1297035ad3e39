"""longarm: smooth 6-DoF B-spline tool paths and joint trajectories for a long, slender
7-joint manipulator, on Pinocchio.

Conventions (see README): lengths [m], angles [rad], time [s]; ``T_a_b`` is the pose of frame b
in frame a; quaternions are scalar-first ``quat_wxyz`` everywhere in the public API.
"""

from longarm.errors import (
    InputError,
    JointLimitError,
    LongArmError,
    PathContinuityError,
    RobotDataError,
    SingularityError,
    UnreachableError,
    WaypointError,
)

# --- model (issue 2) ---
from longarm.model import TOOL_FRAME, WRIST_FRAME, LongArm, pose_error
from longarm.robot_data import DHRow, JointSpec, LinkBody, RobotData, load_robot_data
from longarm.urdf import urdf_text, write_urdf
# --- end model ---

# --- path (issue 4) ---
# --- end path ---

__version__ = "0.1.0"

__all__ = [
    "InputError",
    "JointLimitError",
    "LongArmError",
    "PathContinuityError",
    "RobotDataError",
    "SingularityError",
    "UnreachableError",
    "WaypointError",
    "__version__",
    # --- model names ---
    "DHRow",
    "JointSpec",
    "LinkBody",
    "LongArm",
    "RobotData",
    "TOOL_FRAME",
    "WRIST_FRAME",
    "load_robot_data",
    "pose_error",
    "urdf_text",
    "write_urdf",
    # --- path names ---
]
