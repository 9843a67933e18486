"""Per-tick deadlines of the status-driven loop, in arrays allocated once.

Per tick: the wall-clock receipt of the status, the publish of the command
(latency = publish − receipt), the period between receipts, and whether the
command missed its deadline: it left after the next status had arrived. A
command is stale when it answers a status older than one period by the time
it leaves. :data:`TIMING_KEYS` are the report's ``timing`` keys (a
contract).
"""

from __future__ import annotations

import numpy as np

#: The keys of a hardware report's ``timing`` (a contract); times in s.
TIMING_KEYS = (
    "ticks",
    "period_p50",
    "period_p99",
    "latency_p50",
    "latency_p99",
    "latency_max",
    "missed",
    "longest_missed_streak",
    "stale_commands",
)


class TickTimes:
    """Receipt and publish times of up to ``capacity`` ticks (preallocated)."""

    def __init__(self, capacity: int, period: float):
        self._period = period
        self.received = np.zeros(capacity)
        self.published = np.zeros(capacity)
        self.missed = np.zeros(capacity, dtype=bool)
        self.count = 0

    @property
    def full(self) -> bool:
        return self.count >= self.received.size

    def Record(self, received: float, published: float, missed: bool) -> None:
        k = self.count
        self.received[k] = received
        self.published[k] = published
        self.missed[k] = missed
        self.count = k + 1

    def Summary(self) -> dict:
        """The ``timing`` report (:data:`TIMING_KEYS`)."""
        k = self.count
        latency = self.published[:k] - self.received[:k]
        period = np.diff(self.received[:k])
        missed = self.missed[:k]
        streak = longest = 0
        for m in missed:
            streak = streak + 1 if m else 0
            longest = max(longest, streak)

        def percentile(x, p):
            return float(np.percentile(x, p)) if x.size else None

        return {
            "ticks": int(k),
            "period_p50": percentile(period, 50),
            "period_p99": percentile(period, 99),
            "latency_p50": percentile(latency, 50),
            "latency_p99": percentile(latency, 99),
            "latency_max": float(latency.max()) if k else None,
            "missed": int(missed.sum()),
            "longest_missed_streak": int(longest),
            "stale_commands": int(np.sum(latency > self._period)),
        }
