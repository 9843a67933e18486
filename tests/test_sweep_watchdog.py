"""A sweep bounded in time whatever its workers or its scheduler do.

``--run-timeout`` kept by the sweep itself: a worker that stops (SIGSTOP)
in the middle of a run no longer holds the sweep. The run is recorded as
timed out (the keys a worker's own timeout writes), its worker killed, the
others run, and a resume runs nothing again; on local processes and on a
local Dask cluster. The clock's rules are tested with a clock of our own.
``--scheduler`` at a server that is no Dask scheduler (silent, or HTTP)
is one line and status 2 within the handshake's bound.

The sweeps run as a user runs them, in a process of their own, a driver
that makes run 1 tan stop its worker a second after it began (the stop
comes from inside the run: no race with an outside signal). A subprocess
timeout bounds a hang; nothing here asserts a time.
"""

from __future__ import annotations

import contextlib
import http.server
import json
import os
import socket
import subprocess
import sys
import threading
import time
from concurrent.futures import Future

import psutil
import pytest
from sweeps import (
    DESIGNS,
    DURATION,
    POOLS,
    RUNS,
    SEED,
    file_records,
    start_in_session,
    sweep,
)

from blf_drake.sweep.dask_pool import CONNECT_TIMEOUT_S
from blf_drake.sweep.records import without_timing
from blf_drake.sweep.run_pool import RunPool
from blf_drake.sweep.tasks import run_tasks
from blf_drake.sweep.watchdog import GRACE_S, NOT_BEGUN_FACTOR, Watchdog

pytestmark = pytest.mark.concurrency

TIMEOUT = 5
#: The bound on a hang only: a sweep of 6 short runs, one of them stopped.
HANG_S = 300

#: ``python -c DRIVER STOP ARGV...``: the sweep command with run STOP (a
#: JSON [run, design]) stopping its own worker process a second after it
#: began (time for the pool to hear that it began). Defined in __main__,
#: the patched run_one reaches Dask's workers by value (cloudpickle).
DRIVER = """
import json, os, signal, sys, time
from blf_drake.sweep import monte_carlo
real_run_one = monte_carlo.run_one
STOP = json.loads(sys.argv[1])
def run_one(scenario, settings, run, design, run_timeout=None):
    if [run, design] == STOP:
        time.sleep(1.0)
        os.kill(os.getpid(), signal.SIGSTOP)
    return real_run_one(scenario, settings, run, design, run_timeout)
monte_carlo.run_one = run_one
from blf_drake.cli.main import main
sys.exit(main(sys.argv[2:]))
"""


def sweep_command(path, pool_options, stop=(1, "tan")):
    """Runs the sweep command in a session of its own; returns the finished
    process and whatever of that session outlived it."""
    argv = ["sweep", "paper", "--runs", str(RUNS), "--seed", str(SEED)]
    argv += ["--duration", str(DURATION), "--designs", *DESIGNS]
    argv += ["--run-timeout", str(TIMEOUT), "--json", str(path), *pool_options]
    command = [sys.executable, "-c", DRIVER, json.dumps(list(stop)), *argv]
    process = start_in_session(command)
    try:
        process.out, process.err = process.communicate(timeout=HANG_S)
    finally:
        leftovers = session_processes(process.pid)
        for leftover in leftovers:  # stopped ones too: SIGKILL ends them
            leftover.kill()
        if process.poll() is None:
            process.kill()
    return process, leftovers


def session_processes(session: int) -> list[psutil.Process]:
    """The processes of ``session`` alive after a moment to exit in."""
    found = []
    deadline = time.monotonic() + 10.0
    while True:
        found = []
        for process in psutil.process_iter():
            try:
                if (
                    os.getsid(process.pid) == session
                    and process.pid != session
                    and process.status() != psutil.STATUS_ZOMBIE  # dead
                ):
                    found.append(process)
            except (ProcessLookupError, PermissionError, psutil.Error):
                pass
        if not found or time.monotonic() > deadline:
            return found
        time.sleep(0.2)


