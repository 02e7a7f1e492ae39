"""Progress reporting shared by the command line, batch jobs and Blender.

Pipeline functions take an optional ``progress`` callable, ``progress(stage, fraction)``, with
`fraction` in [0, 1] for the whole job. The command line draws a bar; Blender drives
``wm.progress_update``.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable

ProgressCallback = Callable[[str, float], None] | None


def report(progress: ProgressCallback, stage: str, fraction: float) -> None:
    if progress is not None:
        progress(stage, min(max(fraction, 0.0), 1.0))


class TerminalBar:
    """``[########------------]  40%  rbf warp`` on stderr, redrawn in place on a terminal and
    printed once per stage otherwise (for logs of batch jobs)."""

    def __init__(self, label: str = "", stream=None, width: int = 28):
        self.stream = stream or sys.stderr
        self.label = label
        self.width = width
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self._last_stage = None
        self._start = time.perf_counter()

    def __call__(self, stage: str, fraction: float) -> None:
        if not self.tty and stage == self._last_stage:
            return
        self._last_stage = stage
        filled = int(round(fraction * self.width))
        bar = "#" * filled + "-" * (self.width - filled)
        text = f"{self.label}[{bar}] {fraction * 100:3.0f}%  {stage}"
        if self.tty:
            self.stream.write("\r" + text.ljust(self.width + 40))
            if fraction >= 1.0:
                self.stream.write(f"  ({time.perf_counter() - self._start:.2f} s)\n")
        else:
            self.stream.write(text + "\n")
        self.stream.flush()
