"""Progress reporting for long operations.

Library functions take an optional ``progress`` callback ``(done, total, what) -> None``; they never
print. The CLI passes :class:`TerminalProgress`, which draws a bar on stderr when it is a terminal
and stays silent when quiet or not a TTY.
"""

from __future__ import annotations

import sys
import time
from typing import Callable, Optional, TextIO

ProgressCallback = Callable[[float, float, str], None]


class TerminalProgress:
    """A one-line progress bar on a terminal; silent when ``quiet`` or the stream is not a TTY."""

    def __init__(self, quiet: bool = False, stream: Optional[TextIO] = None, width: int = 30):
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = (not quiet) and bool(getattr(self.stream, "isatty", lambda: False)())
        self.width = width
        self._last = 0.0
        self._open = False
        self._finished_key: Optional[tuple] = None

    def __call__(self, done: float, total: float, what: str = "") -> None:
        if not self.enabled:
            return
        now = time.monotonic()
        finished = total > 0 and done >= total
        if not finished and now - self._last < 0.1:
            return
        if finished and self._finished_key == (what, total):
            return  # this stage's bar is already drawn complete
        self._finished_key = (what, total) if finished else None
        self._last = now
        frac = min(max(done / total, 0.0), 1.0) if total > 0 else 0.0
        filled = int(round(frac * self.width))
        bar = "#" * filled + "-" * (self.width - filled)
        count = f"{done:g}/{total:g}" if total > 0 else f"{done:g}"
        self.stream.write(f"\r{what[:40]:<40} [{bar}] {count}")
        self.stream.flush()
        self._open = True
        if finished:
            self.close()

    def close(self) -> None:
        """End the bar's line (call once the operation is over)."""
        if self.enabled and self._open:
            self.stream.write("\n")
            self.stream.flush()
            self._open = False
