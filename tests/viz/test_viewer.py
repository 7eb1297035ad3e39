"""The meshcat scene and animation, without a browser or a server: what is sent to meshcat.

Every command goes through the scene's recording window, lowered exactly as meshcat would send
it; the checks read those commands back (geometry, paths, transforms, animation keyframes) and
compare them to Pinocchio.
"""

from __future__ import annotations

import base64
import json
import os
import re

import numpy as np
import pinocchio as pin
import pytest
import umsgpack

from longarm import BSplinePath, InputError, paper_waypoints
from longarm.geometry.rotations import quat_wxyz_to_matrix, quat_xyzw_to_wxyz
from longarm.viz.viewer import (
    TARGETS_NODE,
    TCP_PATH_NODE,
    TOOL_NODE,
    RobotVisual,
    Scene,
    build_scene,
    export_html,
    frame_samples,
    robot_visual,
)

#: Transforms sent to meshcat vs Pinocchio's placements [m], [-].
PLACEMENT_TOL = 1e-9
FPS = 50.0  # divides the 1 kHz sampling: frame k is sample 20 k


@pytest.fixture(scope="module")
def paper(arm):
    """The paper's path at 1 kHz and its joint trajectory (joint 2 locked at 0)."""
    samples = BSplinePath(paper_waypoints()).sample()
    T = np.zeros((len(samples), 4, 4))
    T[:, :3, :3] = samples.R_world_tool
    T[:, :3, 3] = samples.position
    T[:, 3, 3] = 1.0
    return samples, arm.ik_path(T, 0.0)


@pytest.fixture(scope="module")
def scene(arm, paper):
    samples, q = paper
    return build_scene(
        arm, samples.t, q, tcp_path=samples.position, targets=paper_waypoints(), fps=FPS
    )


def _by_type(scene: Scene, kind: str) -> list[dict]:
    return [c for c in scene.commands if c["type"] == kind]


def _last(scene: Scene, kind: str, path: str) -> dict:
    found = [c for c in scene.commands if c["type"] == kind and c["path"] == path]
    assert found, f"no {kind} sent to {path}"
    return found[-1]


def _T_from_matrix(column_major: list) -> np.ndarray:
    return np.asarray(column_major, dtype=float).reshape(4, 4).T


def _T_from_keys(position: list, quat_xyzw: list) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = quat_wxyz_to_matrix(quat_xyzw_to_wxyz(np.asarray(quat_xyzw)))
    T[:3, 3] = position
    return T


def _pin_placements(robot: RobotVisual, q: np.ndarray) -> dict[str, np.ndarray]:
    data, gdata = robot.model.createData(), robot.visual_model.createData()
    pin.forwardKinematics(robot.model, data, q)
    pin.updateGeometryPlacements(robot.model, data, robot.visual_model, gdata)
    return {
        g.name: gdata.oMg[i].homogeneous for i, g in enumerate(robot.visual_model.geometryObjects)
    }


# ---------------------------------------------------------------------------------------------
# The robot's geometry
# ---------------------------------------------------------------------------------------------


def test_every_visual_geometry_is_sent_with_its_shape_and_colour(arm, scene):
    robot = robot_visual(arm)
    assert len(scene.visual_nodes) == len(robot.visual_model.geometryObjects) == 16
    for g in robot.visual_model.geometryObjects:
        path = scene.visual_nodes[g.name]
        assert path == f"/meshcat/long_arm/visuals/{g.name}"
        obj = _last(scene, "set_object", path)["object"]
        (geometry,) = obj["geometries"]
        shape = g.geometry
        if geometry["type"] == "BoxGeometry":
            size = [geometry["width"], geometry["height"], geometry["depth"]]
            np.testing.assert_allclose(size, 2 * shape.halfSide, rtol=0, atol=1e-12)
        elif geometry["type"] == "CylinderGeometry":
            assert geometry["radiusTop"] == geometry["radiusBottom"] == pytest.approx(shape.radius)
            assert geometry["height"] == pytest.approx(2 * shape.halfLength)
        elif geometry["type"] == "SphereGeometry":
            assert geometry["radius"] == pytest.approx(shape.radius)
        else:
            pytest.fail(f"{g.name}: unexpected {geometry['type']}")
        rgb = [int(c * 255) for c in g.meshColor[:3]]
        assert obj["materials"][0]["color"] == (rgb[0] << 16) + (rgb[1] << 8) + rgb[2]


def test_start_pose_transforms_equal_pinocchio_placements(arm, scene, paper):
    robot = robot_visual(arm)
    expected = _pin_placements(robot, paper[1][0])
    for name, path in scene.visual_nodes.items():
        T = _T_from_matrix(_last(scene, "set_transform", path)["matrix"])
        np.testing.assert_allclose(T, expected[name], rtol=0, atol=PLACEMENT_TOL, err_msg=name)
    T_tool = _T_from_matrix(_last(scene, "set_transform", f"/meshcat/{TOOL_NODE}")["matrix"])
    np.testing.assert_allclose(T_tool, arm.fk(paper[1][0]), rtol=0, atol=PLACEMENT_TOL)


