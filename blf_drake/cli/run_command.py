"""``python -m blf_drake run SCENARIO [--json OUT] [--plots DIR] [--html OUT]
[--log OUT.npz]``: every design of a scenario run, the comparison table
printed, the JSON report (keys in :data:`blf_drake.analysis.metrics.REPORT_KEYS`,
a contract), figures, a Meshcat recording and a run log
(:mod:`blf_drake.model.run_log`,
:func:`blf_drake.scenario.run_logs.simulation_run_log`) written; and the
exit status every command shares (:func:`exit_status`).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Iterable

from blf_drake.atomic_files import write_file
from blf_drake.cli.arguments import EXIT_FAILED, EXIT_OK, PROG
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
from blf_drake.scenario.run_logs import simulation_run_log
from blf_drake.scenario.stiffness import check_steps
from blf_drake.systems.simulation import SimulationResult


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


def chosen_design(prepared: PreparedScenario, asked: str | None, option: str) -> str:
    """The design an output records: ``asked``, else tan if the scenario has
    it, else the first; ScenarioError naming ``option`` for one it lacks."""
    names = prepared.design_names
    design = asked or ("tan" if "tan" in names else names[0])
    if design not in names:
        raise ScenarioError(
            f"{option} = '{design}': not a design of the scenario ({', '.join(names)})"
        )
    return design


def run(args: argparse.Namespace) -> int:
    log_design = args.log_design
    if log_design and args.log is None:
        raise ScenarioError("--log-design: give --log too (the file to write to)")
    scenario, prepared = load_scenario_args(args)
    record = None
    if args.html is not None:
        record = chosen_design(prepared, args.html_design, "--html-design")
    if args.log is not None:
        log_design = chosen_design(prepared, log_design, "--log-design")
    print(
        f"scenario {scenario.name}: arm {scenario.arm_source().describe()}, regressor "
        f"{scenario.regressor} ({len(prepared.gains.Gamma)} parameters), "
        f"{scenario.duration:g} s"
    )
    if getattr(prepared.trajectory, "condition_number", None) is not None:
        print(
            f"excitation: cond(W) = {prepared.trajectory.condition_number:.4g} over "
            f"one {prepared.trajectory.period:g} s period (base regressor, columns "
            "scaled to unit norm)"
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
        try:
            result = _run_one(prepared, name, record)
        except KeyboardInterrupt:
            raise Interrupted(_keep_partial(args, scenario, reports, name)) from None
        if name == record:
            recording = result
            result = recording.result
        results[name] = result
        reports[name] = report_design(prepared, result)
        print(
            f"  {name}: {result.status} in {result.wall_time_s:.1f} s"
            + (" (recorded)" if name == record else ""),
            file=sys.stderr,
        )
    _finish_run_output(args, scenario, prepared, reports, results, recording)
    status = exit_status(prepared, ((n, r.status) for n, r in results.items()))
    if args.log is not None and not write_run_log(
        args.log, prepared, log_design, results[log_design]
    ):
        return max(status, EXIT_FAILED)
    return status


class Interrupted(KeyboardInterrupt):
    """Ctrl-C during ``run``, with what was kept (``main`` prints it, 130)."""


def _run_one(prepared, name: str, record: str | None):
    """One design's run (its recording, for the design ``--html`` records)."""
    if name == record:
        from blf_drake.outputs.animation import record_run  # Meshcat when asked

        return record_run(prepared, name)  # the table's run, recorded as it runs
    return run_design(prepared, name)


def _keep_partial(args, scenario: Scenario, reports: dict, running: str) -> str:
    """Writes ``--json`` with the designs already finished, marked partial;
    returns what was kept, in words."""
    if not args.json:
        return f"during {running}; nothing kept (no --json)"
    if not reports:
        return f"during {running}, the first design; no report to keep"
    write_file(
        args.json,
        json.dumps(
            {
                "scenario": scenario.name,
                "designs": reports,
                "partial": True,
                "interrupted_during": running,
            },
            indent=2,
        ),
    )
    return (
        f"during {running}; {args.json} keeps the {len(reports)} designs "
        f"finished ({', '.join(reports)}), marked partial"
    )


def _finish_run_output(
    args, scenario: Scenario, prepared: PreparedScenario, reports, results, recording
) -> None:
    """The table, the notes and the outputs asked for, after every design."""
    print(format_table(reports, prepared))
    for line in certificate_notes(reports, prepared):
        print(line)
    for name, rep in reports.items():
        if rep["message"]:
            print(f"{name}: {rep['message']}")
    if args.json:
        write_file(
            args.json,
            json.dumps({"scenario": scenario.name, "designs": reports}, indent=2),
        )
    if args.plots:
        from blf_drake.outputs import (
            plots,  # matplotlib only when figures are asked for
        )

        for path in plots.write_scenario_figures(prepared, results, args.plots):
            print(f"wrote {path}")
    if recording is not None:
        print(f"wrote {recording.save(args.html)} ({recording.result.design})")


def write_run_log(
    path, prepared: PreparedScenario, design: str, result: SimulationResult
) -> bool:
    """Writes ``--log`` (:func:`simulation_run_log`); a run whose samples are
    no run log (under 2 samples, a NaN) is said on stderr, and False."""
    try:
        log, state = simulation_run_log(prepared, design, result)
    except ValueError as error:
        print(f"{PROG}: --log {path}: not written: {error}", file=sys.stderr)
        return False
    log.save(path)  # its folder created, whole or not at all
    print(
        f"wrote {path} ({design}: {log.num_samples} samples, {state} q and v, "
        "applied τ)"
    )
    return True


def load_scenario_args(args: argparse.Namespace) -> tuple[Scenario, PreparedScenario]:
    """The command's scenario, its ``--duration`` and ``--max-steps`` applied,
    and its preparation; a run predicted past its step budget refused
    (:func:`~blf_drake.scenario.stiffness.check_steps`), one near it warned
    of on stderr."""
    scenario = load_scenario(args.scenario)
    if args.duration is not None:
        if not args.duration > 0:
            raise ScenarioError(f"--duration = {args.duration}: must be > 0")
        scenario.duration = args.duration
    max_steps = getattr(args, "max_steps", None)
    if max_steps is not None:
        if max_steps < 1:
            raise ScenarioError(f"--max-steps = {max_steps}: must be >= 1")
        scenario.simulator.max_steps = max_steps
    prepared = prepare(scenario)
    for prediction in check_steps(prepared):
        if prediction.warned:
            print(f"{PROG}: warning: {prediction.warning()}", file=sys.stderr)
    return scenario, prepared
