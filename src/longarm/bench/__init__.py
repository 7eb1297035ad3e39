"""Side-by-side benchmarks against named peers, one module per job.

Each module ``longarm.bench.<name>`` exposes ``main(argv: list[str] | None) -> int``; the CLI
runs it as ``longarm bench <name> [options]``. Results are reported as ratios measured in one
process, never as absolute time targets.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TypeVar

__all__ = ["best_of"]

_T = TypeVar("_T")


def best_of(f: Callable[[], _T], repeats: int) -> tuple[float, _T]:
    """The best wall time of ``repeats`` calls of ``f`` [s], and the last call's result."""
    best = float("inf")
    out: _T
    for _ in range(max(int(repeats), 1)):
        t0 = time.perf_counter()
        out = f()
        best = min(best, time.perf_counter() - t0)
    return best, out
