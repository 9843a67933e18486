"""The bench's closed loops: how they are built, simulated and timed.

Each arm runs its scenario's trajectory under (a) this project's controller
(tan design, the scenario's gains, Yd from a
:class:`~blf_drake.model.desired_regressor.DesiredRegressorTable`, no loggers),
(b) Drake's C++ ``InverseDynamicsController`` on an exact copy of the plant
(kp = 100, kd = 20, ki = 0, qd'' fed forward from the same
``DesiredTrajectorySource``), (c) the plant alone at zero torque and (d) the
Python floor: :class:`PythonFloorController`, the cheapest controller
written in Python with the same ports (it reads its three inputs, so the
trajectory source runs as in (a) and (b), and writes a constant τ), under
each of :data:`INTEGRATORS`. One row per arm and integrator compares their
wall and CPU times, integrator steps and derivative evaluations, and says
whether run (a) is a valid timing: a run that ended past the barrier (or
not finite) timed a diverged simulation, not the controller.

The four cases run as (a), (b), (d), (c) in interleaved rounds, after one
untimed run of each, every round's runs cut in :data:`~.slices.SLICES`
slices taken in turn (:mod:`blf_drake.bench.slices`: the contestants see
the machine at the same moments); every ratio is the median of the
rounds' ratios (:mod:`.loop_ratios`). Long cases are repeated as the short
ones are (at least five rounds).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.controllers import InverseDynamicsController
from pydrake.systems.framework import BasicVector, Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource

from blf_drake.bench.loop_ratios import compare_rounds
from blf_drake.bench.rounds import Stopwatch
from blf_drake.bench.slices import SLICES, interleave_slices, slice_boundaries
from blf_drake.model.arms import ArmSource, add_arm
from blf_drake.model.desired_regressor import DesiredRegressorTable
from blf_drake.model.dynamics import inverse_dynamics
from blf_drake.model.trajectories import DesiredTrajectory
from blf_drake.scenario import PreparedScenario, build_loop
from blf_drake.systems.controller import DeclareControllerInputPorts
from blf_drake.systems.diagram import ClosedLoop, ConnectClosedLoop, MakeArmPlant
from blf_drake.systems.integrators import IntegratorSettings
from blf_drake.systems.trajectory_source import DesiredTrajectorySource

INTEGRATORS = {
    "rk3_error_control_1e-6": IntegratorSettings("runge_kutta3", 1e-6, 1e-3, True),
    "rk2_fixed_1kHz": IntegratorSettings("runge_kutta2", 1e-6, 1e-3, False),
}
DESIGN = "tan"
#: Drake's inverse-dynamics controller gains (ki = 0).
IDC_KP, IDC_KD = 100.0, 20.0


def make_drake_idc_loop(
    arm: str | ArmSource, trajectory: DesiredTrajectory
) -> tuple[Diagram, MultibodyPlant]:
    """The arm under Drake's InverseDynamicsController on an exact model."""
    builder = DiagramBuilder()
    plant = MakeArmPlant(builder, arm)
    model = MultibodyPlant(0.0)
    add_arm(model, arm)
    model.Finalize()
    n = plant.num_velocities()
    idc = builder.AddNamedSystem(
        "controller",
        InverseDynamicsController(
            model,
            kp=np.full(n, IDC_KP),
            ki=np.zeros(n),
            kd=np.full(n, IDC_KD),
            has_reference_acceleration=True,
        ),
    )
    source = builder.AddNamedSystem(
        "desired_trajectory", DesiredTrajectorySource(trajectory)
    )
    builder.Connect(plant.get_state_output_port(), idc.get_input_port_estimated_state())
    builder.Connect(
        source.GetOutputPort("desired_state"), idc.get_input_port_desired_state()
    )
    builder.Connect(
        source.GetOutputPort("desired_acceleration"),
        idc.get_input_port_desired_acceleration(),
    )
    _check_identity_actuation(plant)
    builder.Connect(idc.get_output_port_control(), plant.get_actuation_input_port())
    return builder.Build(), plant


