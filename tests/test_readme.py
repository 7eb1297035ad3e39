"""The README stays true: its quick start runs, and CI runs the README's test command."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def _blocks(lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", README, flags=re.S)


def test_ci_runs_the_readme_test_command():
    sh = _blocks("sh")
    assert len(sh) >= 2, "the README must show the two commands"
    test_command = next(b.strip() for b in sh if "pytest" in b)
    assert test_command in (ROOT / ".ci" / "run").read_text(encoding="utf-8")


def test_main_command_installs_and_runs_longarm():
    main_command = _blocks("sh")[0].strip()
    assert "pip install" in main_command and main_command.endswith(".venv/bin/longarm plan")


def test_quick_start_runs(capsys):
    code = _blocks("python")[0]
    exec(compile(code, "README.md quick start", "exec"), {})
    out = capsys.readouterr().out
    assert "5.3" in out and "NEAR-SINGULAR" in out


def test_readme_figures_exist():
    names = re.findall(r"\]\((notebooks/figures/[^)]+)\)", README)
    assert len(names) >= 2, "the README shows Fig. 3 and Fig. 8"
    for name in names:
        assert (ROOT / name).is_file(), name


def _run_after_quick_start(index: int, name: str):
    """The README's python block ``index`` run after the quick start; its ``tr``."""
    blocks = _blocks("python")
    namespace: dict = {}
    exec(compile(blocks[0], "README.md quick start", "exec"), namespace)
    exec(compile(blocks[index], f"README.md {name}", "exec"), namespace)
    return namespace["tr"]


def test_the_stop_on_the_column_axis_example_runs(capsys):
    """The re-timing section's example: in to the column axis, a self-motion, out; the
    numbers it states are today's."""
    tr = _run_after_quick_start(1, "stop on the column axis")
    assert tr.report.feasible
    assert abs(tr.t[-1] - 15.6) < 0.05
    assert any("waits for 7.100 s" in n for n in tr.report.notes)


def test_the_stop_on_the_wrist_singularity_example_runs():
    """The wrist-stop example: in to theta6 = 0, q5 turns, out; the numbers it states are
    today's."""
    tr = _run_after_quick_start(2, "stop on the wrist singularity")
    assert tr.report.feasible
    assert abs(tr.t[-1] - 8.0) < 0.05
    assert any("waits for 3.09" in n and "joint 5" in n for n in tr.report.notes), tr.report.notes
