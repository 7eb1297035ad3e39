"""The live meshcat server: loopback only, forwarded commands, and nothing left behind.

Sockets are read from the kernel (``/proc/net/tcp*`` through psutil) for the server's process;
every test checks that the processes it started are gone and their ports closed.
"""

from __future__ import annotations

import base64
import os
import re
import signal
import socket
import subprocess
import sys
import textwrap
import time
import urllib.request

import numpy as np
import pytest
import zmq

from longarm.errors import InputError
from longarm.viz.server import LOOPBACK, MeshcatServer
from longarm.viz.viewer import Viewer

psutil = pytest.importorskip("psutil", reason="psutil reads the server's sockets")


def _listening(pid: int) -> list[tuple[str, int]]:
    conns = psutil.Process(pid).net_connections(kind="inet")
    return sorted((c.laddr.ip, c.laddr.port) for c in conns if c.status == psutil.CONN_LISTEN)


def _port_open(port: int) -> bool:
    with socket.socket() as s:
        s.settimeout(1.0)
        return s.connect_ex((LOOPBACK, port)) == 0


def _gone(pid: int, timeout: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            if psutil.Process(pid).status() == psutil.STATUS_ZOMBIE:
                return True
        except psutil.NoSuchProcess:
            return True
        time.sleep(0.05)
    return False


def _port(url: str) -> int:
    return int(re.search(r":(\d+)", url.split("//", 1)[1]).group(1))


def test_server_listens_on_loopback_only_and_stops():
    with MeshcatServer() as server:
        pid = server.pid
        listening = _listening(pid)
        assert len(listening) == 2  # ZMQ and HTTP, nothing else
        assert {ip for ip, _ in listening} == {LOOPBACK}
        ports = {port for _, port in listening}
        assert ports == {_port(server.zmq_url), _port(server.web_url)}
        assert server.web_url.startswith(f"http://{LOOPBACK}:")
        with urllib.request.urlopen(server.web_url, timeout=10) as reply:
            assert reply.status == 200 and b"MeshCat.Viewer" in reply.read()
        # the web server answers on loopback only: not on this host's other addresses
        others = {
            a.address
            for addrs in psutil.net_if_addrs().values()
            for a in addrs
            if a.family == socket.AF_INET and not a.address.startswith("127.")
        }
        for address in others:
            with socket.socket() as s:
                s.settimeout(1.0)
                assert s.connect_ex((address, _port(server.web_url))) != 0, address
    assert _gone(pid)
    assert not any(_port_open(p) for p in ports)
    server.close()  # a second close is harmless


def test_viewer_forwards_the_scene_to_the_server(arm):
    t = np.linspace(0.0, 1.0, 11)
    q = np.outer(t, np.full(7, 0.3))
    with Viewer() as viewer:
        pid = viewer.server.pid
        scene = viewer.show(arm, t, q, fps=10)
        blobs = scene.recorder.scene_blobs()
        # ask the server for the scene it holds (meshcat's "get_scene": an HTML page of it)
        context = zmq.Context()
        sock = context.socket(zmq.REQ)
        sock.setsockopt(zmq.LINGER, 0)
        sock.connect(viewer.server.zmq_url)
        sock.send(b"get_scene")
        assert sock.poll(20_000), "the server did not answer"
        held = sock.recv().decode()
        sock.close()
        context.term()
    assert _gone(pid)
    sent = set(re.findall(r'base64,([A-Za-z0-9+/=]+)"', held))
    assert sent == {base64.b64encode(b).decode() for b in blobs}
    assert len(sent) > 30


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_ctrl_c_or_sigterm_stops_run_viewer_and_its_server(sig):
    script = textwrap.dedent(
        """
        import numpy as np
        from longarm import LongArm
        from longarm.viz.viewer import run_viewer
        t = np.linspace(0.0, 1.0, 11)
        raise SystemExit(run_viewer(LongArm.load(), t, np.zeros((11, 7)), fps=10))
        """
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", script],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        line = proc.stdout.readline()
        assert "meshcat viewer: http://127.0.0.1:" in line, line + proc.stderr.read()
        (server,) = psutil.Process(proc.pid).children(recursive=True)
        ports = [port for _, port in _listening(server.pid)]
        assert _port_open(_port(line))
        proc.send_signal(sig)
        assert proc.wait(timeout=30) == 0
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        proc.stdout.close()
        proc.stderr.close()
    assert _gone(server.pid)
    assert not any(_port_open(p) for p in ports)


def test_the_server_exits_when_its_parent_is_killed():
    script = "from longarm.viz.server import MeshcatServer; s = MeshcatServer(); print(s.pid, flush=True); import time; time.sleep(60)"
    proc = subprocess.Popen(
        [sys.executable, "-c", script], stdout=subprocess.PIPE, text=True, start_new_session=True
    )
    try:
        server_pid = int(proc.stdout.readline())
        ports = [port for _, port in _listening(server_pid)]
        proc.kill()  # SIGKILL: no atexit, no cleanup in the parent
        proc.wait()
        assert _gone(server_pid, timeout=10.0), "the orphaned server is still running"
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stdout.close()
    assert not any(_port_open(p) for p in ports)


def test_run_viewer_without_blocking_returns_and_cleans_up(arm, capsys):
    from longarm.viz.viewer import run_viewer

    before = {p.pid for p in psutil.Process().children(recursive=True)}
    t = np.linspace(0.0, 1.0, 11)
    assert run_viewer(arm, t, np.zeros((11, 7)), fps=10, block=False) == 0
    url = capsys.readouterr().out
    assert "http://127.0.0.1:" in url
    assert not _port_open(_port(url.split("meshcat viewer: ", 1)[1]))
    left = {p.pid for p in psutil.Process().children(recursive=True)} - before
    assert left == set()


@pytest.mark.parametrize("port", [-1, 70000, True, 1.5])
def test_bad_port_is_refused(port):
    with pytest.raises(InputError) as err:
        MeshcatServer(http_port=port)
    assert err.value.field == "http_port"
