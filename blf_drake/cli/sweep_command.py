"""``python -m blf_drake sweep SCENARIO --runs N [--workers W] [--json OUT]``:
a seeded Monte Carlo sweep (:func:`blf_drake.sweep.monte_carlo.run_sweep`),
one JSON line per run in OUT as runs finish (rerun to resume), then a
summary per design.
"""

from __future__ import annotations

import argparse
import os
import sys

from blf_drake.cli.arguments import EXIT_FAILED, PROG
from blf_drake.cli.run_command import barrier_designs, exit_status, load_scenario_args
from blf_drake.outputs.tables import format_sweep_table
from blf_drake.scenario import ScenarioError

#: The most runs one sweep takes (its task list and records live in memory).
MAX_RUNS = 1_000_000


def sweep(args: argparse.Namespace) -> int:
    import signal

    from blf_drake.sweep.monte_carlo import SweepIncompleteError, run_sweep
    from blf_drake.sweep.summary import claim_lines, summarize

    if not 1 <= args.runs <= MAX_RUNS:
        raise ScenarioError(f"--runs = {args.runs}: must be in [1, {MAX_RUNS}]")
    if args.seed < 0:
        raise ScenarioError(f"--seed = {args.seed}: must be >= 0")
    if args.run_timeout is not None and not args.run_timeout > 0:
        raise ScenarioError(f"--run-timeout = {args.run_timeout}: must be > 0")
    pool = _pool(args)
    scenario, prepared = load_scenario_args(args)
    if args.vertices:
        if scenario.uncertainty is None:
            raise ScenarioError(
                f"--vertices: scenario {scenario.name} has no uncertainty: section "
                "(the set whose corners to draw)"
            )
        scenario.sweep.vertices = True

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
        from blf_drake.outputs.sweep_plots import write_sweep_figures  # matplotlib

        title = f"{scenario.name}, {len({r['run'] for r in records})} runs"
        barriers = [d for d in designs if d in barrier_designs(prepared)]
        for path in write_sweep_figures(
            records,
            designs,
            args.plots,
            title,
            Delta=prepared.Delta,
            a_priori_designs=barriers,
        ):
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


def _pool(args: argparse.Namespace):
    """Where the runs execute: None (here), W local processes or a Dask
    cluster; at most MAX_WORKERS_PER_CORE local processes per core."""
    from blf_drake.sweep.cluster import DaskPool, ProcessPool, parse_scheduler
    from blf_drake.sweep.run_pool import MAX_WORKERS_PER_CORE

    most = MAX_WORKERS_PER_CORE * (os.cpu_count() or 1)
    if not 1 <= args.workers <= most:
        raise ScenarioError(
            f"--workers = {args.workers}: must be in [1, {most}] "
            f"({MAX_WORKERS_PER_CORE} per core of the {os.cpu_count()} here; a "
            "cluster's workers are --scheduler's)"
        )
    if args.scheduler is None:
        if args.workers > 1 or args.run_timeout is not None:
            # With a time limit even one worker is a process of its own: one
            # that stops or sticks in C++ is killed, as this one could not be.
            return ProcessPool(args.workers)
        return None
    if args.workers != 1:
        raise ScenarioError(
            "--workers with --scheduler: give one (a cluster has its workers)"
        )
    spec = parse_scheduler(args.scheduler)
    if spec.local_workers is not None and spec.local_workers > most:
        raise ScenarioError(
            f"--scheduler {args.scheduler}: at most local:{most} "
            f"({MAX_WORKERS_PER_CORE} per core of the {os.cpu_count()} here)"
        )
    return DaskPool(spec)


def record_status(record: dict) -> str:
    """A sweep record's run status; ``failed`` for a run that could not be set
    up or simulated (its reason is the record's ``error``)."""
    return record["report"]["status"] if "report" in record else "failed"


class _SweepProgress:
    """A progress bar on a terminal (a line per finished run elsewhere), and
    the machinery's notices (a worker lost, a run retried) on lines of their
    own. :func:`blf_drake.sweep.monte_carlo.run_sweep` calls ``started``, ``finished``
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
