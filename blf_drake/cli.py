"""Command line: ``python -m blf_drake run SCENARIO [--json OUT] [--plots DIR]``.

Runs every design of a scenario, prints the comparison table and writes the
JSON report (keys in :data:`blf_drake.analysis.REPORT_KEYS`, a contract) and
figures. Bad input prints one line to stderr and exits with status 2.

``python -m blf_drake max-period SCENARIO [--designs ...] [--json OUT]``
finds, per design, the largest controller sample period at which the error
bound still holds (:func:`blf_drake.sweep.largest_sample_period`).

``python -m blf_drake sweep SCENARIO --runs N [--workers W] [--json OUT]``
runs a seeded Monte Carlo sweep (:func:`blf_drake.sweep.run_sweep`): one JSON
line per run in OUT as runs finish (rerun to resume), then a summary per
design.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from concurrent.futures import ProcessPoolExecutor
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
        "--html",
        type=Path,
        help="record one design's run with Meshcat into this self-contained HTML file",
    )
    run.add_argument(
        "--html-design",
        help="the design --html records (default: tan if the scenario has it, "
        "else the first)",
    )
    run.add_argument(
        "--duration", type=float, help="simulate this long instead (seconds)"
    )
    period = commands.add_parser(
        "max-period",
        help="largest controller sample period at which each design keeps the bound",
    )
    period.add_argument("scenario", help="a shipped scenario name or a path")
    period.add_argument(
        "--designs", nargs="+", help="only these designs (default: all)"
    )
    period.add_argument("--duration", type=float, help="simulate this long instead")
    period.add_argument(
        "--start", type=float, default=1e-3, help="first period tried [s]"
    )
    period.add_argument(
        "--limit", type=float, default=0.256, help="largest period tried [s]"
    )
    period.add_argument(
        "--rel-tol", type=float, default=0.05, help="relative width of the bracket"
    )
    period.add_argument(
        "--workers", type=int, default=1, help="designs searched in parallel"
    )
    period.add_argument(
        "--criterion",
        choices=("bound", "lyapunov"),
        default="bound",
        help="what must hold: the error bound, or also the Lyapunov decrease",
    )
    period.add_argument("--json", type=Path, help="write the results as JSON here")
    sweep = commands.add_parser("sweep", help="seeded Monte Carlo runs of a scenario")
    sweep.add_argument("scenario", help="a shipped scenario name or a path")
    sweep.add_argument("--runs", type=int, required=True, help="number of runs")
    sweep.add_argument(
        "--workers", type=int, default=1, help="processes (1: run here, in order)"
    )
    sweep.add_argument(
        "--json", type=Path, help="JSON lines, one per run, appended as runs finish"
    )
    sweep.add_argument("--seed", type=int, default=0, help="seed of the draws")
    sweep.add_argument("--duration", type=float, help="simulate this long instead")
    sweep.add_argument("--designs", nargs="+", help="only these designs (default: all)")
    return parser.parse_args(argv)


def _vector(values, digits: int = 3) -> str:
    return " ".join(f"{x:.{digits}f}" for x in values)


def _scalar(value) -> str:
    return "-" if value is None else f"{value:.4g}"


def _effort_cell(report: dict) -> str:
    """The worst peak |τ_i| / effort limit_i, flagged past 1 ('-': no limits)."""
    ratios = [
        (x, i) for i, x in enumerate(report.get("peak_tau_over_effort_limit") or [])
        if x is not None
    ]
    if not ratios:
        return "-"
    worst, joint = max(ratios)
    flag = f" EXCEEDS (joint {joint + 1})" if worst > 1.0 else ""
    return f"{worst:.2f}{flag}"


def format_table(reports: dict[str, dict]) -> str:
    """The comparison table: one row per design, one column per metric."""
    columns = [
        ("design", lambda name, r: name),
        ("max |e_i|/Δ_i", lambda name, r: _vector(r["max_abs_e_over_delta"])),
        ("violated", lambda name, r: "yes" if r["violated"] else "no"),
        ("RMS e_i [rad]", lambda name, r: _vector(r["rms_e"], 4)),
        ("peak |τ_i| [N·m]", lambda name, r: _vector(r["max_abs_tau"], 2)),
        ("peak τ/limit", lambda name, r: _effort_cell(r)),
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
        ("wall [s]", lambda name, r: f"{r['wall_time_s']:.1f}"),
        ("status", lambda name, r: r["status"]),
    ]
    cells = [[title for title, _ in columns]] + [
        [cell(name, rep) for _, cell in columns] for name, rep in reports.items()
    ]
    return _format_rows(cells)


def run(args: argparse.Namespace) -> int:
    scenario, prepared = _load(args)
    if args.html_design and args.html_design not in prepared.design_names:
        raise ScenarioError(
            f"--html-design = '{args.html_design}': not a design of the scenario "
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
    reports, results = {}, {}
    for name in prepared.design_names:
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
        from blf_drake import plots  # matplotlib only when figures are asked for

        for path in plots.write_scenario_figures(prepared, results, args.plots):
            print(f"wrote {path}")
    if args.html:
        from blf_drake.animation import record_html

        design = args.html_design or (
            "tan" if "tan" in prepared.design_names else prepared.design_names[0]
        )
        print(f"wrote {record_html(prepared, design, args.html)} ({design})")
    return 0


def _load(args: argparse.Namespace):
    scenario = load_scenario(args.scenario)
    if args.duration is not None:
        if not args.duration > 0:
            raise ScenarioError(f"--duration = {args.duration}: must be > 0")
        scenario.duration = args.duration
    return scenario, prepare(scenario)


def _search_period(scenario, design: str, args: argparse.Namespace):
    """One design's search; takes the Scenario (picklable, unlike a plant)."""
    from blf_drake.sweep import largest_sample_period

    prepared = prepare(scenario)

    def progress(name, period, status):
        print(f"  {name}: T = {period * 1e3:.4g} ms -> {status}", file=sys.stderr)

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
    scenario, prepared = _load(args)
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
    if not (0 < args.start <= args.limit) or not args.rel_tol > 0:
        raise ScenarioError(
            f"--start = {args.start}, --limit = {args.limit}, --rel-tol = "
            f"{args.rel_tol}: need 0 < start <= limit and rel-tol > 0"
        )
    print(
        f"scenario {scenario.name}: {scenario.duration:g} s; largest sample period "
        f"at which |e_i| < Δ_i holds"
        + (
            " and V decreases as the theorem says"
            if args.criterion == "lyapunov"
            else ""
        )
        + f" (scan from {args.start * 1e3:g} ms, doubling "
        f"up to {args.limit * 1e3:g} ms, then bisection to {args.rel_tol:.0%})"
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
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(
            json.dumps(
                {
                    "scenario": scenario.name,
                    "duration": scenario.duration,
                    "designs": {s.design: dataclasses.asdict(s) for s in searches},
                },
                indent=2,
            )
        )
    return 0


def format_period_table(searches) -> str:
    """One row per design: continuous time, then the bracket of periods."""

    def ms(value):
        return "-" if value is None else f"{value * 1e3:.4g}"

    rows = [["design", "continuous", "holds at T [ms]", "fails at T [ms]", "runs"]]
    for s in searches:
        rows.append(
            [
                s.design,
                "holds" if s.holds_continuous else "violated",
                ms(s.largest_holding),
                ms(s.smallest_failing)
                if s.holds_continuous
                else "(violated without sampling)",
                str(len(s.trials)),
            ]
        )
    return _format_rows(rows)


def _format_rows(cells: list[list[str]]) -> str:
    widths = [max(len(row[i]) for row in cells) for i in range(len(cells[0]))]
    lines = [
        "  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)) for row in cells
    ]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(line.rstrip() for line in lines)


def sweep(args: argparse.Namespace) -> int:
    from blf_drake.sweep import run_sweep, summarize

    scenario, _ = _load(args)
    if args.workers < 1:
        raise ScenarioError(f"--workers = {args.workers}: must be >= 1")

    designs = args.designs or list(scenario.controller.designs)
    progress = _SweepProgress(args.runs * len(designs))
    options = dict(
        seed=args.seed, designs=args.designs, path=args.json, progress=progress
    )
    if args.workers > 1:
        with ProcessPoolExecutor(args.workers) as pool:
            records = run_sweep(scenario, args.runs, executor=pool, **options)
    else:
        records = run_sweep(scenario, args.runs, **options)
    progress.close()
    print(
        f"scenario {scenario.name}: {args.runs} runs of {scenario.duration:g} s, "
        f"seed {args.seed}"
    )
    print(format_sweep_table(summarize(records, designs)))
    for record in records:
        if "error" in record:
            print(f"run {record['run']} {record['design']}: {record['error']}")
    return 0


class _SweepProgress:
    """A progress bar on a terminal (a line per finished run elsewhere)."""

    WIDTH = 30

    def __init__(self, total: int):
        self._total, self._done, self._failed = total, 0, 0
        self._bar = sys.stderr.isatty()

    def __call__(self, record: dict) -> None:
        self._done += 1
        outcome = record["report"]["status"] if "report" in record else "error"
        self._failed += outcome in ("error", "failed")
        if not self._bar:
            print(
                f"  run {record['run']} {record['design']}: {outcome}", file=sys.stderr
            )
            return
        filled = self.WIDTH * min(self._done, self._total) // max(self._total, 1)
        bar = "#" * filled + "-" * (self.WIDTH - filled)
        print(
            f"\r  [{bar}] {self._done}/{self._total} simulations, "
            f"{self._failed} failed",
            end="",
            file=sys.stderr,
            flush=True,
        )

    def close(self) -> None:
        if self._bar and self._done:
            print(file=sys.stderr)


def format_sweep_table(summaries) -> str:
    """One row per design: runs, failures, violation rate, worst |e|/Δ, V̇ ≤ 0."""

    def share(value):
        return "-" if value is None else f"{value:.0%}"

    rows = [["design", "runs", "failed", "violated", "worst max |e_i|/Δ_i", "V̇ ≤ 0"]]
    for s in summaries:
        rows.append(
            [
                s.design,
                str(s.runs),
                str(s.failures),
                share(s.violation_rate),
                _scalar(s.worst_max_abs_e_over_delta),
                share(s.vdot_nonpositive_fraction),
            ]
        )
    return _format_rows(rows)


def main(argv=None) -> int:
    args = _arguments(argv)
    try:
        if args.command == "max-period":
            return max_period(args)
        if args.command == "sweep":
            return sweep(args)
        return run(args)
    except ScenarioError as error:
        print(f"python -m blf_drake: error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
