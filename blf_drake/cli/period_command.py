"""``python -m blf_drake max-period SCENARIO [--designs ...] [--json OUT]``:
per design, the largest controller sample period at which the error bound
still holds (:func:`blf_drake.sweep.period_search.largest_sample_period`).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from concurrent.futures import ProcessPoolExecutor

from blf_drake.atomic_files import write_file
from blf_drake.cli.run_command import exit_status, load_scenario_args
from blf_drake.outputs.tables import format_period_table
from blf_drake.scenario import ScenarioError, prepare
from blf_drake.sweep.period_search import check_search


def _period_label(period: float) -> str:
    return (
        "T = 0 (continuous time, no sampling)"
        if period == 0
        else f"T = {period * 1e3:.4g} ms"
    )


def _search_period(scenario, design: str, args: argparse.Namespace):
    """One design's search; takes the Scenario (picklable, unlike a plant)."""
    from blf_drake.sweep.period_search import largest_sample_period

    prepared = prepare(scenario)

    def progress(name, period, status):
        print(f"  {name}: {_period_label(period)} -> {status}", file=sys.stderr)

    return largest_sample_period(
        prepared,
        design,
        start=args.start,
        limit=args.limit,
        rel_tol=args.rel_tol,
        criterion=args.criterion,
        progress=progress,
    )


def max_period(args: argparse.Namespace) -> int:
    scenario, prepared = load_scenario_args(args)
    designs = args.designs or [
        name
        for name in prepared.design_names
        if args.criterion == "bound" or name in prepared.designs or name == "slotine_li"
    ]
    for name in designs:
        if name not in prepared.design_names:
            raise ScenarioError(
                f"--designs: '{name}' is not a design of scenario {scenario.name} "
                f"({', '.join(prepared.design_names)})"
            )
    check_search(
        args.start,
        args.limit,
        args.rel_tol,
        scenario.duration,
        ("--start", "--limit", "--rel-tol", "--duration"),
    )
    if args.workers < 1:
        raise ScenarioError(f"--workers = {args.workers}: must be >= 1")
    print(
        f"scenario {scenario.name}: {scenario.duration:g} s; largest sample period "
        f"at which |e_i| < Δ_i holds"
        + (
            " and V decreases as the theorem says"
            if args.criterion == "lyapunov"
            else ""
        )
        + ". T = 0 is the continuous-time law (no sampling), run first; then a "
        f"scan from {args.start * 1e3:g} ms, doubling up to {args.limit * 1e3:g} ms, "
        f"and bisection to {args.rel_tol:.0%}"
    )
    if args.workers > 1:
        with ProcessPoolExecutor(args.workers) as pool:
            futures = [
                pool.submit(_search_period, scenario, name, args) for name in designs
            ]
            searches = [f.result() for f in futures]
    else:
        searches = [_search_period(scenario, name, args) for name in designs]
    print(format_period_table(searches))
    if args.json:
        write_file(
            args.json,
            json.dumps(
                {
                    "scenario": scenario.name,
                    "duration": scenario.duration,
                    "designs": {s.design: dataclasses.asdict(s) for s in searches},
                },
                indent=2,
            ),
        )
    # The statuses without sampling: what the continuous-time law did.
    return exit_status(prepared, ((s.design, s.trials[0][1]) for s in searches))
