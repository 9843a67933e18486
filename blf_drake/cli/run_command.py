"""``python -m blf_drake run SCENARIO [--json OUT] [--plots DIR] [--html OUT]``:
every design of a scenario run, the comparison table printed, the JSON report
(keys in :data:`blf_drake.analysis.metrics.REPORT_KEYS`, a contract), figures
and a Meshcat recording written; and the exit status every command shares
(:func:`exit_status`).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Iterable

from blf_drake.cli.arguments import EXIT_FAILED, EXIT_OK
from blf_drake.outputs.tables import certificate_notes, format_table
from blf_drake.scenario import (
    PreparedScenario,
    Scenario,
    ScenarioError,
    load_scenario,
    prepare,
    report_design,
    run_design,
)


def barrier_designs(prepared: PreparedScenario) -> list[str]:
    """The designs whose gain keeps |e_i| < Δ_i (log, tan): the exit status's."""
    return [name for name, d in prepared.designs.items() if d.constrains_error]


def exit_status(prepared: PreparedScenario, statuses: Iterable[tuple[str, str]]) -> int:
    """:data:`EXIT_FAILED` if a barrier design ended other than ``ok`` or any
    (design, status) is ``failed``; else :data:`EXIT_OK`."""
    barriers = set(barrier_designs(prepared))
    for design, status in statuses:
        if status == "failed" or (design in barriers and status != "ok"):
            return EXIT_FAILED
    return EXIT_OK


def run(args: argparse.Namespace) -> int:
    scenario, prepared = load_scenario_args(args)
    record = None
    if args.html is not None:
        record = args.html_design or (
            "tan" if "tan" in prepared.design_names else prepared.design_names[0]
        )
        if record not in prepared.design_names:
            raise ScenarioError(
                f"--html-design = '{record}': not a design of the scenario "
                f"({', '.join(prepared.design_names)})"
            )
    print(
        f"scenario {scenario.name}: arm {scenario.arm_source().describe()}, regressor "
        f"{scenario.regressor} ({len(prepared.gains.Gamma)} parameters), "
        f"{scenario.duration:g} s"
    )
    if prepared.rho_estimate is not None:
        rho = prepared.rho_estimate
        print(
            f"rho: auto -> rho1 = {rho.rho1:.4g}, rho2 = {rho.rho2:.4g} (margin "
            f"{rho.margin:g}, |r| <= {rho.r_max:g}, worst sampled ratio "
            f"{rho.worst_ratio:.3g})"
        )
    reports, results, recording = {}, {}, None
    for name in prepared.design_names:
        if name == record:
            from blf_drake.outputs.animation import (
                record_run,  # Meshcat only when asked
            )

            # The table's run of this design is the one recorded.
            recording = record_run(prepared, name)
            result = recording.result
        else:
            result = run_design(prepared, name)
        results[name] = result
        reports[name] = report_design(prepared, result)
        print(
            f"  {name}: {result.status} in {result.wall_time_s:.1f} s"
            + (" (recorded)" if name == record else ""),
            file=sys.stderr,
        )
    print(format_table(reports, prepared))
    for line in certificate_notes(reports, prepared):
        print(line)
    for name, rep in reports.items():
        if rep["message"]:
            print(f"{name}: {rep['message']}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(
            json.dumps({"scenario": scenario.name, "designs": reports}, indent=2)
        )
    if args.plots:
        from blf_drake.outputs import (
            plots,  # matplotlib only when figures are asked for
        )

        for path in plots.write_scenario_figures(prepared, results, args.plots):
            print(f"wrote {path}")
    if recording is not None:
        print(f"wrote {recording.save(args.html)} ({record})")
    return exit_status(prepared, ((n, r.status) for n, r in results.items()))


def load_scenario_args(args: argparse.Namespace) -> tuple[Scenario, PreparedScenario]:
    """The command's scenario, its ``--duration`` applied, and its preparation."""
    scenario = load_scenario(args.scenario)
    if args.duration is not None:
        if not args.duration > 0:
            raise ScenarioError(f"--duration = {args.duration}: must be > 0")
        scenario.duration = args.duration
    return scenario, prepare(scenario)
