"""``python -m blf_drake sim-robot SCENARIO --robot iiwa|panda [--lcm URL]
[--realtime | --lockstep] [--duration S] [--json OUT]``: a simulated robot
behind its driver, publishing its status every 1 ms
(:mod:`blf_drake.hardware.sim_robot`), until SIGINT or SIGTERM or
``--duration`` of simulated time. Exit status 0, 1 if its driver aborted
(a command inside the start guard), 2 bad input, 3 its report could not be
written.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys

from blf_drake.atomic_files import write_file
from blf_drake.cli.arguments import PROG
from blf_drake.hardware.setup import MakeHardwareSetup
from blf_drake.hardware.sim_robot import RunSimulatedRobot
from blf_drake.scenario import ScenarioError, load_scenario


def sim_robot(args: argparse.Namespace) -> int:
    """Runs ``sim-robot``; returns its exit status (see the module)."""
    if args.duration is not None and not args.duration > 0:
        raise ScenarioError(f"--duration = {args.duration:g}: must be > 0")
    setup = MakeHardwareSetup(
        load_scenario(args.scenario), args.robot, lcm_url=args.lcm, design=None
    )
    mode = "lockstep" if args.lockstep else "realtime"

    def on_ready(robot) -> None:
        for number in (signal.SIGINT, signal.SIGTERM):
            signal.signal(number, lambda *_: robot.Stop())
        print(
            f"sim-robot: the {setup.robot.name} ({mode}) over {setup.lcm_url}: "
            f"publishing {setup.robot.status_channel} every {setup.period:g} s",
            flush=True,
        )

    robot = RunSimulatedRobot(
        setup,
        lockstep=args.lockstep,
        duration=float("inf") if args.duration is None else args.duration,
        low_pass_hz=args.low_pass_hz,
        rate_limit=args.rate_limit,
        on_ready=on_ready,
    )
    report = robot.Report()
    if args.json is not None:
        write_file(args.json, json.dumps(report, indent=2) + "\n")
    print(
        f"sim-robot: {report['steps']} steps to t = {report['time']:g} s, "
        f"{report['commands']} commands, {report['hold_ticks']} ticks held"
    )
    if report["status"] != "ok":
        print(
            f"{PROG} sim-robot: {report['status']}: {report['message']}",
            file=sys.stderr,
        )
        return 1
    return 0