@pytest.fixture(scope="module")
def serial():
    return {(r["run"], r["design"]): r for r in without_timing(sweep())}


@pytest.mark.parametrize("pool", POOLS)
def test_a_stopped_worker_is_killed_its_run_timed_out_the_others_done(
    tmp_path, serial, pool
):
    path = tmp_path / "runs.jsonl"
    process, leftovers = sweep_command(path, POOLS[pool])
    assert leftovers == []  # the stopped worker was killed, no other outlived it
    assert process.returncode == 1, process.err  # a failed run: status 1
    assert "Traceback" not in process.err, process.err
    records = {(r["run"], r["design"]): r for r in file_records(path)}
    assert len(records) == len(file_records(path)) == RUNS * len(DESIGNS)
    stopped = records.pop((1, "tan"))
    assert list(stopped) == ["run", "design", "draws", "error"]  # as a worker's
    assert stopped["draws"] == serial[(1, "tan")]["draws"]
    assert stopped["error"].startswith(
        f"timed out: still running after the {TIMEOUT} s limit (not back "
        f"{GRACE_S:g} s later either; its worker process"
    ), stopped["error"]
    assert "killed" in stopped["error"]
    for task, record in records.items():
        assert without_timing([record]) == [serial[task]]
    assert f"run 1 tan: not back {TIMEOUT + GRACE_S:g} s after it began" in process.err
    assert "run 1 tan: failed: timed out" in process.out

    # A resume runs nothing again: the timed-out run is a result.
    again, leftovers = sweep_command(path, POOLS[pool], stop=(-1, ""))
    assert leftovers == [] and again.returncode == 1, again.err
    assert "6 simulations already in the file; 0 to run" in again.err
    assert len(file_records(path)) == RUNS * len(DESIGNS)


# --------------------------------------------------------- the clock's rules


class Clock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


def test_a_run_is_timed_from_when_it_began_not_when_it_was_sent():
    clock = Clock()
    watchdog = Watchdog(limit=15.0, clock=clock)
    watchdog.sent("a")
    clock.now = 10.0
    watchdog.seen({"a": "pid 1"})  # began 10 s after it was sent
    clock.now = 24.0
    assert watchdog.overran() == [] and watchdog.never_began() == []
    clock.now = 25.5
    assert watchdog.overran() == [("a", "pid 1")]
    watchdog.forget("a")
    assert watchdog.overran() == [] and watchdog.never_began() == []


def test_a_run_begun_again_elsewhere_is_timed_again():
    clock = Clock()
    watchdog = Watchdog(limit=15.0, clock=clock)
    watchdog.sent("a")
    watchdog.seen({"a": "worker 1"})
    clock.now = 10.0
    watchdog.seen({"a": "worker 1"})  # the same: still timed from 0
    clock.now = 12.0
    watchdog.seen({"a": "worker 2"})  # its worker lost, begun again
    clock.now = 20.0
    assert watchdog.overran() == []
    clock.now = 27.5
    assert watchdog.overran() == [("a", "worker 2")]


def test_a_run_that_never_begins_is_the_machinerys_after_two_limits():
    clock = Clock()
    watchdog = Watchdog(limit=15.0, clock=clock)
    watchdog.sent("a")
    watchdog.sent("b")
    watchdog.seen({"b": "pid 2"})
    watchdog.seen({"c": "pid 3"})  # not sent here: ignored
    clock.now = NOT_BEGUN_FACTOR * 15.0 + 0.1
    assert watchdog.never_began() == ["a"]
    assert watchdog.overran() == [("b", "pid 2")]


