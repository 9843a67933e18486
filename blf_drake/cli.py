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

from blf_drake.scenario import (
    ScenarioError,
    load_scenario,
    prepare,
    report_design,
    run_design,
)

EXIT_BAD_INPUT = 2


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, status 2, like every bad input
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


def _arguments(argv) -> argparse.Namespace:
    parser = _Parser(
        prog="python -m blf_drake", description="Run the scenarios of blf_drake."
    )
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


def _vector(values, digits: int = 3) -> str:
    return " ".join(f"{x:.{digits}f}" for x in values)


def _scalar(value) -> str:
    return "-" if value is None else f"{value:.4g}"


def format_table(reports: dict[str, dict]) -> str:
    """The comparison table: one row per design, one column per metric."""
    columns = [
        ("design", lambda name, r: name),
        ("max |e_i|/Δ_i", lambda name, r: _vector(r["max_abs_e_over_delta"])),
        ("violated", lambda name, r: "yes" if r["violated"] else "no"),
        ("peak |τ_i| [N·m]", lambda name, r: _vector(r["max_abs_tau"], 2)),
        ("V(0)", lambda name, r: _scalar(r["V_initial"])),
        ("V(T)", lambda name, r: _scalar(r["V_final"])),
        ("max V̇", lambda name, r: _scalar(r["max_Vdot"])),
        (
            "certified |e_i| ≤ [rad]",
            lambda name, r: (
                "none"
                if r["certified_e_bound"] is None
                else _vector(r["certified_e_bound"], 4)
            ),
        ),
        (
            "χ bound",
            lambda name, r: (
                "-"
                if "chi_bound_holds" not in r
                else ("holds" if r["chi_bound_holds"] else "FAILS")
                + f" ({r['worst_chi_ratio']:.2f})"
            ),
        ),
        ("status", lambda name, r: r["status"]),
    ]
    cells = [[title for title, _ in columns]] + [
        [cell(name, rep) for _, cell in columns] for name, rep in reports.items()
    ]
    widths = [max(len(row[i]) for row in cells) for i in range(len(columns))]
    lines = [
        "  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)) for row in cells
    ]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(line.rstrip() for line in lines)


def run(args: argparse.Namespace) -> int:
    scenario = load_scenario(args.scenario)
    if args.duration is not None:
        if not args.duration > 0:
            raise ScenarioError(f"--duration = {args.duration}: must be > 0")
        scenario.duration = args.duration
    prepared = prepare(scenario)
    print(
        f"scenario {scenario.name}: arm {scenario.arm}, regressor "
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
    reports, results = {}, {}
    for name in prepared.designs:
        result = run_design(prepared, name)
        results[name] = result
        reports[name] = report_design(prepared, result)
        print(
            f"  {name}: {result.status} in {result.wall_time_s:.1f} s", file=sys.stderr
        )
    print(format_table(reports))
    for name, rep in reports.items():
        if rep["message"]:
            print(f"{name}: {rep['message']}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(
            json.dumps({"scenario": scenario.name, "designs": reports}, indent=2)
        )
    if args.plots:
        from blf_drake import plots

        for path in plots.write_scenario_figures(prepared, results, args.plots):
            print(f"wrote {path}")
    return 0


def main(argv=None) -> int:
    args = _arguments(argv)
    try:
        return run(args)
    except ScenarioError as error:
        print(f"python -m blf_drake: error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
