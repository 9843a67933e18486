"""Monte Carlo sweeps: a scenario run many times with seeded draws.

:func:`run_sweep` runs a scenario many times with seeded perturbations
(:mod:`blf_drake.systems.faults`, :mod:`blf_drake.model.true_arm`), here, on local
processes or a Dask cluster (:mod:`blf_drake.sweep.cluster`,
:mod:`blf_drake.sweep.tasks`), writing one JSON line per run as runs finish
(:mod:`blf_drake.sweep.records`);
:mod:`blf_drake.sweep.summary` sums the records up and
:mod:`blf_drake.outputs.sweep_plots` draws them.
"""

from __future__ import annotations

import copy
import threading
import traceback
from collections.abc import Callable, Iterable
from concurrent.futures import Executor
from pathlib import Path
from typing import NamedTuple

import numpy as np

from blf_drake.model.true_arm import true_theta_parts
from blf_drake.scenario import (
    PreparedScenario,
    Scenario,
    ScenarioError,
    prepare,
    report_design,
    run_design,
)
from blf_drake.scenario.check import check_sweep
from blf_drake.scenario.uncertainty import certify_scenario
from blf_drake.sweep.records import (
    SweepFile,
    SweepSettings,
    scenario_identity,
    sweep_header,
)
from blf_drake.sweep.run_pool import RunPool, as_pool
from blf_drake.sweep.set_draws import draw_from_set
from blf_drake.sweep.tasks import RunTimeout, deadline, run_tasks
from blf_drake.sweep.watchdog import GRACE_S

# ------------------------------------------------------------- Monte Carlo


class Task(NamedTuple):
    """One simulation of a sweep: a run (its draws) and a design."""

    run: int
    design: str

    def __str__(self) -> str:
        return f"run {self.run} {self.design}"


def draw_run(
    scenario: Scenario,
    seed: int,
    run: int,
    prepared: PreparedScenario | None = None,
) -> tuple[Scenario, dict]:
    """Run ``run`` of the sweep: the scenario with its draws, and the draws.

    A function of (scenario, seed, run) only, through
    ``numpy.random.default_rng([seed, run])``, so every executor gives
    every run the same draws. See :class:`blf_drake.scenario.SweepConfig`;
    a scenario with an ``uncertainty:`` section draws from that set
    (:func:`blf_drake.sweep.set_draws.draw_from_set`).
    ``prepared``: ``prepare(scenario)``, if at hand (else made here).
    """
    rng = np.random.default_rng([seed, run])
    drawn = copy.deepcopy(scenario)
    config = scenario.sweep
    check_sweep(config)
    from_set = scenario.uncertainty is not None
    if prepared is None and (
        from_set or config.initial_error > 0 or config.true_theta_spread
    ):
        prepared = prepare(scenario)
    draws: dict = {}
    if from_set:
        draws = draw_from_set(scenario, drawn, prepared, rng)
    if config.initial_error > 0 and not from_set:
        Delta = prepared.Delta
        e0 = rng.uniform(-1.0, 1.0, Delta.size) * config.initial_error * Delta
        qd0 = prepared.trajectory.Eval(0.0)[0]
        drawn.initial_state.q = (qd0 - e0).tolist()
        draws["e0"] = e0.tolist()
    if config.theta_hat0_scale:
        low, high = config.theta_hat0_scale
        drawn.theta_hat0_scale = float(rng.uniform(low, high))
        draws["theta_hat0_scale"] = drawn.theta_hat0_scale
    spread = config.true_theta_spread
    if spread != 0.0 and not from_set:
        # One draw per part: bodies, joints, then actuators with a rotor.
        count = true_theta_parts(prepared.plant).total
        scales = rng.uniform(1.0 - spread, 1.0 + spread, count)
        drawn.faults.true_theta_scale = scales.tolist()
        draws["true_theta_scale"] = drawn.faults.true_theta_scale
    noise_seed = int(rng.integers(2**31))
    if scenario.faults.noise_q > 0 or scenario.faults.noise_v > 0:
        drawn.faults.noise_seed = noise_seed
        draws["noise_seed"] = noise_seed
    return drawn, draws


#: Per thread: its last sweep scenario and that prepared (see
#: :func:`prepared_once`). Not shared between threads: a prepared scenario's
#: plant, regressor and Yd table hold scratch space its runs write to.
_PREPARED = threading.local()


