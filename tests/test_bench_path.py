"""``longarm bench path`` runs and reports a ratio (a smoke test: no timing is asserted)."""

from __future__ import annotations

import re

import pytest

#: scipy's B-spline on the same knots and control points gives longarm's positions [m].
SAME_SPLINE_TOL = 1e-12


def test_bench_path_runs_and_prints_a_ratio(capsys):
    pytest.importorskip("scipy")
    from longarm.bench import path as bench

    assert bench.main(["--repeats", "1"]) == 0
    out = capsys.readouterr().out
    assert "12,001 samples" in out
    assert re.search(r"ratio scipy / longarm: \d+(\.\d+)?x", out)


def test_bench_path_run_compares_the_same_spline():
    pytest.importorskip("scipy")
    from longarm.bench.path import run

    r = run(repeats=1, dt=0.01, orientation="so3")
    assert r["samples"] == 1201
    assert r["ratio"] > 0 and r["longarm_s"] > 0 and r["scipy_s"] > 0
    assert r["position_mismatch_m"] < SAME_SPLINE_TOL


def test_bench_path_rejects_bad_options(capsys):
    from longarm.bench import path as bench

    with pytest.raises(SystemExit):
        bench.main(["--repeats", "0"])
    assert "--repeats must be >= 1" in capsys.readouterr().err
