"""The hardware loop in real time: ``sim-robot --realtime`` in a process of
its own, the status-driven loop in this one, over ``udpm://``, for
:data:`HARDWARE_SECONDS` s of each 7-dof arm at 1 kHz (``--hardware``).

Each row: the loop's ``timing`` (:data:`blf_drake.hardware.timing.TIMING_KEYS`),
``missed_fraction`` (missed / ticks), how the run ended, and ``multicast``
(false, with no timing, where the host has no multicast route). The
watchdog is :data:`BENCH_WATCHDOG` s, not the robot's 5 periods: on a
shared machine without a real-time kernel the simulated robot itself is
late now and then, and the bench measures the loop, not that. Targets:
latency p99 ≤ :data:`LATENCY_P99_TARGET` s and missed ≤
:data:`MISSED_FRACTION_TARGET` of the ticks.
"""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys

from pydrake.lcm import DrakeLcm

from blf_drake.hardware.loop import RunHardware
from blf_drake.hardware.setup import MakeHardwareSetup
from blf_drake.scenario import load_scenario

#: Seconds of each arm's trajectory, at 1 kHz.
HARDWARE_SECONDS = 10.0
#: The watchdog of the bench's runs [s].
BENCH_WATCHDOG = 0.1
#: Status receipt to command publish, 99th percentile [s].
LATENCY_P99_TARGET = 3e-4
#: Missed deadlines, as a fraction of the ticks.
MISSED_FRACTION_TARGET = 1e-3
#: Bench arm → (shipped scenario, robot).
HARDWARE_ARMS = {"iiwa14": ("iiwa14", "iiwa"), "panda": ("panda", "panda")}


def _multicast(url: str) -> bool:
    lcm, got = DrakeLcm(url), []
    lcm.Subscribe("BLF_DRAKE_PROBE", got.append)
    for _ in range(10):
        lcm.Publish("BLF_DRAKE_PROBE", b"probe")
        lcm.HandleSubscriptions(50)
        if got:
            return True
    return False


def bench_hardware(seconds: float = HARDWARE_SECONDS) -> list[dict]:
    """One row per arm (see the module)."""
    rows = []
    for k, (arm, (name, robot)) in enumerate(HARDWARE_ARMS.items()):
        url = f"udpm://239.255.76.67:{30000 + (os.getpid() * 4 + k) % 30000}?ttl=0"
        row = {"arm": arm, "robot": robot, "seconds": seconds}
        if not _multicast(url):
            rows.append(row | {"multicast": False, "status": "skipped"})
            continue
        scenario = load_scenario(name)
        # θ̂(0) = the nominal θ, the robot's own model: with θ̂(0) = 0 the first
        # command would undo the robot's gravity compensation, a step the
        # Panda's rate limit cannot follow (README, "On a real arm").
        scenario = dataclasses.replace(
            scenario, duration=max(seconds, 1e-3), theta_hat0_scale=1.0
        )
        setup = MakeHardwareSetup(scenario, robot, "tan", lcm_url=url)
        sim = subprocess.Popen(
            [sys.executable, "-m", "blf_drake", "sim-robot", name,
             "--robot", robot, "--lcm", url, "--realtime"],
            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
        )  # fmt: skip
        try:
            sim.stdout.readline()  # its first line: it publishes
            run = RunHardware(setup, watchdog=BENCH_WATCHDOG)
        finally:
            sim.terminate()
            sim.communicate(timeout=60)
        timing = run.timing
        ticks = max(timing["ticks"], 1)
        rows.append(
            row
            | {"multicast": True, "status": run.status, "message": run.message}
            | timing
            | {"missed_fraction": timing["missed"] / ticks}
        )
    return rows


def hardware_targets(rows: list[dict]) -> list[dict]:
    """The targets' rows (as :func:`blf_drake.bench.suite.check_targets`')."""
    targets = []
    for row in rows:
        if not row.get("multicast"):
            continue
        for name, value, limit in (
            ("hardware_latency_p99", row["latency_p99"], LATENCY_P99_TARGET),
            (
                "hardware_missed_fraction",
                row["missed_fraction"],
                MISSED_FRACTION_TARGET,
            ),
        ):
            targets.append(
                {
                    "target": name,
                    "arm": row["arm"],
                    "integrator": "",
                    "value": value,
                    "limit": limit,
                    "reached": value is not None and value <= limit,
                }
            )
    return targets