class PythonFloorController(LeafSystem):
    """The cheapest Python controller in the loop: reads its inputs, writes τ0.

    .. pydrake_system::

        name: PythonFloorController
        input_ports:
        - estimated_state
        - desired_state
        - desired_acceleration
        output_ports:
        - generalized_force

    ``generalized_force`` is the constant ``tau``; the three inputs are
    evaluated first, as any controller must, so that what feeds them runs.
    What a Python controller costs beyond this is its own work.
    """

    def __init__(self, tau: np.ndarray):
        super().__init__()
        tau = np.asarray(tau, dtype=float).copy()
        inputs = DeclareControllerInputPorts(self, tau.size)

        def calc(context, output):
            for port in inputs:
                port.Eval(context)
            output.SetFromVector(tau)

        self.DeclareVectorOutputPort(
            "generalized_force",
            BasicVector(tau.size),
            calc,
            prerequisites_of_calc={port.ticket() for port in inputs},
        )


def make_python_floor_loop(
    arm: str | ArmSource, trajectory: DesiredTrajectory, q0: np.ndarray
) -> tuple[Diagram, MultibodyPlant]:
    """The arm under :class:`PythonFloorController` holding τ = G(q0), the
    gravity torque of the initial pose (the arm stays near it)."""
    builder = DiagramBuilder()
    plant = MakeArmPlant(builder, arm)
    n = plant.num_velocities()
    gravity = inverse_dynamics(
        plant, plant.CreateDefaultContext(), q0, np.zeros(n), np.zeros(n)
    )
    loop = ConnectClosedLoop(
        builder,
        plant,
        PythonFloorController(gravity),
        trajectory,
        log_period=None,
        name="python_floor",
        Delta=np.full(n, np.inf),
        stop_at_barrier=False,
    )
    return loop.diagram, plant


def make_plant_only(arm: str | ArmSource) -> tuple[Diagram, MultibodyPlant]:
    """The arm alone, at zero actuation."""
    builder = DiagramBuilder()
    plant = MakeArmPlant(builder, arm)
    zero = builder.AddNamedSystem(
        "zero_torque", ConstantVectorSource(np.zeros(plant.num_actuators()))
    )
    builder.Connect(zero.get_output_port(), plant.get_actuation_input_port())
    return builder.Build(), plant


def _check_identity_actuation(plant: MultibodyPlant) -> None:
    # The IDC outputs generalized forces; the plant takes actuator inputs.
    B = plant.MakeActuationMatrix()
    if not np.array_equal(B, np.eye(B.shape[0])):
        raise ValueError("the bench arms must have actuators in velocity order")


def simulate_once(
    diagram: Diagram,
    plant: MultibodyPlant,
    q0: np.ndarray,
    v0: np.ndarray,
    duration: float,
    integrator: IntegratorSettings,
) -> tuple[dict, Simulator]:
    """Wall and CPU time of Initialize + AdvanceTo (``wall_s``, ``cpu_s``),
    steps and derivative evaluations: a :class:`_LoopRun` in one slice."""
    run = _LoopRun(diagram, plant, q0, v0, duration, integrator, None, 1)
    with Stopwatch() as clock:
        run.advance(0)
    stats = {"wall_s": clock.wall_s, "cpu_s": clock.cpu_s, **run.finish()}
    return stats, run.simulator


def error_over_delta(loop: ClosedLoop, simulator: Simulator) -> float:
    """max |e_i|/Δ_i at the end of the run (≥ 1: it ended past the barrier).

    Only the end: a monitor at every step would cost (a) 5 to 30 % more
    (measured) and (b) has none.
    """
    controller = loop.controller
    context = controller.GetMyContextFromRoot(simulator.get_context())
    e = controller.GetOutputPort("tracking_error").Eval(context)
    return float(np.max(np.abs(e) / controller.design.Delta))


