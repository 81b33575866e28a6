"""Named wall-clock timers for the learner's loop phases (sample, critic, actor, targets, ...).

Usage: ``with timers("critic"): ...``; ``timers.summary()`` gives per-name totals, counts and
mean milliseconds, ``timers.reset()`` starts a new reporting window.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager


class Timers:
    """Accumulates elapsed time per phase name."""

    def __init__(self) -> None:
        self.total: dict[str, float] = {}
        self.count: dict[str, int] = {}

    @contextmanager
    def __call__(self, name: str) -> Iterator[None]:
        start = time.perf_counter()
        try:
            yield
        finally:
            self.total[name] = self.total.get(name, 0.0) + time.perf_counter() - start
            self.count[name] = self.count.get(name, 0) + 1

    def summary(self) -> dict[str, dict[str, float]]:
        """{name: {"total_s", "count", "mean_ms"}} for every phase timed since the last reset."""
        return {
            name: {
                "total_s": self.total[name],
                "count": float(self.count[name]),
                "mean_ms": 1e3 * self.total[name] / self.count[name],
            }
            for name in self.total
        }

    def reset(self) -> None:
        self.total.clear()
        self.count.clear()
