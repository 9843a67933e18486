"""Builders that wire the closed loop: arm, desired trajectory, controller.

    desired_trajectory ──desired_state, desired_acceleration──▶ controller
    plant ──state──▶ controller ──generalized_force──▶ plant (actuation)

Analysis signals are logged with Drake's ``VectorLogSink`` at a fixed
period (1 ms by default), fine enough for the metrics.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable, Sequence

import numpy as np
from pydrake.geometry import Meshcat, MeshcatVisualizer, MeshcatVisualizerParams, Role
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.systems.framework import Context, Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import MatrixGain, VectorLogSink

from blf_drake.law.barriers import GainDesign
from blf_drake.law.control_law import ControlGains
from blf_drake.model import paper_regressor, regressor
from blf_drake.model.arms import ArmSource, add_arm, check_arm
from blf_drake.model.trajectories import DesiredTrajectory
from blf_drake.systems.controller import ConstrainedAdaptiveController
from blf_drake.systems.trajectory_source import DesiredTrajectorySource

#: Controller outputs logged for analysis, besides τ and θ̂.
ANALYSIS_PORTS = (
    "tracking_error",
    "filtered_error",
    "barrier_gain",
    "lyapunov_value",
    "lyapunov_rate",
)


@dataclasses.dataclass
class ClosedLoop:
    """A built closed-loop diagram and handles to its named parts.

    ``controller`` is any system with the ports of
    :class:`ConstrainedAdaptiveController` (``estimated_state``,
    ``desired_state``, ``desired_acceleration`` in, ``generalized_force``
    out); ``name`` names its design, ``Delta`` the error bounds the run is
    judged against, and ``stop_at_barrier`` whether crossing them must stop
    the run (a barrier design's gain is undefined past them).
    """

    diagram: Diagram
    plant: MultibodyPlant
    controller: LeafSystem
    trajectory_source: DesiredTrajectorySource
    loggers: dict[str, VectorLogSink]
    name: str
    Delta: np.ndarray
    stop_at_barrier: bool

    def tracking_error(self, root_context: Context) -> np.ndarray:
        """e = qd − q at a context of the diagram."""
        source, plant = self.trajectory_source, self.plant
        qd = source.GetOutputPort("desired_state").Eval(
            source.GetMyContextFromRoot(root_context)
        )[: plant.num_positions()]
        return qd - plant.GetPositions(plant.GetMyContextFromRoot(root_context))


def MakeArmPlant(builder: DiagramBuilder, arm: str | ArmSource) -> MultibodyPlant:
    """Adds a continuous-time plant of the arm (finalized) and a SceneGraph.

    ``arm``: a shipped model name, a model file, or an :class:`ArmSource`
    (e.g. Drake model directives with a package map).
    """
    plant, _ = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    plant.set_name("plant")
    add_arm(plant, arm)
    plant.Finalize()
    check_arm(plant)
    return plant


def MakeRegressor(plant: MultibodyPlant, kind: str):
    """The regressor called ``kind``: 'paper', 'automatic' or 'automatic_base'.

    The same (plant, kind) gives the same object while it is among the few
    most recent: building a JointTorqueRegressor (its AutoDiff plant, the
    base parameters' search) costs 0.1 to 1 s for a 7-dof arm, and a run's
    table and report ask for the scenario plant's again.
    """
    return _regressor(plant, kind)


@functools.lru_cache(maxsize=4)
def _regressor(plant: MultibodyPlant, kind: str):
    if kind == "paper":
        check_arm(plant, revolute_only=True)
        return paper_regressor.TwoLinkPaperRegressor(plant)
    if kind in ("automatic", "automatic_base"):
        return regressor.JointTorqueRegressor(plant, base=kind == "automatic_base")
    raise ValueError(
        f"regressor = '{kind}': choose one of 'paper', 'automatic', 'automatic_base'"
    )


def ConnectClosedLoop(
    builder: DiagramBuilder,
    plant: MultibodyPlant,
    controller: LeafSystem,
    trajectory: DesiredTrajectory,
    *,
    log_period: float | None = 1e-3,
    log_analysis: bool = True,
    name: str | None = None,
    Delta: np.ndarray | None = None,
    stop_at_barrier: bool | None = None,
    meshcat: Meshcat | None = None,
    logged: Sequence[str] | None = None,
) -> ClosedLoop:
    """Adds the trajectory source and loggers, connects the loop, builds it.

    For a :class:`ConstrainedAdaptiveController`, ``name``, ``Delta`` and
    ``stop_at_barrier`` come from its design; another controller (a
    baseline) must give them, and ``log_analysis`` only where it has the
    analysis ports. With ``meshcat`` the arm's illustration geometry is
    drawn there as it moves.

    Logged every ``log_period``: the plant's ``state``, the
    ``desired_state``, ``generalized_force`` and ``estimated_parameters``,
    and with ``log_analysis`` the :data:`ANALYSIS_PORTS`; ``logged`` names
    another selection of these (e.g. only ``state`` and
    ``estimated_parameters``, to time a run against).
    """
    if isinstance(controller, ConstrainedAdaptiveController):
        design = controller.design
        name = design.name if name is None else name
        Delta = design.Delta if Delta is None else Delta
        stop_at_barrier = (
            design.constrains_error if stop_at_barrier is None else stop_at_barrier
        )
    if name is None or Delta is None or stop_at_barrier is None:
        raise ValueError(
            "name, Delta and stop_at_barrier are needed for this controller"
        )
    builder.AddNamedSystem("controller", controller)
    source = builder.AddNamedSystem(
        "desired_trajectory", DesiredTrajectorySource(trajectory)
    )
    builder.Connect(
        plant.get_state_output_port(), controller.GetInputPort("estimated_state")
    )
    for port_name in ("desired_state", "desired_acceleration"):
        builder.Connect(
            source.GetOutputPort(port_name), controller.GetInputPort(port_name)
        )
    # τ is in velocity order; the actuation input is in actuator order.
    B = plant.MakeActuationMatrix()
    torque = controller.GetOutputPort("generalized_force")
    if not np.array_equal(B, np.eye(B.shape[0])):
        to_actuators = builder.AddNamedSystem("to_actuators", MatrixGain(B.T))
        builder.Connect(torque, to_actuators.get_input_port())
        torque = to_actuators.get_output_port()
    builder.Connect(torque, plant.get_actuation_input_port())

    loggers: dict[str, VectorLogSink] = {}
    if log_period is not None:
        sources = {
            "state": plant.get_state_output_port(),
            "desired_state": source.GetOutputPort("desired_state"),
        }
        if logged is None:
            logged = [
                "state",
                "desired_state",
                "generalized_force",
                "estimated_parameters",
                *(ANALYSIS_PORTS if log_analysis else ()),
            ]
        for signal in logged:
            port = (
                sources[signal]
                if signal in sources
                else controller.GetOutputPort(signal)
            )
            sink = builder.AddNamedSystem(
                f"log_{signal}", VectorLogSink(port.size(), log_period)
            )
            builder.Connect(port, sink.get_input_port())
            loggers[signal] = sink
    if meshcat is not None:
        MeshcatVisualizer.AddToBuilder(
            builder,
            builder.GetSubsystemByName("scene_graph"),
            meshcat,
            MeshcatVisualizerParams(role=Role.kIllustration),
        )
    diagram = builder.Build()
    diagram.set_name("closed_loop")
    return ClosedLoop(
        diagram,
        plant,
        controller,
        source,
        loggers,
        name,
        np.asarray(Delta, dtype=float),
        bool(stop_at_barrier),
    )


#: Builds a loop's controller from its plant, its regressor and θ̂(0).
ControllerMaker = Callable[[MultibodyPlant, object, np.ndarray], LeafSystem]


def AssembleClosedLoop(
    arm: str | ArmSource,
    trajectory: DesiredTrajectory,
    make_controller: ControllerMaker,
    *,
    regressor: str = "automatic",
    theta_hat0: np.ndarray | None = None,
    theta_hat0_scale: float = 0.0,
    log_period: float | None = 1e-3,
    log_analysis: bool = True,
    name: str | None = None,
    Delta: np.ndarray | None = None,
    stop_at_barrier: bool | None = None,
    meshcat: Meshcat | None = None,
    logged: Sequence[str] | None = None,
) -> ClosedLoop:
    """The one path every closed loop is built by: the arm's plant, its
    regressor called ``regressor`` and θ̂(0), the controller
    ``make_controller(plant, regressor, theta_hat0)`` returns, and the
    connections and loggers of :func:`ConnectClosedLoop`.

    θ̂(0) is ``theta_hat0`` if given, else ``theta_hat0_scale`` times the
    arm's own θ. ``name``, ``Delta`` and ``stop_at_barrier`` are as in
    :func:`ConnectClosedLoop`.
    """
    builder = DiagramBuilder()
    plant = MakeArmPlant(builder, arm)
    if trajectory.num_joints != plant.num_velocities():
        raise ValueError(
            f"the desired trajectory has {trajectory.num_joints} joints; the arm "
            f"has {plant.num_velocities()}"
        )
    Y = MakeRegressor(plant, regressor)
    if theta_hat0 is None:
        theta_hat0 = theta_hat0_scale * Y.parameters(plant.CreateDefaultContext())
    return ConnectClosedLoop(
        builder,
        plant,
        make_controller(plant, Y, theta_hat0),
        trajectory,
        log_period=log_period,
        log_analysis=log_analysis,
        name=name,
        Delta=Delta,
        stop_at_barrier=stop_at_barrier,
        meshcat=meshcat,
        logged=logged,
    )


def MakeClosedLoop(
    arm: str | ArmSource,
    trajectory: DesiredTrajectory,
    design: GainDesign,
    gains: ControlGains,
    *,
    regressor: str = "automatic",
    theta_hat0: np.ndarray | None = None,
    theta_hat0_scale: float = 0.0,
    log_period: float | None = 1e-3,
    log_analysis: bool = True,
    desired_regressor: Callable[[float], np.ndarray] | None = None,
    meshcat: Meshcat | None = None,
    logged: Sequence[str] | None = None,
) -> ClosedLoop:
    """Builds the closed loop of the arm under the paper's controller.

    θ̂(0) is ``theta_hat0`` if given, else ``theta_hat0_scale`` times the
    arm's true θ. ``log_period=None`` adds no loggers; ``log_analysis`` and
    ``logged`` choose what is logged (:func:`ConnectClosedLoop`).
    ``desired_regressor`` (t ↦ Yd(t)) replaces the online Yd; see the
    controller. With ``meshcat`` the arm's visual shapes are drawn there as
    it moves. A convenience over :func:`AssembleClosedLoop`, the path a
    scenario's loops take too (:func:`blf_drake.scenario.build_loop`).
    """

    def make_controller(plant, Y, theta_hat0):
        return ConstrainedAdaptiveController(
            plant, Y, design, gains, theta_hat0, desired_regressor=desired_regressor
        )

    return AssembleClosedLoop(
        arm,
        trajectory,
        make_controller,
        regressor=regressor,
        theta_hat0=theta_hat0,
        theta_hat0_scale=theta_hat0_scale,
        log_period=log_period,
        log_analysis=log_analysis,
        meshcat=meshcat,
        logged=logged,
    )
