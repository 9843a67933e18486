"""The bench's sweep case: Monte Carlo runs per second against worker processes.

:func:`bench_sweep_scaling` runs the same sweep as ``python -m blf_drake
sweep paper --runs N --workers W --designs tan --duration S`` for each W:
W = 1 in this process, one run after another (what ``--workers 1`` does),
W > 1 on a :class:`~blf_drake.sweep.cluster.ProcessPool` of W processes
started for it. A sweep's wall time is the whole :func:`run_sweep` call,
the pool's start-up and every worker's preparation of the scenario
included, as a user waits for it. The worker counts take turns in
interleaved rounds (:mod:`blf_drake.bench.rounds`: a warm-up sweep of W
runs each, then ``rounds`` rounds, the order alternating); ``speedup`` is
the median of the rounds' speedups (W = 1's wall time over W's, in the
same round), with their spread. The collector stays on (a sweep's workers
are forked from this process and would inherit it off; a sweep of many
runs needs it), after a ``gc.collect()`` before each sweep. The speedup
is of wall times, what parallel workers change; ``cpu_s_parent`` is this
process's CPU time only (all of a sweep on 1 worker, the client's share on
more): a worker's CPU time cannot be told from another sweep's, as the
pool's processes are reaped whenever the pool's threads get to it.

The records of every W and round must be the same (they depend on the
scenario, seed and run only): a row whose records differ from the
first's says so (``same_records``).
"""

from __future__ import annotations

import time

from blf_drake.bench.rounds import (
    interleave,
    median_of,
    ratio_keys,
    rounds_record,
    summarize,
)
from blf_drake.scenario import Scenario, load_scenario
from blf_drake.sweep.cluster import ProcessPool
from blf_drake.sweep.monte_carlo import run_sweep
from blf_drake.sweep.records import without_timing

#: The sweep timed: the paper scenario's tan design, seeded draws.
SWEEP_SCENARIO = "paper"
SWEEP_DESIGNS = ("tan",)
SWEEP_SEED = 0
WORKERS = (1, 2)


def _sweep(scenario: Scenario, runs: int, duration: float, workers: int) -> dict:
    """One timed sweep: ``{"wall_s", "cpu_s"`` (this process's), ``"records"}``."""
    pool = None if workers == 1 else ProcessPool(workers)
    cpu, start = time.process_time(), time.perf_counter()
    records = run_sweep(
        scenario,
        runs,
        seed=SWEEP_SEED,
        duration=duration,
        designs=SWEEP_DESIGNS,
        executor=pool,
    )
    wall = time.perf_counter() - start
    return {"wall_s": wall, "cpu_s": time.process_time() - cpu, "records": records}


def bench_sweep_scaling(
    runs: int,
    duration: float,
    workers: tuple[int, ...] = WORKERS,
    rounds: int = 5,
) -> list[dict]:
    """One row per worker count: ``{workers, runs, runs_per_second, ...}``;
    ``speedup`` is the median over the rounds of the first row's wall time
    over this row's."""
    scenario = load_scenario(SWEEP_SCENARIO)

    def case(count: int, how_many: int):
        return lambda: _sweep(scenario, how_many, duration, count)

    entries = interleave(
        {str(count): case(count, runs) for count in workers},
        rounds,
        warmup={str(count): case(count, max(workers)) for count in workers},
        gc_off=False,
    )
    first = str(workers[0])
    reference = without_timing(entries[0]["results"][first]["records"])
    rows: list[dict] = []
    for count in workers:
        name = str(count)
        every = [entry["results"][name]["records"] for entry in entries]
        wall = median_of(entries, name)
        speedups = [e["wall_s"][first] / e["wall_s"][name] for e in entries]
        row = {
            "workers": count,
            "runs": runs,
            "runs_per_second": runs / wall,
            "scenario": SWEEP_SCENARIO,
            "designs": list(SWEEP_DESIGNS),
            "duration_s": duration,
            "simulations": len(every[-1]),
            "failed": sum("error" in r for records in every for r in records),
            "repetitions": len(entries),
            "wall_s": wall,
            "wall_s_rounds": [entry["wall_s"][name] for entry in entries],
            "cpu_s_parent": median_of(entries, name, "cpu_s"),
            "cpu_s_parent_rounds": [entry["cpu_s"][name] for entry in entries],
            "same_records": all(without_timing(r) == reference for r in every),
            "rounds": rounds_record(entries),
        }
        row.update(ratio_keys("speedup", summarize(speedups)))
        rows.append(row)
    return rows
