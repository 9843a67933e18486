"""Benchmarks: ``python -m blf_drake.bench [--json OUT.json] [--quick] [--scaling]``.

Everything runs in one process and is reported side by side, as ratios:
absolute times on a shared machine mean little, ratios measured in the same
rounds do. Each case is repeated (median); ``--quick`` makes one repetition
of a short horizon (for the test suite).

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
- ``targets``: the closed loops (a)/(b) ≤ :data:`RATIO_TARGET` on every arm
  and integrator; on the 7-dof arms steps ≤ :data:`STEPS_RATIO_TARGET` x
  Drake's under RK3 and inside the barrier under RK2 at 1 kHz; the online
  regressor ≤ :data:`ONLINE_REGRESSOR_TARGET` inverse dynamics and the
  analysis ≤ :data:`ANALYSIS_TARGET` x the state-only run.
- ``hardware`` (``--hardware``, :mod:`blf_drake.bench.hardware_timing`):
  the status-driven loop against ``sim-robot --realtime`` in another
  process over udpm://, 10 s of each 7-dof arm: latency p50/p99/max and
  missed deadlines, with targets p99 ≤ 0.3 ms and missed ≤ 0.1 % (absent
  without ``--hardware``; not in :data:`CONTRACT`).
- ``sweep_scaling`` (``--scaling``, :mod:`blf_drake.bench.sweep_scaling`): Monte
  Carlo runs per second of ``sweep paper`` (tan, :data:`SWEEP_RUNS` runs of
  :data:`SWEEP_SECONDS` s) with 1 and 2 worker processes, start-up
  included, the faster of two rounds each; the target: 2 workers ≥
  :data:`SWEEP_SPEEDUP_TARGET` x the runs per second of 1 (empty without
  ``--scaling``).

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
from blf_drake.bench.sweep_scaling import bench_sweep_scaling
from blf_drake.model.limits import check_trajectory_limits
from blf_drake.scenario import PreparedScenario, load_scenario, prepare

__all__ = [
    "BENCH_SCENARIOS",
    "CONTRACT",
    "DESIGN",
    "INTEGRATORS",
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
#: Targets on the 7-dof arms: (a) takes at most this many times the steps
#: of (b) under RK3, and stays inside the barrier under RK2 at 1 kHz.
TARGET_ARMS = ("iiwa14", "panda")
STEPS_RATIO_TARGET = 2.0
#: (a)/(b) on every arm and integrator.
RATIO_TARGET = 1.5
#: The online regressor per sample against one inverse dynamics (7-dof arms).
ONLINE_REGRESSOR_TARGET = 10.0
#: A run with its analysis against the state-only run.
ANALYSIS_TARGET = 1.25
#: ``sweep --workers 2`` against ``--workers 1``, runs per second.
SWEEP_SPEEDUP_TARGET = 1.7
#: The sweep of ``sweep_scaling``: runs, and seconds simulated per run.
SWEEP_RUNS = 20
SWEEP_SECONDS = 5.0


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


def check_targets(
    closed_loop: list[dict],
    regressor: list[dict] | None = None,
    analysis_rows: list[dict] | None = None,
    sweep_rows: list[dict] | None = None,
) -> list[dict]:
    """The targets, each with its measured value.

    Every closed loop: (a)/(b) ≤ :data:`RATIO_TARGET` (and a valid run). On
    the 7-dof arms, under RK3: steps a/b ≤ :data:`STEPS_RATIO_TARGET` (and a
    valid run); under RK2 at 1 kHz: "stable", the run ends inside the
    barrier; the ``online`` regressor ≤ :data:`ONLINE_REGRESSOR_TARGET`
    inverse dynamics. Every arm's analysis: ≤ :data:`ANALYSIS_TARGET`.
    A sweep on more workers: ≥ :data:`SWEEP_SPEEDUP_TARGET` x the runs per
    second of one (and the same records, none failed).
    """

    def target(name, row, integrator, value, limit, reached):
        return {
            "target": name,
            "arm": row["arm"],
            "integrator": integrator,
            "value": value,
            "limit": limit,
            "reached": bool(reached),
        }

    targets = []
    for row in closed_loop:
        if row["arm"] not in TARGET_ARMS:
            continue
        rk3 = row["integrator"] == "rk3_error_control_1e-6"
        value = row["steps_ratio_to_drake_idc" if rk3 else "final_error_over_delta"]
        limit = STEPS_RATIO_TARGET if rk3 else 1.0
        targets.append(
            target(
                "steps_ratio_to_drake_idc" if rk3 else "stable",
                row,
                row["integrator"],
                value,
                limit,
                row["valid"] and (value <= limit or not rk3),
            )
        )
    for row in closed_loop:
        value = row["ratio_to_drake_idc"]
        targets.append(
            target(
                "ratio_to_drake_idc",
                row,
                row["integrator"],
                value,
                RATIO_TARGET,
                row["valid"] and value <= RATIO_TARGET,
            )
        )
    for row in regressor or ():
        if row["arm"] in TARGET_ARMS and row["variant"] == "online":
            value = row["ratio_to_inverse_dynamics"]
            limit = ONLINE_REGRESSOR_TARGET
            targets.append(
                target("online_regressor", row, "", value, limit, value <= limit)
            )
    for row in analysis_rows or ():
        value, limit = row["ratio_to_state_only"], ANALYSIS_TARGET
        targets.append(
            target(
                "analysis_ratio_to_state_only", row, "", value, limit, value <= limit
            )
        )
    for row in (sweep_rows or ())[1:]:
        value, limit = row["speedup"], SWEEP_SPEEDUP_TARGET
        reached = value >= limit and row["same_records"] and not row["failed"]
        where = {"arm": f"{row['workers']} workers"}
        targets.append(target("sweep_speedup", where, "", value, limit, reached))
    return targets


def run(quick: bool = False, scaling: bool = False, hardware: bool = False) -> dict:
    """Runs the bench; returns the report (the JSON content). ``hardware``:
    the ``hardware`` section too (:mod:`blf_drake.bench.hardware_timing`)."""
    repetitions = 1 if quick else 3
    duration = 0.2 if quick else CLOSED_LOOP_SECONDS
    scenarios = bench_scenarios(duration)
    yd_rows, tables = bench_yd_table(scenarios, repetitions)
    closed_loop = bench_closed_loop(scenarios, tables, duration, repetitions)
    regressor = bench_regressor(scenarios, tables, 50 if quick else 1000, repetitions)
    analysis_rows = bench_analysis(scenarios, duration, repetitions)
    sweep_rows = []
    if scaling:
        sweep_rows = bench_sweep_scaling(
            4 if quick else SWEEP_RUNS,
            0.2 if quick else SWEEP_SECONDS,
            rounds=1 if quick else 2,
        )
    report = {
        "quick": quick,
        "closed_loop": closed_loop,
        "targets": check_targets(closed_loop, regressor, analysis_rows, sweep_rows),
        "regressor": regressor,
        "yd_table": yd_rows,
        "analysis": analysis_rows,
        "sweep_scaling": sweep_rows,
    }
    if scaling:
        report["scaling"] = bench_scaling(50 if quick else 1000, repetitions)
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
        "--quick", action="store_true", help="one repetition, short horizon"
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
