"""The plan job: the paper's example by default, files complete and atomic, clear errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from longarm import UnreachableError, Waypoint, save_waypoints
from longarm.cli.main import main
from longarm.planning.plan import CSV_COLUMNS, PlanSettings, plan, settings_from, write_outputs
from longarm.viz.plots import FIGURES
from longarm.path.waypoints import WaypointsFile

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

REACHABLE = [
    Waypoint([6.0, 1.0, 8.0], [1.0, 0.0, 0.0, 0.0]),
    Waypoint([5.0, 2.0, 9.0], [0.9238795325112867, 0.0, 0.3826834323650898, 0.0]),
    Waypoint([7.0, -1.0, 7.0], [0.9238795325112867, 0.3826834323650898, 0.0, 0.0]),
]


@pytest.fixture(scope="module")
def paper_result(arm):
    return plan(arm=arm)


def test_default_is_the_paper_example(paper_result):
    tr = paper_result.trajectory
    assert tr.t.shape == (12001,) and tr.t[-1] == pytest.approx(12.0)
    np.testing.assert_allclose(tr.samples.position[0], [4.0, 0.0, 4.0], atol=1e-12)
    np.testing.assert_allclose(tr.samples.position[-1], [4.0, 0.0, 14.0], atol=1e-12)
    s = paper_result.settings
    assert (s.duration, s.dt, s.q2, s.through, s.orientation, s.degree) == (
        12.0,
        1e-3,
        0.0,
        False,
        "axis-angle",
        4,
    )


def test_outputs_are_complete(paper_result, tmp_path):
    files = write_outputs(paper_result, tmp_path)
    names = {p.name for p in files}
    assert {"trajectory.csv", "trajectory.npz", "summary.json", *FIGURES} == names
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(names)  # no temporary file left
    with open(tmp_path / "trajectory.csv") as fh:
        assert fh.readline().strip() == ",".join(CSV_COLUMNS)
    table = np.loadtxt(tmp_path / "trajectory.csv", delimiter=",", skiprows=1)
    tr = paper_result.trajectory
    assert table.shape == (12001, len(CSV_COLUMNS))
    col = {name: table[:, i] for i, name in enumerate(CSV_COLUMNS)}
    np.testing.assert_array_equal(col["t"], tr.t)
    np.testing.assert_array_equal(col["q5"], tr.q[:, 4])
    np.testing.assert_array_equal(col["ddq7"], tr.ddq[:, 6])
    np.testing.assert_array_equal(col["qw"], tr.samples.quat_wxyz[:, 0])
    with np.load(tmp_path / "trajectory.npz") as npz:
        np.testing.assert_array_equal(npz["q"], tr.q)
        np.testing.assert_array_equal(npz["angular_velocity"], tr.samples.angular_velocity)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["report"]["singularities"][0]["kind"] == "wrist"
    assert summary["settings"]["duration"] == 12.0 and summary["columns"] == list(CSV_COLUMNS)
    for name in FIGURES:
        assert (tmp_path / name).read_bytes()[:8] == PNG_MAGIC


def test_a_failed_write_leaves_no_file(paper_result, tmp_path, monkeypatch):
    def boom(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez", boom)
    with pytest.raises(OSError, match="disk full"):
        write_outputs(paper_result, tmp_path, plots=False)
    assert [p.name for p in tmp_path.iterdir()] == [
        "trajectory.csv"
    ]  # written before; no npz, no temp


def test_settings_precedence():
    wf = WaypointsFile(
        waypoints=tuple(REACHABLE), duration=20.0, dt=0.01, q2=None, through=True, degree=5
    )
    wps, s = settings_from(wf, duration=None, dt=0.002, degree=None)
    assert wps == tuple(REACHABLE)
    assert (s.duration, s.dt, s.through, s.degree, s.q2) == (20.0, 0.002, True, 5, 0.0)
    _, default = settings_from(None)
    assert default == PlanSettings()


def test_fit_limits_meets_every_rate_limit(arm):
    s = PlanSettings(duration=10.0, through=True, fit_limits=True)
    result = plan(REACHABLE, s, arm=arm)
    assert result.time_scale_applied > 1.0
    assert result.settings.duration == pytest.approx(10.0 * result.time_scale_applied)
    assert not [
        v for v in result.trajectory.report.violations if v.kind in ("velocity", "acceleration")
    ]


def test_unreachable_waypoint_is_named(arm):
    far = [REACHABLE[0], Waypoint([30.0, 0.0, 5.0], [1.0, 0.0, 0.0, 0.0])]
    with pytest.raises(
        UnreachableError,
        match=r"waypoint 1 \(position \[30\.0, 0\.0, 5\.0\] m\).*beyond the stretched arm",
    ):
        plan(far, PlanSettings(), arm=arm)


def test_cli_plan_writes_and_reports(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["plan", "--out", str(out), "--no-plots", "--quiet", "--dt", "0.01"]) == 0
    text = capsys.readouterr().out
    assert "Planned the paper's example" in text and "singularity wrist" in text
    assert (out / "trajectory.csv").is_file() and not (out / "fig03_tcp_z.png").exists()


@pytest.mark.parametrize(
    ("content", "pattern"),
    [
        (None, r"not found|No such file"),
        ("waypoints: [", r"YAML|yaml"),
        (
            "waypoints:\n  - {position: [4, 0, 4], quat_wxyz: [0, 0, 2, 0]}\n  - {position: [4, 0, 6], quat_wxyz: [1, 0, 0, 0]}\n",
            r"quat_wxyz",
        ),
        (
            "waypoints:\n  - {position: [6, 1, 8], quat_wxyz: [1, 0, 0, 0]}\n  - {position: [40, 0, 6], quat_wxyz: [1, 0, 0, 0]}\n",
            r"waypoint 1 .*out of reach",
        ),
    ],
)
def test_cli_plan_bad_input_is_one_line(tmp_path, capsys, content, pattern):
    path = tmp_path / "wps.yaml"
    if content is not None:
        path.write_text(content)
    assert main(["plan", str(path), "--out", str(tmp_path / "out"), "--no-plots", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert __import__("re").search(pattern, err), err
    assert not (tmp_path / "out").exists()


def test_cli_plan_reads_a_waypoints_file(tmp_path, capsys):
    path = save_waypoints(
        tmp_path / "w.yaml", WaypointsFile(waypoints=tuple(REACHABLE), duration=8.0, through=True)
    )
    assert (
        main(
            [
                "plan",
                str(path),
                "--out",
                str(tmp_path / "o"),
                "--no-plots",
                "--quiet",
                "--dt",
                "0.01",
            ]
        )
        == 0
    )
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["settings"]["through"] is True and summary["settings"]["duration"] == 8.0
