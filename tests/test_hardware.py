"""The hardware path in one process, over ``memq://``: the messages and their
signs, the status-driven loop against a simulated robot in lockstep (equal
to an offline run of the same scenario), the gravity policy, the stops and
the driver's guards. The two-process tests are in test_hardware_processes.py.
"""

from __future__ import annotations

import dataclasses
import os
import signal
import time

import numpy as np
import pytest
from pydrake.lcm import DrakeLcm

from blf_drake.analysis.metrics import REPORT_KEYS
from blf_drake.hardware.loop import START_GUARD, HardwareLoop, RunHardware
from blf_drake.hardware.messages import (
    ROBOTS,
    CommandEncoder,
    StatusDecoder,
    StatusEncoder,
    status_utime,
)
from blf_drake.hardware.records import LOG_FORMAT, hardware_report, write_log
from blf_drake.hardware.setup import MakeHardwareSetup
from blf_drake.hardware.sim_robot import EXPIRY, SimulatedRobot
from blf_drake.hardware.timing import TIMING_KEYS
from blf_drake.model.dynamics import inverse_dynamics
from blf_drake.scenario import load_scenario, run_design

#: The tolerance of the lockstep equivalence: the same arithmetic on both
#: sides (the law's CalcLaw, the same integrator stopping at the same sample
#: times, G_robot(q_k) held over each period by the driver and subtracted by
#: the law), so round-off only (measured: ≤ 2e-16 rad on q, 3e-16 on θ̂,
#: 2e-12 N·m on τ over 0.3 s).
EQUIVALENCE_Q = 1e-10
EQUIVALENCE_TAU = 1e-8

SCENARIOS = {"iiwa": "iiwa14", "panda": "panda"}


def _scenario(robot: str, **changes):
    scenario = load_scenario(SCENARIOS[robot])
    hardware = changes.pop("hardware", {})
    return dataclasses.replace(
        scenario,
        **changes,
        hardware=dataclasses.replace(scenario.hardware, **hardware),
    )


def _run_lockstep(setup, **robot_options):
    """The loop against a simulated robot sharing one memq:// LCM."""
    lcm = DrakeLcm("memq://")
    # The Panda's command filter and rate limit are off: the offline run has none.
    options = dict(low_pass_hz=0.0, rate_limit=0.0) | robot_options
    robot = SimulatedRobot(setup, lcm, lockstep=True, **options)
    run = HardwareLoop(setup, lcm, idle=robot.Poll, watchdog=5.0).Run()
    return run, robot


@pytest.mark.parametrize("robot", ["iiwa", "panda"])
def test_status_signs_are_converted_in_one_place(robot):
    r = ROBOTS[robot]
    q, v = np.linspace(-1, 1, 7), np.linspace(2, -2, 7)
    tau_cmd, tau_meas = np.arange(1.0, 8.0), np.arange(10.0, 17.0)
    data = StatusEncoder(r).Encode(0.25, q, v, tau_cmd, tau_meas)
    message = r.status_type.decode(data)
    if robot == "iiwa":  # Drake's README: iiwa's measured and commanded negated
        np.testing.assert_array_equal(message.joint_torque_measured, -tau_meas)
        np.testing.assert_array_equal(message.joint_torque_commanded, -tau_cmd)
        assert message.utime == 250000
    else:  # the Panda's measured torque is as it is
        np.testing.assert_array_equal(message.joint_torque, tau_meas)
        assert message.utime == 250000
    assert status_utime(data) == message.utime == 250000
    decoder = StatusDecoder(r)
    assert decoder.Decode(data) == pytest.approx(0.25)
    np.testing.assert_array_equal(decoder.q, q)
    np.testing.assert_array_equal(decoder.v, v)
    np.testing.assert_array_equal(decoder.tau_measured, tau_meas)
    command = r.command_type.decode(CommandEncoder(r).Encode(tau_cmd, 1.5))
    np.testing.assert_array_equal(command.joint_torque, tau_cmd)
    if robot == "iiwa":
        assert (command.num_joints, command.num_torques) == (0, 7)  # torque-only
    else:
        assert command.control_mode_expected == 4  # PandaControlMode.kTorque


def _heavier(robot: str):
    """The true arm 30 % heavier than the model the robot's gravity uses, and
    a 2 kg payload picked up at t = 0.1 s: G − G_robot is the law's to adapt."""
    scenario = _scenario(robot)
    faults = scenario.faults
    payload = dataclasses.replace(faults.payload, mass=2.0, time=0.1)
    scenario.faults = dataclasses.replace(
        faults, true_theta_scale=[1.3], payload=payload
    )
    return scenario


