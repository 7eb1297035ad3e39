"""Beyond the long arm: a B-spline tool path for the UR5 and the Panda (example-robot-data),
solved by Pinocchio's numerical IK and played with the same viewer."""

from __future__ import annotations

import os

import numpy as np
import pinocchio as pin
import pytest

from longarm import InputError, UnreachableError
from longarm.geometry.rotations import quat_wxyz_to_matrix, quat_xyzw_to_wxyz
from longarm.ik.numerical import MAX_JOINT_STEP, solve_ik_path
from longarm.robots_other.standard import default_waypoints, load_robot, plan_robot_path
from longarm.viz.viewer import Viewer, build_scene

#: IK residual [m], [rad] (the solver's tolerance on the SE(3) error is 1e-10).
IK_TOL = 1e-9


@pytest.fixture(scope="module", params=["ur5", "panda"])
def plan(request):
    return plan_robot_path(request.param)


def _fk(robot, q: np.ndarray) -> np.ndarray:
    model = robot.model
    data = model.createData()
    fid = model.getFrameId(robot.tool_frame)
    out = np.empty((q.shape[0], 4, 4))
    for k, qk in enumerate(q):
        pin.framesForwardKinematics(model, data, qk)
        out[k] = data.oMf[fid].homogeneous
    return out


def test_models_are_the_standard_robots():
    ur5, panda = load_robot("ur5"), load_robot("panda")
    assert (ur5.model.nq, ur5.tool_frame, len(ur5.visual_model.geometryObjects)) == (6, "tool0", 7)
    assert panda.model.nq == 7  # fingers locked
    assert panda.tool_frame == "panda_hand_tcp"
    assert all(g.meshPath.endswith(".dae") for g in ur5.visual_model.geometryObjects)


def test_ik_follows_the_whole_path(plan):
    ik = plan.ik
    assert ik.ok, ik.summary()
    assert ik.position_error.max() < IK_TOL and ik.rotation_error.max() < IK_TOL
    T = _fk(plan.robot, plan.q)  # independent forward kinematics of the solution
    np.testing.assert_allclose(T, plan.T_world_tool, atol=IK_TOL)
    model = plan.robot.model
    assert np.all(plan.q >= model.lowerPositionLimit) and np.all(plan.q <= model.upperPositionLimit)
    assert ik.max_joint_step.max() < 0.05  # 10 ms steps: a smooth joint path, no branch jump
    assert ik.iterations[1:].max() <= 10  # warm-started


def test_the_path_passes_through_the_waypoints(plan):
    times = plan.path.waypoint_times
    at = plan.path.at(times)
    np.testing.assert_allclose(at.position, [w.position for w in plan.path.waypoints], atol=1e-9)
    dots = np.abs(np.sum(at.quat_wxyz * np.array([w.quat_wxyz for w in plan.path.waypoints]), 1))
    np.testing.assert_allclose(dots, 1.0, atol=1e-9)
    np.testing.assert_allclose(plan.T_world_target[:, :3, 3], at.position, atol=1e-9)


def test_unreachable_target_raises_naming_the_sample():
    far = default_waypoints("ur5")
    far[2] = type(far[2])([1.2, 0.0, 0.4], far[2].quat_wxyz)  # beyond the UR5's 0.85 m reach
    with pytest.raises(UnreachableError, match=r"at sample \d+ of \d+") as err:
        plan_robot_path("ur5", far, duration=4.0, dt=0.02)
    assert err.value.field == "T_world_tool" and isinstance(err.value.value, int)
    report = plan_robot_path("ur5", far, duration=4.0, dt=0.02, on_failure="report")
    assert not report.ik.ok
    assert 0 < np.count_nonzero(~report.ik.converged) < report.q.shape[0]
    assert report.ik.position_error[~report.ik.converged].min() > 1e-3
    assert "not converged" in report.ik.summary()


def test_a_joint_jump_is_reported():
    robot = load_robot("ur5")
    T = _fk(
        robot, np.array([[0.0, -1.9, 1.9, -1.57, -1.57, 0.0], [2.0, -1.9, 1.9, -1.57, -1.57, 0.0]])
    )
    with pytest.raises(UnreachableError, match="jumped"):
        solve_ik_path(robot.model, "tool0", T, np.array([0.0, -1.9, 1.9, -1.57, -1.57, 0.0]))
    result = solve_ik_path(
        robot.model, "tool0", T, np.array([0.0, -1.9, 1.9, -1.57, -1.57, 0.0]), on_failure="report"
    )
    assert result.max_joint_step[1] > MAX_JOINT_STEP and not result.ok


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"tool_frame": "nope"}, "tool_frame"),
        ({"q_start": np.zeros(5)}, "q_start"),
        ({"T_world_tool": np.zeros((2, 4, 4))}, "T_world_tool"),
        ({"on_failure": "ignore"}, "on_failure"),
    ],
)
def test_ik_bad_input_names_the_field(kwargs, field):
    model = load_robot("ur5").model
    args = {"tool_frame": "tool0", "T_world_tool": np.eye(4), "q_start": np.zeros(6), **kwargs}
    with pytest.raises(InputError) as err:
        solve_ik_path(model, **args)
    assert err.value.field == field


def test_unknown_robot_is_refused():
    with pytest.raises(InputError, match="ur5") as err:
        load_robot("kuka")
    assert err.value.field == "robot"


def test_the_viewer_plays_it_with_pinocchios_placements(plan):
    scene = build_scene(
        plan.robot,
        plan.t,
        plan.q,
        tcp_path=plan.samples.position,
        targets=plan.T_world_target,
        fps=20,
    )
    visual = plan.robot.visual_model
    meshes = [c for c in scene.commands if c["type"] == "set_object" and "/visuals/" in c["path"]]
    assert len(meshes) == len(visual.geometryObjects)
    assert {m["object"]["object"]["type"] for m in meshes} == {"_meshfile_object"}
    assert {m["object"]["object"]["format"] for m in meshes} == {"dae"}
    (anim,) = [c for c in scene.commands if c["type"] == "set_animation"]
    clips = {a["path"]: a["clip"] for a in anim["animations"]}
    frame = 37  # t = 1.85 s: sample 185 at dt = 10 ms
    q = plan.q[185]
    data, gdata = plan.robot.model.createData(), visual.createData()
    pin.forwardKinematics(plan.robot.model, data, q)
    pin.updateGeometryPlacements(plan.robot.model, data, visual, gdata)
    for i, g in enumerate(visual.geometryObjects):
        tracks = {t["name"]: t["keys"] for t in clips[scene.visual_nodes[g.name]]["tracks"]}
        (p,) = [k["value"] for k in tracks[".position"] if k["time"] == frame]
        (quat,) = [k["value"] for k in tracks[".quaternion"] if k["time"] == frame]
        M = gdata.oMg[i]
        np.testing.assert_allclose(p, M.translation, atol=1e-9)
        R = quat_wxyz_to_matrix(quat_xyzw_to_wxyz(np.asarray(quat)))
        np.testing.assert_allclose(R, M.rotation, atol=1e-9)


def test_it_plays_on_the_live_loopback_viewer():
    plan = plan_robot_path("ur5", duration=4.0, dt=0.02)
    with Viewer() as viewer:
        pid = viewer.server.pid
        scene = viewer.show(plan.robot, plan.t, plan.q, targets=plan.T_world_target, fps=20)
        assert viewer.server.alive() and viewer.url.startswith("http://127.0.0.1:")
        assert scene.frames.duration == pytest.approx(plan.t[-1])
    assert not viewer.server.alive()
    with pytest.raises(ProcessLookupError):
        os.kill(pid, 0)
