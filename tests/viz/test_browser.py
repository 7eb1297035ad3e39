"""The exported page in a real headless Chromium, offline: the robot is drawn where Pinocchio
puts it.

The page written by :func:`longarm.viz.viewer.export_html` gets one extra script (a probe) that
waits for the scene, pauses the animation, seeks to given times and writes into the DOM, as
JSON: the world matrices of named nodes as three.js holds them, and the pixels at the screen
projections of Pinocchio's link positions with the robot shown and hidden. Chromium runs with
``--dump-dom`` under a virtual time budget, with a dead proxy and no name resolution (so the
page must need no network), in its own process group, which is killed and checked empty.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from longarm import BSplinePath, paper_waypoints
from longarm.viz.viewer import TOOL_NODE, export_html, robot_visual

CHROMIUM = shutil.which("chromium") or (
    "/usr/bin/chromium" if os.path.exists("/usr/bin/chromium") else None
)

if CHROMIUM is None and os.environ.get("CI"):
    # in CI the browser test must run: .ci/run installs Chromium, so its absence is a failure
    raise RuntimeError("CI is set but chromium is not installed: .ci/run must install it")

pytestmark = pytest.mark.skipif(
    CHROMIUM is None, reason="chromium is not installed (.ci/run installs it with apt-get)"
)

FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--proxy-server=socks5://127.0.0.1:9",  # nothing listens there: no network at all
    "--host-resolver-rules=MAP * ~NOTFOUND",
    "--window-size=800,600",
]
FPS = 50.0
#: Frames probed (frame k is t = k / 50 s, sample 20 k); not the last one, where a looping
#: three.js action wraps to 0.
FRAMES = (0, 150, 367, 599)
#: three.js holds keyframes in float32: about 1e-6 of 15 m.
WORLD_TOL_M = 2e-5
ROTATION_TOL = 2e-6
#: Link geometries whose centres are probed on screen (the beams are orange, 0xF28C19).
BEAMS = ("link2_0", "link3_0", "link4_0")
PROBED = ("link1_0", *BEAMS, "link7_0")

PROBE = """
<script>
(function () {
  var spec = __SPEC__;
  function pixel(gl, xy) {
    var b = new Uint8Array(4);
    gl.readPixels(xy[0], xy[1], 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, b);
    return Array.from(b);
  }
  function probe() {
    var out = document.createElement("pre");
    out.id = "longarm-probe";
    try {
      var result = {actions: viewer.animator.actions.length, duration: viewer.animator.duration,
                    frames: []};
      viewer.animator.pause();
      var gl = viewer.renderer.getContext();
      var robot = viewer.scene_tree.find(spec.robot).object;
      var THREE = MeshCat.THREE;
      spec.times.forEach(function (time, i) {
        viewer.animator.seek(time);
        viewer.render();
        var frame = {time: time, nodes: {}, xy: [], shown: [], hidden: []};
        // meshcat's world (z up) is the scene's frame; three.js' world is y up
        var world_from_three = new THREE.Matrix4().copy(viewer.scene.matrixWorld).invert();
        spec.nodes.forEach(function (n) {
          var node = viewer.scene_tree.find(n[1]).object;
          var T = new THREE.Matrix4().multiplyMatrices(world_from_three, node.matrixWorld);
          frame.nodes[n[0]] = Array.from(T.elements);
        });
        frame.xy = spec.points[i].map(function (p) {
          var v = viewer.scene.localToWorld(new THREE.Vector3(p[0], p[1], p[2]));
          v.project(viewer.camera);
          return [Math.round((v.x + 1) / 2 * gl.drawingBufferWidth),
                  Math.round((v.y + 1) / 2 * gl.drawingBufferHeight)];
        });
        viewer.render();
        frame.shown = frame.xy.map(function (xy) { return pixel(gl, xy); });
        robot.visible = false;
        viewer.render();
        frame.hidden = frame.xy.map(function (xy) { return pixel(gl, xy); });
        robot.visible = true;
        result.frames.push(frame);
      });
      out.textContent = JSON.stringify(result);
    } catch (e) {
      out.textContent = JSON.stringify({error: String(e), stack: e.stack});
    }
    document.body.appendChild(out);
  }
  function wait() {
    var ready = document.body.getAttribute("data-longarm-ready") === "1"
      && viewer.animator.actions.length > 0;
    if (ready) { probe(); } else { setTimeout(wait, 50); }
  }
  setTimeout(wait, 0);
})();
</script>
"""


def _group_members(pgid: int) -> list[int]:
    members = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2 :].split()
        if int(fields[2]) == pgid and fields[0] != "Z":
            members.append(int(entry.name))
    return members


def _dump_dom(url: str, budget_ms: int = 10_000, timeout: float = 120.0) -> str:
    """Chromium's DOM after the virtual time budget; its whole process group is killed and
    checked gone, its profile directory removed."""
    with tempfile.TemporaryDirectory(prefix="longarm-chromium-", ignore_cleanup_errors=True) as d:
        args = [CHROMIUM, *FLAGS, f"--user-data-dir={d}"]
        args += [f"--virtual-time-budget={budget_ms}", "--dump-dom", url]
        proc = subprocess.Popen(
            args,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
        try:
            out, _ = proc.communicate(timeout=timeout)
        finally:
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            proc.wait()
            deadline = time.monotonic() + 10.0
            while _group_members(proc.pid) and time.monotonic() < deadline:
                time.sleep(0.05)
        assert _group_members(proc.pid) == [], "chromium left processes behind"
    return out.decode("utf-8", "replace")


@pytest.fixture(scope="module")
def page(arm, tmp_path_factory):
    """Export the paper trajectory, add the probe, run Chromium on it; the probe's result and
    the trajectory."""
    samples = BSplinePath(paper_waypoints()).sample()
    T = np.zeros((len(samples), 4, 4))
    T[:, :3, :3] = samples.R_world_tool
    T[:, :3, 3] = samples.position
    T[:, 3, 3] = 1.0
    q = arm.ik_path(T, 0.0)
    robot = robot_visual(arm)
    directory = tmp_path_factory.mktemp("browser")
    out = export_html(
        directory / "arm.html",
        arm,
        samples.t,
        q,
        tcp_path=samples.position,
        targets=paper_waypoints(),
        fps=FPS,
    )
    expected = [_placements(robot, q[20 * k]) for k in FRAMES]
    spec = {
        "times": [k / FPS for k in FRAMES],
        "robot": ["meshcat", robot.name],
        "nodes": [[n, ["meshcat", robot.name, "visuals", n]] for n in PROBED]
        + [["tool", ["meshcat", *TOOL_NODE.split("/")]]],
        "points": [[e[n][:3, 3].tolist() for n in PROBED] for e in expected],
    }
    text = out.read_text(encoding="utf-8")
    probed = directory / "probed.html"
    probed.write_text(
        text.replace("</body>", PROBE.replace("__SPEC__", json.dumps(spec)) + "</body>")
    )
    dom = _dump_dom(probed.as_uri())
    match = re.search(r'<pre id="longarm-probe">(.*?)</pre>', dom, flags=re.S)
    assert match, f"the probe did not report (page not loaded?): {dom[-500:]!r}"
    result = json.loads(match.group(1).replace("&quot;", '"').replace("&amp;", "&"))
    assert "error" not in result, result
    return result, expected, [arm.fk(q[20 * k]) for k in FRAMES]


def _placements(robot, q: np.ndarray) -> dict[str, np.ndarray]:
    data, gdata = robot.model.createData(), robot.visual_model.createData()
    pin.forwardKinematics(robot.model, data, q)
    pin.updateGeometryPlacements(robot.model, data, robot.visual_model, gdata)
    return {
        g.name: gdata.oMg[i].homogeneous for i, g in enumerate(robot.visual_model.geometryObjects)
    }


def test_the_page_loads_the_animation_offline(page):
    result, _, _ = page
    assert result["actions"] == 17  # 16 visual geometries and the tool triad
    assert result["duration"] == pytest.approx(12.0, abs=1e-6)


@pytest.mark.parametrize("i", range(len(FRAMES)))
def test_links_are_where_pinocchio_puts_them(page, i):
    result, expected, T_world_tool = page
    frame = result["frames"][i]
    for name in PROBED:
        T = np.asarray(frame["nodes"][name]).reshape(4, 4).T  # three.js: column-major
        np.testing.assert_allclose(T[:3, 3], expected[i][name][:3, 3], atol=WORLD_TOL_M)
        np.testing.assert_allclose(T[:3, :3], expected[i][name][:3, :3], atol=ROTATION_TOL)
    T = np.asarray(frame["nodes"]["tool"]).reshape(4, 4).T
    np.testing.assert_allclose(T, T_world_tool[i], atol=WORLD_TOL_M)


@pytest.mark.parametrize("i", range(len(FRAMES)))
def test_the_robot_is_drawn_at_pinocchios_link_positions(page, i):
    frame = page[0]["frames"][i]
    for name, (x, y), shown, hidden in zip(
        PROBED, frame["xy"], frame["shown"], frame["hidden"], strict=True
    ):
        assert 0 <= x < 800 and 0 <= y < 600, f"{name} is off screen at {x, y}"
        diff = np.abs(np.subtract(shown[:3], hidden[:3])).max()
        assert diff > 20, f"{name}: nothing drawn at its projection {x, y}: {shown} vs {hidden}"
        if name in BEAMS:  # orange: red well above blue, green in between
            r, g, b = shown[:3]
            assert r > g > b and r - b > 60, f"{name} at {x, y} is not orange: {shown}"
