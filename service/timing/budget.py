"""A latency budget: an absolute deadline on `time.perf_counter()`, the one way time is handed down.

The API starts a request's budget when the request arrives; the planner splits what is
left between decoding and refinement; solvers stop at `deadline`. A cancelled request
(`service.cancellation`) counts as expired.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

from service.cancellation import cancelled


@dataclass(frozen=True)
class Budget:
    """Time until `deadline` (seconds on the perf_counter clock); `total_ms` is what the caller granted."""

    deadline: float
    total_ms: float
    started: float

    @classmethod
    def start(cls, total_ms: float, started: float | None = None) -> Budget:
        """A budget of `total_ms` counted from `started` (default: now)."""
        started = time.perf_counter() if started is None else started
        return cls(started + max(0.0, total_ms) / 1000.0, float(total_ms), started)

    @classmethod
    def unlimited(cls) -> Budget:
        return cls(math.inf, math.inf, time.perf_counter())

    @property
    def unbounded(self) -> bool:
        return math.isinf(self.deadline)

    def left_s(self) -> float:
        return self.deadline - time.perf_counter()

    def left_ms(self) -> float:
        return self.left_s() * 1000.0

    def elapsed_ms(self) -> float:
        return (time.perf_counter() - self.started) * 1000.0

    def expired(self) -> bool:
        return time.perf_counter() >= self.deadline or cancelled()

    def less_ms(self, reserve_ms: float) -> Budget:
        """The same budget ending `reserve_ms` earlier (never before its start)."""
        deadline = max(self.started, self.deadline - max(0.0, reserve_ms) / 1000.0)
        return Budget(deadline, self.total_ms, self.started)

    def split(self, share: float) -> Budget:
        """A sub-budget ending after `share` of the time left now (0 < share <= 1)."""
        if not 0.0 < share <= 1.0:
            raise ValueError(f"share must be in (0, 1], got {share}")
        if self.unbounded:
            return self
        now = time.perf_counter()
        return Budget(now + max(0.0, self.deadline - now) * share, self.total_ms, self.started)

    def within_ms(self, ms: float) -> Budget:
        """A sub-budget of at most `ms` from now, never past this one's deadline."""
        return Budget(min(self.deadline, time.perf_counter() + ms / 1000.0), self.total_ms, self.started)
