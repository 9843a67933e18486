"""Where a sweep's runs execute: a local process pool or a Dask cluster.

A :class:`RunPool` is what :func:`blf_drake.sweep.tasks.run_tasks` hands
the tasks to: :class:`ProcessPool` (W local processes that watch their
parent and ignore Ctrl-C, rebuilt when one dies), :class:`DaskPool` (a running Dask
scheduler's address, or a ``LocalCluster`` of W processes started for the
sweep), :class:`BorrowedExecutor` (any ``concurrent.futures.Executor`` the
caller owns). However the sweep ends, a pool it started is closed and its
workers with it; a Ctrl-C cancels what is queued and stops what runs.
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import os
import re
import signal
import threading
import time
from collections.abc import Callable, Iterator
from concurrent.futures import CancelledError, Executor, Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool

from blf_drake.scenario.schema import ScenarioError

#: How long to wait for a Dask scheduler to answer [s].
CONNECT_TIMEOUT_S = 10.0
#: How often a pool worker checks that the process that started it lives [s].
PARENT_CHECK_S = 0.5


# --------------------------------------------------------- the --scheduler


@dataclasses.dataclass(frozen=True)
class SchedulerSpec:
    """A Dask scheduler to use: its ``address``, or ``local_workers`` W for a
    LocalCluster started for the sweep."""

    address: str | None = None
    local_workers: int | None = None

    def describe(self) -> str:
        if self.address is not None:
            return f"the Dask scheduler at {self.address}"
        return f"a local Dask cluster of {self.local_workers} worker processes"


_ADDRESS = re.compile(r"^(?:(tcp|tls|ws|wss|ucx)://)?([^\s/:]+|\[[0-9a-fA-F:]+\]):\d+$")


def parse_scheduler(text: str) -> SchedulerSpec:
    """``local:W`` (W ≥ 1) or a scheduler address ``[tcp://]HOST:PORT``."""
    if text.startswith("local:"):
        count = text.removeprefix("local:")
        if not count.isdigit() or int(count) < 1:
            raise ScenarioError(
                f"--scheduler {text}: local:W needs a whole number W >= 1 of workers"
            )
        return SchedulerSpec(local_workers=int(count))
    if not _ADDRESS.match(text):
        raise ScenarioError(
            f"--scheduler {text}: give a Dask scheduler's address "
            "(tcp://HOST:8786) or local:W (W worker processes on this machine)"
        )
    return SchedulerSpec(address=text if "://" in text else f"tcp://{text}")


# ------------------------------------------------------------------ pools


class RunPool:
    """What :func:`run_tasks` needs of a pool; the hooks do nothing here.

    ``window``: how many tasks may be submitted at once (None: all).
    ``generation`` changes when the pool is rebuilt; a failure of a future
    from an older generation needs no new rebuild.
    """

    window: int | None = None
    generation: int = 0

    def start(self) -> None:
        """Brings up the workers (after the inputs are checked)."""

    def submit(self, fn: Callable, *args) -> Future:
        raise NotImplementedError

    def recover(self, error: BaseException, generation: int) -> None:
        """Makes the pool usable again after ``error`` failed a task."""

    def interrupt(self) -> None:
        """Cancels what is queued and stops what runs, at once."""

    def close(self) -> None:
        """Releases the workers; the pool is not used again."""

    def describe(self) -> str:
        return "an executor"


@contextlib.contextmanager
def _workers_ignore_ctrl_c() -> Iterator[None]:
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


def dask_setup(worker) -> None:
    """Dask's preload hook, run in each worker of a cluster the sweep starts
    (``preload=[this module]``): a worker its nanny restarts (after one
    died) starts with SIGINT as the client has it, so it ignores it here
    (see :func:`_workers_ignore_ctrl_c`)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _watch_parent(parent: int) -> None:
    """A pool worker's initializer: it ignores Ctrl-C (the sweep decides; a
    terminal sends SIGINT to the whole process group) and exits as soon as
    the process that started it is gone, however that one ended."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(PARENT_CHECK_S)
        os._exit(1)

    threading.Thread(target=watch, name="watch-parent", daemon=True).start()