@pytest.mark.parametrize(
    ("robot", "arm"), [("iiwa", "nominal"), ("panda", "nominal"), ("iiwa", "heavier")]
)
def test_lockstep_loop_equals_the_offline_run(robot, arm):
    scenario = _scenario(robot) if arm == "nominal" else _heavier(robot)
    setup = MakeHardwareSetup(scenario, robot, "tan", duration=0.3,
                              lcm_url="memq://")  # fmt: skip
    run, sim = _run_lockstep(setup)
    assert run.status == "ok", run.message
    offline = run_design(setup.prepared, "tan", setup.duration)
    log = run.log
    assert len(log["t"]) == len(offline.t) == 301
    np.testing.assert_allclose(log["t"], offline.t, atol=1e-12)
    np.testing.assert_allclose(log["q"], offline.q, rtol=0, atol=EQUIVALENCE_Q)
    np.testing.assert_allclose(log["v"], offline.v, rtol=0, atol=EQUIVALENCE_Q)
    np.testing.assert_allclose(
        log["theta_hat"], offline.theta_hat, rtol=0, atol=EQUIVALENCE_Q
    )
    # The offline log holds τ of the sample before each logged time.
    np.testing.assert_allclose(
        log["tau_law"][:-1], offline.tau[1:], rtol=0, atol=EQUIVALENCE_TAU
    )
    report = hardware_report(setup, run)
    assert set(REPORT_KEYS) <= set(report)
    assert tuple(report["timing"]) == TIMING_KEYS
    assert report["timing"]["ticks"] == 301
    assert report["premises"]["continuous_time_control"]["holds"] is False
    assert sim.Report()["commands"] == 301
    assert sim.Report()["hold_ticks"] == 0