# ---------------------------------------------------------------------------------------------
# The animation
# ---------------------------------------------------------------------------------------------


def _clips(scene: Scene) -> tuple[dict, dict]:
    (cmd,) = _by_type(scene, "set_animation")
    return {a["path"]: a["clip"] for a in cmd["animations"]}, cmd["options"]


def _track(clip: dict, name: str) -> dict[float, list]:
    (track,) = [t for t in clip["tracks"] if t["name"] == f".{name}"]
    return {k["time"]: k["value"] for k in track["keys"]}


def test_animation_plays_loops_and_lasts_the_trajectory(scene, paper):
    clips, options = _clips(scene)
    assert options == {"play": True, "repetitions": np.inf}
    assert set(clips) == {*scene.visual_nodes.values(), f"/meshcat/{TOOL_NODE}"}
    for clip in clips.values():
        assert clip["fps"] == FPS
        times = sorted(_track(clip, "position"))
        assert times == sorted(_track(clip, "quaternion"))
        assert times == list(np.arange(601.0))  # 12 s at 50 fps, both ends
    assert scene.frames.duration == pytest.approx(paper[0].t[-1]) == 12.0


@pytest.mark.parametrize("frame", [0, 1, 137, 300, 451, 600])
def test_animation_keyframes_equal_pinocchio_placements(arm, scene, paper, frame):
    robot = robot_visual(arm)
    q = paper[1][20 * frame]  # frame k shows t = k / 50 s, sample 20 k of the 1 kHz trajectory
    expected = _pin_placements(robot, q)
    clips, _ = _clips(scene)
    for name, path in scene.visual_nodes.items():
        clip = clips[path]
        T = _T_from_keys(_track(clip, "position")[frame], _track(clip, "quaternion")[frame])
        np.testing.assert_allclose(T, expected[name], rtol=0, atol=PLACEMENT_TOL, err_msg=name)
    tool = clips[f"/meshcat/{TOOL_NODE}"]
    T = _T_from_keys(_track(tool, "position")[frame], _track(tool, "quaternion")[frame])
    np.testing.assert_allclose(T, arm.fk(q), rtol=0, atol=PLACEMENT_TOL)


def test_animation_quaternions_are_continuous(scene):
    clips, _ = _clips(scene)
    for path, clip in clips.items():
        track = _track(clip, "quaternion")
        quats = np.array([track[k] for k in sorted(track)])
        assert np.all(np.sum(quats[1:] * quats[:-1], axis=1) > 0), path


def test_frame_samples_interpolate_between_samples_and_keep_the_duration(arm):
    t = np.linspace(0.0, 1.005, 202)  # 5 ms steps: 30 fps frames fall between samples
    q = np.outer(t, np.arange(1.0, 8.0))  # linear in time
    frames = frame_samples(arm.model, t, q, fps=30)
    assert frames.frame[:31].tolist() == list(range(31))
    assert frames.frame[-1] == pytest.approx(30.15)  # a last, fractional frame at the end
    assert frames.duration == pytest.approx(1.005)
    np.testing.assert_allclose(frames.t, np.append(np.arange(31) / 30, 1.005), atol=1e-15)
    np.testing.assert_allclose(frames.q, np.outer(frames.t, np.arange(1.0, 8.0)), atol=1e-12)


def test_a_frame_on_a_sample_takes_it_exactly(arm, paper):
    samples, q = paper
    frames = frame_samples(arm.model, samples.t, q, fps=FPS)
    np.testing.assert_array_equal(frames.q, q[::20])


# ---------------------------------------------------------------------------------------------
# Path, targets, tool
# ---------------------------------------------------------------------------------------------


def test_tcp_path_is_drawn_as_a_line_through_the_samples(scene, paper):
    obj = _last(scene, "set_object", f"/meshcat/{TCP_PATH_NODE}")["object"]
    assert obj["object"]["type"] == "Line"
    (geometry,) = obj["geometries"]
    packed = geometry["data"]["attributes"]["position"]
    points = np.frombuffer(packed["array"].data, dtype=np.float32).reshape(-1, 3)
    position = paper[0].position
    assert 1000 < points.shape[0] <= 4000  # 12,001 samples, decimated, both ends kept
    np.testing.assert_allclose(points[[0, -1]], position[[0, -1]], atol=1e-6)
    dist = np.min(np.linalg.norm(points[:, None, :] - position[None, ::3, :], axis=2), axis=1)
    assert dist.max() < 1e-2  # every drawn point is on the path (float32, decimated grid)


def test_targets_are_triads_at_the_waypoint_poses(scene):
    for i, w in enumerate(paper_waypoints()):
        path = f"/meshcat/{TARGETS_NODE}/target_{i}"
        T = _T_from_matrix(_last(scene, "set_transform", path)["matrix"])
        np.testing.assert_allclose(T[:3, 3], w.position, atol=1e-12)
        np.testing.assert_allclose(T[:3, :3], quat_wxyz_to_matrix(w.quat_wxyz), atol=1e-12)
        axes = _last(scene, "set_object", f"{path}/axes")["object"]
        assert axes["object"]["type"] == "LineSegments"
    assert not [c for c in scene.commands if c["path"].endswith("/target_3")]


