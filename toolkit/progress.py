"""A minimal text progress bar on stderr (no dependency): ``bar = Progress("bsmc"); bar(k, K)``."""

from __future__ import annotations

import sys
import time

__all__ = ["Progress"]


class Progress:
    """Redraws in place on a terminal; elsewhere (CI logs) prints a line every 25 %."""

    def __init__(self, label: str, width: int = 30, stream=None):
        self.label, self.width = label, width
        self.stream = stream or sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.t0 = time.perf_counter()
        self._last_quarter = 0

    def __call__(self, k: int, total: int) -> None:
        frac = k / total if total else 1.0
        if self.tty:
            n = int(frac * self.width)
            self.stream.write(
                f"\r  {self.label:<22} [{'#' * n}{'.' * (self.width - n)}] {100 * frac:5.1f}% "
                f"{time.perf_counter() - self.t0:5.1f} s"
            )
            if k >= total:
                self.stream.write("\n")
        elif int(frac * 4) > self._last_quarter:
            self._last_quarter = int(frac * 4)
            self.stream.write(f"  {self.label}: {100 * frac:.0f}% ({time.perf_counter() - self.t0:.1f} s)\n")
        self.stream.flush()
