"""Command line: ``python -m blf_drake run SCENARIO [--json OUT] [--plots DIR]``.

Runs every design of a scenario, prints the comparison table and writes the
JSON report (keys in :data:`blf_drake.analysis.REPORT_KEYS`, a contract) and
figures.

``python -m blf_drake max-period SCENARIO [--designs ...] [--json OUT]``
finds, per design, the largest controller sample period at which the error
bound still holds (:func:`blf_drake.sweep.largest_sample_period`).

``python -m blf_drake sweep SCENARIO --runs N [--workers W] [--json OUT]``
runs a seeded Monte Carlo sweep (:func:`blf_drake.sweep.run_sweep`): one JSON
line per run in OUT as runs finish (rerun to resume), then a summary per
design.

The exit status is a contract (:data:`EXIT_STATUS`): 0 when every barrier
design ended ``ok``, 1 when one did not (or a simulation failed), 2 for bad
input, which prints one line to stderr before anything is simulated; output
paths are checked then too.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import textwrap
from collections.abc import Iterable
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from blf_drake.design import add_design_arguments, design_command
from blf_drake.scenario import (
    PreparedScenario,
    ScenarioError,
    load_scenario,
    prepare,
    report_design,
    run_design,
    shipped_scenarios,
)
from blf_drake.tables import (
    format_period_table,
    format_sweep_table,
    format_table,
)

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2
PROG = "python -m blf_drake"

#: What the exit status says, as ``--help`` and the README print it.
EXIT_STATUS = """\
exit status:
  0  every barrier design (log, tan) ended ok; a const or baseline run that
     left its bound is a result, not a failure
  1  a barrier design did not end ok (barrier_crossed, failed), or a
     simulation failed (max-period: in the run without sampling, T = 0;
     sweep: in any run, or runs the machinery could not run, listed)
  2  bad input (arguments, scenario, output paths): one line on stderr,
     nothing simulated
  130  interrupted (Ctrl-C): a sweep keeps every finished run on disk

