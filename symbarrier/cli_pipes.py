"""Standard streams for the command line that survive a reader that goes away.

``symbarrier verify M.yaml | head -1``: ``head`` exits after one line, and the next write to
the pipe fails with ``BrokenPipeError`` (Python ignores SIGPIPE).  Inside :func:`quiet_pipes`
``sys.stdout`` and ``sys.stderr`` are :class:`PipeGuard` proxies: the first such failure
points the stream's descriptor at ``os.devnull`` (as the Python ``signal`` docs advise, so
that the flush at interpreter exit cannot fail either) and every later write is dropped.
Nothing else changes: the command goes on, writes its certificate, plot and other files,
and returns its own exit code.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any, TextIO

__all__ = ["PipeGuard", "quiet_pipes"]


class PipeGuard:
    """A text stream proxy whose writes and flushes never raise ``BrokenPipeError``."""

    def __init__(self, stream: TextIO) -> None:
        self._stream = stream
        self.broken = False

    def write(self, text: str) -> int:
        if not self.broken:
            try:
                return self._stream.write(text)
            except BrokenPipeError:
                self._silence()
        return len(text)

    def writelines(self, lines) -> None:
        for line in lines:
            self.write(line)

    def flush(self) -> None:
        if not self.broken:
            try:
                self._stream.flush()
            except BrokenPipeError:
                self._silence()

    def _silence(self) -> None:
        """The reader is gone: drop this and every later write, now and at exit."""
        self.broken = True
        try:
            fd = self._stream.fileno()
            devnull = os.open(os.devnull, os.O_WRONLY)
        except (OSError, ValueError, AttributeError):   # no descriptor (e.g. StringIO)
            return
        os.dup2(devnull, fd)
        os.close(devnull)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)


@contextmanager
def quiet_pipes() -> Iterator[None]:
    """Guard ``sys.stdout`` and ``sys.stderr`` (see the module docstring), flush on exit."""
    saved = sys.stdout, sys.stderr
    guards = [PipeGuard(s) if s is not None else None for s in saved]
    sys.stdout, sys.stderr = guards
    try:
        yield
    finally:
        for guard in guards:          # buffered output meets a closed pipe here, if at all
            if guard is not None:
                guard.flush()
        sys.stdout, sys.stderr = saved
