"""A sweep's runs on W local worker processes (``sweep --workers W``).

:class:`ProcessPool` keeps W *slots*, each a one-process
``ProcessPoolExecutor`` running one task at a time: the pool knows which
process runs which task and, through a counter the process bumps as it
begins one, whether it has begun. So a worker that dies fails its own task
only, a stuck or stopped one can be killed alone (its slot gets a new
process) while the others go on, and a slot's process is started with its
first task: never more processes than tasks. The processes watch the
process that started them, exiting once it is gone, and ignore Ctrl-C
(the sweep decides; a terminal sends SIGINT to the whole process group).
"""

from __future__ import annotations

import multiprocessing
import multiprocessing.connection
import os
import signal
import threading
import time
from collections.abc import Callable, Iterable
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool

from blf_drake.scenario.schema import ScenarioError
from blf_drake.sweep.run_pool import RunPool

#: How often a pool worker checks that the process that started it lives [s].
PARENT_CHECK_S = 0.5
#: How long a worker process told to exit may take before it is killed [s].
EXIT_S = 10.0

#: In a worker process: the count its slot reads to see a task has begun.
_BEGUN = None


def _worker_setup(parent: int, begun) -> None:
    """A slot process's initializer: it ignores Ctrl-C, keeps its slot's
    counter, and exits as soon as the process that started it is gone,
    however that one ended."""
    global _BEGUN
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _BEGUN = begun

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(PARENT_CHECK_S)
        os._exit(1)

    threading.Thread(target=watch, name="watch-parent", daemon=True).start()


def _begin_then(fn: Callable, *args):
    """Runs ``fn(*args)`` in a slot process, first telling the slot it began."""
    if _BEGUN is not None:
        _BEGUN.value += 1
    return fn(*args)


class _Slot:
    """One worker process (started with its first task) and its task."""

    def __init__(self) -> None:
        context = multiprocessing.get_context()
        self.begun = context.RawValue("q", 0)  # tasks the process has begun
        self.sent = 0  # tasks sent to it
        self.future: Future | None = None
        self.executor = ProcessPoolExecutor(
            1, initializer=_worker_setup, initargs=(os.getpid(), self.begun)
        )

    def free(self) -> bool:
        return self.future is None or self.future.done()

    def submit(self, fn: Callable, args: tuple) -> Future:
        self.sent += 1
        self.future = self.executor.submit(_begin_then, fn, *args)
        return self.future

    def has_begun(self) -> bool:
        return self.begun.value >= self.sent

    def pids(self) -> list[int]:
        return list(getattr(self.executor, "_processes", None) or {})

    def kill(self) -> None:
        processes = getattr(self.executor, "_processes", None) or {}
        for process in list(processes.values()):
            process.kill()

    def shut(self) -> None:
        """Lets the process end, killed if it does not within
        :data:`EXIT_S` (it may be stopped or stuck)."""
        processes = list((getattr(self.executor, "_processes", None) or {}).values())
        self.executor.shutdown(wait=False, cancel_futures=True)
        # Sentinels tell an exit without reaping it (a reaped pid may be reused).
        waiting = {process.sentinel: process for process in processes}
        deadline = time.monotonic() + EXIT_S
        while waiting and time.monotonic() < deadline:
            left = deadline - time.monotonic()
            ready = multiprocessing.connection.wait(list(waiting), timeout=left)
            for sentinel in ready:
                del waiting[sentinel]
        for process in waiting.values():
            process.kill()
        self.executor.shutdown(wait=True)


class ProcessPool(RunPool):
    """``workers`` local processes, one task each at a time; a slot whose
    process broke, or was killed for overrunning, gets a new one."""

    watched = True

    def __init__(self, workers: int):
        if workers < 1:
            raise ScenarioError(f"--workers = {workers}: must be >= 1")
        self.workers = workers
        self.window = workers
        self._slots: list[_Slot] = []

    def start(self, needed: int | None = None) -> None:
        self._slots = [_Slot() for _ in range(self.workers)]

    def submit(self, fn: Callable, *args) -> Future:
        index = next(i for i, slot in enumerate(self._slots) if slot.free())
        try:
            return self._slots[index].submit(fn, args)
        except BrokenProcessPool:  # broke with its last task: a new process
            self._replace(index)
            return self._slots[index].submit(fn, args)

    def running(self) -> dict:
        return {
            slot.future: f"pid {', '.join(map(str, slot.pids())) or '?'}"
            for slot in self._slots
            if not slot.free() and slot.has_begun()
        }

    def abandon(self, future, where: str | None) -> str:
        index = self._slot_of(future)
        if index is None:
            return "its worker already gone"
        self._slots[index].kill()
        self._replace(index)
        return "its worker process killed and replaced"

    def recover(self, error: BaseException, future) -> None:
        index = self._slot_of(future)
        if index is not None and isinstance(error, BrokenProcessPool):
            self._replace(index)

    def _slot_of(self, future) -> int | None:
        for index, slot in enumerate(self._slots):
            if slot.future is future:
                return index
        return None

    def _replace(self, index: int) -> None:
        self._slots[index].shut()
        self._slots[index] = _Slot()

    def worker_pids(self) -> list[int]:
        """The pool's worker processes now (to watch them, or kill one)."""
        return [pid for slot in self._slots for pid in slot.pids()]

    def interrupt(self, futures: Iterable) -> None:
        # ProcessPoolExecutor cannot stop a running task (kill_workers() came
        # in Python 3.14): kill its processes, then let it wind down.
        for slot in self._slots:
            slot.kill()
        self.close()

    def close(self) -> None:
        for slot in self._slots:
            slot.shut()
        self._slots = []

    def describe(self) -> str:
        plural = "es" if self.workers > 1 else ""
        return f"{self.workers} local worker process{plural}"
