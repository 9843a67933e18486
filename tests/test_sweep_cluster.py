"""Sweeps on local processes and a real Dask LocalCluster: the same records as
a serial sweep; a worker killed mid-sweep loses no run and writes none twice;
a failure of the machinery is retried, then reported (status 1), never
recorded as a result; Ctrl-C stops a sweep (status 130) and no worker
outlives the sweep however it ends.

The paper scenario for 0.4 s and few runs keep each sweep to seconds on a
2-core machine; nothing here asserts a time, only that things end.
"""

from __future__ import annotations

import logging
import os
import signal
import socket
import sys
import time

import distributed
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

from blf_drake.cli.main import main
from blf_drake.scenario import ScenarioError, load_scenario
from blf_drake.sweep import monte_carlo as sweep_module
from blf_drake.sweep import tasks as sweep_tasks
from blf_drake.sweep.cluster import (
    DaskPool,
    ProcessPool,
    SchedulerSpec,
    parse_scheduler,
)
from blf_drake.sweep.dask_pool import without_dashboard
from blf_drake.sweep.monte_carlo import SweepIncompleteError, Task, run_sweep
from blf_drake.sweep.records import without_timing
from blf_drake.sweep.tasks import deadline

# Processes, signals or timing: make test-stress runs these beside a CPU hog.
pytestmark = pytest.mark.concurrency

def by_task(records):
    return sorted(without_timing(records), key=lambda r: (r["run"], r["design"]))


@pytest.fixture(scope="module")
def serial():
    return sweep()


class KillOnce:
    """Progress that kills one worker (its pid from ``pick()``) when the first
    run finishes, while others are still queued."""

    def __init__(self, pick):
        self.pick, self.killed = pick, None

    def started(self, on_disk, to_run):
        pass

    def notice(self, text):
        pass

    def finished(self, record):
        if self.killed is None:
            self.killed = self.pick()
            os.kill(self.killed, signal.SIGKILL)


def assert_whole_and_once(path, serial):
    records = file_records(path)
    tasks = [(r["run"], r["design"]) for r in records]
    assert len(tasks) == len(set(tasks)) == RUNS * len(DESIGNS)  # none twice
    assert by_task(records) == by_task(serial)


# ------------------------------------------------------------ Dask cluster


@pytest.fixture(scope="module")
def cluster():
    """A real LocalCluster of 2 worker processes (closed cleanly after)."""
    with (
        distributed.LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            silence_logs=logging.ERROR,
            **without_dashboard(),
        ) as local,
        distributed.Client(local) as client,
    ):
        yield local, client


def test_local_cluster_from_the_command_line_gives_the_serial_records(
    tmp_path, serial, capsys
):
    path, figures = tmp_path / "runs.jsonl", tmp_path / "figures"
    argv = ["sweep", "paper", "--runs", str(RUNS), "--seed", str(SEED)]
    argv += ["--duration", str(DURATION), "--designs", *DESIGNS]
    argv += ["--scheduler", "local:2", "--json", str(path), "--plots", str(figures)]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "on a local Dask cluster of 2 worker processes" in out
    assert "paper's claim: tan never leaves the bound" in out
    assert_whole_and_once(path, serial)
    assert f"wrote {figures / 'sweep_ecdf.png'}" in out
    assert sorted(p.name for p in figures.iterdir()) == [
        "sweep_ecdf.png",
        "sweep_ecdf_conditions.png",
        "sweep_ratio_scale.png",
    ]


def test_a_dask_worker_killed_mid_sweep_loses_no_run(tmp_path, serial, cluster):
    local, client = cluster

    def busy_worker() -> int:
        pids = client.run(os.getpid)
        processing = client.processing()
        address = max(pids, key=lambda a: len(processing.get(a, ())))
        return pids[address]

    path = tmp_path / "runs.jsonl"
    killer = KillOnce(busy_worker)
    pool = DaskPool(SchedulerSpec(address=local.scheduler_address))
    records = sweep(pool, path, progress=killer)
    assert killer.killed is not None and not psutil.pid_exists(killer.killed)
    assert by_task(records) == by_task(serial)
    assert_whole_and_once(path, serial)


def test_the_in_process_dask_executor_gives_the_serial_records(serial, cluster):
    _, client = cluster
    records = sweep(client.get_executor(pure=False))
    assert without_timing(records) == without_timing(serial)


def test_an_unreachable_scheduler_is_one_line_before_any_run(tmp_path, capsys):
    """Refused at once (distributed would retry for the whole timeout)."""
    with socket.socket() as probe:  # a port nobody listens on
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    path = tmp_path / "runs.jsonl"
    argv = ["sweep", "paper", "--runs", "2", "--duration", str(DURATION)]
    argv += ["--scheduler", f"tcp://127.0.0.1:{port}", "--json", str(path)]
    assert main(argv) == 2
    out, err = capsys.readouterr()
    assert out == "" and len(err.splitlines()) == 1
    assert f"--scheduler tcp://127.0.0.1:{port}: nothing listens there" in err
    assert not path.exists()  # nothing started, nothing written