class StuckPool(RunPool):
    """A watched pool whose tasks in ``stuck`` begin and never end, those in
    ``unbegun`` never begin; the others end at once."""

    watched = True
    window = 2

    def __init__(self, stuck=(), unbegun=()):
        self.stuck, self.unbegun = set(stuck), set(unbegun)
        self.pending, self.abandoned = {}, []

    def submit(self, fn, task):
        future = Future()
        if task in self.stuck | self.unbegun:
            self.pending[future] = task
        else:
            future.set_result(f"{task}: done")
        return future

    def running(self):
        return {f: "slot 1" for f, task in self.pending.items() if task in self.stuck}

    def abandon(self, future, where):
        self.abandoned.append((self.pending.pop(future), where))
        return "abandoned"


def test_the_loop_records_an_overrun_and_retries_what_never_began():
    pool = StuckPool(stuck={"b"}, unbegun={"d"})
    kept, notices = [], []
    lost = run_tasks(
        pool,
        ["a", "b", "c", "d"],
        call=lambda task: (None, (task,)),
        keep=kept.append,
        notice=notices.append,
        limit=0.2,
        timed_out=lambda task, done: f"{task}: timed out, {done}",
    )
    assert sorted(kept) == ["a: done", "b: timed out, abandoned", "c: done"]
    assert pool.abandoned == [("b", "slot 1")] + [("d", None)] * 3  # tried 3 times
    assert list(lost) == ["d"] and lost["d"].startswith(
        "NotBegunError: not begun 0.4 s after it was sent; abandoned"
    )
    assert "b: not back 0.2 s after it began (on slot 1): recorded as timed out; " in (
        "\n".join(notices)
    )


def test_an_unwatched_pool_has_no_watchdog():
    """An executor the caller owns says nothing of its runs: only the
    worker's own deadline holds them (nothing is recorded by the client)."""
    pool = StuckPool()
    pool.watched = False
    kept = []
    run_tasks(pool, ["a"], lambda t: (None, (t,)), kept.append, limit=0.0)
    assert kept == ["a: done"] and pool.abandoned == []


# ------------------------------------------------ the scheduler's handshake


@contextlib.contextmanager
def silent_server():
    """A TCP server that accepts every connection and never says a word."""
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(8)
    held = []

    def accept() -> None:
        while True:
            try:
                held.append(server.accept()[0])
            except OSError:  # closed
                return

    thread = threading.Thread(target=accept, daemon=True)
    thread.start()
    try:
        yield server.getsockname()[1]
    finally:
        server.shutdown(socket.SHUT_RDWR)
        server.close()
        thread.join(10)
        for connection in held:
            connection.close()


class QuietHandler(http.server.BaseHTTPRequestHandler):
    def log_message(self, *args):
        pass


@contextlib.contextmanager
def http_server():
    """An HTTP server (it answers Dask's handshake with 400 Bad Request)."""
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), QuietHandler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield server.server_address[1]
    finally:
        server.shutdown()
        server.server_close()
        thread.join(10)


def sweep_on(address):
    """The sweep command on ``--scheduler address``: (status, out, err)."""
    command = [sys.executable, "-m", "blf_drake", "sweep", "paper", "--runs", "1"]
    command += ["--duration", "0.2", "--scheduler", address]
    done = subprocess.run(command, capture_output=True, text=True, timeout=HANG_S)
    return done.returncode, done.stdout, done.stderr


@pytest.mark.parametrize("kind", ["silent", "http"])
def test_a_server_that_is_no_dask_scheduler_is_one_line_and_status_2(kind):
    with (silent_server if kind == "silent" else http_server)() as port:
        status, out, err = sweep_on(f"tcp://127.0.0.1:{port}")
    assert status == 2 and out == "", err
    assert len(err.splitlines()) == 1, err
    assert err.startswith(
        f"python -m blf_drake: error: --scheduler tcp://127.0.0.1:{port}"
    )
    assert f"no answer to Dask's handshake within {CONNECT_TIMEOUT_S:g} s" in err


def test_nothing_listening_is_one_line_and_status_2():
    with socket.socket() as probe:  # a port nobody listens on
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    status, out, err = sweep_on(f"127.0.0.1:{port}")
    assert status == 2 and out == "" and len(err.splitlines()) == 1, err
    assert "nothing listens there (connection refused)" in err