def timing_validity(final_error_over_delta: float) -> tuple[bool, str]:
    """(valid, reason): is a run that ended at this max |e_i|/Δ_i a timing?

    A run past the barrier (≥ 1) or not finite was a diverged simulation
    (DRAKE-NOTES, "Simulating near the barrier"): its wall time measures
    the divergence, not the controller.
    """
    if not math.isfinite(final_error_over_delta):
        return False, f"diverged: |e|/Δ = {final_error_over_delta} at the end"
    if final_error_over_delta >= 1.0:
        return False, (
            f"diverged: |e|/Δ = {final_error_over_delta:.3g} ≥ 1 at the end "
            "(past the barrier)"
        )
    return True, ""


def bench_closed_loop(
    scenarios: dict[str, PreparedScenario],
    tables: dict[str, DesiredRegressorTable],
    duration: float,
    rounds: int | Callable[[float], int],
    slices: int = SLICES,
) -> list[dict]:
    """One row per arm and integrator: (a), (b), (d), (c) side by side.

    The four cases run in interleaved rounds of ``slices`` slices each
    (:mod:`blf_drake.bench.slices`: a warm-up run of each in one slice,
    then ``rounds`` rounds, a count or a function of the warm-up's
    seconds); each ratio is the median of the rounds' ratios. Steps and
    derivative evaluations are the warm-up's (a run in one piece, as a
    user runs it); each slice boundary may end one error-controlled step
    early (``slice_steps_added_*``: how many the cut added).
    """
    rows = []
    count = len(slice_boundaries(duration, slices))
    for arm, prepared in scenarios.items():
        source = prepared.scenario.arm_source()
        loop = build_loop(
            prepared, DESIGN, log_period=None, desired_regressor=tables[arm]
        )
        cases = {
            "this": (loop.diagram, loop.plant),
            "drake_idc": make_drake_idc_loop(source, prepared.trajectory),
            "python_floor": make_python_floor_loop(
                source, prepared.trajectory, prepared.q0
            ),
            "plant_only": make_plant_only(source),
        }
        for integrator_name, integrator in INTEGRATORS.items():
            timed = {
                name: functools.partial(
                    _LoopRun,
                    *built,
                    prepared.q0,
                    prepared.v0,
                    duration,
                    integrator,
                    loop if name == "this" else None,
                )
                for name, built in cases.items()
            }
            entries, warm = interleave_slices(timed, rounds, count)
            error_ratio = entries[-1]["results"]["this"]["error_over_delta"]
            row = {
                "arm": arm,
                "integrator": integrator_name,
                "scenario": prepared.scenario.name,
                "duration_s": duration,
                "repetitions": len(entries),
                "slices": count,
            }
            row.update(compare_rounds(entries, duration, warm))
            valid, reason = timing_validity(error_ratio)
            row.update(
                final_error_over_delta=error_ratio, valid=valid, invalid_reason=reason
            )
            rows.append(row)
    return rows


class _LoopRun:
    """One run of a case in slices (a :class:`~blf_drake.bench.slices.SlicedRun`):
    the Simulator made with ``integrator`` and the plant at (q0, v0); slice
    k advances it to the k-th of ``slice_boundaries(duration, slices)``,
    the first ``Initialize`` too; ``finish`` reads the steps, derivative
    evaluations and, with ``loop`` (case (a)), ``error_over_delta``."""

    def __init__(
        self,
        diagram: Diagram,
        plant: MultibodyPlant,
        q0: np.ndarray,
        v0: np.ndarray,
        duration: float,
        integrator: IntegratorSettings,
        loop: ClosedLoop | None,
        slices: int,
    ):
        self.simulator = simulator = Simulator(diagram)
        ApplySimulatorConfig(integrator.to_simulator_config(), simulator)
        context = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
        plant.SetPositions(context, q0)
        plant.SetVelocities(context, v0)
        self.loop = loop
        self.boundaries = slice_boundaries(duration, slices)

    def advance(self, k: int) -> None:
        if k == 0:
            self.simulator.Initialize()
        self.simulator.AdvanceTo(self.boundaries[k])

    def finish(self) -> dict:
        simulator = self.simulator
        stats = {
            "steps": simulator.get_num_steps_taken(),
            "derivative_evaluations": (
                simulator.get_integrator().get_num_derivative_evaluations()
            ),
        }
        if self.loop is not None:
            stats["error_over_delta"] = error_over_delta(self.loop, simulator)
        return stats
