"""The composition root: a prepared scenario and a design in, a closed-loop
Diagram out (plant, trajectory source, controller, faults, loggers, Meshcat).

Every design's loop is built by :func:`build_loop`, through the same
:func:`blf_drake.systems.diagram.AssembleClosedLoop` that
:func:`~blf_drake.systems.diagram.MakeClosedLoop` uses. Designs differ only
in their controller, which :data:`CONTROLLERS` names by the design's family
(the paper's law for log, tan and const; each baseline by its name) and by
whether the scenario samples the controller; the scenario's faults wrap
whichever it is.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import System

from blf_drake.model.arms import scaled_model_context
from blf_drake.scenario.prepared import PreparedScenario
from blf_drake.systems.barrier_filter import ControlBarrierFilter
from blf_drake.systems.baselines import ComputedTorqueController
from blf_drake.systems.controller import ConstrainedAdaptiveController
from blf_drake.systems.diagram import AssembleClosedLoop, ClosedLoop
from blf_drake.systems.faults import FaultyController
from blf_drake.systems.sample_hold import SampledTorqueController
from blf_drake.systems.sampled import (
    SampledConstrainedAdaptiveController,
    SampledSlotineLiController,
)
from blf_drake.systems.slotine_li import SlotineLiController


@dataclasses.dataclass(frozen=True)
class ControllerParts:
    """What a controller is built from: the scenario, the design's name, the
    loop's plant, its regressor and θ̂(0), and a precomputed Yd(t) (the
    paper's designs only)."""

    prepared: PreparedScenario
    design: str
    plant: MultibodyPlant
    regressor: object
    theta_hat0: np.ndarray
    desired_regressor: Callable[[float], np.ndarray] | None

    @property
    def period(self) -> float:
        return self.prepared.sample_period

    def baseline_model(self):
        """(the context of the baseline's model of the arm, its θ): the
        identified arm where θ̂(0) is identified, else the nominal one scaled."""
        identified = self.prepared.identified
        if identified is not None:
            context = identified.context(self.plant)
        else:
            gains = self.prepared.baselines[self.design]
            context = scaled_model_context(self.plant, gains.model_scale)
        return context, self.regressor.parameters(context)


def _paper(p: ControllerParts) -> System:
    return ConstrainedAdaptiveController(
        p.plant,
        p.regressor,
        p.prepared.designs[p.design],
        p.prepared.gains,
        p.theta_hat0,
        desired_regressor=p.desired_regressor,
    )


def _paper_sampled(p: ControllerParts) -> System:
    return SampledConstrainedAdaptiveController(
        p.plant,
        p.regressor,
        p.prepared.designs[p.design],
        p.prepared.gains,
        p.theta_hat0,
        p.period,
        desired_regressor=p.desired_regressor,
    )


def _slotine_li(p: ControllerParts) -> System:
    gains = p.prepared.baselines[p.design]
    return SlotineLiController(p.plant, p.regressor, gains, p.theta_hat0)


def _slotine_li_sampled(p: ControllerParts) -> System:
    gains = p.prepared.baselines[p.design]
    return SampledSlotineLiController(
        p.plant, p.regressor, gains, p.theta_hat0, p.period
    )


def _computed_torque(p: ControllerParts) -> System:
    context, theta = p.baseline_model()
    gains = p.prepared.baselines[p.design]
    return ComputedTorqueController(p.plant, context, gains, theta)


def _barrier_filter(p: ControllerParts) -> System:
    context, theta = p.baseline_model()
    gains = p.prepared.baselines[p.design]
    return ControlBarrierFilter(p.plant, context, gains, p.prepared.Delta, theta)


def _held(make: Callable[[ControllerParts], System]):
    """A controller without adaptation, its τ sampled and held."""
    return lambda p: SampledTorqueController(make(p), p.period)


#: (design family, sampled) → the controller's builder. The family of log,
#: tan and const is ``paper``; a baseline's is its name.
CONTROLLERS: dict[tuple[str, bool], Callable[[ControllerParts], System]] = {
    ("paper", False): _paper,
    ("paper", True): _paper_sampled,
    ("slotine_li", False): _slotine_li,
    ("slotine_li", True): _slotine_li_sampled,
    ("idc_exact", False): _computed_torque,
    ("idc_exact", True): _held(_computed_torque),
    ("idc_nominal", False): _computed_torque,
    ("idc_nominal", True): _held(_computed_torque),
    ("cbf_qp", False): _barrier_filter,
    ("cbf_qp", True): _held(_barrier_filter),
}


def design_family(prepared: PreparedScenario, design: str) -> str:
    """``paper`` for a gain design of the paper's law, else the design's name."""
    return "paper" if design in prepared.designs else design


def build_loop(
    prepared: PreparedScenario,
    design: str,
    *,
    log_period: float | None = 1e-3,
    meshcat=None,
    desired_regressor: Callable[[float], np.ndarray] | None = None,
    logged=None,
) -> ClosedLoop:
    """The closed loop of one design of a prepared scenario.

    ``desired_regressor`` (t ↦ Yd(t)) is for the paper's designs only;
    ``log_period``, ``meshcat`` and ``logged`` are as in
    :func:`blf_drake.systems.diagram.ConnectClosedLoop`.
    """
    family = design_family(prepared, design)
    make = CONTROLLERS.get((family, prepared.sample_period > 0))
    if make is None or (family != "paper" and design not in prepared.baselines):
        raise ValueError(
            f"design '{design}': not a design of the scenario "
            f"({', '.join(prepared.design_names)})"
        )
    if desired_regressor is not None and family != "paper":
        raise ValueError(f"design '{design}': desired_regressor is for log, tan, const")

    def make_controller(plant, regressor, theta_hat0):
        controller = make(
            ControllerParts(
                prepared, design, plant, regressor, theta_hat0, desired_regressor
            )
        )
        if prepared.faults.active:
            return FaultyController(controller, prepared.faults)
        return controller

    gain_design = prepared.designs.get(design)
    s = prepared.scenario
    return AssembleClosedLoop(
        s.arm_source(),
        prepared.trajectory,
        make_controller,
        regressor=s.regressor,
        theta_hat0=prepared.theta_hat0,
        theta_hat0_scale=s.theta_hat0_scale,
        log_period=log_period,
        log_analysis=gain_design is not None,
        name=design,
        Delta=prepared.Delta,
        stop_at_barrier=gain_design is not None and gain_design.constrains_error,
        meshcat=meshcat,
        logged=logged,
    )
