"""A sweep's runs on a Dask cluster (``sweep --scheduler ADDRESS|local:W``).

:class:`DaskPool` submits each run as a Dask task of its own and waits on
the Dask futures themselves (no ``concurrent.futures`` wrapper whose
callbacks could fail on the IO loop as a cancelled task comes back). Each
run tells the client, through a Dask event, that it began and on which
worker process, so that the client can hold it to ``--run-timeout``
(:mod:`blf_drake.sweep.watchdog`): a run overrunning on a cluster the sweep
started has its worker process killed (its nanny starts a new one); on a
scheduler the sweep did not start it is cancelled, the worker left alone.
"""

from __future__ import annotations

import dataclasses
import logging
import os
import re
import signal
import threading
import time
import uuid
import weakref
from collections.abc import Callable, Collection, Iterable
from concurrent.futures import CancelledError

from blf_drake.scenario.schema import ScenarioError
from blf_drake.sweep.handshake import check_scheduler
from blf_drake.sweep.run_pool import RunPool, workers_ignore_ctrl_c

#: How long to wait for a Dask scheduler to answer [s].
CONNECT_TIMEOUT_S = 10.0
#: How long a finished run's record may take to come back from its worker [s].
RESULT_TIMEOUT_S = 30.0
#: How often :meth:`DaskPool.wait` looks at the futures [s].
POLL_S = 0.02
#: How often a remote cluster's thread count (the window) is asked again [s].
WINDOW_REFRESH_S = 5.0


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
        plural = "es" if self.local_workers != 1 else ""
        return f"a local Dask cluster of {self.local_workers} worker process{plural}"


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


# -------------------------------------------------------- in the workers


