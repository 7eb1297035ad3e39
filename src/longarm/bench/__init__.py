"""Side-by-side benchmarks against named peers, one module per job.

Each module ``longarm.bench.<name>`` exposes ``main(argv: list[str] | None) -> int``; the CLI
runs it as ``longarm bench <name> [options]``. Results are reported as ratios measured in one
process, never as absolute time targets.
"""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Callable
from typing import Any, TypeVar

__all__ = ["best_of", "one_thread"]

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


def one_thread() -> tuple[contextlib.AbstractContextManager[Any], str]:
    """threadpoolctl's 1-thread limit for BLAS/OpenMP pools, and a note saying what was done."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        env = {k: os.environ.get(k) for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS")}
        return contextlib.nullcontext(), (
            "threadpoolctl not installed: BLAS/OpenMP pools as set by the environment "
            f"({', '.join(f'{k}={v}' for k, v in env.items())}); the calls timed are single-threaded"
        )
    return threadpool_limits(limits=1), "BLAS/OpenMP pools limited to 1 thread (threadpoolctl)"
