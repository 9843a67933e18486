"""What :func:`blf_drake.sweep.tasks.run_tasks` needs of a pool of workers.

:class:`RunPool` is the interface, with defaults that fit any
``concurrent.futures`` executor; :class:`BorrowedExecutor` wraps one the
caller owns. The pools a sweep starts itself are
:class:`~blf_drake.sweep.local_pool.ProcessPool` and
:class:`~blf_drake.sweep.dask_pool.DaskPool`: those are *watched* (they say
which runs have begun, and where, and can stop one), so that the process
that sends the runs enforces ``--run-timeout`` itself
(:mod:`blf_drake.sweep.watchdog`).
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Callable, Collection, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, CancelledError, Executor, Future, wait

#: The most local worker processes per core a sweep starts (each holds a
#: prepared arm): ``--workers`` and ``--scheduler local:W`` above it refused.
MAX_WORKERS_PER_CORE = 8


class RunPool:
    """What :func:`run_tasks` needs of a pool; the defaults suit a
    ``concurrent.futures`` executor the sweep does not own.

    ``window``: how many tasks may be in flight at once (None: all).
    ``watched``: whether :meth:`running` says which runs have begun and
    :meth:`abandon` can stop one (else a run's time limit is only the one
    inside the worker, :func:`blf_drake.sweep.tasks.deadline`).
    """

    window: int | None = None
    watched: bool = False

    def start(self, needed: int | None = None) -> None:
        """Brings up the workers (after the inputs are checked); ``needed``:
        how many tasks there are (no more workers are worth starting)."""

    def submit(self, fn: Callable, *args) -> Future:
        raise NotImplementedError

    def wait(self, futures: Collection, timeout: float) -> set:
        """Those of ``futures`` done, once one is or ``timeout`` s have passed."""
        return wait(futures, timeout=timeout, return_when=FIRST_COMPLETED).done

    def outcome(self, future) -> tuple[object, BaseException | None]:
        """(result, None), or (None, the error) of a done future."""
        if future.cancelled():
            return None, CancelledError("cancelled by the executor")
        error = future.exception()
        return (None, error) if error is not None else (future.result(), None)

    def running(self) -> dict:
        """{future: where its run is} for the runs in flight that have begun;
        ``where`` changes if the run begins again elsewhere."""
        return {}

    def abandon(self, future, where: str | None) -> str:
        """Stops ``future``'s run (``where``: :meth:`running`'s, or None if
        it never began) so that its worker serves the others again; says what
        was done."""
        future.cancel()
        return "cancelled"

    def recover(self, error: BaseException, future) -> None:
        """Makes the pool usable again after ``error`` failed ``future``."""

    def interrupt(self, futures: Iterable) -> None:
        """Cancels ``futures`` (those in flight) and stops what runs, at once."""
        for future in futures:
            future.cancel()

    def close(self) -> None:
        """Releases the workers; the pool is not used again."""

    def describe(self) -> str:
        return "an executor"


class BorrowedExecutor(RunPool):
    """Any ``concurrent.futures.Executor`` the caller owns (and closes); a
    broken one is not rebuilt, so the tasks it fails are retried on it and,
    if it stays broken, reported as not run. Not watched: a run past its
    limit is stopped by the worker's own deadline only."""

    def __init__(self, executor: Executor):
        self._executor = executor

    def submit(self, fn: Callable, *args) -> Future:
        return self._executor.submit(fn, *args)

    def describe(self) -> str:
        return type(self._executor).__name__


def as_pool(executor: Executor | RunPool | None) -> RunPool | None:
    """``executor`` as a :class:`RunPool` (None: the runs run here)."""
    if executor is None or isinstance(executor, RunPool):
        return executor
    return BorrowedExecutor(executor)


@contextlib.contextmanager
def workers_ignore_ctrl_c() -> Iterator[None]:
    """SIGINT ignored while worker processes are started: a process started
    with it ignored keeps ignoring it (Python installs its KeyboardInterrupt
    handler only over the default), from its first instruction on.

    Ctrl-C at a terminal reaches the whole process group, workers included;
    a Dask worker dies of it with a traceback. The sweep's client handles
    it: it cancels the tasks and closes the cluster. (A Ctrl-C while the
    cluster starts is lost; press it again.)
    """
    if threading.current_thread() is not threading.main_thread():
        yield  # signal handlers belong to the main thread
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
