"""Standard output for the command line: a reader that leaves does not stop the job."""

from __future__ import annotations

import os

__all__ = ["ClosedPipeSafe"]


class ClosedPipeSafe:
    """Standard output that survives its reader leaving (``longarm plan | head -1``): on the
    first broken pipe, output goes to /dev/null and the command carries on."""

    def __init__(self, stream) -> None:
        self._stream = stream
        self.closed_pipe = False

    def _drop(self) -> None:
        self.closed_pipe = True
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, self._stream.fileno())
            os.close(devnull)
        except (OSError, ValueError, AttributeError):
            pass

    def write(self, text: str) -> int:
        if self.closed_pipe:
            return len(text)
        try:
            return self._stream.write(text)
        except BrokenPipeError:
            self._drop()
            return len(text)

    def flush(self) -> None:
        if self.closed_pipe:
            return
        try:
            self._stream.flush()
        except BrokenPipeError:
            self._drop()

    def __getattr__(self, name: str):
        return getattr(self._stream, name)
