"""A benchmark's time budget: seconds it may spend measuring before it stops and reports.

A benchmark that takes a `budget` checks `over()` between its timed measurements and, once it is
spent, returns the figures it has with a `stopped_early` reason (it always finishes its first
measurement, so a spent budget still yields a figure). `python -m ignav.bench all` gives each
stage one.
"""

from __future__ import annotations

import time


class Budget:
    """`seconds` of wall time from its creation; `over()` once they have passed."""

    def __init__(self, seconds: float) -> None:
        self.seconds = float(seconds)
        self.start = time.monotonic()

    def elapsed(self) -> float:
        return time.monotonic() - self.start

    def over(self) -> bool:
        return self.elapsed() > self.seconds
