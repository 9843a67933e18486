"""The hardware path across two processes over ``udpm://`` (a port of its own
per test), and its command line: ``sim-robot`` in a subprocess, ``hardware``
from :func:`blf_drake.cli.main.main` or a subprocess; bad input refused
first. Skipped, saying why, where the host has no multicast route."""

from __future__ import annotations

import itertools
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from pydrake.lcm import DrakeLcm
from test_hardware import EQUIVALENCE_Q

from blf_drake.cli.main import main
from blf_drake.hardware.setup import MakeHardwareSetup
from blf_drake.scenario import load_scenario, run_design

# Processes, signals or timing: make test-stress runs these beside a CPU hog.
pytestmark = pytest.mark.concurrency

#: Generous: the tests wait on other processes, on a busy machine.
TIMEOUT = 120.0
_ports = itertools.count()


def _url() -> str:
    """A udpm:// URL on a port of its own (this process's pid and a count)."""
    port = 20000 + (os.getpid() * 16 + next(_ports)) % 40000
    return f"udpm://239.255.76.67:{port}?ttl=0"


@pytest.fixture(scope="module")
def multicast():
    """Skips unless a udpm:// message comes back to this process."""
    url = _url()
    lcm = DrakeLcm(url)
    got = []
    lcm.Subscribe("BLF_DRAKE_PROBE", got.append)
    for _ in range(20):
        lcm.Publish("BLF_DRAKE_PROBE", b"probe")
        lcm.HandleSubscriptions(50)
        if got:
            return
    pytest.skip(
        "no multicast route for LCM's udpm:// on this host "
        "(try: sudo ip route add 224.0.0.0/4 dev lo)"
    )


def _python(*args: str) -> list[str]:
    return [sys.executable, "-m", "blf_drake", *args]


