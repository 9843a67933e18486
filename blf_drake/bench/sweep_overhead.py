"""The bench's sweep-overhead case: one sweep run's wall time, part by part.

:func:`bench_sweep_overhead` runs what a worker runs for each task of
``python -m blf_drake sweep paper --designs tan --duration 5``:
:func:`blf_drake.sweep.monte_carlo.run_one` itself, for runs 1..N of the
sweep's seeded draws, then appends each record to a sweep file
(:class:`~blf_drake.sweep.records.SweepFile`, as the sweep's client does)
and pickles the task and its record there and back (what a worker pool
sends). Nothing of the run is re-implemented here: :func:`timed_sections`
wraps, for the time of the bench, the functions ``run_one`` calls (module
attributes of :mod:`blf_drake.sweep.monte_carlo` and
:mod:`blf_drake.scenario.run`) with a clock that charges every moment to
the innermost part running (exclusive times):

- ``prepare``: the worker's prepared scenario looked up
  (``prepared_once``), the run's draws (``draw_run``) and the scenario
  prepared like the worker's (``prepare(drawn, like=...)``,
  ``certify_scenario``);
- ``build_loop``: the run's checks and closed loop (``design_loop``);
- ``simulate``: Drake's ``Initialize`` + ``AdvanceTo`` (the result's
  ``wall_time_s``);
- ``simulator``: the rest of ``run_design`` (the Simulator and its
  context made, the logs turned into arrays);
- ``analysis``: e, r, Ke, V, V̇ from the logs (``complete_analysis``);
- ``premises``: the report, χ, β, the premises (``report_design``);
- ``write``: the record appended to the file (JSON, write, fsync);
- ``transfer``: the task and the record pickled and unpickled.

A warm-up run (run 0, untimed) prepares the worker's scenario once, as a
worker's first task does (``wall_s_prepare_once``). The collector is on, as
in a sweep, after a ``gc.collect()`` before each run. The row's
``overhead_fraction`` is the median over the runs of 1 − simulate / run:
what a run costs beyond its simulation (target ≤ :data:`OVERHEAD_TARGET`).
"""

from __future__ import annotations

import contextlib
import functools
import gc
import pickle
import statistics
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path

from blf_drake.bench.rounds import Stopwatch, summarize
from blf_drake.scenario import Scenario, load_scenario
from blf_drake.scenario import run as scenario_run
from blf_drake.sweep import monte_carlo
from blf_drake.sweep.records import SweepFile, SweepSettings, sweep_header

SCENARIO = "paper"
DESIGN = "tan"
SEED = 0
#: Everything but the simulation, as a fraction of one run's wall time.
OVERHEAD_TARGET = 0.25
#: The parts of a run, in the order they happen.
PARTS = (
    "prepare",
    "build_loop",
    "simulator",
    "simulate",
    "analysis",
    "premises",
    "write",
    "transfer",
)
#: What is wrapped, and the part its time is charged to.
SECTIONS = (
    (monte_carlo, "prepared_once", "prepare"),
    (monte_carlo, "draw_run", "prepare"),
    (monte_carlo, "prepare", "prepare"),
    (monte_carlo, "certify_scenario", "prepare"),
    (monte_carlo, "run_design", "simulator"),
    (scenario_run, "design_loop", "build_loop"),
    (scenario_run, "complete_analysis", "analysis"),
    (monte_carlo, "report_design", "premises"),
)


class SectionClock:
    """Exclusive wall times of nested sections: entering a section pauses
    the one around it, so the parts of a span add up to what they cover."""

    def __init__(self, now: Callable[[], float] = time.perf_counter) -> None:
        self._now = now
        self.parts: dict[str, float] = dict.fromkeys(PARTS, 0.0)
        self.simulated_s = 0.0  # the runs' own wall_time_s
        self._stack: list[str] = []
        self._since = 0.0

    def wrap(self, part: str, function: Callable) -> Callable:
        @functools.wraps(function)
        def timed(*args, **kwargs):
            self._switch(part)
            try:
                result = function(*args, **kwargs)
            finally:
                self._switch(None)
            if part == "simulator":  # run_design: its simulation's own time
                self.simulated_s += result.wall_time_s
            return result

        return timed

    def _switch(self, entering: str | None) -> None:
        now = self._now()
        if self._stack:
            self.parts[self._stack[-1]] += now - self._since
        if entering is None:
            self._stack.pop()
        else:
            self._stack.append(entering)
        self._since = now

    @contextlib.contextmanager
    def part(self, name: str) -> Iterator[None]:
        self._switch(name)
        try:
            yield
        finally:
            self._switch(None)

    def take(self) -> dict[str, float]:
        """The parts since the last take (``simulate`` split from
        ``simulator``), then reset."""
        parts = dict(self.parts)
        parts["simulate"] = self.simulated_s
        parts["simulator"] -= self.simulated_s
        self.parts = dict.fromkeys(PARTS, 0.0)
        self.simulated_s = 0.0
        return parts


