"""``python -m blf_drake design SCENARIO [--write OUT.yaml] [--json OUT]
[--plots DIR]``: gains from the theorem's conditions
(:func:`blf_drake.design.gains.design_gains`), the report printed, the
designed scenario, its JSON and figures written.
"""

from __future__ import annotations

import argparse
import sys

from blf_drake.cli.arguments import EXIT_FAILED, PROG
from blf_drake.cli.output_paths import check_outputs
from blf_drake.design import report as design_report
from blf_drake.design import scenario_file
from blf_drake.design.gains import design_gains
from blf_drake.scenario import load_scenario


def design_command(args: argparse.Namespace) -> int:
    """Runs ``design``: prints the report, writes what was asked; returns 0,
    or 1 without writing ``--write`` where a designed gain fails one of the
    designer's own conditions (unless ``--write-failing``).

    Raises ScenarioError for bad input (output paths are checked before
    anything is computed).
    """
    check_outputs(args)
    scenario = load_scenario(args.scenario)
    print(
        f"scenario {scenario.name}: choosing the gains of log and tan from the "
        "theorem's conditions",
        flush=True,
    )
    result = design_gains(
        scenario,
        margin=args.margin,
        hold=args.hold,
        effort_limits=not args.ignore_effort_limits,
    )
    print(design_report.format_report(result))
    failed = {
        name: a.failed_conditions
        for name, a in result.designs.items()
        if a.failed_conditions
    }
    if args.write and failed and not args.write_failing:
        for name, conditions in failed.items():
            print(
                f"design {name}: fails the designer's own "
                f"{', '.join(conditions)} (the table above)",
                file=sys.stderr,
            )
        print(
            f"{PROG}: --write {args.write}: not written: a designed gain fails "
            "its own conditions (--write-failing writes it anyway)",
            file=sys.stderr,
        )
        return EXIT_FAILED
    if args.write:
        scenario_file.write_scenario(result, args.write)
        print(f"wrote {args.write}")
    if args.json:
        design_report.write_json(result, args.json)
        print(f"wrote {args.json}")
    if args.plots:
        from blf_drake.outputs.design_plots import write_design_figures  # matplotlib

        for path in write_design_figures(result, args.plots):
            print(f"wrote {path}")
    return 0