def dask_setup(worker) -> None:
    """Dask's preload hook, run in each worker of a cluster the sweep starts
    (``preload=[this module]``): a worker its nanny restarts (after one
    died) starts with SIGINT as the client has it, so it ignores it here
    (see :func:`blf_drake.sweep.run_pool.workers_ignore_ctrl_c`)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _begin_then(topic: str, token: str, fn: Callable, *args):
    """Runs ``fn(*args)`` on a Dask worker, first telling the client (an
    event on ``topic``) that run ``token`` began, and where."""
    from distributed import get_worker

    worker = get_worker()
    where = {"token": token, "worker": worker.address, "pid": os.getpid()}
    worker.log_event(topic, where)
    return fn(*args)


# ------------------------------------------------------------- the client


def _not_cancelled(record: logging.LogRecord) -> bool:
    """A logging filter: False for a record about a cancelled future."""
    error = record.exc_info[1] if record.exc_info else None
    return not isinstance(error, CancelledError)


#: The loggers that report a callback's or a future's exception on the IO loop.
_LOOP_LOGGERS = ("tornado.application", "asyncio")


def without_dashboard() -> dict:
    """``LocalCluster`` options for no dashboard and no fixed port: its
    scheduler's HTTP server (health, metrics) starts anyway, on 8787 unless
    told (warning "Port 8787 is already in use" beside another cluster), so
    it is put on a free port of the loopback."""
    return {
        "dashboard_address": None,
        "scheduler_kwargs": {"dashboard_address": "127.0.0.1:0"},
    }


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
    """The runs on a Dask cluster, every submission a task of its own
    (``pure=False``), as a serial sweep runs it.

    With ``SchedulerSpec.local_workers`` W, a ``LocalCluster`` of
    min(W, tasks) single-threaded worker processes, without a dashboard, is
    started by :meth:`start` and closed by :meth:`close`; its nannies
    restart a worker that dies, and the scheduler moves that worker's tasks
    elsewhere. A scheduler that does not answer within ``connect_timeout``
    is bad input (ScenarioError). Two tasks per worker thread are in flight.
    """

    watched = True

    def __init__(self, spec: SchedulerSpec, connect_timeout: float | None = None):
        self.spec = spec
        self.connect_timeout = (
            CONNECT_TIMEOUT_S if connect_timeout is None else connect_timeout
        )
        self._cluster = self._client = None
        self._spec_started: SchedulerSpec | None = None  # the workers started
        self._topic = f"blf-drake-began-{uuid.uuid4().hex}"
        self._futures: weakref.WeakValueDictionary = weakref.WeakValueDictionary()
        self._began: dict[str, dict] = {}
        self._lock = threading.Lock()
        self._threads, self._threads_at = 1, -float("inf")

    def start(self, needed: int | None = None) -> None:
        distributed = _distributed()
        # The IO loop logs each future cancelled (a Ctrl-C's, or the client's
        # own as it notices one) as an error with a traceback: cancelling them
        # is what was asked for. Other errors it logs still show.
        for name in _LOOP_LOGGERS:
            logging.getLogger(name).addFilter(_not_cancelled)
        if self.spec.local_workers is not None:
            workers = min(self.spec.local_workers, needed or self.spec.local_workers)
            with workers_ignore_ctrl_c():
                self._cluster = self._local_cluster(distributed, workers)
            self._spec_started = SchedulerSpec(local_workers=workers)
            address = self._cluster
        else:
            address = self.spec.address
            check_scheduler(address, self.connect_timeout)
        try:
            self._client = distributed.Client(address, timeout=self.connect_timeout)
        except OSError as error:  # distributed: "Timed out trying to connect ..."
            self.close()
            reason = str(error).strip().splitlines()[0]
            raise ScenarioError(f"--scheduler {self.spec.address}: {reason}") from None
        self._client.subscribe_topic(self._topic, self._on_began)

    @staticmethod
    def _local_cluster(distributed, workers: int):
        return distributed.LocalCluster(
            n_workers=workers,
            threads_per_worker=1,  # one run per process, like the pool
            processes=True,
            # Dask's own errors (a heartbeat that finds the scheduler closed as
            # a worker its nanny restarts comes up, with a traceback) are not
            # the user's: what fails a run reaches the sweep as a failure of
            # the machinery, which it reports.
            silence_logs=logging.CRITICAL,
            preload=[__name__],  # dask_setup: a restarted worker too
            **without_dashboard(),
        )

    def _on_began(self, event) -> None:  # on the client's IO loop
        _, where = event
        with self._lock:
            self._began[where["token"]] = where

    @property
    def window(self) -> int:
        if self.spec.local_workers is not None and self._cluster is not None:
            return 2 * len(self._cluster.workers)
        if time.monotonic() - self._threads_at > WINDOW_REFRESH_S:
            self._threads_at = time.monotonic()
            try:
                self._threads = max(1, sum(self._client.nthreads().values()))
            except Exception:  # the scheduler's trouble shows in the futures
                pass
        return 2 * self._threads

    def submit(self, fn: Callable, *args):
        token = uuid.uuid4().hex
        future = self._client.submit(
            _begin_then, self._topic, token, fn, *args, pure=False
        )
        self._futures[token] = future
        return future

    def wait(self, futures: Collection, timeout: float) -> set:
        deadline = time.monotonic() + timeout
        while True:
            done = {future for future in futures if future.done()}
            if done or time.monotonic() >= deadline:
                return done
            time.sleep(POLL_S)

    def outcome(self, future) -> tuple[object, BaseException | None]:
        try:
            if future.cancelled():
                return None, CancelledError("cancelled by the scheduler")
            error = future.exception(timeout=RESULT_TIMEOUT_S)
            if error is not None:
                return None, error
            return future.result(timeout=RESULT_TIMEOUT_S), None
        except Exception as error:  # the record lost on its way back
            return None, error

    def running(self) -> dict:
        with self._lock:
            began = dict(self._began)
        out = {}
        for token, where in began.items():
            future = self._futures.get(token)
            if future is None:
                with self._lock:
                    self._began.pop(token, None)
            elif not future.done():
                out[future] = f"{where['worker']} (pid {where['pid']})"
        return out

    def abandon(self, future, where: str | None) -> str:
        self._client.cancel([future], force=True)
        if self._cluster is None:
            return (
                "its task cancelled (a worker of a scheduler the sweep did not "
                "start is not the sweep's to kill: it may stay busy)"
            )
        pid = self._pid_running(future)
        if pid is None:
            return "its task cancelled"
        os.kill(pid, signal.SIGKILL)
        return f"its worker process (pid {pid}) killed; its nanny starts another"

    def _pid_running(self, future) -> int | None:
        """The pid of this cluster's worker that runs ``future`` (as its run
        told, else as the scheduler has it), None if none does."""
        with self._lock:
            token = next((t for t, f in self._futures.items() if f is future), None)
            where = self._began.get(token)
        ours = {n.worker_address: n.pid for n in self._cluster.workers.values()}
        if where is not None and where["pid"] in ours.values():
            return where["pid"]
        for address, keys in self._client.processing().items():
            if future.key in keys and ours.get(address):
                return ours[address]
        return None

    def interrupt(self, futures: Iterable) -> None:
        if self._client is not None:
            # What the IO loop logs as the cluster winds down is noise now.
            logging.getLogger("tornado.application").setLevel(logging.CRITICAL)
            every = {*futures, *self._futures.values()}
            pending = [f for f in every if hasattr(f, "key") and not f.done()]
            self._client.cancel(pending, force=True)

    def worker_pids(self) -> dict[str, int]:
        """{worker address: process id} of the cluster's workers now."""
        return self._client.run(os.getpid)

    def close(self) -> None:
        if self._client is not None:
            self._client.close()
            self._client = None
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None

    def describe(self) -> str:
        return (self._spec_started or self.spec).describe()
