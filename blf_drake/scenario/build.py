"""The composition root: a prepared scenario and a design in, a closed-loop
Diagram out (plant, trajectory source, controller, loggers, Meshcat)."""

from pydrake.systems.framework import DiagramBuilder

from blf_drake import baselines, sample_hold, sampled
from blf_drake.controller import ConstrainedAdaptiveController
from blf_drake.diagram import (
    ClosedLoop,
    ConnectClosedLoop,
    MakeArmPlant,
    MakeClosedLoop,
    MakeRegressor,
)
from blf_drake.faults import (
    FaultyController,
)
from blf_drake.scenario.prepared import PreparedScenario


def build_loop(prepared: PreparedScenario, design: str, **kwargs) -> ClosedLoop:
    """The closed loop of one design of a prepared scenario."""
    if (
        design in prepared.baselines
        or prepared.sample_period > 0
        or prepared.faults.active
    ):
        return _build_other_loop(prepared, design, **kwargs)
    s = prepared.scenario
    return MakeClosedLoop(
        s.arm_source(),
        prepared.trajectory,
        prepared.designs[design],
        prepared.gains,
        regressor=s.regressor,
        theta_hat0_scale=s.theta_hat0_scale,
        **kwargs,
    )


def _build_other_loop(
    prepared: PreparedScenario,
    design: str,
    *,
    log_period: float | None = 1e-3,
    meshcat=None,
    desired_regressor=None,
) -> ClosedLoop:
    """A baseline's loop, or any design's with a sampled controller or faults.

    ``desired_regressor`` (t ↦ Yd(t)) is for the paper's designs only.
    """
    s = prepared.scenario
    builder = DiagramBuilder()
    plant = MakeArmPlant(builder, s.arm_source())
    regressor = MakeRegressor(plant, s.regressor)
    theta_hat0 = s.theta_hat0_scale * regressor.parameters(plant.CreateDefaultContext())
    controller = _make_controller(
        prepared, design, plant, regressor, theta_hat0, desired_regressor
    )
    if prepared.faults.active:
        controller = FaultyController(controller, prepared.faults)
    gain_design = prepared.designs.get(design)
    return ConnectClosedLoop(
        builder,
        plant,
        controller,
        prepared.trajectory,
        log_period=log_period,
        log_analysis=gain_design is not None,
        name=design,
        Delta=prepared.Delta,
        stop_at_barrier=gain_design is not None and gain_design.constrains_error,
        meshcat=meshcat,
    )


def _make_controller(
    prepared: PreparedScenario,
    design: str,
    plant,
    regressor,
    theta_hat0,
    desired_regressor=None,
):
    """The controller of ``design``, sampled if the scenario says so."""
    period = prepared.sample_period
    if design in prepared.designs:
        args = (plant, regressor, prepared.designs[design], prepared.gains, theta_hat0)
        table = {"desired_regressor": desired_regressor}
        if period > 0:
            return sampled.SampledConstrainedAdaptiveController(*args, period, **table)
        return ConstrainedAdaptiveController(*args, **table)
    if desired_regressor is not None:
        raise ValueError(f"design '{design}': desired_regressor is for log, tan, const")
    gains = prepared.baselines[design]
    if design == "slotine_li" and period > 0:
        return sampled.SampledSlotineLiController(
            plant, regressor, gains, theta_hat0, period
        )
    controller = baselines.MakeBaselineController(
        design, plant, regressor, gains, Delta=prepared.Delta, theta_hat0=theta_hat0
    )
    return (
        sample_hold.SampledTorqueController(controller, period)
        if period > 0
        else controller
    )
