"""A minimal progress display for long CLI work (stderr; quiet when not asked for)."""

from __future__ import annotations

import sys
import time
from typing import TextIO

__all__ = ["Progress"]


class Progress:
    """Show ``label [####....] k/n`` on ``stream``; redraws in place on a terminal, otherwise
    prints a line at every 25 %. Silent when ``enabled`` is false."""

    def __init__(
        self, label: str, total: int, *, enabled: bool = True, stream: TextIO | None = None
    ) -> None:
        self.label = label
        self.total = max(int(total), 1)
        self.enabled = enabled
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.done = 0
        self._next_quarter = 1
        self._last = 0.0
        self._t0 = time.perf_counter()

    def update(self, k: int = 1) -> None:
        self.done = min(self.done + k, self.total)
        if not self.enabled:
            return
        frac = self.done / self.total
        if self.tty:
            now = time.perf_counter()
            if now - self._last > 0.1 or self.done == self.total:
                self._last = now
                bar = "#" * int(30 * frac)
                self.stream.write(f"\r{self.label:<24} [{bar:<30}] {self.done}/{self.total}")
                self.stream.flush()
        elif frac * 4 >= self._next_quarter:
            while frac * 4 >= self._next_quarter:
                self._next_quarter += 1
            self.stream.write(f"{self.label}: {self.done}/{self.total}\n")
            self.stream.flush()

    def close(self) -> None:
        if self.enabled and self.tty:
            self.stream.write(f"  ({time.perf_counter() - self._t0:.1f} s)\n")
            self.stream.flush()

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
