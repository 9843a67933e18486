"""A simulated robot behind its driver, over LCM, where no robot is.

The arm is the scenario's true arm (``faults.true_theta_scale`` and
``payload``: see :class:`blf_drake.model.true_arm.TrueArm`), a continuous
MultibodyPlant simulated with the scenario's integrator. Its driver:

- iiwa: Drake's ``SimIiwaDriver`` in torque-only mode, whose gravity
  compensation is computed on the robot's model (``hardware.robot_model``,
  else the nominal arm), not the true one, as KUKA's is;
- Panda: gravity compensation by Drake's ``InverseDynamics`` on the same
  model, plus the command filter (first order, ``low_pass_hz``; 0: none)
  and the torque rate limit (``rate_limit`` N·m/s) of libfranka;
- both: the commanded torque plus gravity clipped at the effort limits
  (``Saturation``, counted as ``clipped_ticks``). The driver samples the
  arm's state every period (a ``ZeroOrderHold``): its gravity compensation
  is G_robot(q_k), held, as a 1 kHz servo computes it.

A status every period (1 ms). ``--realtime`` follows the wall clock: a
step every period with the last command, the driver's guards on it (a
command within the start guard, 0.25 s of the first status, aborts it, as
the iiwa driver does; one older than ``expiry``, iiwa 50 ms by receipt
time, Panda 0.1 s of the wall clock by its ``utime``, is dropped and the
robot holds: iiwa a PD on the position where it began to hold, Panda
damping only), counted in its report (:meth:`SimulatedRobot.Report`).

``--lockstep`` advances one period per command that answers its current
status, and by nothing else: its time waits for the controller, so no
command grows old in it and it never holds. Until such a command comes it
repeats its current status every period of wall time (counted as
``repeated_statuses``; before the first command that is the initial state,
and the controller sends nothing in its first 0.25 s). The repeats are
what make it deterministic over ``udpm://``: pydrake's
``DrakeLcm.Subscribe`` keeps one undispatched message per subscription and
LCM drops any other that arrives meanwhile, so a status can be lost (e.g.
the first one after the first command, behind a repeat of the initial
state still waiting in the controller's queue); the next repeat brings it.
A command answers the current status unless it repeats, byte for byte,
the command taken last (a duplicate) or, for the iiwa, its ``utime`` names
another status (a late one): those are ignored (``ignored_commands``). The
Panda's command carries the wall clock, not the status it answers; the
controller answers each status time once and the robot publishes a new
status only after a command, so one command at most is in flight and it
answers the current status. The start guard aborts in lockstep too (wall
time: the controller's own guard starts at its first status, after the
robot's).
"""

from __future__ import annotations

import math
import time
import typing

import numpy as np
from pydrake.lcm import DrakeLcm
from pydrake.manipulation import IiwaDriver, SimIiwaDriver
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.controllers import InverseDynamics
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Adder, Saturation, ZeroOrderHold

from blf_drake.hardware.messages import CommandDecoder, StatusEncoder
from blf_drake.hardware.setup import HardwareSetup
from blf_drake.model.limits import effort_limits
from blf_drake.systems.diagram import MakeArmPlant

#: The driver's start guard [s]: a command sooner after its first status aborts.
START_GUARD = 0.25
#: In ``--realtime`` a command older than this is dropped and the robot
#: holds [s] (never in ``--lockstep``: its time waits for the command).
EXPIRY = {"iiwa": 0.05, "panda": 0.1}
#: The holding PD of the iiwa (N·m/rad, N·m·s/rad) and the Panda's damping.
HOLD_KP, HOLD_KD, PANDA_DAMPING = 100.0, 20.0, 10.0


def MakeSimulatedRobotDiagram(setup: HardwareSetup):
    """(diagram, plant): the true arm, the driver, the state sampled; input
    port ``torque`` (the command, Drake's signs), output ``applied_torque``."""
    prepared, robot = setup.prepared, setup.robot
    n, T = robot.num_joints, setup.period
    builder = DiagramBuilder()
    plant = MakeArmPlant(builder, prepared.scenario.arm_source())
    sampled = builder.AddNamedSystem("sampled_state", ZeroOrderHold(T, 2 * n))
    builder.Connect(plant.get_state_output_port(), sampled.get_input_port())
    limit = effort_limits(plant)
    clip = builder.AddNamedSystem("effort_limit", Saturation(-limit, limit))
    if robot.name == "iiwa":
        config = IiwaDriver()
        config.control_mode = "torque_only"
        driver = builder.AddNamedSystem(
            "driver", SimIiwaDriver(config, setup.robot_plant)
        )
        builder.Connect(sampled.get_output_port(), driver.GetInputPort("state"))
        first_actuator = plant.GetJointActuatorIndices()[0]
        instance = plant.get_joint_actuator(first_actuator).model_instance()
        builder.Connect(
            plant.get_generalized_contact_forces_output_port(instance),
            driver.GetInputPort("generalized_contact_forces"),
        )
        builder.Connect(driver.GetOutputPort("actuation"), clip.get_input_port())
        builder.ExportInput(driver.GetInputPort("torque"), "torque")
    else:
        gravity = builder.AddNamedSystem(
            "gravity_compensation",
            InverseDynamics(
                setup.robot_plant,
                InverseDynamics.InverseDynamicsMode.kGravityCompensation,
            ),
        )
        builder.Connect(sampled.get_output_port(), gravity.get_input_port(0))
        adder = builder.AddNamedSystem("adder", Adder(2, n))
        builder.Connect(gravity.get_output_port(0), adder.get_input_port(1))
        builder.Connect(adder.get_output_port(), clip.get_input_port())
        builder.ExportInput(adder.get_input_port(0), "torque")
    builder.Connect(clip.get_output_port(), plant.get_actuation_input_port())
    builder.ExportOutput(clip.get_output_port(), "applied_torque")
    diagram = builder.Build()
    diagram.set_name("simulated_robot")
    return diagram, plant, limit


