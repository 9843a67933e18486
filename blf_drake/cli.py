"""Command line: ``python -m blf_drake run SCENARIO [--json OUT] [--plots DIR]``.

Runs every design of a scenario, prints the comparison table and writes the
JSON report (keys in :data:`blf_drake.analysis.REPORT_KEYS`, a contract) and
figures. Bad input prints one line to stderr and exits with status 2.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from blf_drake.analysis import design_report
from blf_drake.scenario import ScenarioError, load_scenario, prepare, run_design

EXIT_BAD_INPUT = 2


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, status 2, like every bad input
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


def _arguments(argv) -> argparse.Namespace:
    parser = _Parser(prog="python -m blf_drake", description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(
        dest="command", required=True, parser_class=_Parser
    )
    run = commands.add_parser("run", help="simulate every design of a scenario")
    run.add_argument("scenario", help="a shipped scenario name (e.g. paper) or a path")
    run.add_argument("--json", type=Path, help="write the report as JSON here")
    run.add_argument("--plots", type=Path, help="write figures (PNG) in this folder")
    run.add_argument(
        "--duration", type=float, help="simulate this long instead (seconds)"
    )
    return parser.parse_args(argv)


def format_table(reports: dict[str, dict], n: int) -> str:
    """The comparison table: one row per design."""
    header = (
        f"{'design':<7} {'max|e_i|/Δ_i':>{9 * n}}  {'violated':>8}  "
        f"{'peak|τ_i| [N·m]':>{9 * n}}  {'V(0)':>9} {'V(T)':>9} {'max V̇':>10}  "
        f"{'certified |e_i| ≤':>{9 * n}}  {'status'}"
    )
    lines = [header, "-" * len(header)]
    for name, rep in reports.items():

        def row(values):
            return " ".join(f"{x:8.4f}" for x in values)

        bound = row(rep["certified_e_bound"]) if rep["certified_e_bound"] else "none"
        lines.append(
            f"{name:<7} {row(rep['max_abs_e_over_delta']):>{9 * n}}  "
            f"{'yes' if rep['violated'] else 'no':>8}  "
            f"{row(rep['max_abs_tau']):>{9 * n}}  {rep['V_initial']:9.4f} "
            f"{_number(rep['V_final']):>9} {_number(rep['max_Vdot'], 10):>10}  "
            f"{bound:>{9 * n}}  {rep['status']}"
        )
    return "\n".join(lines)


def _number(value, width=9) -> str:
    return "-" if value is None else f"{value:{width}.4g}"


def run(args: argparse.Namespace) -> int:
    scenario = load_scenario(args.scenario)
    if args.duration is not None:
        if not args.duration > 0:
            raise ScenarioError(f"--duration = {args.duration}: must be > 0")
        scenario.duration = args.duration
    prepared = prepare(scenario)
    reports, results = {}, {}
    for name, design in prepared.designs.items():
        result = run_design(prepared, name)
        results[name] = result
        reports[name] = design_report(result, design, prepared.gains)
        print(f"{name}: {result.status} in {result.wall_time_s:.1f} s", file=sys.stderr)
    n = len(prepared.q0)
    print(f"scenario {scenario.name}: {scenario.duration:g} s, arm {scenario.arm}")
    print(format_table(reports, n))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(
            json.dumps({"scenario": scenario.name, "designs": reports}, indent=2)
        )
    if args.plots:
        from blf_drake import plots

        plots.write_scenario_figures(prepared, results, args.plots)
    return 0


def main(argv=None) -> int:
    args = _arguments(argv)
    try:
        return run(args)
    except ScenarioError as error:
        print(f"python -m blf_drake: error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
