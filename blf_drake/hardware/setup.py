"""A hardware run's inputs checked, and its parts built, before anything moves.

Refused first (:class:`~blf_drake.scenario.ScenarioError`, naming the field
and the value): a robot that is not one of :data:`~.messages.ROBOTS`, or not
the scenario's ``hardware.robot``; an arm whose joint count is not the
robot's; an LCM URL that does not parse (Drake's ``DrakeLcm`` prints an
error for one and goes on); a design that is not a barrier design; a
duration past the scenario's. The law is the scenario's own sampled
controller (:data:`blf_drake.scenario.build.CONTROLLERS`), sampled at the
robot's period, with the scenario's Yd table.
"""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np
from pydrake.multibody.plant import MultibodyPlant

from blf_drake.hardware.messages import ROBOTS, Robot
from blf_drake.model.arms import ArmSource
from blf_drake.scenario import PreparedScenario, Scenario, ScenarioError, prepare
from blf_drake.scenario.build import CONTROLLERS, ControllerParts
from blf_drake.scenario.hardware_check import check_hardware, robot_model_path
from blf_drake.scenario.physical import make_plant
from blf_drake.systems.diagram import MakeRegressor
from blf_drake.systems.sampled import SampledConstrainedAdaptiveController

#: LCM URLs the hardware path takes: ``memq://`` (one process) or
#: ``udpm://A.B.C.D:PORT`` with optional ``?key=value&…``.
_LCM_URL = re.compile(
    r"^(memq://|udpm://(\d{1,3})\.(\d{1,3})\.(\d{1,3})\.(\d{1,3}):(\d{1,5})"
    r"(\?[A-Za-z_]+=[^&=?]*(&[A-Za-z_]+=[^&=?]*)*)?)$"
)

#: LCM's default URL (Drake's default too).
DEFAULT_LCM_URL = "udpm://239.255.76.67:7667?ttl=0"


def check_lcm_url(url: str) -> str:
    """``url`` if it is a memq:// or udpm://IP:PORT URL, else a ScenarioError."""
    match = _LCM_URL.match(url)
    ok = match is not None
    if ok and url.startswith("udpm://"):
        octets = [int(match.group(i)) for i in range(2, 6)]
        port = int(match.group(6))
        ok = all(o <= 255 for o in octets) and 224 <= octets[0] <= 239
        ok = ok and 0 < port < 65536
    if not ok:
        raise ScenarioError(
            f"--lcm = '{url}': not an LCM URL (memq:// or "
            "udpm://MULTICAST_IP:PORT[?ttl=0])"
        )
    return url


def check_robot(name: str, scenario: Scenario) -> Robot:
    """The robot called ``name``, refused unless known and the scenario's."""
    if name not in ROBOTS:
        raise ScenarioError(f"--robot = '{name}': choose one of {', '.join(ROBOTS)}")
    check_hardware(scenario.hardware, scenario.folder)
    if scenario.hardware.robot and scenario.hardware.robot != name:
        raise ScenarioError(
            f"--robot = '{name}': the scenario's hardware.robot is "
            f"'{scenario.hardware.robot}'"
        )
    return ROBOTS[name]


def prepare_for_robot(scenario: Scenario, robot: Robot) -> PreparedScenario:
    """The scenario prepared with its controller sampled at the robot's
    period, refused unless the arm has the robot's joint count."""
    scenario = dataclasses.replace(
        scenario,
        controller=dataclasses.replace(scenario.controller, sample_period=robot.period),
    )
    prepared = prepare(scenario)
    n = prepared.plant.num_velocities()
    if n != robot.num_joints:
        raise ScenarioError(
            f"arm = '{scenario.arm or 'directives'}': {n} joints, but --robot "
            f"{robot.name} has {robot.num_joints}"
        )
    return prepared


def check_duration(prepared: PreparedScenario, duration: float | None) -> float:
    """The run's duration: the scenario's, or ``duration`` if within it."""
    s = prepared.scenario
    if duration is None:
        return s.duration
    if not (math.isfinite(duration) and 0 < duration <= s.duration):
        raise ScenarioError(
            f"--duration = {duration:g}: must be > 0 and within the scenario's "
            f"trajectory ({s.duration:g} s)"
        )
    return float(duration)


def check_barrier_design(prepared: PreparedScenario, design: str) -> None:
    gain = prepared.designs.get(design)
    if gain is None or not gain.constrains_error:
        barriers = [d for d, g in prepared.designs.items() if g.constrains_error]
        raise ScenarioError(
            f"--design = '{design}': not a barrier design of the scenario "
            f"(choose from {', '.join(barriers)}); on a robot only a design "
            "whose gain keeps |e_i| < Δ_i may run"
        )


@dataclasses.dataclass
class HardwareSetup:
    """What a hardware run (or a simulated robot) is made of."""

    prepared: PreparedScenario
    robot: Robot
    design: str | None
    duration: float
    lcm_url: str
    #: The arm with the robot's model of it: its gravity is the robot's.
    robot_plant: MultibodyPlant

    @property
    def period(self) -> float:
        return self.robot.period

    @property
    def robot_compensates_gravity(self) -> bool:
        return self.prepared.scenario.hardware.gravity == "robot"

    def MakeController(self) -> SampledConstrainedAdaptiveController:
        """The scenario's sampled law (its θ̂(0), Yd table and gains)."""
        prepared = self.prepared
        plant = prepared.plant
        regressor = MakeRegressor(plant, prepared.scenario.regressor)
        theta_hat0 = prepared.scenario.theta_hat0_scale * regressor.parameters(
            plant.CreateDefaultContext()
        )
        parts = ControllerParts(
            prepared,
            self.design,
            plant,
            regressor,
            theta_hat0,
            prepared.desired_regressor(self.duration),
        )
        return CONTROLLERS[("paper", True)](parts)


def robot_model_plant(prepared: PreparedScenario) -> MultibodyPlant:
    """The plant the robot computes its gravity on: ``hardware.robot_model``,
    else the scenario's arm (its default parameters are the nominal ones)."""
    hardware = prepared.scenario.hardware
    if not hardware.robot_model:
        return prepared.plant
    path = robot_model_path(hardware, prepared.scenario.folder)
    plant = make_plant(ArmSource(str(path.resolve())))
    if plant.num_velocities() != prepared.plant.num_velocities():
        raise ScenarioError(
            f"hardware.robot_model = '{hardware.robot_model}': "
            f"{plant.num_velocities()} joints, the arm has "
            f"{prepared.plant.num_velocities()}"
        )
    return plant


def MakeHardwareSetup(
    scenario: Scenario,
    robot: str,
    design: str | None = "tan",
    *,
    duration: float | None = None,
    lcm_url: str = DEFAULT_LCM_URL,
) -> HardwareSetup:
    """Every input checked (see the module), the parts built. ``design``
    None: a simulated robot's setup (no law)."""
    check_lcm_url(lcm_url)
    robot_ = check_robot(robot, scenario)
    prepared = prepare_for_robot(scenario, robot_)
    if design is not None:
        check_barrier_design(prepared, design)
    duration = check_duration(prepared, duration)
    return HardwareSetup(
        prepared, robot_, design, duration, lcm_url, robot_model_plant(prepared)
    )


def gravity_compensation(plant: MultibodyPlant, context, q: np.ndarray) -> np.ndarray:
    """G(q) of ``plant`` at its parameters in ``context``: the torque that
    holds the arm against gravity (−Drake's gravity generalized forces)."""
    plant.SetPositions(context, q)
    return -plant.CalcGravityGeneralizedForces(context)