def test_log_has_the_documented_format_and_the_robot_gravity(tmp_path):
    setup = MakeHardwareSetup(_scenario("iiwa"), "iiwa", duration=0.05,
                              lcm_url="memq://")  # fmt: skip
    run, _ = _run_lockstep(setup)
    path = tmp_path / "log.npz"
    write_log(path, setup, run)
    log = np.load(path)
    assert str(log["format"]) == LOG_FORMAT and str(log["robot"]) == "iiwa"
    N = len(log["t"])
    assert N == 51
    for name in ("q", "v", "tau_commanded", "tau_measured", "tau_law"):
        assert log[name].shape == (N, 7)
    # τ commanded = τ − G_robot(q): G from Drake's inverse dynamics at rest.
    plant = setup.robot_plant
    context = plant.CreateDefaultContext()
    zero = np.zeros(7)
    for k in (0, N // 2, N - 1):
        gravity = inverse_dynamics(plant, context, log["q"][k], zero, zero)
        np.testing.assert_allclose(
            log["tau_law"][k] - log["tau_commanded"][k], gravity, atol=1e-9
        )


def test_gravity_compensated_twice_fails_visibly():
    """θ̂(0) = θ: with the policy right the error stays at its initial Δ/3;
    with ``gravity: none`` against a robot that compensates anyway, the
    gravity is added twice and the error runs to the barrier."""
    ratios = {}
    for gravity in ("robot", "none"):
        scenario = _scenario(
            "panda", theta_hat0_scale=1.0, hardware={"gravity": gravity}
        )
        setup = MakeHardwareSetup(scenario, "panda", duration=0.3,
                                  lcm_url="memq://")  # fmt: skip
        run, _ = _run_lockstep(setup)
        ratios[gravity] = max(hardware_report(setup, run)["max_abs_e_over_delta"])
    e0 = 1 / 3  # the scenario's |e(0)| = Δ/3
    assert ratios["robot"] == pytest.approx(e0, rel=1e-3)
    assert ratios["none"] > 0.85 > 2 * ratios["robot"]


def test_no_robot_is_a_watchdog_stop():
    setup = MakeHardwareSetup(_scenario("iiwa"), "iiwa", duration=0.1,
                              lcm_url="memq://")  # fmt: skip
    run = RunHardware(setup, DrakeLcm("memq://"), first_status_timeout=0.2)
    assert (run.status, run.exit_status) == ("watchdog", 1)
    assert "no IIWA_STATUS for 0.2 s" in run.message
    assert len(run.log["t"]) == 0


@pytest.mark.concurrency
def test_ctrl_c_stops_with_status_130_and_keeps_the_log():
    setup = MakeHardwareSetup(_scenario("iiwa"), "iiwa", lcm_url="memq://")
    lcm = DrakeLcm("memq://")
    robot = SimulatedRobot(setup, lcm, lockstep=True)

    def idle():  # Ctrl-C once the robot has taken 20 steps
        robot.Poll()
        if robot.Report()["steps"] == 20:
            os.kill(os.getpid(), signal.SIGINT)

    before = signal.getsignal(signal.SIGINT)
    run = HardwareLoop(setup, lcm, idle=idle, watchdog=5.0).Run()
    assert (run.status, run.exit_status) == ("interrupted", 130)
    assert 20 <= len(run.log["t"]) <= 21  # stopped within one period
    assert signal.getsignal(signal.SIGINT) is before  # the handler restored


def test_barrier_reached_stops_commanding():
    """Gravity twice and a bound too tight to hold it: the loop stops at Δ."""
    scenario = _scenario("panda", theta_hat0_scale=1.0, hardware={"gravity": "none"})
    scenario.controller = dataclasses.replace(
        scenario.controller,
        designs={"tan": dataclasses.replace(scenario.controller.designs["tan"],
                                            k=[20.0] * 7)},
    )  # fmt: skip
    setup = MakeHardwareSetup(scenario, "panda", duration=0.5, lcm_url="memq://")
    run, _ = _run_lockstep(setup)
    assert (run.status, run.exit_status) == ("barrier_crossed", 1)
    assert "reached Δ" in run.message
    t_stop = run.log["t"][-1]
    assert t_stop < setup.duration
    e = np.abs(run.log["q"][-1] - setup.prepared.trajectory.Eval(t_stop)[0])
    assert np.all(e < setup.prepared.Delta)  # the last command was inside


def _wait_until(condition, timeout=30.0):
    end = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < end, "timed out"


def _past_the_start_guard(robot: SimulatedRobot, lcm: DrakeLcm):
    """A pump of ``lcm`` and ``robot``, returned once past its start guard."""

    def pump():
        lcm.HandleSubscriptions(1)
        robot.Poll()

    pump()  # its first status: the guard starts there, whenever that is
    start = time.monotonic()
    _wait_until(lambda: pump() or time.monotonic() - start > START_GUARD + 0.05)
    return pump


@pytest.mark.concurrency
def test_stalled_controller_makes_the_driver_hold_and_report_it():
    setup = MakeHardwareSetup(_scenario("iiwa"), "iiwa", lcm_url="memq://")
    lcm = DrakeLcm("memq://")
    robot = SimulatedRobot(setup, lcm, lockstep=False)
    encoder = CommandEncoder(setup.robot)
    pump = _past_the_start_guard(robot, lcm)
    assert robot.Report()["holds"] == 1  # no command yet: it holds from the start
    for _ in range(5):  # a controller that sends five commands, then stalls
        last_sent = time.perf_counter()
        lcm.Publish(setup.robot.command_channel, encoder.Encode(np.zeros(7), 0.0))
    pump()
    assert robot.Report()["commands"] == 5
    _wait_until(lambda: pump() or robot.Report()["holds"] == 2)
    assert time.perf_counter() - last_sent > EXPIRY["iiwa"]  # by receipt time
    assert robot.Report()["commands"] == 5


def test_a_stalled_controller_leaves_lockstep_time_waiting():
    """In lockstep no command grows old: the robot repeats its status and
    waits, however long the controller takes."""
    setup = MakeHardwareSetup(_scenario("iiwa"), "iiwa", lcm_url="memq://")
    lcm = DrakeLcm("memq://")
    robot = SimulatedRobot(setup, lcm, lockstep=True)
    statuses = []
    lcm.Subscribe(setup.robot.status_channel, statuses.append)
    pump = _past_the_start_guard(robot, lcm)
    lcm.Publish(
        setup.robot.command_channel,
        CommandEncoder(setup.robot).Encode(np.zeros(7), 0.0),
    )
    pump()
    start = time.monotonic()
    _wait_until(lambda: pump() or time.monotonic() - start > 6 * EXPIRY["iiwa"])
    lcm.HandleSubscriptions(0)  # the last status published
    report = robot.Report()
    assert report["steps"] == report["commands"] == 1
    assert report["hold_ticks"] == 0 and report["first_hold_time"] is None
    after = statuses[[status_utime(s) for s in statuses].index(1000) :]
    assert len(after) >= 2 and {status_utime(s) for s in after} == {1000}
    assert report["repeated_statuses"] == len(statuses) - 2


@pytest.mark.parametrize("robot_name", ["iiwa", "panda"])
def test_lockstep_ignores_duplicate_and_late_commands(robot_name):
    setup = MakeHardwareSetup(_scenario(robot_name), robot_name, lcm_url="memq://")
    lcm = DrakeLcm("memq://")
    robot = SimulatedRobot(setup, lcm, lockstep=True)
    encoder, channel = CommandEncoder(setup.robot), setup.robot.command_channel
    pump = _past_the_start_guard(robot, lcm)
    # The iiwa's commands carry the status time; the Panda's the wall clock.
    stamp = {"iiwa": lambda t: t, "panda": lambda t: time.time()}[robot_name]
    first = encoder.Encode(np.zeros(7), stamp(0.0))
    sent = [first, first]  # answers the status at t = 0, then a duplicate
    if robot_name == "iiwa":  # a late one: another torque, for t = 0 again
        sent.append(encoder.Encode(np.ones(7), 0.0))
    sent.append(encoder.Encode(np.ones(7), stamp(setup.period)))
    for data in sent:
        lcm.Publish(channel, data)
        pump()
    report = robot.Report()
    assert report["steps"] == report["commands"] == 2
    assert report["ignored_commands"] == len(sent) - 2
    assert robot.time == pytest.approx(2 * setup.period)


class _LosingLcm:
    """memq:// that loses the messages ``lose(channel, data)`` names."""

    def __init__(self, lose):
        self._lcm, self._lose = DrakeLcm("memq://"), lose
        self.lost = 0

    def Subscribe(self, channel, handler):
        self._lcm.Subscribe(channel, handler)

    def HandleSubscriptions(self, timeout_millis):
        return self._lcm.HandleSubscriptions(timeout_millis)

    def Publish(self, channel, data):
        if self._lose(channel, data):
            self.lost += 1
            return
        self._lcm.Publish(channel, data)


def test_lockstep_recovers_a_lost_status():
    setup = MakeHardwareSetup(_scenario("iiwa"), "iiwa", duration=0.05,
                              lcm_url="memq://")  # fmt: skip
    # The status at t = 0.001 s lost once, as udpm:// loses it when a repeat
    # of the initial state still waits in the controller's one-message queue.
    channel = setup.robot.status_channel
    lcm = _LosingLcm(
        lambda c, data: c == channel and status_utime(data) == 1000 and not lcm.lost
    )
    robot = SimulatedRobot(setup, lcm, lockstep=True)
    run = HardwareLoop(setup, lcm, idle=robot.Poll, watchdog=5.0).Run()
    assert run.status == "ok", run.message
    assert lcm.lost == 1
    offline = run_design(setup.prepared, "tan", setup.duration)
    assert len(run.log["t"]) == len(offline.t) == 51
    np.testing.assert_allclose(run.log["q"], offline.q, rtol=0, atol=EQUIVALENCE_Q)
    np.testing.assert_allclose(
        run.log["theta_hat"], offline.theta_hat, rtol=0, atol=EQUIVALENCE_Q
    )
    report = robot.Report()
    assert report["commands"] == 51 and report["hold_ticks"] == 0
    assert report["ignored_commands"] == 0 and report["repeated_statuses"] >= 1
    assert run.timing["missed"] == 0


def test_a_command_inside_the_start_guard_aborts_the_driver():
    setup = MakeHardwareSetup(_scenario("iiwa"), "iiwa", lcm_url="memq://")
    lcm = DrakeLcm("memq://")
    robot = SimulatedRobot(setup, lcm, lockstep=True)
    robot.Poll()  # its first status
    lcm.Publish(
        setup.robot.command_channel,
        CommandEncoder(setup.robot).Encode(np.zeros(7), 0.0),
    )
    lcm.HandleSubscriptions(10)
    assert robot.stopped and robot.Report()["status"] == "aborted"


def test_repeated_statuses_do_not_feed_the_watchdog():
    """Every command after the 11th lost: the robot repeats its status at
    t = 0.011 s and waits; the loop stops on its watchdog, not never."""
    setup = MakeHardwareSetup(_scenario("iiwa"), "iiwa", duration=0.1,
                              lcm_url="memq://")  # fmt: skip
    channel, sent = setup.robot.command_channel, []

    def lose(c, data):
        if c != channel:
            return False
        sent.append(data)
        return len(sent) > 11

    lcm = _LosingLcm(lose)
    last = []  # the statuses at t = 0.011 s: the first and its repeats
    lcm.Subscribe(
        setup.robot.status_channel,
        lambda data: status_utime(data) == 11000 and last.append(data),
    )
    robot = SimulatedRobot(setup, lcm, lockstep=True)
    run = HardwareLoop(setup, lcm, idle=robot.Poll, watchdog=0.5).Run()
    assert (run.status, run.exit_status) == ("watchdog", 1), run.message
    assert "no IIWA_STATUS for 0.5 s" in run.message
    assert len(run.log["t"]) == 12 and robot.Report()["steps"] == 11
    assert len(last) >= 2  # repeats came, and the watchdog still stopped it
