"""``longarm bench retime`` against toppra: the same job on both sides, and the results agree
with what each promises (toppra: the velocity+acceleration optimum, a lower bound; longarm:
every limit, jerk included, within 1.25x of it)."""

from __future__ import annotations

import pytest

#: toppra's output may exceed its limits a little between its gridpoints (its docs: the
#: constraints hold at the gridpoints).
TOPPRA_BETWEEN_GRIDPOINTS = 1.05
#: longarm's limits hold to rounding, on analytic rates and finite differences alike.
RATIO_TOL = 1e-9
WORST_FACTOR = 1.25


def test_both_sides_do_what_they_promise(arm):
    pytest.importorskip("toppra")
    from longarm.bench.retime import run

    lo, tp = run("so3", warmup=0, repeats=1, arm=arm)
    assert lo.name == "longarm" and tp.name == "toppra"
    assert tp.duration <= lo.duration <= WORST_FACTOR * tp.duration
    assert all(r <= 1 + RATIO_TOL for r in lo.ratios.values()), lo.ratios
    assert tp.ratios["velocity"] <= TOPPRA_BETWEEN_GRIDPOINTS
    assert tp.ratios["acceleration"] <= TOPPRA_BETWEEN_GRIDPOINTS
    assert tp.ratios["fd jerk"] > 1  # toppra ignores jerk: its acceleration jumps
    assert "jerk" not in tp.ratios and lo.best_s > 0 and tp.best_s > 0


def test_bench_retime_prints_the_side_by_side(capsys):
    pytest.importorskip("toppra")
    from longarm.bench.retime import main

    assert main(["--orientation", "so3", "--repeats", "1", "--warmup", "0"]) == 0
    out = capsys.readouterr().out
    assert "longarm" in out and "toppra" in out and "worst limit ratios" in out
    assert "duration longarm / toppra" in out and "solve time toppra / longarm" in out