def test_a_local_cluster_has_no_dashboard_nor_port_8787():
    """Its scheduler's HTTP server on a free loopback port: no "Port 8787 is
    already in use" beside another cluster (a warning, an error in pytest)."""
    pool = DaskPool(SchedulerSpec(local_workers=1))
    pool.start(1)
    try:
        server = pool._cluster.scheduler.http_server
        assert server.port != 8787 and server.address == "127.0.0.1"
    finally:
        pool.close()


@pytest.mark.parametrize("kind", ["process pool", "local cluster"])
def test_no_more_workers_start_than_there_are_tasks(kind):
    local = kind == "local cluster"
    four = DaskPool(parse_scheduler("local:4")) if local else ProcessPool(4)
    seen = []
    run_sweep(
        load_scenario("paper"),
        1,
        seed=SEED,
        duration=DURATION,
        designs=("tan",),
        executor=four,
        progress=lambda record: seen.append(len(four.worker_pids())),
    )
    assert seen == [1]  # worker processes as the one task finished


@pytest.mark.parametrize(
    "text, expected",
    [
        ("local:3", SchedulerSpec(local_workers=3)),
        ("tcp://10.0.0.5:8786", SchedulerSpec(address="tcp://10.0.0.5:8786")),
        ("scheduler.lab:8786", SchedulerSpec(address="tcp://scheduler.lab:8786")),
    ],
)
def test_the_two_forms_of_scheduler(text, expected):
    assert parse_scheduler(text) == expected


# ------------------------------------------------------ local process pool


def test_a_pool_worker_killed_mid_sweep_loses_no_run(tmp_path, serial):
    path = tmp_path / "runs.jsonl"
    pool = ProcessPool(2)
    killer = KillOnce(lambda: pool.worker_pids()[0])
    records = sweep(pool, path, progress=killer)
    assert killer.killed is not None
    assert by_task(records) == by_task(serial)
    assert_whole_and_once(path, serial)


REAL_RUN_ONE = sweep_module.run_one


def dies_on_run_1_tan(scenario, settings, run, design, run_timeout=None):
    """A task that kills its worker process (as a crash in Drake would)."""
    if (run, design) == (1, "tan"):
        os._exit(3)
    return REAL_RUN_ONE(scenario, settings, run, design, run_timeout)


def test_what_the_machinery_cannot_run_is_reported_and_resumed(
    tmp_path, serial, monkeypatch, capsys
):
    """The task that kills its worker every time is retried alone, then
    reported (status 1); no error record is written for it, the others all
    run, and a resume runs it."""
    monkeypatch.setattr(sweep_module, "run_one", dies_on_run_1_tan)
    path = tmp_path / "runs.jsonl"
    with pytest.raises(SweepIncompleteError) as failure:
        sweep(ProcessPool(2), path)
    assert list(failure.value.not_run) == [Task(1, "tan")]
    assert "BrokenProcessPool" in failure.value.not_run[Task(1, "tan")]
    written = file_records(path)
    assert all("error" not in r for r in written)
    assert sorted((r["run"], r["design"]) for r in written) == sorted(
        (run, d) for run in range(RUNS) for d in DESIGNS if (run, d) != (1, "tan")
    )
    calls = []
    monkeypatch.setattr(
        sweep_module,
        "run_one",
        lambda *args: calls.append(args[2:4]) or REAL_RUN_ONE(*args),
    )
    records = sweep(None, path)
    assert calls == [(1, "tan")]
    assert without_timing(records) == without_timing(serial)