statuses of a run: ok; constraint_violated (a design without a barrier left
|e_i| < Δ_i and ran on); barrier_crossed (a barrier design reached Δ_i and
was stopped); failed (the simulation could not go on); max-period
--criterion lyapunov adds lyapunov_violated (the bound held, the Lyapunov
decrease did not)."""


def _wrap(text: str) -> str:
    return textwrap.fill(text, width=79)


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, status 2, like every bad input
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


class _HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Keeps the epilog's lines; adds the default to every option that has one
    (an option whose default is None says in its help what it does then)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if (
            action.option_strings
            # 'is': a default of 0 is shown (0 == False)
            and not any(action.default is x for x in (None, False, argparse.SUPPRESS))
            and "%(default)" not in text
        ):
            text += " (default: %(default)s)"
        return text


def _arguments(argv) -> argparse.Namespace:
    scenarios = ", ".join(shipped_scenarios())
    scenario_help = f"a shipped scenario ({scenarios}) or the path of a scenario file"
    common = dict(formatter_class=_HelpFormatter, epilog=EXIT_STATUS)
    parser = _Parser(
        prog=PROG,
        description=f"Run the scenarios of blf_drake. Shipped scenarios: {scenarios}.",
        **common,
    )
    commands = parser.add_subparsers(
        dest="command", required=True, parser_class=_Parser
    )
    run = commands.add_parser(
        "run",
        help="simulate every design of a scenario",
        description=_wrap(
            "Simulate every design of a scenario; print the comparison table, "
            "write the report, figures and animation."
        ),
        **common,
    )
    run.add_argument("scenario", help=scenario_help)
    run.add_argument(
        "--json", type=Path, metavar="OUT.json", help="write the report as JSON here"
    )
    run.add_argument(
        "--plots", type=Path, metavar="DIR", help="write figures (PNG) in this folder"
    )
    run.add_argument(
        "--html",
        type=Path,
        metavar="OUT.html",
        help="record one design's run with Meshcat into this self-contained HTML "
        "file (the run the table reports, recorded as it is simulated)",
    )
    run.add_argument(
        "--html-design",
        metavar="DESIGN",
        help="the design --html records (default: tan if the scenario has it, "
        "else the first)",
    )
    run.add_argument(
        "--duration",
        type=float,
        metavar="S",
        help="simulate this long [s] (default: the scenario's duration)",
    )
    period = commands.add_parser(
        "max-period",
        help="largest controller sample period at which each design keeps the bound",
        description=_wrap(
            "Per design, the largest controller sample period T at which the "
            "criterion still holds over the run. T = 0 is the continuous-time "
            "law (no sampling), run first: a design that fails there has no period."
        ),
        **common,
    )
    period.add_argument("scenario", help=scenario_help)
    period.add_argument(
        "--designs",
        nargs="+",
        metavar="DESIGN",
        help="only these designs (default: all; with --criterion lyapunov, those "
        "with a Lyapunov function)",
    )
    period.add_argument(
        "--duration",
        type=float,
        metavar="S",
        help="simulate this long [s] (default: the scenario's duration)",
    )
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
        help="what must hold: the error bound, or also the Lyapunov decrease "
        "(a run where only that fails is lyapunov_violated)",
    )
    period.add_argument(
        "--json", type=Path, metavar="OUT.json", help="write the results as JSON here"
    )
    sweep = commands.add_parser(
        "sweep",
        help="seeded Monte Carlo runs of a scenario",
        description=_wrap(
            "Seeded Monte Carlo runs of a scenario (its sweep: section says what "
            "is drawn), here, on local processes or on a Dask cluster, then a "
            "summary per design, split by whether the theorem's conditions held "
            "on the run. A simulation the machinery could not run (a worker "
            "died) is retried; one still not run is reported, with status 1. "
            "Ctrl-C stops the sweep with status 130, every finished run kept."
        ),
        **common,
    )
    sweep.add_argument("scenario", help=scenario_help)
    sweep.add_argument("--runs", type=int, required=True, help="number of runs")
    sweep.add_argument(
        "--workers", type=int, default=1, help="processes (1: run here, in order)"
    )
    sweep.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on a Dask cluster (pip install 'blf_drake[cluster]'): a running "
        "scheduler's address (tcp://HOST:8786), or local:W for a cluster of W "
        "worker processes started for the sweep",
    )
    sweep.add_argument(
        "--run-timeout",
        type=float,
        metavar="S",
        help="a simulation still running after S seconds stops and is recorded "
        "as failed (default: no limit)",
    )
    sweep.add_argument(
        "--json",
        type=Path,
        metavar="OUT.jsonl",
        help="JSON lines, one per run, appended as runs finish (rerun to resume; "
        "the file's header must be the same experiment)",
    )
    sweep.add_argument(
        "--plots",
        type=Path,
        metavar="DIR",
        help="write figures (PNG) in this folder: per design the distribution "
        "of max |e_i|/Δ_i, also by the theorem's conditions, and against the "
        "true arm drawn",
    )
    sweep.add_argument("--seed", type=int, default=0, help="seed of the draws")
    sweep.add_argument(
        "--duration",
        type=float,
        metavar="S",
        help="simulate this long [s] (default: the scenario's duration)",
    )
    sweep.add_argument(
        "--designs",
        nargs="+",
        metavar="DESIGN",
        help="only these designs (default: all)",
    )
    design = commands.add_parser(
        "design",
        help="choose the barrier gains and kn from the theorem's conditions",
        description=_wrap(
            "Chooses, for log and tan, the barrier gains k_i (so Ke(0)) and kn "
            "that satisfy the theorem's gain condition with a margin while "
            "making the closed loop as slow as the scenario's alpha and Kr "
            "allow; prints the chosen gains, beta, every condition's margin, "
            "the fastest rate, RK2's largest stable step, the predicted largest "
            "sample period, the certified bound and the peak torque, beside the "
            "scenario's own gains judged the same way."
        ),
        **common,
    )
    add_design_arguments(design)
    return parser.parse_args(argv)


# ------------------------------------------------------------ output paths


def check_output_path(path: Path | None, option: str, folder: bool = False) -> None:
    """Refuses, before anything runs, an output path that cannot be written.

    ``folder``: the path is a folder to write files in (else a file). It must
    not be an existing entry of the other kind, nor lie under a file, and
    the folder it is (or the nearest existing one above it) must be
    writable. Raises ScenarioError naming the option and the path.
    """
    if path is None:
        return
    where = f"{option} {path}"
    if path.exists():
        if folder and not path.is_dir():
            raise ScenarioError(f"{where}: is a file, not a folder")
        if not folder and path.is_dir():
            raise ScenarioError(f"{where}: is a folder, not a file")
        if not os.access(path, os.W_OK | (os.X_OK if folder else 0)):
            raise ScenarioError(f"{where}: not writable")
        return
    for above in path.parents:
        if not above.exists():
            continue
        if not above.is_dir():
            raise ScenarioError(f"{where}: {above} is a file, not a folder")
        if not os.access(above, os.W_OK | os.X_OK):
            raise ScenarioError(f"{where}: cannot create it in {above} (not writable)")
        return


def _check_outputs(args: argparse.Namespace) -> None:
    check_output_path(args.json, "--json")
    check_output_path(getattr(args, "plots", None), "--plots", folder=True)
    html = getattr(args, "html", None)
    check_output_path(html, "--html")
    if (
        html is not None
        and args.json is not None
        and html.absolute() == args.json.absolute()
    ):
        raise ScenarioError(f"--json and --html both name {html}")
    if getattr(args, "html_design", None) and html is None:
        raise ScenarioError("--html-design: give --html too (the file to record to)")


# ------------------------------------------------------------- exit status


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


# --------------------------------------------------------------------- run


def run(args: argparse.Namespace) -> int:
    scenario, prepared = _load(args)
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
            from blf_drake.animation import record_run  # Meshcat only when asked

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
    if recording is not None:
        print(f"wrote {recording.save(args.html)} ({record})")
    return exit_status(prepared, ((n, r.status) for n, r in results.items()))


def _load(args: argparse.Namespace):
    scenario = load_scenario(args.scenario)
    if args.duration is not None:
        if not args.duration > 0:
            raise ScenarioError(f"--duration = {args.duration}: must be > 0")
        scenario.duration = args.duration
    return scenario, prepare(scenario)


# -------------------------------------------------------------- max-period


def _period_label(period: float) -> str:
    return (
        "T = 0 (continuous time, no sampling)"
        if period == 0
        else f"T = {period * 1e3:.4g} ms"
    )


def _search_period(scenario, design: str, args: argparse.Namespace):
    """One design's search; takes the Scenario (picklable, unlike a plant)."""
    from blf_drake.sweep import largest_sample_period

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
    # The statuses without sampling: what the continuous-time law did.
    return exit_status(prepared, ((s.design, s.trials[0][1]) for s in searches))


