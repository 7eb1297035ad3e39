"""Beyond the long arm: B-spline tool paths for standard robots, through numerical IK.

The path module knows nothing of the long arm: a :class:`longarm.BSplinePath` is a tool pose as
a function of time. Here it is planned for a robot of ``example-robot-data`` (the UR5, or the
Panda with its fingers locked), solved along the path by Pinocchio damped-least-squares IK
(each sample warm-started from the previous solution), and returned as a joint trajectory
``(t, q)`` with the robot's :class:`longarm.viz.viewer.RobotVisual`, ready for
:func:`longarm.viz.viewer.export_html` or :class:`longarm.viz.viewer.Viewer`.

Frames: the world frame is the robot's base frame (z up); the tool frame is ``tool0`` (UR5,
the flange, z out of it) or ``panda_hand_tcp`` (Panda, between the fingertips, z along the
fingers). Lengths [m], angles [rad], time [s].
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from longarm.errors import InputError
from longarm.geometry.rotations import matrix_to_quat_wxyz, quat_wxyz_to_matrix
from longarm.ik.numerical import (
    NumericalIKPath,
    solve_ik_path,
)
from longarm.path.tool_path import BSplinePath, PathSamples
from longarm.path.waypoints import Waypoint
from longarm.viz.viewer import RobotVisual

__all__ = [
    "ROBOTS",
    "NumericalIKPath",
    "RobotPlan",
    "default_waypoints",
    "load_robot",
    "plan_robot_path",
    "solve_ik_path",
]


@dataclass(frozen=True)
class _RobotSpec:
    tool_frame: str
    #: joints locked at their reference value (the Panda's fingers)
    locked_joints: tuple[str, ...]
    #: configuration the first IK sample starts from [rad]
    seed: tuple[float, ...]


ROBOTS: dict[str, _RobotSpec] = {
    "ur5": _RobotSpec("tool0", (), (0.0, -1.9, 1.9, -1.57, -1.57, 0.0)),
    "panda": _RobotSpec(
        "panda_hand_tcp",
        ("panda_finger_joint1", "panda_finger_joint2"),
        (0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785),
    ),
}


def _check_name(name: Any) -> str:
    key = str(name).lower() if isinstance(name, str) else None
    if key not in ROBOTS:
        raise InputError(
            f"robot must be one of {sorted(ROBOTS)}, got {name!r}", value=name, field="robot"
        )
    return key


def load_robot(name: str = "ur5") -> RobotVisual:
    """A robot of ``example-robot-data`` (``"ur5"`` or ``"panda"``; installed locally, no
    network) as a :class:`RobotVisual`: its model (the Panda's fingers locked, 7 joints), visual
    meshes and tool frame."""
    import example_robot_data

    key = _check_name(name)
    spec = ROBOTS[key]
    robot = example_robot_data.load(key)
    model, visual = robot.model, robot.visual_model
    if spec.locked_joints:
        ids = [model.getJointId(j) for j in spec.locked_joints]
        model, visual = pin.buildReducedModel(model, visual, ids, robot.q0)
    return RobotVisual(model, visual, spec.tool_frame, key)


def _pose(position: Sequence[float], rpy: Sequence[float]) -> Waypoint:
    R = pin.rpy.rpyToMatrix(*[float(a) for a in rpy])
    return Waypoint(position, matrix_to_quat_wxyz(R))


def default_waypoints(name: str = "ur5") -> list[Waypoint]:
    """Four reachable tool targets for the robot: a sweep in front of it, the tool pointing
    down (roll pi about x) and turning about and tilting off the vertical on the way.

    Positions [m] in the base frame; orientations from roll, pitch, yaw [rad] as
    ``R_world_tool = Rz(yaw) Ry(pitch) Rx(roll)``."""
    key = _check_name(name)
    if key == "ur5":
        return [
            _pose([0.40, -0.30, 0.20], [np.pi, 0.0, 0.0]),
            _pose([0.50, -0.05, 0.40], [np.pi, 0.3, 0.4]),
            _pose([0.35, 0.25, 0.45], [np.pi - 0.3, 0.0, 0.9]),
            _pose([0.30, 0.40, 0.15], [np.pi, 0.0, 1.2]),
        ]
    return [
        _pose([0.45, -0.25, 0.25], [np.pi, 0.0, 0.0]),
        _pose([0.55, -0.05, 0.45], [np.pi, 0.3, 0.4]),
        _pose([0.40, 0.20, 0.55], [np.pi - 0.3, 0.0, 0.8]),
        _pose([0.35, 0.35, 0.20], [np.pi, 0.0, 1.2]),
    ]


@dataclass(frozen=True, eq=False)
class RobotPlan:
    """A tool path planned for a standard robot, and its joint trajectory.

    Attributes:
        robot: the model, visual geometry and tool frame (for the viewer).
        path: the :class:`~longarm.BSplinePath`; samples: it, every ``dt``.
        T_world_tool: (N, 4, 4) the sampled tool poses [m]; T_world_target: (M, 4, 4) the
            waypoints'.
        ik: the :class:`NumericalIKPath` (``ik.q`` is the joint trajectory).
    """

    robot: RobotVisual
    path: BSplinePath
    samples: PathSamples
    T_world_tool: np.ndarray
    T_world_target: np.ndarray
    ik: NumericalIKPath

    @property
    def t(self) -> np.ndarray:
        """(N,) sample times [s]."""
        return self.samples.t

    @property
    def q(self) -> np.ndarray:
        """(N, nq) joint trajectory [rad]."""
        return self.ik.q


def _poses(position: np.ndarray, R: np.ndarray) -> np.ndarray:
    T = np.zeros((position.shape[0], 4, 4))
    T[:, :3, :3] = R
    T[:, :3, 3] = position
    T[:, 3, 3] = 1.0
    return T


def plan_robot_path(
    name: str = "ur5",
    waypoints: Sequence[Waypoint] | None = None,
    *,
    duration: float = 8.0,
    dt: float = 0.01,
    through: bool = True,
    orientation: str = "so3",
    degree: int = 4,
    q_start: Any = None,
    on_failure: str = "raise",
) -> RobotPlan:
    """Plan a B-spline tool path for a standard robot and solve it by numerical IK.

    Args:
        name: ``"ur5"`` or ``"panda"``.
        waypoints: tool targets (default :func:`default_waypoints`).
        duration: T_end [s]; dt: sampling step [s].
        through, orientation, degree: the :class:`~longarm.BSplinePath` options (default: pass
            through every target, orientation on SO(3)).
        q_start: IK start of the first sample (nq,) [rad]; default the robot's seed.
        on_failure: see :func:`solve_ik_path`.
    """
    key = _check_name(name)
    robot = load_robot(key)
    wps = list(default_waypoints(key) if waypoints is None else waypoints)
    path = BSplinePath(
        wps, duration=duration, through=through, orientation=orientation, degree=degree
    )
    samples = path.sample(dt)
    T = _poses(samples.position, samples.R_world_tool)
    seed = ROBOTS[key].seed if q_start is None else q_start
    ik = solve_ik_path(robot.model, robot.tool_frame or "", T, seed, on_failure=on_failure)
    targets = _poses(
        np.array([w.position for w in wps]),
        quat_wxyz_to_matrix(np.array([w.quat_wxyz for w in wps])),
    )
    return RobotPlan(robot, path, samples, T, targets, ik)
