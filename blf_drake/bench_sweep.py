"""The bench's sweep case: Monte Carlo runs per second against worker processes.

:func:`bench_sweep_scaling` runs the same sweep as ``python -m blf_drake
sweep paper --runs N --workers W --designs tan --duration S`` for each W:
W = 1 in this process, one run after another (what ``--workers 1`` does),
W > 1 on a :class:`~blf_drake.sweep_cluster.ProcessPool` of W processes
started for it. Each row's wall time is the whole :func:`run_sweep` call,
the pool's start-up and every worker's preparation of the scenario
included, as a user waits for it. The records of every W must be the same
(they depend on the scenario, seed and run only): a row whose records
differ from the first row's says so (``same_records``).
"""

from __future__ import annotations

import time

from blf_drake.scenario import load_scenario
from blf_drake.sweep import run_sweep
from blf_drake.sweep_cluster import ProcessPool
from blf_drake.sweep_records import without_timing

#: The sweep timed: the paper scenario's tan design, seeded draws.
SWEEP_SCENARIO = "paper"
SWEEP_DESIGNS = ("tan",)
SWEEP_SEED = 0
WORKERS = (1, 2)


def bench_sweep_scaling(
    runs: int, duration: float, workers: tuple[int, ...] = WORKERS
) -> list[dict]:
    """One row per worker count: ``{workers, runs, runs_per_second, ...}``;
    ``speedup`` is runs per second over the first row's."""
    scenario = load_scenario(SWEEP_SCENARIO)
    rows: list[dict] = []
    reference = None
    for count in workers:
        pool = None if count == 1 else ProcessPool(count)
        start = time.perf_counter()
        records = run_sweep(
            scenario,
            runs,
            seed=SWEEP_SEED,
            duration=duration,
            designs=SWEEP_DESIGNS,
            executor=pool,
        )
        wall = time.perf_counter() - start
        comparable = without_timing(records)
        if reference is None:
            reference = comparable
        rate = runs / wall
        rows.append(
            {
                "workers": count,
                "runs": runs,
                "runs_per_second": rate,
                "scenario": SWEEP_SCENARIO,
                "designs": list(SWEEP_DESIGNS),
                "duration_s": duration,
                "simulations": len(records),
                "failed": sum("error" in record for record in records),
                "wall_s": wall,
                "speedup": rate / rows[0]["runs_per_second"] if rows else 1.0,
                "same_records": comparable == reference,
            }
        )
    return rows