# ------------------------------------------------------------------- sweep


def sweep(args: argparse.Namespace) -> int:
    import signal

    from blf_drake.sweep import SweepIncompleteError, run_sweep
    from blf_drake.sweep_cluster import DaskPool, ProcessPool, parse_scheduler
    from blf_drake.sweep_summary import claim_lines, summarize

    if args.runs < 1:
        raise ScenarioError(f"--runs = {args.runs}: must be >= 1")
    if args.workers < 1:
        raise ScenarioError(f"--workers = {args.workers}: must be >= 1")
    if args.run_timeout is not None and not args.run_timeout > 0:
        raise ScenarioError(f"--run-timeout = {args.run_timeout}: must be > 0")
    pool = None
    if args.scheduler is not None:
        if args.workers != 1:
            raise ScenarioError(
                "--workers with --scheduler: give one (a cluster has its workers)"
            )
        pool = DaskPool(parse_scheduler(args.scheduler))
    elif args.workers > 1:
        pool = ProcessPool(args.workers)
    scenario, prepared = _load(args)

    designs = args.designs or list(scenario.controller.designs)
    progress = _SweepProgress(args.runs * len(designs))
    not_run = {}
    try:
        records = run_sweep(
            scenario,
            args.runs,
            seed=args.seed,
            designs=args.designs,
            executor=pool,
            path=args.json,
            progress=progress,
            run_timeout=args.run_timeout,
        )
    except SweepIncompleteError as incomplete:
        records, not_run = incomplete.records, incomplete.not_run
    except KeyboardInterrupt:
        progress.close()
        kept = f", in {args.json} (rerun to resume)" if args.json else ""
        print(
            f"{PROG}: interrupted: {progress.finished_count} simulations finished"
            f"{kept}; the rest cancelled",
            file=sys.stderr,
        )
        return 128 + signal.SIGINT  # 130, as a shell reports a Ctrl-C
    progress.close()
    where = "here" if pool is None else f"on {pool.describe()}"
    print(
        f"scenario {scenario.name}: {args.runs} runs of {scenario.duration:g} s, "
        f"seed {args.seed}, {where}"
    )
    summaries = summarize(records, designs)
    print(format_sweep_table(summaries))
    for line in claim_lines(summaries, barrier_designs(prepared)):
        print(line)
    for record in records:
        if "error" in record:
            print(f"run {record['run']} {record['design']}: failed: {record['error']}")
    if args.plots:
        from blf_drake.sweep_plots import write_sweep_figures  # matplotlib

        title = f"{scenario.name}, {len({r['run'] for r in records})} runs"
        for path in write_sweep_figures(records, designs, args.plots, title):
            print(f"wrote {path}")
    status = exit_status(prepared, ((r["design"], record_status(r)) for r in records))
    if not_run:
        print(
            f"not run: {len(not_run)} simulations (the machinery failed; rerun to "
            "run them):"
        )
        for task, why in sorted(not_run.items()):
            print(f"  {task}: {why}")
        status = EXIT_FAILED
    return status