class SimulatedRobot:
    """The simulated robot of a hardware setup on ``lcm`` (see the module).

    :meth:`OnCommand` is the command channel's handler; :meth:`Poll` does
    what the wall clock asks (real time: steps and holds; lockstep: the
    current status repeated); :meth:`Run` alternates the two until
    :meth:`Stop`.
    """

    def __init__(
        self,
        setup: HardwareSetup,
        lcm: DrakeLcm,
        *,
        lockstep: bool = True,
        low_pass_hz: float = 30.0,
        rate_limit: float = 1000.0,
    ):
        self._setup, self._lcm, self._lockstep = setup, lcm, lockstep
        robot, prepared = setup.robot, setup.prepared
        self._robot, self._n, self._T = robot, robot.num_joints, setup.period
        self._diagram, self._plant, self._limit = MakeSimulatedRobotDiagram(setup)
        self._simulator = Simulator(self._diagram)
        ApplySimulatorConfig(prepared.integrator.to_simulator_config(), self._simulator)
        root = self._simulator.get_mutable_context()
        self._root = root
        self._plant_context = self._plant.GetMyMutableContextFromRoot(root)
        self._plant.SetPositions(self._plant_context, prepared.q0)
        self._plant.SetVelocities(self._plant_context, prepared.v0)
        changes = sorted(prepared.true_arm.changes(), key=lambda c: c[0])
        for _, f in (c for c in changes if c[0] <= 0.0):
            f(self._plant, self._plant_context)
        self._changes = [c for c in changes if c[0] > 0.0]
        self._torque = self._diagram.GetInputPort("torque")
        self._torque.FixValue(root, np.zeros(self._n))
        self._applied = self._diagram.GetOutputPort("applied_torque")
        self._simulator.Initialize()
        self._decoder = CommandDecoder(robot)
        self._encoder = StatusEncoder(robot)
        self._expiry = EXPIRY[robot.name]
        self._period_us = self._T * 1e6
        panda = robot.name == "panda"
        self._alpha = (
            1.0 - math.exp(-2 * math.pi * low_pass_hz * self._T)
            if panda and low_pass_hz > 0
            else 1.0
        )
        self._max_step = rate_limit * self._T if panda and rate_limit > 0 else math.inf
        self._filtered = np.zeros(self._n)
        self._command = np.zeros(self._n)
        self._k, self._published = 0, -1
        self._first_status = self._last_command = self._next_tick = None
        self._last_taken: bytes | None = None
        self._hold_q: np.ndarray | None = None
        self._stopped = False
        self._counts = dict(
            commands=0, steps=0, hold_ticks=0, holds=0, clipped_ticks=0,
            rate_limited_ticks=0, refused_commands=0, expired_commands=0,
            ignored_commands=0, repeated_statuses=0,
        )  # fmt: skip
        self._first_hold_time: float | None = None
        self.status, self.message = "ok", ""
        lcm.Subscribe(robot.command_channel, self.OnCommand)

    @property
    def time(self) -> float:
        return self._k * self._T

    @property
    def stopped(self) -> bool:
        return self._stopped

    def Stop(self) -> None:
        self._stopped = True

    def OnCommand(self, data: bytes) -> None:
        if self._stopped:
            return
        now = time.perf_counter()
        try:
            utime = self._decoder.Decode(data)
        except RuntimeError:
            self._counts["refused_commands"] += 1
            return
        if self._first_status is None or now - self._first_status < START_GUARD:
            self.status = "aborted"
            self.message = (
                "a command within the driver's start guard "
                f"({START_GUARD:g} s after its first status): aborted"
            )
            self._stopped = True
            return
        if self._lockstep:
            self._OnLockstepCommand(data, utime)
        elif (
            self._robot.name == "panda"
            and abs(utime * 1e-6 - time.time()) > self._expiry
        ):
            self._counts["expired_commands"] += 1
        else:
            self._Take(data, now)

    def _OnLockstepCommand(self, data: bytes, utime: int) -> None:
        """One step and the next status, if the command answers the current
        status; else ignored (see the module)."""
        if not self._Answers(data, utime):
            self._counts["ignored_commands"] += 1
            return
        self._Take(data, time.perf_counter())
        self._Step(self._Driven(self._command))
        self._Publish()
        self._next_tick = time.perf_counter() + self._T

    def _Answers(self, data: bytes, utime: int) -> bool:
        if data == self._last_taken:
            return False  # a duplicate of the command taken last
        if self._robot.name == "iiwa":  # its utime is the status time it answers
            return round(utime / self._period_us) == self._k
        return True  # the Panda's utime is the wall clock (see the module)

    def _Take(self, data: bytes, now: float) -> None:
        self._command[:] = self._decoder.tau
        self._last_command, self._last_taken = now, data
        self._counts["commands"] += 1
        self._hold_q = None

    def Poll(self) -> None:
        """Real time: a step each period (the command, or a hold); lockstep:
        the current status again each period (see the module)."""
        if self._stopped:
            return
        now = time.perf_counter()
        if self._first_status is None:
            self._first_status = self._next_tick = now
        if now < self._next_tick:
            return
        if self._lockstep:
            self._next_tick = now + self._T
            self._Publish()  # time waits for the command that answers it
            return
        self._next_tick = max(self._next_tick + self._T, now - self._T)
        fresh = (
            self._last_command is not None and now - self._last_command <= self._expiry
        )
        self._Step(self._Driven(self._command) if fresh else self._Hold())
        self._Publish()

    def Run(self, duration: float = math.inf) -> None:
        """Alternates LCM and :meth:`Poll` until stopped or ``duration``."""
        wait = 1 if self._lockstep else 0
        while not self._stopped and self.time < duration - 1e-12:
            self._lcm.HandleSubscriptions(wait)
            self.Poll()
            if not self._lockstep:
                remaining = self._next_tick - time.perf_counter()
                if remaining > 2e-4:
                    time.sleep(remaining - 1.5e-4)

    def _Driven(self, command: np.ndarray) -> np.ndarray:
        """The Panda's filter and rate limit on a command (none for the iiwa)."""
        if self._alpha == 1.0 and math.isinf(self._max_step):
            return command
        target = self._filtered + self._alpha * (command - self._filtered)
        step = np.clip(target - self._filtered, -self._max_step, self._max_step)
        if np.any(step != target - self._filtered):
            self._counts["rate_limited_ticks"] += 1
        self._filtered = self._filtered + step
        return self._filtered

    def _Hold(self) -> np.ndarray:
        q = self._plant.GetPositions(self._plant_context)
        v = self._plant.GetVelocities(self._plant_context)
        if self._hold_q is None:
            self._hold_q = q.copy()
            self._counts["holds"] += 1
            if self._first_hold_time is None:
                self._first_hold_time = self.time
        self._counts["hold_ticks"] += 1
        if self._robot.name == "panda":
            return -PANDA_DAMPING * v
        return HOLD_KP * (self._hold_q - q) - HOLD_KD * v

    def _Step(self, torque: np.ndarray) -> None:
        self._torque.FixValue(self._root, torque)
        t_next = (self._k + 1) * self._T
        while self._changes and self._changes[0][0] <= t_next:
            t_change, f = self._changes.pop(0)
            self._simulator.AdvanceTo(t_change)
            f(self._plant, self._plant_context)
        self._simulator.AdvanceTo(t_next)
        self._k += 1
        self._counts["steps"] += 1
        applied = self._applied.Eval(self._root)
        if np.any(np.abs(applied) >= self._limit * (1 - 1e-12)):
            self._counts["clipped_ticks"] += 1

    def _Publish(self) -> None:
        if self._published == self._k:
            self._counts["repeated_statuses"] += 1
        self._published = self._k
        plant, context = self._plant, self._plant_context
        data = self._encoder.Encode(
            self.time,
            plant.GetPositions(context),
            plant.GetVelocities(context),
            self._command,
            self._applied.Eval(self._root),
        )
        self._lcm.Publish(self._robot.status_channel, data)

    def Report(self) -> dict:
        """The driver's own report: what it did and which guards acted."""
        return {
            "robot": self._robot.name,
            "mode": "lockstep" if self._lockstep else "realtime",
            "status": self.status,
            "message": self.message,
            "time": self.time,
            **self._counts,
            "first_hold_time": self._first_hold_time,
        }


def RunSimulatedRobot(
    setup: HardwareSetup,
    lcm: DrakeLcm | None = None,
    *,
    lockstep: bool = False,
    duration: float = math.inf,
    low_pass_hz: float = 30.0,
    rate_limit: float = 1000.0,
    on_ready: typing.Callable[[SimulatedRobot], None] | None = None,
) -> SimulatedRobot:
    """Runs a simulated robot on ``lcm`` (default: ``setup.lcm_url``) until
    its :meth:`~SimulatedRobot.Stop`, an abort, or ``duration`` of simulated
    time; returns it (its :meth:`~SimulatedRobot.Report`). ``on_ready`` is
    called once it is built, before its first status (e.g. to install a
    signal handler that stops it)."""
    if lcm is None:
        lcm = DrakeLcm(setup.lcm_url)
    robot = SimulatedRobot(
        setup, lcm, lockstep=lockstep, low_pass_hz=low_pass_hz, rate_limit=rate_limit
    )
    if on_ready is not None:
        on_ready(robot)
    robot.Run(duration)
    return robot