@contextlib.contextmanager
def timed_sections(clock: SectionClock) -> Iterator[None]:
    """The functions of :data:`SECTIONS` wrapped by ``clock`` in the block
    (put back after it, whatever happens)."""
    originals = [(module, name, getattr(module, name)) for module, name, _ in SECTIONS]
    try:
        for module, name, part in SECTIONS:
            setattr(module, name, clock.wrap(part, getattr(module, name)))
        yield
    finally:
        for module, name, function in originals:
            setattr(module, name, function)


def _one_run(
    clock: SectionClock,
    scenario: Scenario,
    settings: SweepSettings,
    run: int,
    out: SweepFile,
) -> dict:
    """One task as a worker and the client do it, timed whole and in parts."""
    gc.collect()
    with Stopwatch() as whole:
        with clock.part("transfer"):
            task = (scenario, settings, run, DESIGN, None)
            task = pickle.loads(pickle.dumps(task))
        record = monte_carlo.run_one(*task)
        with clock.part("transfer"):
            record = pickle.loads(pickle.dumps(record))
        with clock.part("write"):
            out.append(record)
    parts = clock.take()
    return {
        "run": run,
        "wall_s": whole.wall_s,
        "cpu_s": whole.cpu_s,
        "parts_s": parts,
        "unaccounted_s": whole.wall_s - sum(parts.values()),
        "error": record.get("error"),
    }


def bench_sweep_overhead(runs: int, duration: float) -> dict:
    """The row: each part's median over ``runs`` runs, every run's parts."""
    scenario = load_scenario(SCENARIO)
    settings = SweepSettings(scenario.name, SEED, float(duration), (DESIGN,))
    clock = SectionClock()
    monte_carlo.forget_prepared()
    with tempfile.TemporaryDirectory() as folder:
        out = SweepFile(Path(folder) / "sweep.jsonl", sweep_header(scenario, settings))
        out.lock()
        out.read()
        out.open()
        try:
            with timed_sections(clock):
                warmup = _one_run(clock, scenario, settings, 0, out)
                timed = [
                    _one_run(clock, scenario, settings, run, out)
                    for run in range(1, runs + 1)
                ]
        finally:
            out.close()
            monte_carlo.forget_prepared()
    return _overhead_row(warmup, timed, duration)


def _overhead_row(warmup: dict, timed: list[dict], duration: float) -> dict:
    wall = [run["wall_s"] for run in timed]
    fractions = [1.0 - run["parts_s"]["simulate"] / run["wall_s"] for run in timed]
    overhead = summarize(fractions)
    row = {
        "scenario": SCENARIO,
        "design": DESIGN,
        "duration_s": duration,
        "runs": len(timed),
        "wall_s_run": statistics.median(wall),
        "cpu_s_run": statistics.median(run["cpu_s"] for run in timed),
        **{
            f"wall_s_{part}": statistics.median(run["parts_s"][part] for run in timed)
            for part in PARTS
        },
        # The first task's preparation beyond a run's own: the worker's.
        "wall_s_prepare_once": warmup["parts_s"]["prepare"]
        - statistics.median(run["parts_s"]["prepare"] for run in timed),
        "overhead_fraction": overhead["median"],
        "overhead_fraction_spread": overhead["spread"],
        "overhead_fraction_rounds": overhead["rounds"],
        "overhead_target": OVERHEAD_TARGET,
        "failed": sum(run["error"] is not None for run in timed),
        "run_details": timed,
    }
    row["projected_s_1000_runs_2_workers"] = project(row, 1000, 2.0)
    return row


def project(row: dict, runs: int, speedup: float) -> float:
    """A sweep of ``runs`` such runs at ``speedup`` x one worker's rate
    (each worker prepares the scenario once): seconds."""
    return row["wall_s_prepare_once"] + runs * row["wall_s_run"] / speedup
