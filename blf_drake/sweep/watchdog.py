"""``--run-timeout`` kept by the process that sends the runs, not only by them.

The deadline inside a worker (:func:`blf_drake.sweep.tasks.deadline`) needs
the worker to run Python: a worker stopped (SIGSTOP, a frozen machine) or
stuck in C++ that never returns never raises it, and its run would hold
the sweep forever. :class:`Watchdog` times every run in flight from the
moment its pool says it began (:meth:`~blf_drake.sweep.run_pool.RunPool.running`):

- a run not back ``limit`` = run_timeout + :data:`GRACE_S` seconds after it
  began has *overrun*: the sweep records it as timed out, as the worker
  would have (not retried: its draws are fixed, so a run that hangs hangs
  again, and a retry would only spend the limit twice), and the pool stops
  it, killing its worker process where the sweep owns it;
- a run sent but not begun :data:`NOT_BEGUN_FACTOR` x ``limit`` seconds
  later (its worker stopped before it began, or the cluster has no thread
  for it) *never began*: a failure of the machinery, not a result; it is
  retried, then reported as not run.

The grace is what the worker's own deadline needs to land and its record to
come back; within it the worker's record wins.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Hashable

#: How long past the run's limit the client waits before it stops the run [s].
GRACE_S = 10.0
#: A run not begun this many limits after it was sent never began: it waits
#: for at most one run before it on its worker (two in flight per thread),
#: and that one has one limit.
NOT_BEGUN_FACTOR = 2.0


class NotBegunError(Exception):
    """A run sent to a worker that did not begin it in time (the machinery's
    failure: retried like a worker that died)."""


class Watchdog:
    """Deadlines of the runs in flight; ``clock`` in seconds (monotonic)."""

    def __init__(self, limit: float, clock: Callable[[], float] = time.monotonic):
        self.limit = limit
        self._clock = clock
        self._sent: dict[Hashable, float] = {}
        self._began: dict[Hashable, tuple[str, float]] = {}

    def sent(self, future: Hashable) -> None:
        self._sent[future] = self._clock()

    def forget(self, future: Hashable) -> None:
        self._sent.pop(future, None)
        self._began.pop(future, None)

    def seen(self, running: dict[Hashable, str]) -> None:
        """``running``: {future: where it runs}; a run seen somewhere new
        (begun again after its worker was lost) is timed from now."""
        now = self._clock()
        for future, where in running.items():
            if future in self._sent and self._began.get(future, ("",))[0] != where:
                self._began[future] = (where, now)

    def overran(self) -> list[tuple[Hashable, str]]:
        """(future, where) of the runs begun more than ``limit`` s ago."""
        now = self._clock()
        return [
            (future, where)
            for future, (where, began) in self._began.items()
            if now - began > self.limit
        ]

    def never_began(self) -> list[Hashable]:
        """The runs sent more than NOT_BEGUN_FACTOR x ``limit`` s ago, not begun."""
        now = self._clock()
        bound = NOT_BEGUN_FACTOR * self.limit
        return [
            future
            for future, sent in self._sent.items()
            if future not in self._began and now - sent > bound
        ]
