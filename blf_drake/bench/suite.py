"""Benchmarks: ``python -m blf_drake.bench [--json OUT.json] [--quick] [--scaling]``.

Everything runs in one process and is reported side by side, as ratios:
absolute times on a shared machine mean little, ratios measured in the same
rounds do. Every comparison runs in interleaved rounds
(:mod:`blf_drake.bench.rounds`): one untimed warm-up run of each
contestant, then at least :data:`~blf_drake.bench.rounds.MIN_ROUNDS`
rounds (more for short cases, up to about
:data:`~blf_drake.bench.rounds.ROUND_BUDGET_S` s of them), the garbage
collector treated alike for all; each ratio is computed within its round
and the reported ratio is the median of the rounds' ratios, with its
spread ([min, max], the interquartile range, every round's ratio: keys
``ratio_spread``, ``ratio_iqr``, ``ratio_rounds`` for a row's headline
ratio). Within a round of the closed loops, the analysis and the
regressor, the contestants take turns every few milliseconds
(:mod:`blf_drake.bench.slices`: each run cut in slices, slice k of every
contestant before slice k + 1 of any): this machine's speed moves from
second to second by itself, and contestants run a second apart did not
see the same machine. ``--quick`` makes two rounds of a short horizon
(for the test suite).

Wall and CPU time. Every case's wall time (``time.perf_counter``) and CPU
time (``time.process_time``) of the same span are kept per round, and
each headline ratio has its CPU-time twin (``cpu_ratio_to_...``). The
headlines and the targets use wall time: it is what a user waits for and
what the targets were set in, it counts all the run costs (a page fault's
wait included), and interleaved rounds with a median already keep a
disturbed round from deciding a ratio; alone on the machine (what a
measurement to quote needs) the two agree. A shared machine steals wall
time, not CPU time: ``cpu_share`` (CPU / wall, about 1 alone on a core)
says how much was stolen; below 0.9 the machine was busy, the wall ratios
are the noisier ones (the report says so) and the CPU ratios are the ones
to read.

The arms and their gains are the shipped scenarios' (:data:`BENCH_SCENARIOS`),
read with :func:`~blf_drake.scenario.load_scenario`: the bench times the
loops the scenarios run.

- ``closed_loop`` (:mod:`blf_drake.bench.loops`): 10 s of each arm, under
  error-controlled RK3 (accuracy 1e-6) and fixed-step RK2 at 1 kHz, driven
  by (a) this project's controller, (b) Drake's C++
  ``InverseDynamicsController`` on an exact model, (c) the plant alone and
  (d) the Python floor, a Python controller with the same ports that only
  reads its inputs and writes a constant τ. The headlines are
  ``ratio_to_drake_idc`` = wall time (a) / (b), ``ratio_to_python_floor``
  = (a) / (d) and ``steps_ratio_to_drake_idc`` = integrator steps (a) / (b);
  ``valid`` is false when run (a) ended past the barrier (|e|/Δ ≥ 1) or not
  finite: its wall time is then that of a diverged run, not a timing.
- ``regressor``, ``yd_table``, ``scaling`` (``--scaling``)
  (:mod:`blf_drake.bench.costs`): µs per regressor sample (``online``: the
  path ``JointTorqueRegressor.calc`` takes) and per table lookup against one
  inverse dynamics; the table's build time; the cost of one controller
  evaluation on random arms of 2 to 14 joints.
- ``analysis`` (:mod:`blf_drake.bench.analysis`): per arm, a run with every
  analysis output against the same simulation logging only the state and
  θ̂ (``ratio_to_state_only``).
- ``sweep_overhead`` (:mod:`blf_drake.bench.sweep_overhead`): one sweep
  run of the paper scenario's tan design (:data:`SWEEP_SECONDS` s), its
  wall time split into prepare, building the loop, simulate, analysis,
  premises, record writing and transfer, over several runs; the target:
  all but the simulation ≤ ``OVERHEAD_TARGET`` of the run.
- ``targets``, from the medians, each with its spread and whether it held
  in every round: the closed loops (a)/(b) ≤ :data:`RATIO_TARGET` on every arm
  and integrator; on the 7-dof arms steps ≤ :data:`STEPS_RATIO_TARGET` x
  Drake's under RK3 and inside the barrier under RK2 at 1 kHz; the online
  regressor ≤ :data:`ONLINE_REGRESSOR_TARGET` inverse dynamics, the
  analysis ≤ :data:`ANALYSIS_TARGET` x the state-only run, a sweep run's
  overhead and (``--scaling``) the sweep's speedup.
- ``hardware`` (``--hardware``, :mod:`blf_drake.bench.hardware_timing`):
  the status-driven loop against ``sim-robot --realtime`` in another
  process over udpm://, 10 s of each 7-dof arm: latency p50/p99/max and
  missed deadlines, with targets p99 ≤ 0.3 ms and missed ≤ 0.1 % (absent
  without ``--hardware``; not in :data:`CONTRACT`).
- ``sweep_scaling`` (``--scaling``, :mod:`blf_drake.bench.sweep_scaling`): Monte
  Carlo runs per second of ``sweep paper`` (tan, :data:`SWEEP_RUNS` runs of
  :data:`SWEEP_SECONDS` s) with 1 and 2 worker processes, start-up
  included, in :data:`SWEEP_ROUNDS` interleaved rounds; the target: 2
  workers ≥ :data:`SWEEP_SPEEDUP_TARGET` x the runs per second of 1, the
  median of the rounds' speedups (empty without ``--scaling``).

The JSON keys listed in :data:`CONTRACT` are a contract; extra keys may be
added.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from blf_drake.atomic_files import WriteError, write_file
from blf_drake.bench.analysis import bench_analysis
from blf_drake.bench.costs import (
    bench_regressor,
    bench_scaling,
    bench_yd_table,
    random_revolute_arm,
)
from blf_drake.bench.hardware_timing import (
    HARDWARE_SECONDS,
    bench_hardware,
    hardware_targets,
)
from blf_drake.bench.loops import (
    DESIGN,
    INTEGRATORS,
    PythonFloorController,
    bench_closed_loop,
    make_drake_idc_loop,
    make_plant_only,
    make_python_floor_loop,
    simulate_once,
    timing_validity,
)
from blf_drake.bench.report import format_report
from blf_drake.bench.rounds import rounds_for
from blf_drake.bench.sweep_overhead import (
    OVERHEAD_TARGET,
    bench_sweep_overhead,
    project,
)
from blf_drake.bench.sweep_scaling import bench_sweep_scaling
from blf_drake.bench.targets import (
    ANALYSIS_TARGET,
    ONLINE_REGRESSOR_TARGET,
    RATIO_TARGET,
    STEPS_RATIO_TARGET,
    SWEEP_SPEEDUP_TARGET,
    TARGET_ARMS,
    check_targets,
)
from blf_drake.model.limits import check_trajectory_limits
from blf_drake.scenario import PreparedScenario, load_scenario, prepare

__all__ = [
    "ANALYSIS_TARGET",
    "BENCH_SCENARIOS",
    "CONTRACT",
    "DESIGN",
    "INTEGRATORS",
    "ONLINE_REGRESSOR_TARGET",
    "OVERHEAD_TARGET",
    "RATIO_TARGET",
    "STEPS_RATIO_TARGET",
    "SWEEP_SPEEDUP_TARGET",
    "TARGET_ARMS",
    "PythonFloorController",
    "bench_scenarios",
    "check_targets",
    "format_report",
    "main",
    "make_drake_idc_loop",
    "make_plant_only",
    "make_python_floor_loop",
    "random_revolute_arm",
    "run",
    "simulate_once",
    "timing_validity",
]

#: Keys every JSON report has (per section, per row).
CONTRACT = {
    "closed_loop": (
        "arm",
        "integrator",
        "wall_s_this",
        "wall_s_drake_idc",
        "wall_s_plant_only",
        "ratio_to_drake_idc",
        "steps_this",
        "steps_drake_idc",
        "steps_ratio_to_drake_idc",
        "realtime_factor",
        "final_error_over_delta",
        "valid",
        "ratio_to_python_floor",
    ),
    "regressor": ("arm", "variant", "us_per_sample", "ratio_to_inverse_dynamics"),
    "yd_table": ("arm", "seconds"),
    "targets": ("target", "arm", "integrator", "value", "limit", "reached"),
    "analysis": ("arm", "ratio_to_state_only"),
    "sweep_scaling": ("workers", "runs", "runs_per_second"),
    "sweep_overhead": (
        "scenario",
        "design",
        "runs",
        "wall_s_run",
        "wall_s_simulate",
        "overhead_fraction",
    ),
}
#: Sections that may be empty (the rest always have rows): sweep_scaling
#: without ``--scaling``.
OPTIONAL_SECTIONS = ("sweep_scaling",)

#: Bench arm (the rows' ``arm``) → shipped scenario whose gains it runs.
BENCH_SCENARIOS = {
    "two_link_direct_drive": "paper",
    "iiwa14": "iiwa14",
    "panda": "panda",
}
CLOSED_LOOP_SECONDS = 10.0
#: The sweep of ``sweep_scaling``: runs, and seconds simulated per run.
SWEEP_RUNS = 20
SWEEP_SECONDS = 5.0
#: Rounds of the sweep comparison (each round is two whole sweeps, about
#: a minute: its speedup scatters by 1.45-1.92 over the rounds here).
SWEEP_ROUNDS = 7
#: Runs of the sweep-overhead row (after one warm-up run).
OVERHEAD_RUNS = 20
#: ``--quick``: rounds of every comparison, seconds simulated.
QUICK_ROUNDS, QUICK_SECONDS = 2, 0.2


def bench_scenarios(
    duration: float = CLOSED_LOOP_SECONDS,
) -> dict[str, PreparedScenario]:
    """The bench's arms, each with its shipped scenario prepared.

    The scenarios are checked over their own duration; the bench runs
    ``duration``, so their trajectories are checked again over it.
    """
    scenarios = {}
    for arm, name in BENCH_SCENARIOS.items():
        prepared = prepare(load_scenario(name))
        if prepared.scenario.arm != arm:
            raise ValueError(f"scenario '{name}' runs arm '{prepared.scenario.arm}'")
        check_trajectory_limits(prepared.plant, prepared.trajectory, duration)
        scenarios[arm] = prepared
    return scenarios


def run(quick: bool = False, scaling: bool = False, hardware: bool = False) -> dict:
    """Runs the bench; returns the report (the JSON content). ``hardware``:
    the ``hardware`` section too (:mod:`blf_drake.bench.hardware_timing`)."""
    # Rounds: a count (--quick), or as many as fill the budget (at least 5).
    rounds = QUICK_ROUNDS if quick else rounds_for
    duration = QUICK_SECONDS if quick else CLOSED_LOOP_SECONDS
    sweep_seconds = QUICK_SECONDS if quick else SWEEP_SECONDS
    scenarios = bench_scenarios(duration)
    yd_rows, tables = bench_yd_table(scenarios, 1 if quick else 3)
    closed_loop = bench_closed_loop(scenarios, tables, duration, rounds)
    regressor = bench_regressor(scenarios, tables, 50 if quick else 1000, rounds)
    analysis_rows = bench_analysis(scenarios, duration, rounds)
    overhead = [bench_sweep_overhead(2 if quick else OVERHEAD_RUNS, sweep_seconds)]
    sweep_rows = []
    if scaling:
        sweep_rows = bench_sweep_scaling(
            4 if quick else SWEEP_RUNS,
            sweep_seconds,
            rounds=QUICK_ROUNDS if quick else SWEEP_ROUNDS,
        )
        for row in overhead:  # at the speedup measured, not an ideal 2
            row["projected_s_1000_runs_2_workers_measured"] = project(
                row, 1000, sweep_rows[-1]["speedup"]
            )
    report = {
        "quick": quick,
        "closed_loop": closed_loop,
        "targets": check_targets(
            closed_loop, regressor, analysis_rows, sweep_rows, overhead
        ),
        "regressor": regressor,
        "yd_table": yd_rows,
        "analysis": analysis_rows,
        "sweep_scaling": sweep_rows,
        "sweep_overhead": overhead,
    }
    if scaling:
        report["scaling"] = bench_scaling(50 if quick else 1000, 1 if quick else 3)
    if hardware:
        report["hardware"] = bench_hardware(1.0 if quick else HARDWARE_SECONDS)
        report["targets"] += hardware_targets(report["hardware"])
    return report


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m blf_drake.bench", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--json", type=Path, help="write the report as JSON here")
    parser.add_argument(
        "--quick", action="store_true", help="two rounds, short horizon"
    )
    parser.add_argument(
        "--scaling",
        action="store_true",
        help="also random arms of 2 to 14 joints, and sweeps on 1 and 2 workers",
    )
    parser.add_argument(
        "--hardware",
        action="store_true",
        help="also the hardware loop against sim-robot --realtime over udpm://",
    )
    args = parser.parse_args(argv)
    if args.json is not None:  # refused before the minutes of measuring
        problem = _unwritable(args.json)
        if problem:
            parser.exit(2, f"{parser.prog}: error: --json {args.json}: {problem}\n")
    report = run(quick=args.quick, scaling=args.scaling, hardware=args.hardware)
    print(format_report(report))
    if args.json is not None:
        try:  # whole or not at all: an earlier report stays if this fails
            write_file(args.json, json.dumps(report, indent=2) + "\n")
        except WriteError as error:
            print(
                f"{parser.prog}: error: --json {args.json}: not written "
                f"({error.strerror}); the report is above",
                file=sys.stderr,
            )
            return 3
    return 0


def _unwritable(path: Path) -> str:
    """Why the report could not be written at ``path`` ("" if it could)."""
    if path.is_dir():
        return "is a folder, not a file"
    folder = next((p for p in path.absolute().parents if p.exists()), None)
    if folder is None or not folder.is_dir():
        return f"{folder} is not a folder"
    if not os.access(folder if not path.exists() else path, os.W_OK):
        return "not writable"
    return ""
