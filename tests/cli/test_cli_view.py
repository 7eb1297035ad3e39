"""`longarm view` and `longarm plan --html`: the commands end to end."""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import time
import urllib.request

import pytest

from longarm.cli.main import main

#: How long the viewer may take to plan and print its URL [s].
START_TIMEOUT_S = 120


def test_plan_html_writes_a_self_contained_page(tmp_path, capsys):
    page = tmp_path / "paper.html"
    assert (
        main(
            [
                "plan",
                "--out",
                str(tmp_path / "o"),
                "--no-plots",
                "--quiet",
                "--dt",
                "0.01",
                "--html",
                str(page),
            ]
        )
        == 0
    )
    text = page.read_text()
    assert "<script" in text and len(text) > 100_000  # meshcat's JS inlined
    assert not re.search(r"<script[^>]+src=[\"']https?://", text), "no network fetch"
    assert "paper.html" in capsys.readouterr().out


def test_plan_html_into_a_missing_folder_is_one_line(tmp_path, capsys):
    args = ["plan", "--out", str(tmp_path / "o"), "--no-plots", "--quiet", "--dt", "0.01"]
    assert main([*args, "--html", str(tmp_path / "nope" / "x.html")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "does not exist" in err


def test_view_serves_on_loopback_and_stops_on_ctrl_c():
    proc = subprocess.Popen(
        [sys.executable, "-m", "longarm", "view", "--dt", "0.01", "--quiet"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        url, deadline = None, time.monotonic() + START_TIMEOUT_S
        while time.monotonic() < deadline and url is None:
            line = proc.stdout.readline()
            if not line:
                break
            m = re.search(r"(http://127\.0\.0\.1:(\d+)/\S*)", line)
            if m:
                url, port = m.group(1), int(m.group(2))
        assert url is not None, proc.stderr.read()
        no_proxy = urllib.request.build_opener(urllib.request.ProxyHandler({}))
        with no_proxy.open(url, timeout=10) as resp:
            assert resp.status == 200
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 0
        with socket.socket() as s:
            assert s.connect_ex(("127.0.0.1", port)) != 0, "the server's port is closed"
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        proc.stdout.close()
        proc.stderr.close()


@pytest.mark.parametrize("flag", ["--help"])
def test_view_help(flag, capsys):
    with pytest.raises(SystemExit) as info:
        main(["view", flag])
    assert info.value.code == 0
    assert "127.0.0.1" in capsys.readouterr().out