def test_the_tool_frame_has_a_triad_and_an_approach_rod(scene):
    axes = _last(scene, "set_object", f"/meshcat/{TOOL_NODE}/axes")["object"]
    assert axes["object"]["type"] == "LineSegments"
    rod = _last(scene, "set_transform", f"/meshcat/{TOOL_NODE}/approach")
    R = _T_from_matrix(rod["matrix"])
    np.testing.assert_allclose(R[:3, 1], [0, 0, 1], atol=1e-15)  # three.js y (cylinder) -> z


def test_targets_accept_poses_and_the_default_path_is_the_traced_tool(arm, paper):
    samples, q = paper
    T = np.tile(np.eye(4), (2, 1, 1))
    T[:, :3, 3] = [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]
    scene = build_scene(arm, samples.t[:2001], q[:2001], targets=T, fps=25)
    got = _T_from_matrix(
        _last(scene, "set_transform", f"/meshcat/{TARGETS_NODE}/target_1")["matrix"]
    )
    np.testing.assert_array_equal(got, T[1])
    obj = _last(scene, "set_object", f"/meshcat/{TCP_PATH_NODE}")["object"]
    packed = obj["geometries"][0]["data"]["attributes"]["position"]
    points = np.frombuffer(packed["array"].data, dtype=np.float32).reshape(-1, 3)
    np.testing.assert_allclose(points, arm.fk(q[:2001:40])[:, :3, 3], atol=1e-5)


# ---------------------------------------------------------------------------------------------
# HTML
# ---------------------------------------------------------------------------------------------


def _embedded_commands(text: str) -> list[dict]:
    match = re.search(r"var commands = (\[.*?\]);", text, flags=re.S)
    assert match, "no embedded commands"
    return [umsgpack.unpackb(base64.b64decode(b)) for b in json.loads(match.group(1))]


def test_export_html_is_self_contained_and_holds_the_scene(arm, paper, tmp_path):
    samples, q = paper
    out = export_html(tmp_path / "arm.html", arm, samples.t, q, targets=paper_waypoints())
    assert out == tmp_path / "arm.html"
    assert sorted(os.listdir(tmp_path)) == ["arm.html"]  # no temporary file left
    text = out.read_text(encoding="utf-8")
    assert "<script src" not in text.lower() and "<link" not in text.lower()
    assert "viewer.connect" not in text  # no websocket: the commands are inlined
    urls = set(re.findall(r"(?:https?|wss?)://[^\s\"'<>)`]*", text))
    # the XHTML namespace name (never fetched) and the default of meshcat's connect(), which
    # the page never calls
    assert urls <= {"http://www.w3.org/1999/xhtml", "ws://${location.host}"}
    commands = _embedded_commands(text)
    kinds = [c["type"] for c in commands]
    assert kinds[-1] == "set_animation" and kinds.count("set_animation") == 1
    paths = {c["path"] for c in commands if c["type"] == "set_object"}
    assert {f"/meshcat/long_arm/visuals/{n}" for n in ("link2_0", "link7_2")} <= paths
    assert f"/meshcat/{TCP_PATH_NODE}" in paths


def test_export_html_overwrites_atomically(arm, paper, tmp_path):
    samples, q = paper
    target = tmp_path / "page.html"
    target.write_text("old")
    export_html(target, arm, samples.t[:101], q[:101], fps=10)
    assert target.read_text(encoding="utf-8").startswith("<!DOCTYPE html>")
    assert sorted(os.listdir(tmp_path)) == ["page.html"]
    with pytest.raises(InputError, match="does not exist") as err:
        export_html(tmp_path / "missing" / "x.html", arm, samples.t[:101], q[:101])
    assert err.value.field == "path"


# ---------------------------------------------------------------------------------------------
# Bad input
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"q": np.zeros((5, 6))}, "q"),
        ({"t": [0.0, 0.1, 0.1, 0.3, 0.4]}, "t"),
        ({"t": [0.0]}, "t"),
        ({"q": np.full((5, 7), np.nan)}, "q"),
        ({"fps": 0}, "fps"),
        ({"fps": True}, "fps"),
        ({"targets": np.zeros((2, 4, 4))}, "targets"),
        ({"tcp_path": np.zeros((5, 2))}, "tcp_path"),
    ],
)
def test_bad_input_names_the_field(arm, kwargs, field):
    args = {"t": np.linspace(0, 0.4, 5), "q": np.zeros((5, 7)), **kwargs}
    with pytest.raises(InputError) as err:
        build_scene(arm, **args)
    assert err.value.field == field


def test_robot_must_be_a_long_arm_or_a_robot_visual(arm):
    with pytest.raises(InputError, match="LongArm or a RobotVisual") as err:
        Scene(arm.model)
    assert err.value.field == "robot"
    visual = robot_visual(arm).visual_model
    with pytest.raises(InputError, match="not a frame") as err:
        RobotVisual(arm.model, visual, tool_frame="flange")
    assert err.value.field == "tool_frame"
