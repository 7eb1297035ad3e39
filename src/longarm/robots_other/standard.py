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

from longarm._util.checks import as_finite_array, as_transform
from longarm.errors import InputError, UnreachableError
from longarm.geometry.rotations import matrix_to_quat_wxyz, quat_wxyz_to_matrix
from longarm.path.tool_path import BSplinePath, PathSamples
from longarm.path.waypoints import Waypoint
from longarm.viz.viewer import RobotVisual

__all__ = [
    "ROBOTS",
    "IKPathResult",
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

#: IK convergence: norm of the SE(3) log error [m, rad].
IK_TOL = 1e-10
IK_MAX_ITERATIONS = 100
#: Damping lambda^2 of the least-squares step [m^2].
IK_DAMPING = 1e-8
#: Largest joint move in one IK iteration [rad].
IK_MAX_ITERATION_STEP = 0.2
#: A joint that moves more than this between two samples [rad] is a branch jump.
MAX_JOINT_STEP = 0.5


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
class IKPathResult:
    """Numerical IK along a pose sequence.

    Attributes:
        q: (N, nq) configurations [rad].
        position_error: (N,) TCP position residual |p(q) - p_target| [m].
        rotation_error: (N,) tool rotation residual [rad].
        iterations: (N,) IK iterations each sample took.
        converged: (N,) whether the SE(3) error fell below the tolerance within the limits.
        max_joint_step: (N,) largest joint move from the previous sample [rad] (0 at 0).
    """

    q: np.ndarray
    position_error: np.ndarray
    rotation_error: np.ndarray
    iterations: np.ndarray
    converged: np.ndarray
    max_joint_step: np.ndarray

    @property
    def ok(self) -> bool:
        """Every sample converged, and no joint jumped more than ``MAX_JOINT_STEP``."""
        return bool(np.all(self.converged) and np.all(self.max_joint_step <= MAX_JOINT_STEP))

    def summary(self) -> str:
        """One line: worst residuals, iterations, failures."""
        bad = np.flatnonzero(~self.converged)
        return (
            f"{self.q.shape[0]} samples, worst residual {self.position_error.max():.2e} m / "
            f"{self.rotation_error.max():.2e} rad, {self.iterations.mean():.1f} iterations on "
            f"average (max {self.iterations.max()}), largest joint step "
            f"{self.max_joint_step.max():.3g} rad, "
            + (
                f"{bad.size} not converged (first: sample {bad[0]})"
                if bad.size
                else "all converged"
            )
        )


def solve_ik_path(
    model: pin.Model,
    tool_frame: str,
    T_world_tool: Any,
    q_start: Any,
    *,
    tol: float = IK_TOL,
    max_iterations: int = IK_MAX_ITERATIONS,
    damping: float = IK_DAMPING,
    on_failure: str = "raise",
    clip_to_limits: bool = True,
) -> IKPathResult:
    """Damped-least-squares IK at every pose (N, 4, 4), warm-started from the previous one.

    Each iteration takes the Gauss-Newton step on ``log6(T(q)^-1 T_target)`` (local frame, with
    ``Jlog6``), damped by ``damping``, at most ``IK_MAX_ITERATION_STEP`` per joint, and clips q
    to the model's position limits (so the model's joints must be plain revolute or prismatic
    ones, nq = nv, as the UR5's and the Panda's are).

    ``clip_to_limits=False`` leaves q unclipped (for joints that turn through their modelled
    +-pi limits, or to compare with a solver that ignores limits).

    Args:
        model: Pinocchio model; tool_frame: name of the frame to place.
        T_world_tool: targets (N, 4, 4) [m].
        q_start: (nq,) where the first sample starts [rad].
        tol: convergence on the norm of the 6-vector error [m, rad].
        on_failure: ``"raise"``: :class:`~longarm.errors.UnreachableError` at the first sample
            that does not converge (or jumps more than ``MAX_JOINT_STEP``), naming it and its
            residual; ``"report"``: return, with ``converged`` False there.
    """
    if on_failure not in ("raise", "report"):
        raise InputError(
            f"on_failure must be 'raise' or 'report', got {on_failure!r}",
            value=on_failure,
            field="on_failure",
        )
    if not model.existFrame(tool_frame):
        raise InputError(
            f"tool_frame {tool_frame!r} is not a frame of the model",
            value=tool_frame,
            field="tool_frame",
        )
    T, _ = as_transform(T_world_tool, "T_world_tool")
    q = as_finite_array(q_start, "q_start", shape=(model.nq,)).copy()
    fid = model.getFrameId(tool_frame)
    data = model.createData()
    lo, hi = model.lowerPositionLimit, model.upperPositionLimit
    n = T.shape[0]
    out = np.empty((n, model.nq))
    pos_err, rot_err = np.empty(n), np.empty(n)
    iters, conv, step = np.zeros(n, dtype=int), np.zeros(n, dtype=bool), np.zeros(n)
    eye6 = np.eye(6)
    for k in range(n):
        target = pin.SE3(T[k, :3, :3], T[k, :3, 3])
        for it in range(max_iterations + 1):
            pin.framesForwardKinematics(model, data, q)
            iMd = data.oMf[fid].actInv(target)
            err = pin.log6(iMd).vector
            if np.linalg.norm(err) < tol or it == max_iterations:
                break
            J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL)
            J = -pin.Jlog6(iMd.inverse()) @ J
            dq = -J.T @ np.linalg.solve(J @ J.T + damping * eye6, err)
            big = np.max(np.abs(dq))
            if big > IK_MAX_ITERATION_STEP:  # trust region: far from the solution, go slowly
                dq *= IK_MAX_ITERATION_STEP / big
            q = pin.integrate(model, q, dq)
            if clip_to_limits:
                q = np.clip(q, lo, hi)
        out[k] = q
        iters[k] = it
        M = data.oMf[fid]
        pos_err[k] = np.linalg.norm(M.translation - T[k, :3, 3])
        rot_err[k] = np.linalg.norm(pin.log3(M.rotation.T @ T[k, :3, :3]))
        conv[k] = np.linalg.norm(err) < tol
        if k:
            step[k] = np.max(np.abs(pin.difference(model, out[k - 1], q)))
        if on_failure == "raise" and (not conv[k] or step[k] > MAX_JOINT_STEP):
            why = (
                f"did not converge in {max_iterations} iterations"
                if not conv[k]
                else f"jumped {step[k]:.3g} rad (> {MAX_JOINT_STEP} rad) from the previous one"
            )
            raise UnreachableError(
                f"numerical IK for {tool_frame!r} at sample {k} of {n} {why}: residual "
                f"{pos_err[k]:.3g} m, {rot_err[k]:.3g} rad, target position "
                f"{np.round(T[k, :3, 3], 4).tolist()} m",
                value=k,
                field="T_world_tool",
            )
    return IKPathResult(out, pos_err, rot_err, iters, conv, step)


@dataclass(frozen=True, eq=False)
class RobotPlan:
    """A tool path planned for a standard robot, and its joint trajectory.

    Attributes:
        robot: the model, visual geometry and tool frame (for the viewer).
        path: the :class:`~longarm.BSplinePath`; samples: it, every ``dt``.
        T_world_tool: (N, 4, 4) the sampled tool poses [m]; T_world_target: (M, 4, 4) the
            waypoints'.
        ik: the :class:`IKPathResult` (``ik.q`` is the joint trajectory).
    """

    robot: RobotVisual
    path: BSplinePath
    samples: PathSamples
    T_world_tool: np.ndarray
    T_world_target: np.ndarray
    ik: IKPathResult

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
