"""The study's figures: headless (matplotlib's Agg canvas, no pyplot state), written atomically
with the usual file permissions (:func:`longarm._util.io.atomic_write`)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from longarm._util.io import atomic_write
from longarm.dynamics.metrics import SETTLING_THRESHOLD
from longarm.dynamics.study import ProfileResult, VibrationTable

__all__ = ["FIGURE_DPI", "write_plots"]

#: Resolution of the PNGs [dots per inch].
FIGURE_DPI = 110


def _figure(rows: int, cols: int, **kw: Any) -> tuple[Any, Any]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(12, 7.5), layout="constrained")
    FigureCanvasAgg(fig)
    return fig, fig.subplots(rows, cols, squeeze=False, **kw)


def _save(fig: Any, path: Path) -> Path:
    return atomic_write(path, lambda fh: fig.savefig(fh, format="png", dpi=FIGURE_DPI))


def _deviation_panels(axes: Any, rows: tuple[ProfileResult, ...], title: str) -> None:
    top, bottom = axes
    for r in rows:
        s = r.simulation
        top.plot(s.t, 1e3 * s.deviation, lw=1.0, label=f"{r.label} ({r.duration:.1f} s)")
        top.axvline(s.t_stop, color="0.6", ls=":", lw=0.6)
        after = s.t >= s.t_stop
        bottom.semilogy(s.t[after] - s.t_stop, np.maximum(1e3 * s.deviation[after], 1e-6), lw=1.0)
    top.set(xlabel="t [s]", ylabel="dynamic TCP deviation [mm]", title=title)
    top.legend(fontsize=7)
    bottom.axhline(1e3 * SETTLING_THRESHOLD, color="k", ls=":", lw=0.8)
    bottom.set(xlabel="time after the stop [s]", ylabel="deviation [mm] (log)")


def write_plots(table: VibrationTable, out_dir: str | Path) -> list[Path]:
    """Write ``vibration_deviation.png`` (deviation over time and after the stop, log scale,
    one column per comparison) and ``vibration_profiles.png`` (planned TCP acceleration and
    joint-2 torque of every row) to ``out_dir``; returns their paths."""
    out = Path(out_dir)
    groups = [("equal time", table.equal_time), ("equal limits", table.equal_limits)]
    if table.time_optimal is not None:
        groups[-1] = ("equal limits and time-optimal", (*table.equal_limits, table.time_optimal))
    groups = [g for g in groups if g[1]]
    paths = []
    fig, axes = _figure(2, max(1, len(groups)))
    for col, (title, rows) in enumerate(groups):
        _deviation_panels(axes[:, col], rows, title)
    paths.append(_save(fig, out / "vibration_deviation.png"))

    fig, axes = _figure(2, max(1, len(groups)))
    for col, (title, rows) in enumerate(groups):
        acc, tau = axes[:, col]
        for r in rows:
            s = r.simulation
            n = r.tcp_acceleration.size
            acc.plot(s.t[:n], r.tcp_acceleration, lw=1.0, label=f"{r.label} ({r.continuity})")
            tau.plot(s.t, s.tau[:, 1] / 1e3, lw=1.0)
        acc.set(ylabel="planned |a_tcp| [m/s^2]", title=title)
        acc.legend(fontsize=7)
        tau.set(xlabel="t [s]", ylabel="joint 2 torque [kN m]")
    paths.append(_save(fig, out / "vibration_profiles.png"))
    return paths