def prepared_once(scenario: Scenario) -> PreparedScenario:
    """``prepare(scenario)``, made once per process for a sweep's scenario.

    A worker runs many tasks of one sweep, each sent the scenario anew (a
    copy): it is known by its values (:func:`scenario_identity`). Its draws are prepared
    ``like`` it (:func:`blf_drake.scenario.prepare`), so the arm is parsed,
    ρ estimated and the Yd table built once per worker (per thread), not
    once per task.
    """
    key = scenario_identity(scenario)
    if getattr(_PREPARED, "key", None) != key:
        _PREPARED.key, _PREPARED.prepared = None, None  # released first
        _PREPARED.prepared = prepare(scenario)
        _PREPARED.key = key
    return _PREPARED.prepared


def forget_prepared() -> None:
    """Releases this thread's :func:`prepared_once` (its plant and tables)."""
    _PREPARED.key, _PREPARED.prepared = None, None


def run_one(
    scenario: Scenario,
    settings: SweepSettings,
    run: int,
    design: str,
    run_timeout: float | None = None,
) -> dict:
    """One (run, design) of a sweep as a JSON-ready record; never raises.

    ``{"run", "design", "draws", "report"}``, or ``"error"`` (the reason)
    instead of ``"report"`` if the run could not be set up or simulated,
    or was still running after ``run_timeout`` seconds: the run's own
    failure, a result like any other.
    """
    record: dict = {"run": run, "design": design}
    try:
        with deadline(run_timeout):
            base = prepared_once(scenario)
            drawn, record["draws"] = draw_run(scenario, settings.seed, run, base)
            prepared = prepare(drawn, like=base)
            if scenario.uncertainty is not None and "theta_hat0_scale" not in (
                record["draws"]
            ):
                # The run's a-priori bound is the set's (the file's initial
                # state its centre), not one around the state drawn.
                certify_scenario(base)
                prepared._certificates = base._certificates
            result = run_design(prepared, design, settings.duration)
            record["report"] = report_design(prepared, result)
    except RunTimeout:
        record.pop("report", None)
        record["error"] = timeout_reason(run_timeout)
    except Exception as error:  # recorded, so that the sweep goes on
        lines = traceback.format_exception_only(type(error), error)
        record["error"] = lines[-1].strip()
    return record


def timeout_reason(run_timeout: float) -> str:
    """A timed-out record's ``error`` (what follows it, if anything, says more)."""
    return f"timed out: still running after the {run_timeout:g} s limit"


def overrun_record(
    scenario: Scenario,
    settings: SweepSettings,
    task: Task,
    run_timeout: float,
    detail: str,
    prepared: PreparedScenario,
) -> dict:
    """The record of a run the sweep stopped itself (its worker did not come
    back ``detail`` says how long after its limit, nor what was done): the
    keys :func:`run_one`'s timed-out record has, its draws made here."""
    record: dict = {"run": task.run, "design": task.design}
    try:
        record["draws"] = draw_run(scenario, settings.seed, task.run, prepared)[1]
    except Exception:  # as a run whose draws failed: no draws
        pass
    record["error"] = f"{timeout_reason(run_timeout)} ({detail})"
    return record


class SweepProgress:
    """What :func:`run_sweep` tells as it goes (any object with these three
    methods will do); every method does nothing here.

    ``started``: how many simulations the file already holds and how many
    are to run; ``finished``: each new record; ``notice``: a line about
    the machinery (a worker lost, a simulation retried or given up).
    """

    def started(self, on_disk: int, to_run: int) -> None:
        pass

    def finished(self, record: dict) -> None:
        pass

    def notice(self, text: str) -> None:
        pass


class _Finished(SweepProgress):
    def __init__(self, call: Callable[[dict], None]):
        self.finished = call


class SweepIncompleteError(Exception):
    """The machinery could not run some simulations of a sweep.

    ``records``: those that ran (as :func:`run_sweep` returns them, and in
    its file); ``not_run``: {Task: the last failure}. A resume runs them.
    """

    def __init__(self, records: list[dict], not_run: dict[Task, str]):
        self.records, self.not_run = records, not_run
        super().__init__(
            f"{len(not_run)} simulations could not be run: "
            + "; ".join(f"{task}: {why}" for task, why in sorted(not_run.items()))
        )