def test_the_command_line_exits_1_for_runs_not_run(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(sweep_module, "run_one", dies_on_run_1_tan)
    argv = ["sweep", "paper", "--runs", "2", "--duration", str(DURATION)]
    argv += ["--designs", "tan", "--workers", "2"]
    assert main(argv) == 1
    out = capsys.readouterr().out
    assert "not run: 1 simulations" in out and "run 1 tan: BrokenProcessPool" in out


# ------------------------------------------------------------ run timeout


@pytest.mark.parametrize(
    "workers, where",
    [("2", "2 local worker processes"), ("1", "1 local worker process")],
)
def test_a_run_past_its_timeout_is_a_record_with_its_reason(
    tmp_path, capsys, workers, where
):
    """The worker's own deadline, well inside the sweep's grace; with a time
    limit even --workers 1 runs in a process of its own (one that could be
    killed)."""
    path = tmp_path / "runs.jsonl"
    argv = ["sweep", "paper", "--runs", "2", "--designs", "tan", "--workers", workers]
    argv += ["--run-timeout", "0.5", "--json", str(path)]  # a 20 s run: > 0.5 s
    assert main(argv) == 1
    records = file_records(path)
    assert len(records) == 2
    assert all(
        r["error"] == "timed out: still running after the 0.5 s limit" for r in records
    )
    out = capsys.readouterr().out
    assert "run 0 tan: failed: timed out" in out and f"on {where}" in out


def test_deadline_is_disarmed_on_leaving_its_block():
    with deadline(0.05):
        pass
    time.sleep(0.2)  # nothing arrives later
    with pytest.raises(sweep_tasks.RunTimeout), deadline(0.05):
        while True:
            time.sleep(0.01)


# ----------------------------------------------------------- bad input


@pytest.mark.parametrize(
    "extra, expected",
    [
        (["--runs", "0"], "--runs = 0: must be in [1, 1000000]"),
        (["--runs", "2", "--workers", "0"], "--workers = 0: must be in [1, "),
        (["--runs", "2", "--workers", "100000"], "--workers = 100000: must be in"),
        (["--runs", "2", "--scheduler", "somewhere"], "--scheduler somewhere: give"),
        (["--runs", "2", "--scheduler", "local:0"], "local:W needs a whole number"),
        (["--runs", "2", "--scheduler", "local:two"], "local:W needs a whole number"),
        (
            ["--runs", "2", "--workers", "2", "--scheduler", "local:2"],
            "--workers with --scheduler: give one",
        ),
        (["--runs", "2", "--run-timeout", "0"], "--run-timeout = 0.0: must be > 0"),
        (
            ["--runs", "2", "--scheduler", "local:100000"],
            "--scheduler local:100000: at most local:",
        ),
    ],
)
def test_bad_sweep_arguments_are_one_line_and_status_2(capsys, extra, expected):
    assert main(["sweep", "paper", *extra]) == 2
    out, err = capsys.readouterr()
    assert out == "" and len(err.splitlines()) == 1 and expected in err


def test_a_bad_scheduler_is_refused_by_the_library_too():
    with pytest.raises(ScenarioError, match=r"--scheduler tcp://: give"):
        parse_scheduler("tcp://")


# ---------------------------------------- Ctrl-C, and a killed main process


#: ``python -m blf_drake`` as a terminal starts it, Ctrl-C raising
#: KeyboardInterrupt, even where these tests run with SIGINT ignored (as a
#: non-interactive shell's background job does, and its children inherit).
AS_AT_A_TERMINAL = (
    "import runpy, signal; signal.signal(signal.SIGINT, signal.default_int_handler);"
    " runpy.run_module('blf_drake', run_name='__main__', alter_sys=True)"
)


def start_sweep(path, pool_options, runs=12):
    """A sweep in its own process group (as a terminal runs it); returns the
    process once the first run is on disk, and its worker processes then."""
    command = [sys.executable, "-c", AS_AT_A_TERMINAL, "sweep", "paper", "--designs"]
    command += ["tan", "--runs", str(runs), "--duration", str(DURATION)]
    command += [*pool_options, "--json", str(path)]
    process = start_in_session(command)
    while not path.exists() or len(path.read_text().splitlines()) < 2:
        assert process.poll() is None, process.communicate()
        time.sleep(0.05)
    return process, psutil.Process(process.pid).children(recursive=True)


def assert_no_orphans(workers):
    _, alive = psutil.wait_procs(workers, timeout=30)
    for process in alive:
        process.kill()
    assert alive == []


@pytest.mark.parametrize("pool", [*POOLS, "here"])
def test_ctrl_c_cancels_the_queue_keeps_the_runs_and_exits_130(tmp_path, pool):
    path = tmp_path / "runs.jsonl"
    process, workers = start_sweep(path, POOLS.get(pool, []))
    assert workers or pool == "here"
    os.killpg(process.pid, signal.SIGINT)  # a terminal's Ctrl-C: the group
    _, err = process.communicate(timeout=60)
    assert process.returncode == 130, err
    assert "interrupted:" in err and "Traceback" not in err, err
    assert "already in use" not in err and "Exception in callback" not in err, err
    records = file_records(path)  # every line whole
    assert 1 <= len(records) < 12  # the queue was cancelled
    assert_no_orphans(workers)


@pytest.mark.parametrize("pool", POOLS)
def test_a_killed_sweep_leaves_no_worker_behind(tmp_path, pool):
    path = tmp_path / "runs.jsonl"
    process, workers = start_sweep(path, POOLS[pool])
    process.kill()  # SIGKILL: no cleanup runs in the main process
    process.communicate(timeout=60)
    assert_no_orphans(workers)
    file_records(path)


def test_cancelled_futures_are_not_logged_as_errors():
    """What the IO loop logs about a cancelled future (a Ctrl-C's, or the
    client's own cancelling as it notices) is dropped; other errors stay."""
    from distributed.client import FutureCancelledError

    from blf_drake.sweep.dask_pool import _not_cancelled

    def record(error):
        try:
            raise error
        except Exception:
            info = sys.exc_info()
        return logging.LogRecord(
            "tornado.application", logging.ERROR, __file__, 1, "callback", None, info
        )

    assert not _not_cancelled(record(FutureCancelledError("key", "reason")))
    assert _not_cancelled(record(ValueError("a real error")))
    assert _not_cancelled(
        logging.LogRecord("x", logging.ERROR, __file__, 1, "no exc", None, None)
    )
