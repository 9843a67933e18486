"""``python -m blf_drake hardware SCENARIO --design tan --robot iiwa|panda
[--lcm URL] [--duration S] [--json OUT] [--log OUT.npz] [--watchdog S]``:
the scenario's law against a robot over LCM (:mod:`blf_drake.hardware`).

Exit status: 0 the trajectory ran to its end; 1 the run was stopped (the
watchdog, the barrier, a message that does not decode), with one line on
stderr saying what happened and when; 2 bad input, refused before anything
is sent; 3 the log or the report could not be written (one line naming it;
each file is written whole or not at all); 130 Ctrl-C. The log and the
report are written in every case.
"""

from __future__ import annotations

import argparse
import json
import sys

from blf_drake.atomic_files import write_file
from blf_drake.cli.arguments import PROG
from blf_drake.cli.output_paths import check_output_path
from blf_drake.hardware.loop import RunHardware
from blf_drake.hardware.records import hardware_report, write_log
from blf_drake.hardware.setup import MakeHardwareSetup
from blf_drake.scenario import ScenarioError, load_scenario


def hardware(args: argparse.Namespace) -> int:
    """Runs ``hardware``; returns its exit status (see the module)."""
    check_output_path(args.log, "--log")
    if args.watchdog is not None and not args.watchdog > 0:
        raise ScenarioError(f"--watchdog = {args.watchdog:g}: must be > 0")
    setup = MakeHardwareSetup(
        load_scenario(args.scenario),
        args.robot,
        args.design,
        duration=args.duration,
        lcm_url=args.lcm,
    )
    print(
        f"hardware: {setup.design} on the {setup.robot.name} over {setup.lcm_url}, "
        f"{setup.duration:g} s, gravity: {setup.prepared.scenario.hardware.gravity}; "
        f"waiting for {setup.robot.status_channel}",
        flush=True,
    )
    result = RunHardware(setup, watchdog=args.watchdog)
    report = hardware_report(setup, result)
    if args.log is not None:
        write_log(args.log, setup, result)
        print(f"wrote {args.log}")
    if args.json is not None:
        write_file(args.json, json.dumps(report, indent=2) + "\n")
        print(f"wrote {args.json}")
    timing = report["timing"]
    if timing["ticks"]:
        print(
            f"{timing['ticks']} ticks, latency p50 {timing['latency_p50'] * 1e3:.3f} "
            f"ms, p99 {timing['latency_p99'] * 1e3:.3f} ms, max "
            f"{timing['latency_max'] * 1e3:.3f} ms, {timing['missed']} missed, "
            f"max |e|/Δ {max(report['max_abs_e_over_delta']):.3f}"
        )
    if result.status != "ok":
        print(f"{PROG} hardware: {result.status}: {result.message}", file=sys.stderr)
    return result.exit_status
