"""The composition root: ``build_loop`` gives each design the loop its parts
make when wired by hand (the design's own controller class, from the same
plant, regressor and θ̂(0), wrapped in the scenario's faults, through
``ConnectClosedLoop``), bit for bit, continuous, sampled and faulty; and
``MakeClosedLoop``'s loop is ``build_loop``'s."""

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder

from blf_drake import MakeClosedLoop, build_loop, load_scenario, prepare
from blf_drake.model.arms import scaled_model_context
from blf_drake.systems.barrier_filter import ControlBarrierFilter
from blf_drake.systems.baselines import ComputedTorqueController
from blf_drake.systems.controller import ConstrainedAdaptiveController
from blf_drake.systems.diagram import ConnectClosedLoop, MakeArmPlant, MakeRegressor
from blf_drake.systems.faults import FaultyController
from blf_drake.systems.sample_hold import SampledTorqueController
from blf_drake.systems.sampled import (
    SampledConstrainedAdaptiveController,
    SampledSlotineLiController,
)
from blf_drake.systems.simulation import Simulate
from blf_drake.systems.slotine_li import SlotineLiController

DURATION = 0.4


def hand_controller(prepared, design, plant, Y, theta0):
    """The controller of ``design``, chosen and built here, not by the root."""
    T = prepared.sample_period
    if design in prepared.designs:
        args = (plant, Y, prepared.designs[design], prepared.gains, theta0)
        if T > 0:
            return SampledConstrainedAdaptiveController(*args, T)
        return ConstrainedAdaptiveController(*args)
    gains = prepared.baselines[design]
    if design == "slotine_li":
        if T > 0:
            return SampledSlotineLiController(plant, Y, gains, theta0, T)
        return SlotineLiController(plant, Y, gains, theta0)
    context = scaled_model_context(plant, gains.model_scale)
    theta = Y.parameters(context)
    if design == "cbf_qp":
        controller = ControlBarrierFilter(plant, context, gains, prepared.Delta, theta)
    else:
        assert design in ("idc_exact", "idc_nominal")
        controller = ComputedTorqueController(plant, context, gains, theta)
    return SampledTorqueController(controller, T) if T > 0 else controller


def hand_loop(prepared, design):
    s = prepared.scenario
    builder = DiagramBuilder()
    plant = MakeArmPlant(builder, s.arm_source())
    Y = MakeRegressor(plant, s.regressor)
    theta0 = s.theta_hat0_scale * Y.parameters(plant.CreateDefaultContext())
    controller = hand_controller(prepared, design, plant, Y, theta0)
    if prepared.faults.active:
        controller = FaultyController(controller, prepared.faults)
    gain_design = prepared.designs.get(design)
    return ConnectClosedLoop(
        builder,
        plant,
        controller,
        prepared.trajectory,
        name=design,
        Delta=prepared.Delta,
        stop_at_barrier=gain_design is not None and gain_design.constrains_error,
        log_analysis=gain_design is not None,
    )


def simulate(prepared, loop):
    return Simulate(loop, DURATION, prepared.q0, prepared.v0, prepared.integrator)


def assert_same_run(a, b):
    assert (a.status, a.steps) == (b.status, b.steps)
    for name in ("t", "q", "v", "tau", "theta_hat", "e", "V", "Vdot"):
        x, y = getattr(a, name), getattr(b, name)
        if x is None:
            assert y is None, name
        else:
            np.testing.assert_array_equal(x, y, err_msg=name)


def compare_scenario(variant):
    s = load_scenario("compare")
    s.duration = 1.0
    if variant == "sampled":
        s.controller.sample_period = 0.002
    elif variant == "faults":
        s.faults.noise_q = 1e-4
        s.faults.torque_limit = [5.0, 1.2]
        s.faults.true_theta_scale = [1.3]
    return prepare(s)


@pytest.fixture(scope="module", params=["continuous", "sampled", "faults"])
def prepared(request):
    return compare_scenario(request.param)


DESIGNS = ["log", "tan", "const", "idc_exact", "idc_nominal", "slotine_li", "cbf_qp"]


@pytest.mark.parametrize("design", DESIGNS)
def test_build_loop_is_the_hand_wired_loop(prepared, design):
    loop = build_loop(prepared, design)
    expected = hand_loop(prepared, design)
    assert type(loop.controller) is type(expected.controller)
    assert loop.name == design
    np.testing.assert_array_equal(loop.Delta, prepared.Delta)
    assert loop.stop_at_barrier == (design in ("log", "tan"))
    assert sorted(loop.loggers) == sorted(expected.loggers)
    assert_same_run(simulate(prepared, loop), simulate(prepared, expected))


@pytest.mark.parametrize(("scenario", "design"), [("paper", "tan"), ("iiwa14", "log")])
def test_make_closed_loop_is_build_loop(scenario, design):
    s = load_scenario(scenario)
    s.duration = DURATION
    prepared = prepare(s)
    loop = MakeClosedLoop(
        s.arm_source(),
        prepared.trajectory,
        prepared.designs[design],
        prepared.gains,
        regressor=s.regressor,
        theta_hat0_scale=s.theta_hat0_scale,
    )
    assert_same_run(
        simulate(prepared, loop), simulate(prepared, build_loop(prepared, design))
    )


def test_build_loop_refuses_what_the_scenario_does_not_have():
    prepared = prepare(load_scenario("paper"))
    with pytest.raises(ValueError, match=r"design 'cbf_qp': not a design of the"):
        build_loop(prepared, "cbf_qp")
    with pytest.raises(ValueError, match=r"design 'pid': not a design"):
        build_loop(prepared, "pid")
    compare = prepare(load_scenario("compare"))
    with pytest.raises(ValueError, match="desired_regressor is for log, tan, const"):
        build_loop(compare, "slotine_li", desired_regressor=lambda t: None)
