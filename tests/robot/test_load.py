"""LongArm.load: the data file is the truth (a stale URDF is refused), and every problem with
the robot files is a RobotDataError naming the file and the field, never a traceback from deep
inside (issue 12)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from longarm import LongArm, RobotDataError
from longarm.cli.main import main
from longarm.robot.data import DEFAULT_ROBOT_DIR, load_robot_data
from longarm.robot.urdf import urdf_text, write_urdf

SRC = Path(__file__).resolve().parents[2] / "src"


@pytest.fixture
def robot_dir(tmp_path) -> Path:
    """A copy of the built-in robot folder (data file, committed URDF, waypoints)."""
    dest = tmp_path / "long_arm"
    shutil.copytree(DEFAULT_ROBOT_DIR, dest)
    return dest


def _lengthen_l2(robot_dir: Path) -> Path:
    toml = robot_dir / "long_arm.toml"
    text = toml.read_text()
    assert "L2 = 5.0 " in text
    toml.write_text(text.replace("L2 = 5.0 ", "L2 = 6.0 "))
    return toml


def test_a_stale_urdf_is_refused_with_how_to_regenerate(robot_dir):
    toml = _lengthen_l2(robot_dir)  # the old URDF stays beside it
    with pytest.raises(
        RobotDataError,
        match=rf"long_arm\.urdf: out of date with long_arm\.toml .*regenerate it with "
        rf"`longarm urdf --robot {toml}`",
    ) as e:
        LongArm.load(robot_dir)
    assert e.value.path == robot_dir / "long_arm.urdf"


def test_after_regenerating_fk_and_ik_use_the_same_new_arm(robot_dir):
    old = LongArm.load(robot_dir)
    write_urdf(load_robot_data(_lengthen_l2(robot_dir)))
    arm = LongArm.load(robot_dir)
    assert arm.urdf_path == robot_dir / "long_arm.urdf"
    q = np.array([0.1, 0.0, 0.2, 0.3, 0.4, 0.5, 0.6])
    T = arm.fk(q)
    assert np.linalg.norm(T[:3, 3] - old.fk(q)[:3, 3]) > 0.5  # a metre longer link 2
    ik = arm.ik(T, 0.0)
    assert np.nanmin(ik.residual_m) < 1e-10  # the IK solves the arm the FK moves


def test_without_a_urdf_the_model_is_built_from_the_data(robot_dir):
    (robot_dir / "long_arm.urdf").unlink()
    _lengthen_l2(robot_dir)
    arm = LongArm.load(robot_dir)
    assert arm.urdf_path is None and arm.urdf == urdf_text(arm.robot_data)
    assert arm.robot_data.lengths["L2"] == 6.0


def test_the_cli_says_it_in_one_line(robot_dir, capsys):
    _lengthen_l2(robot_dir)
    assert main(["validate", "--robot", str(robot_dir), "--samples", "5", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "out of date" in err and "longarm urdf --robot" in err
    assert main(["urdf", "--robot", str(robot_dir)]) == 0
    assert main(["validate", "--robot", str(robot_dir), "--samples", "5", "--quiet"]) == 0


@pytest.mark.parametrize(
    ("break_it", "pattern"),
    [
        (
            lambda d: (d / "long_arm.toml").write_bytes(b"\xff\xfe\x00binary"),
            r"long_arm\.toml: not a text file",
        ),
        (
            lambda d: (d / "long_arm.urdf").write_bytes(b"\xff\xfe"),
            r"long_arm\.urdf: cannot read the URDF",
        ),
        (
            lambda d: (d / "other.toml").write_text(""),
            r"exactly one \.toml data file in the folder, found 2",
        ),
        (
            lambda d: (d / "long_arm.toml").unlink(),
            r"exactly one \.toml data file in the folder, found 0",
        ),
        (
            lambda d: (d / "long_arm.toml").write_text(
                (d / "long_arm.toml").read_text().replace("L2 = 5.0 ", 'L2 = "five" ')
            ),
            r"long_arm\.toml: field 'lengths\.L2': expected a number, got 'five'",
        ),
    ],
)
def test_file_problems_are_robot_data_errors(robot_dir, break_it, pattern):
    break_it(robot_dir)
    with pytest.raises(RobotDataError, match=pattern):
        LongArm.load(robot_dir)


def test_an_unreadable_data_file_names_it(robot_dir, monkeypatch):
    real = Path.read_text

    def denied(self, *args, **kwargs):
        if self.name == "long_arm.toml":
            raise PermissionError(13, "Permission denied", str(self))
        return real(self, *args, **kwargs)

    monkeypatch.setattr(Path, "read_text", denied)
    with pytest.raises(
        RobotDataError, match=r"long_arm\.toml: cannot read the robot data file: Permission denied"
    ):
        LongArm.load(robot_dir)


def test_a_urdf_without_the_tool_frame_is_named():
    data = load_robot_data()
    text = (
        urdf_text(data)
        .replace('link="tool"', 'link="tcp"')
        .replace('<link name="tool"/>', '<link name="tcp"/>')
    )
    with pytest.raises(RobotDataError, match=r"no frame 'tool'"):
        LongArm(data, text)
    with pytest.raises(RobotDataError, match=r"Pinocchio cannot build a model"):
        LongArm(data, "<robot name='x'><link name='a'/><joint")


def test_random_damage_to_the_data_file_is_always_a_robot_data_error(robot_dir):
    """Seeded fuzzing: delete a line, blank a value, or put text where a number goes; loading
    either works or raises RobotDataError, never anything else."""
    rng = np.random.default_rng(12)
    toml = robot_dir / "long_arm.toml"
    (robot_dir / "long_arm.urdf").unlink()  # check the data, not the URDF's freshness
    original = toml.read_text().splitlines()
    values = [
        i for i, line in enumerate(original) if "=" in line and not line.lstrip().startswith("#")
    ]
    outcomes = {"ok": 0, "error": 0}
    for _ in range(60):
        lines = list(original)
        i = int(rng.choice(values))
        key = lines[i].split("=", 1)[0]
        lines[i] = [
            "",
            f'{key}= "x"',
            f"{key}= []",
            f"{key}= {{}}",
            f"{key}= -1",
            f"{key}= 0",
            f"{key}= nan",
            f"{key}= true",
        ][int(rng.integers(8))]
        toml.write_text("\n".join(lines) + "\n")
        try:
            LongArm.load(robot_dir)
            outcomes["ok"] += 1
        except RobotDataError as exc:
            assert str(exc).startswith(str(toml)), exc
            outcomes["error"] += 1
    assert outcomes["error"] > 30


def test_the_packaged_copy_is_used_outside_a_checkout(tmp_path):
    """A wheel's layout: longarm/robot/_builtin/long_arm beside the code, no robots/ above."""
    site = tmp_path / "site"
    shutil.copytree(SRC / "longarm", site / "longarm", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(DEFAULT_ROBOT_DIR, site / "longarm" / "robot" / "_builtin" / "long_arm")
    code = (
        "from longarm.robot.data import DEFAULT_ROBOT_DIR; from longarm import LongArm; "
        "arm = LongArm.load(); print(DEFAULT_ROBOT_DIR); print(arm.urdf_path)"
    )
    env = {**os.environ, "PYTHONPATH": str(site)}
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    builtin = site / "longarm" / "robot" / "_builtin" / "long_arm"
    assert out.stdout.splitlines() == [str(builtin), str(builtin / "long_arm.urdf")]
    # without the copy: the message says how to install
    shutil.rmtree(builtin)
    out = subprocess.run(
        [sys.executable, "-m", "longarm", "plan", "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        timeout=120,
    )
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert "installed without its robot data" in out.stderr
