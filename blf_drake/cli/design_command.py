"""``python -m blf_drake design SCENARIO [--write OUT.yaml] [--json OUT]
[--plots DIR]``: gains from the theorem's conditions
(:func:`blf_drake.design.gains.design_gains`), the report printed, the
designed scenario, its JSON and figures written.
"""

from __future__ import annotations

import argparse

from blf_drake.cli.output_paths import check_outputs
from blf_drake.design import report as design_report
from blf_drake.design import scenario_file
from blf_drake.design.gains import design_gains
from blf_drake.scenario import load_scenario


def design_command(args: argparse.Namespace) -> int:
    """Runs ``design``: prints the report, writes what was asked; returns 0.

    Raises ScenarioError for bad input (output paths are checked before
    anything is computed).
    """
    check_outputs(args)
    result = design_gains(
        load_scenario(args.scenario),
        margin=args.margin,
        hold=args.hold,
        effort_limits=not args.ignore_effort_limits,
    )
    print(design_report.format_report(result))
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
