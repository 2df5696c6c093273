"""A one-line progress bar on stderr for long runs, with an estimate of the time left."""
from __future__ import annotations

import sys
import time


class Progress:
    """A one-line progress bar on stderr with an estimate of the time left."""

    def __init__(self, total: float, enabled: bool):
        self.total, self.enabled, self.last = total, enabled, 0.0
        self.t0 = time.perf_counter()

    def update(self, t: float) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if now - self.last < 0.5 and t < self.total:
            return
        self.last = now
        frac = min(1.0, t / self.total) if self.total > 0 else 1.0
        bar = "#" * int(30 * frac)
        eta = (now - self.t0) * (1 - frac) / frac if frac > 0 else float("nan")
        print(f"\r  t = {t:8.4f} s [{bar:<30}] {100 * frac:5.1f}%  ETA {eta:5.1f} s", end="", file=sys.stderr, flush=True)
        if frac >= 1.0:
            print(file=sys.stderr)