def _start_sim_robot(tmp_path: Path, scenario, robot, url, *extra) -> subprocess.Popen:
    """A ``sim-robot`` subprocess, returned once it publishes."""
    process = subprocess.Popen(
        _python("sim-robot", scenario, "--robot", robot, "--lcm", url,
                "--json", str(tmp_path / "sim.json"), *extra),
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    line = process.stdout.readline()
    assert line.startswith("sim-robot:"), line + process.stderr.read()
    return process


def _stop(process: subprocess.Popen, how=signal.SIGTERM) -> tuple[int, str]:
    """Sends ``how`` to a running process, waits for it, closes its pipes;
    (its exit status, its stderr)."""
    if process.poll() is None and how is not None:
        process.send_signal(how)
    _, err = process.communicate(timeout=TIMEOUT)
    return process.returncode, err


def test_a_drake_subscription_keeps_one_message(multicast):
    """What the lockstep is built against (see blf_drake.hardware.sim_robot):
    over udpm:// pydrake's Subscribe keeps one undispatched message and LCM
    drops the others that arrive before it is handled."""
    url = _url()
    publisher, subscriber = DrakeLcm(url), DrakeLcm(url)
    got = []
    subscriber.Subscribe("BLF_DRAKE_QUEUE", got.append)
    for k in range(3):
        publisher.Publish("BLF_DRAKE_QUEUE", bytes([k]))
    time.sleep(0.5)  # LCM's receive thread reads all three meanwhile
    while subscriber.HandleSubscriptions(50):
        pass
    assert got == [bytes([0])]


@pytest.mark.parametrize(
    ("robot", "scenario", "extra"),
    [("iiwa", "iiwa14", ()), ("panda", "panda", ("--low-pass-hz", "0",
                                                "--rate-limit", "0"))],
)  # fmt: skip
def test_udpm_lockstep_across_processes_equals_the_offline_run(
    multicast, tmp_path, capsys, robot, scenario, extra
):
    url = _url()
    sim = _start_sim_robot(tmp_path, scenario, robot, url, "--lockstep", *extra)
    try:
        status = main(
            ["hardware", scenario, "--robot", robot, "--lcm", url,
             "--duration", "0.2", "--watchdog", "10",
             "--log", str(tmp_path / "log.npz"), "--json", str(tmp_path / "r.json")]
        )  # fmt: skip
    finally:
        code, err = _stop(sim)
    assert status == 0, capsys.readouterr().err
    assert code == 0, err
    log = np.load(tmp_path / "log.npz")
    setup = MakeHardwareSetup(load_scenario(scenario), robot, duration=0.2,
                              lcm_url=url)  # fmt: skip
    offline = run_design(setup.prepared, "tan", 0.2)
    assert len(log["t"]) == len(offline.t)
    np.testing.assert_allclose(log["q"], offline.q, rtol=0, atol=EQUIVALENCE_Q)
    np.testing.assert_allclose(
        log["theta_hat"], offline.theta_hat, rtol=0, atol=EQUIVALENCE_Q
    )
    report = json.loads((tmp_path / "r.json").read_text())
    assert report["status"] == "ok" and report["timing"]["ticks"] == len(log["t"])
    sim_report = json.loads((tmp_path / "sim.json").read_text())
    assert sim_report["commands"] == len(log["t"])
    assert sim_report["hold_ticks"] == sim_report["ignored_commands"] == 0


def test_sim_robot_killed_mid_run_stops_the_controller(multicast, tmp_path):
    url = _url()
    sim = _start_sim_robot(tmp_path, "iiwa14", "iiwa", url, "--lockstep")
    log = tmp_path / "log.npz"
    # The test listens too: it kills the robot once 50 commands went out.
    lcm, commands = DrakeLcm(url), []
    lcm.Subscribe("IIWA_COMMAND", commands.append)
    controller = subprocess.Popen(
        _python("hardware", "iiwa14", "--robot", "iiwa", "--lcm", url,
                "--log", str(log), "--watchdog", "0.5"),
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        end = time.monotonic() + TIMEOUT
        while len(commands) < 50 and time.monotonic() < end:
            lcm.HandleSubscriptions(10)
        assert len(commands) >= 50
        _stop(sim, signal.SIGKILL)
        code, err = _stop(controller, None)
    finally:
        for process in (sim, controller):
            _stop(process, signal.SIGKILL)
    assert code == 1, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "watchdog: no IIWA_STATUS for 0.5 s" in lines[0]
    t = np.load(log)["t"]
    assert len(t) >= 50 and t[-1] < 5.0


def test_sim_robot_from_the_command_line_in_real_time(multicast, tmp_path):
    url = _url()
    sim = _start_sim_robot(tmp_path, "iiwa14", "iiwa", url, "--realtime",
                           "--duration", "0.3")  # fmt: skip
    code, err = _stop(sim, None)
    assert code == 0, err
    report = json.loads((tmp_path / "sim.json").read_text())
    # No command ever came: the driver held from its first status on.
    assert report["mode"] == "realtime" and report["commands"] == 0
    assert report["holds"] == 1 and report["hold_ticks"] == report["steps"] >= 300


@pytest.mark.parametrize(
    ("arguments", "expected"),
    [
        (["paper", "--robot", "iiwa"], "2 joints, but --robot iiwa has 7"),
        (["iiwa14", "--robot", "ur5"], "--robot = 'ur5': choose one of"),
        (["iiwa14", "--robot", "iiwa", "--lcm", "udpm://nonsense"], "not an LCM URL"),
        (["iiwa14", "--robot", "iiwa", "--lcm", "tcpq://1.2.3.4:5"], "not an LCM URL"),
        (["iiwa14", "--robot", "iiwa", "--design", "const"], "not a barrier design"),
        (["iiwa14", "--robot", "iiwa", "--duration", "6"], "within the scenario's"),
    ],
)
def test_bad_input_is_refused_first(capsys, arguments, expected):
    assert main(["hardware", *arguments]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and expected in err[0], err


@pytest.mark.parametrize(
    ("section", "command", "expected"),
    [
        ("{robot: iiwa, gravity: twice}", "sim-robot", "hardware.gravity = 'twice'"),
        ("{robot: panda}", "hardware", "the scenario's hardware.robot is 'panda'"),
        ("{robot: ur5}", "sim-robot", "hardware.robot = 'ur5'"),
        ("{robot_model: nowhere.urdf}", "hardware", "'nowhere.urdf': no such file"),
    ],
)
def test_bad_hardware_section_is_refused(tmp_path, capsys, section, command, expected):
    text = (Path(load_scenario("iiwa14").folder) / "iiwa14.yaml").read_text()
    path = tmp_path / "bad.yaml"
    path.write_text(text + f"\nhardware: {section}\n")
    assert main([command, str(path), "--robot", "iiwa"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and expected in err[0], err
