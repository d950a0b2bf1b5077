"""A progress line for a count of finished items: redrawn in place on a terminal, every 10 % or
30 s otherwise (so a log file gets a few lines, not one per item)."""

from __future__ import annotations

import math
import sys
import time
from typing import Any


class Progress:
    """A progress line on a stream (default stderr) for ``total`` items named ``unit``."""

    def __init__(self, total: int, stream: Any = None, *, enabled: bool = True, unit: str = 'files') -> None:
        """Start counting ``total`` items."""
        self.total, self.stream, self.enabled = total, stream or sys.stderr, enabled and total > 0
        self.unit = unit
        self.t0 = time.perf_counter()
        self.done = self.failed = 0
        self.tty = bool(getattr(self.stream, 'isatty', lambda: False)())
        self._last_t, self._last_step = self.t0, -1

    def update(self, failed: bool) -> None:
        """Count one finished item."""
        self.done += 1
        self.failed += int(failed)
        if not self.enabled:
            return
        now = time.perf_counter()
        step = self.done * 10 // self.total
        if self.tty or step != self._last_step or now - self._last_t > 30.0 or self.done == self.total:
            self._last_t, self._last_step = now, step
            self._draw(now)

    def _draw(self, now: float) -> None:
        el = now - self.t0
        rate = self.done / el if el > 0 else 0.0
        eta = (self.total - self.done) / rate if rate > 0 else float('nan')
        width = 30
        fill = int(width * self.done / self.total)
        bar = '#' * fill + '-' * (width - fill)
        u = self.unit
        text = (
            f'[{bar}] {self.done}/{self.total} {u}, {self.failed} failed, {rate:.1f} {u}/s, ETA {eta:.0f} s'
            if math.isfinite(eta)
            else f'[{bar}] {self.done}/{self.total} {u}'
        )
        self.stream.write(('\r' + text + ' ' * 4) if self.tty else text + '\n')
        if self.tty and self.done == self.total:
            self.stream.write('\n')
        self.stream.flush()