def record_status(record: dict) -> str:
    """A sweep record's run status; ``failed`` for a run that could not be set
    up or simulated (its reason is the record's ``error``)."""
    return record["report"]["status"] if "report" in record else "failed"


class _SweepProgress:
    """A progress bar on a terminal (a line per finished run elsewhere), and
    the machinery's notices (a worker lost, a run retried) on lines of their
    own. :func:`blf_drake.sweep.run_sweep` calls ``started``, ``finished``
    and ``notice``."""

    WIDTH = 30

    def __init__(self, total: int):
        self._total, self.finished_count, self._failed = total, 0, 0
        self._bar = sys.stderr.isatty()

    def started(self, on_disk: int, to_run: int) -> None:
        self._total = to_run
        if on_disk:
            self.notice(f"{on_disk} simulations already in the file; {to_run} to run")

    def finished(self, record: dict) -> None:
        self.finished_count += 1
        outcome = record_status(record)
        self._failed += outcome == "failed"
        if not self._bar:
            print(
                f"  run {record['run']} {record['design']}: {outcome}", file=sys.stderr
            )
            return
        self._draw()

    def notice(self, text: str) -> None:
        if self._bar:
            print("\r\033[K", end="", file=sys.stderr)  # the bar's line, cleared
        print(f"  {text}", file=sys.stderr, flush=True)
        if self._bar and self.finished_count:
            self._draw()

    def _draw(self) -> None:
        done = self.finished_count
        filled = self.WIDTH * min(done, self._total) // max(self._total, 1)
        bar = "#" * filled + "-" * (self.WIDTH - filled)
        print(
            f"\r  [{bar}] {done}/{self._total} simulations, {self._failed} failed",
            end="",
            file=sys.stderr,
            flush=True,
        )

    def close(self) -> None:
        if self._bar and self.finished_count:
            print(file=sys.stderr)


def main(argv=None) -> int:
    """Runs the command line; returns the exit status (see :data:`EXIT_STATUS`)."""
    args = _arguments(argv)
    try:
        _check_outputs(args)
        if args.command == "max-period":
            return max_period(args)
        if args.command == "sweep":
            return sweep(args)
        if args.command == "design":
            return design_command(args)
        return run(args)
    except ScenarioError as error:
        print(f"{PROG}: error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as error:  # an output that became unwritable during the run
        print(f"{PROG}: error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