def run_sweep(
    scenario: Scenario,
    runs: int,
    *,
    seed: int = 0,
    duration: float | None = None,
    designs: Iterable[str] | None = None,
    executor: Executor | RunPool | None = None,
    path: Path | None = None,
    progress: SweepProgress | Callable[[dict], None] | None = None,
    run_timeout: float | None = None,
    grace: float = GRACE_S,
) -> list[dict]:
    """Runs ``runs`` seeded draws of every design; returns all records by run.

    Each (run, design) is a task (:func:`run_one`) for ``executor``: a
    :class:`~blf_drake.sweep.cluster.RunPool` (a ``ProcessPool`` or
    ``DaskPool``, started here once the inputs and the file are checked, and
    closed however the sweep ends), any ``concurrent.futures.Executor``
    (the caller's, left open), or None: here, one after another. The
    records depend on (scenario, seed, run, design) only, not on the
    executor or the order tasks finish in (but ``wall_time_s`` does).

    With ``path`` (a JSON lines file, :mod:`blf_drake.sweep.records`),
    every record is appended as soon as its task finishes, and the (run,
    design) already there are not run again: a resume, or an extension to
    more runs, of the same experiment only (another's file is refused, and
    so is a file another sweep is writing: the file is locked). A
    failure of the machinery is no record: the task is retried, and what
    could not be run raises :class:`SweepIncompleteError` at the end.

    ``run_timeout`` [s]: a run still running then stops and is recorded as
    timed out, by the worker itself; on a pool the sweep started, a run not
    back ``grace`` s later still (a worker stopped, or stuck in C++) is
    recorded so by the sweep and its worker killed (a remote cluster's
    worker: its task cancelled), see :mod:`blf_drake.sweep.watchdog`.
    """
    # Checks the scenario and its sweep section once, before any task (and
    # is the one a serial sweep's runs are prepared like).
    prepared = prepared_once(scenario)
    draw_run(scenario, seed, 0, prepared)
    names = tuple(prepared.design_names if designs is None else designs)
    for name in names:
        if name not in prepared.design_names:
            raise ScenarioError(
                f"design '{name}' is not in scenario {scenario.name} "
                f"({', '.join(prepared.design_names)})"
            )
    if runs < 1:
        raise ScenarioError(f"--runs = {runs}: must be >= 1")
    if run_timeout is not None and not run_timeout > 0:
        raise ScenarioError(f"--run-timeout = {run_timeout}: must be > 0")
    if not grace >= 0:
        raise ScenarioError(f"grace = {grace}: must be >= 0")
    settings = SweepSettings(
        scenario.name,
        int(seed),
        float(scenario.duration if duration is None else duration),
        names,
    )
    if progress is None:
        observer = SweepProgress()
    elif callable(getattr(progress, "finished", None)):  # SweepProgress's methods
        observer = progress
    else:
        observer = _Finished(progress)
    out = None if path is None else SweepFile(path, sweep_header(scenario, settings))
    if out is not None:
        out.lock()  # a second sweep on the file is refused here, naming this one
    try:
        records = [] if out is None else out.read()
        done = {Task(r["run"], r["design"]) for r in records}
        every = [Task(run, name) for run in range(runs) for name in names]
        tasks = [task for task in every if task not in done]
        observer.started(len(every) - len(tasks), len(tasks))
    except BaseException:
        if out is not None:
            out.close()  # the lock let go
        raise

    def keep(record: dict) -> None:
        task = Task(record["run"], record["design"])
        if task in done:  # e.g. a cluster that ran a task twice: kept once
            return
        done.add(task)
        records.append(record)
        if out is not None:
            out.append(record)
        observer.finished(record)

    def call(task: Task):
        return run_one, (scenario, settings, task.run, task.design, run_timeout)

    def overran(task: Task, done: str) -> dict:
        detail = f"not back {grace:g} s later either; {done}"
        return overrun_record(scenario, settings, task, run_timeout, detail, prepared)

    limit = None if run_timeout is None else run_timeout + grace
    pool = as_pool(executor) if tasks else None  # all on disk: no workers
    not_run: dict[Task, str] = {}
    try:
        if pool is not None:
            pool.start(len(tasks))
        if out is not None:
            out.open()
        if pool is None:
            for task in tasks:
                keep(run_one(*call(task)[1]))
        else:
            not_run = run_tasks(
                pool, tasks, call, keep, observer.notice, limit=limit, timed_out=overran
            )
    finally:
        if out is not None:
            out.close()
        if pool is not None:
            pool.close()
        forget_prepared()
    wanted = set(names)
    ran = sorted(
        (r for r in records if r["run"] < runs and r["design"] in wanted),
        key=lambda r: (r["run"], names.index(r["design"])),
    )
    if not_run:
        raise SweepIncompleteError(ran, not_run)
    return ran
