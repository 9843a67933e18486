"""The bench's sweep case: Monte Carlo runs per second against worker processes.

:func:`bench_sweep_scaling` runs the same sweep as ``python -m blf_drake
sweep paper --runs N --workers W --designs tan --duration S`` for each W:
W = 1 in this process, one run after another (what ``--workers 1`` does),
W > 1 on a :class:`~blf_drake.sweep.cluster.ProcessPool` of W processes
started for it. A sweep's wall time is the whole :func:`run_sweep` call,
the pool's start-up and every worker's preparation of the scenario
included, as a user waits for it; the worker counts take turns over
``rounds`` rounds and each row keeps its fastest (a shared machine only
ever slows a round down; every round's time is in the row). The records
of every W and round must be the same (they depend on the scenario, seed
and run only): a row whose records differ from the first's says so
(``same_records``).
"""

from __future__ import annotations

import time

from blf_drake.scenario import load_scenario
from blf_drake.sweep.cluster import ProcessPool
from blf_drake.sweep.monte_carlo import run_sweep
from blf_drake.sweep.records import without_timing

#: The sweep timed: the paper scenario's tan design, seeded draws.
SWEEP_SCENARIO = "paper"
SWEEP_DESIGNS = ("tan",)
SWEEP_SEED = 0
WORKERS = (1, 2)


def bench_sweep_scaling(
    runs: int,
    duration: float,
    workers: tuple[int, ...] = WORKERS,
    rounds: int = 2,
) -> list[dict]:
    """One row per worker count: ``{workers, runs, runs_per_second, ...}``;
    ``speedup`` is runs per second over the first row's."""
    scenario = load_scenario(SWEEP_SCENARIO)
    walls: dict[int, list[float]] = {count: [] for count in workers}
    outcomes: dict[int, list] = {count: [] for count in workers}
    for _ in range(rounds):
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
            walls[count].append(time.perf_counter() - start)
            outcomes[count].append(records)
    reference = without_timing(outcomes[workers[0]][0])
    rows: list[dict] = []
    for count in workers:
        wall = min(walls[count])
        rate = runs / wall
        every = outcomes[count]
        rows.append(
            {
                "workers": count,
                "runs": runs,
                "runs_per_second": rate,
                "scenario": SWEEP_SCENARIO,
                "designs": list(SWEEP_DESIGNS),
                "duration_s": duration,
                "simulations": len(every[-1]),
                "failed": sum("error" in r for records in every for r in records),
                "wall_s": wall,
                "wall_s_rounds": walls[count],
                "speedup": rate / rows[0]["runs_per_second"] if rows else 1.0,
                "same_records": all(without_timing(r) == reference for r in every),
            }
        )
    return rows