class ProcessPool(RunPool):
    """``workers`` local processes; a new pool replaces one that broke."""

    def __init__(self, workers: int):
        if workers < 1:
            raise ScenarioError(f"--workers = {workers}: must be >= 1")
        self.workers = workers
        # Two tasks per worker keep it fed; few in flight means few to retry
        # when one dies (a broken pool fails every task it holds).
        self.window = 2 * workers
        self._executor: ProcessPoolExecutor | None = None

    def _new_executor(self) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(
            self.workers, initializer=_watch_parent, initargs=(os.getpid(),)
        )

    def start(self) -> None:
        self._executor = self._new_executor()

    def submit(self, fn: Callable, *args) -> Future:
        return self._executor.submit(fn, *args)

    def recover(self, error: BaseException, generation: int) -> None:
        if isinstance(error, BrokenProcessPool) and generation == self.generation:
            self._executor.shutdown(wait=True, cancel_futures=True)
            self._executor = self._new_executor()
            self.generation += 1

    def worker_pids(self) -> list[int]:
        """The pool's worker processes now (to watch them, or kill one)."""
        processes = getattr(self._executor, "_processes", None) or {}
        return list(processes)

    def interrupt(self) -> None:
        if self._executor is None:
            return
        # ProcessPoolExecutor cannot stop a running task (kill_workers() came
        # in Python 3.14): kill its processes, then let it wind down.
        processes = getattr(self._executor, "_processes", None) or {}
        for process in list(processes.values()):
            process.kill()
        self._executor.shutdown(wait=True, cancel_futures=True)

    def close(self) -> None:
        if self._executor is not None:
            self._executor.shutdown(wait=True, cancel_futures=True)
            self._executor = None

    def describe(self) -> str:
        return f"{self.workers} local worker processes"


def _not_cancelled(record: logging.LogRecord) -> bool:
    """A logging filter: False for a record about a cancelled future."""
    error = record.exc_info[1] if record.exc_info else None
    return not isinstance(error, CancelledError)


def _distributed():
    try:
        import distributed
    except ImportError:
        raise ScenarioError(
            "--scheduler needs Dask's distributed scheduler: "
            "pip install 'blf_drake[cluster]'"
        ) from None
    return distributed


class DaskPool(RunPool):
    """The runs on a Dask cluster, through ``Client.get_executor(pure=False)``
    (every submission a task of its own, as a serial sweep runs it).

    With ``SchedulerSpec.local_workers`` W, a ``LocalCluster`` of W
    single-threaded worker processes is started by :meth:`start` and closed
    by :meth:`close`; its nannies restart a worker that dies, and the
    scheduler moves that worker's tasks elsewhere. A scheduler that does not
    answer within ``connect_timeout`` is bad input (ScenarioError).
    """

    def __init__(self, spec: SchedulerSpec, connect_timeout: float | None = None):
        self.spec = spec
        self.connect_timeout = (
            CONNECT_TIMEOUT_S if connect_timeout is None else connect_timeout
        )
        self._cluster = self._client = self._executor = None

    def start(self) -> None:
        distributed = _distributed()
        # The IO loop logs each future cancelled (a Ctrl-C's, or the client's
        # own as it notices one) as an error with a traceback: cancelling them
        # is what was asked for. Other errors it logs still show.
        logging.getLogger("tornado.application").addFilter(_not_cancelled)
        address = self.spec.address
        if self.spec.local_workers is not None:
            with _workers_ignore_ctrl_c():
                self._cluster = self._local_cluster(distributed)
            address = self._cluster
        try:
            self._client = distributed.Client(address, timeout=self.connect_timeout)
        except OSError as error:  # distributed: "Timed out trying to connect ..."
            self.close()
            reason = str(error).strip().splitlines()[0]
            raise ScenarioError(f"--scheduler {self.spec.address}: {reason}") from None
        self._executor = self._client.get_executor(pure=False)

    def _local_cluster(self, distributed):
        return distributed.LocalCluster(
            n_workers=self.spec.local_workers,
            threads_per_worker=1,  # one run per process, like the pool
            processes=True,
            dashboard_address=None,  # no web server (nor port clash) for it
            silence_logs=logging.ERROR,
            preload=[__name__],  # dask_setup: a restarted worker too
        )

    def submit(self, fn: Callable, *args) -> Future:
        return self._executor.submit(fn, *args)

    def worker_pids(self) -> dict[str, int]:
        """{worker address: process id} of the cluster's workers now."""
        return self._client.run(os.getpid)

    def interrupt(self) -> None:
        if self._executor is not None:
            # What the IO loop logs as the cluster winds down is noise now.
            logging.getLogger("tornado.application").setLevel(logging.CRITICAL)
            self._executor.shutdown(wait=False)  # cancels every task it sent

    def close(self) -> None:
        if self._client is not None:
            self._client.close()
            self._client = self._executor = None
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None

    def describe(self) -> str:
        return self.spec.describe()


class BorrowedExecutor(RunPool):
    """Any ``concurrent.futures.Executor`` the caller owns (and closes); a
    broken one is not rebuilt, so the tasks it fails are retried on it and,
    if it stays broken, reported as not run."""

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
