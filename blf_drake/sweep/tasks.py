"""Running a sweep's tasks on a pool, and a run's time limit.

:func:`run_tasks` hands tasks to a :class:`~blf_drake.sweep.cluster.RunPool`
and tells a run's result from a failure of the machinery. A task
(:func:`blf_drake.sweep.monte_carlo.run_one`) never raises: whatever a run did, even
raising or passing its time limit, comes back as a record. An exception
from its future is therefore the machinery's (a worker process died, the
pool broke, the cluster lost a worker): that task is not a result; it is
retried, alone, so that a task that kills its worker cannot take others
down with it again, and given up after :data:`MACHINERY_RETRIES` retries.
On a watched pool (one the sweep started), a run past its time limit is
stopped and recorded by the client too (:mod:`blf_drake.sweep.watchdog`).

:func:`deadline` bounds a run's wall time inside the worker: when it passes,
:class:`RunTimeout` is raised in the thread running it (the simulation
calls the Python controller at every step, where it lands).
"""

from __future__ import annotations

import collections
import contextlib
import ctypes
import threading
from collections.abc import Callable, Hashable, Iterable, Iterator
from concurrent.futures import Future

from blf_drake.sweep.run_pool import RunPool
from blf_drake.sweep.watchdog import NOT_BEGUN_FACTOR, NotBegunError, Watchdog

#: A task failed by the machinery is retried this many times, then reported.
MACHINERY_RETRIES = 2
#: How often the client wakes up while it waits for results [s] (a Ctrl-C
#: is seen at once anyway; this bounds the wait on a wedged executor).
POLL_S = 0.5
#: How often a run past its time limit is told again until it stops [s].
REFIRE_S = 0.05


# ------------------------------------------------------------- time limit


class RunTimeout(BaseException):
    """A run passed its wall-time limit (a BaseException: the simulation's own
    ``except Exception`` handlers must not swallow it)."""


@contextlib.contextmanager
def deadline(seconds: float | None) -> Iterator[None]:
    """Raises :class:`RunTimeout` in this thread once ``seconds`` have passed.

    Delivered through ``PyThreadState_SetAsyncExc`` at the thread's next
    Python bytecode: in a simulation, the next call of a Python system.
    Disarmed on leaving the block; a timeout still pending then is cleared,
    or raised from the block, never later.
    """
    if seconds is None:
        yield
        return
    thread = ctypes.c_ulong(threading.get_ident())
    lock = threading.Lock()
    state = {"armed": True, "fired": False, "timer": None}

    def fire() -> None:
        with lock:
            if not state["armed"]:
                return
            state["fired"] = True
            ctypes.pythonapi.PyThreadState_SetAsyncExc(
                thread, ctypes.py_object(RunTimeout)
            )
            # Raised where a handler may swallow it (inside a callback from
            # Drake's C++): raise it again until the block is left.
            state["timer"] = _start_timer(REFIRE_S, fire)

    state["timer"] = _start_timer(seconds, fire)
    try:
        yield
    finally:
        with lock:
            state["armed"] = False
            state["timer"].cancel()
            if state["fired"]:  # not delivered yet: delivered nowhere
                ctypes.pythonapi.PyThreadState_SetAsyncExc(thread, None)


def _start_timer(seconds: float, function: Callable[[], None]) -> threading.Timer:
    timer = threading.Timer(seconds, function)
    timer.daemon = True
    timer.start()
    return timer


# -------------------------------------------------------------- the loop


def describe_error(error: BaseException) -> str:
    text = str(error).strip().splitlines()
    return f"{type(error).__name__}: {text[0]}" if text else type(error).__name__


def run_tasks(
    pool: RunPool,
    tasks: Iterable[Hashable],
    call: Callable[[Hashable], tuple[Callable, tuple]],
    keep: Callable[[object], None],
    notice: Callable[[str], None] = lambda text: None,
    retries: int = MACHINERY_RETRIES,
    limit: float | None = None,
    timed_out: Callable[[Hashable, str], object] | None = None,
) -> dict[Hashable, str]:
    """Runs every task on ``pool``; ``keep(result)`` as each finishes.

    ``call(task)`` gives the (function, arguments) to submit. A task whose
    future fails (the machinery's failure, see the module docstring) is
    retried alone, up to ``retries`` times; returns {task: reason} of those
    that could not be run. With ``limit`` [s] on a watched pool, a run not
    back ``limit`` s after it began is stopped and ``keep(timed_out(task,
    what was done to stop it))`` kept instead. On any exception, a
    KeyboardInterrupt included, what is in flight is cancelled and the pool
    interrupted before it propagates.
    """
    queue = collections.deque(tasks)
    suspects: collections.deque = collections.deque()
    failures: collections.Counter = collections.Counter()
    lost: dict[Hashable, str] = {}
    in_flight: dict = {}  # future: task
    watchdog = Watchdog(limit) if limit is not None and pool.watched else None

    def submit(task: Hashable) -> None:
        fn, args = call(task)
        try:
            future = pool.submit(fn, *args)
        except Exception as error:  # e.g. a broken pool refuses work at once
            future = Future()
            future.set_exception(error)
        in_flight[future] = task
        if watchdog is not None:
            watchdog.sent(future)

    def take(future) -> Hashable:
        if watchdog is not None:
            watchdog.forget(future)
        return in_flight.pop(future)

    def failed(task: Hashable, future, error: BaseException) -> None:
        pool.recover(error, future)
        failures[task] += 1
        reason = describe_error(error)
        if failures[task] > retries:
            lost[task] = reason
            notice(f"{task}: not run ({reason}; tried {failures[task]} times)")
        else:
            suspects.append(task)
            notice(f"{task}: the machinery failed ({reason}); retried")

    def watch() -> None:
        watchdog.seen(pool.running())
        for future, where in watchdog.overran():
            if future.done():  # back after all: its result is taken next
                continue
            task = take(future)
            done = pool.abandon(future, where)
            notice(
                f"{task}: not back {limit:g} s after it began (on {where}): "
                f"recorded as timed out; {done}"
            )
            keep(timed_out(task, done))
        for future in watchdog.never_began():
            if future.done():
                continue
            task = take(future)
            done = pool.abandon(future, None)
            late = f"not begun {NOT_BEGUN_FACTOR * limit:g} s after it was sent"
            failed(task, future, NotBegunError(f"{late}; {done}"))

    try:
        while queue or suspects or in_flight:
            if suspects:
                # A task failed by the machinery runs alone: if it is what
                # kills its worker, it takes no other task down with it.
                if not in_flight:
                    submit(suspects.popleft())
            else:
                while queue and (pool.window is None or len(in_flight) < pool.window):
                    submit(queue.popleft())
            for future in pool.wait(in_flight, POLL_S):
                task = take(future)
                result, error = pool.outcome(future)
                if error is None:
                    keep(result)
                else:
                    failed(task, future, error)
            if watchdog is not None:
                watch()
    except BaseException:
        pool.interrupt(list(in_flight))
        raise
    return lost
