"""Command line: ``python -m blf_drake run SCENARIO [--json OUT] [--plots DIR]``.

Runs every design of a scenario, prints the comparison table and writes the
JSON report (keys in :data:`blf_drake.analysis.REPORT_KEYS`, a contract) and
figures.

``python -m blf_drake max-period SCENARIO [--designs ...] [--json OUT]``
finds, per design, the largest controller sample period at which the error
bound still holds (:func:`blf_drake.period_search.largest_sample_period`).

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
import sys
from collections.abc import Iterable
from concurrent.futures import ProcessPoolExecutor

from blf_drake.cli_arguments import (
    EXIT_BAD_INPUT,
    EXIT_FAILED,
    EXIT_OK,
    EXIT_STATUS,
    PROG,
    check_output_path,
    check_outputs,
    parse_arguments,
)
from blf_drake.design import design_command
from blf_drake.scenario import (
    PreparedScenario,
    ScenarioError,
    load_scenario,
    prepare,
    report_design,
    run_design,
)
from blf_drake.tables import (
    certificate_notes,
    format_period_table,
    format_sweep_table,
    format_table,
)

__all__ = ["EXIT_STATUS", "check_output_path", "exit_status", "main", "record_status"]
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
    from blf_drake.period_search import largest_sample_period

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
    summaries = summarize(records, designs, prepared.Delta)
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
    args = parse_arguments(argv)
    try:
        check_outputs(args)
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
