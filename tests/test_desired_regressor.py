"""The batched regressor against the AutoDiff one; the Yd table against Yd."""

from __future__ import annotations

from importlib.resources import files

import numpy as np
import pytest
from arms import driven_arm, random_serial_arm
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import DiagramBuilder

from blf_drake.bench.suite import random_revolute_arm
from blf_drake.model.desired_regressor import (
    BatchedJointTorqueRegressor,
    DesiredRegressorTable,
    calc_regressor_batch,
)
from blf_drake.model.dynamics import inverse_dynamics
from blf_drake.model.regressor import JointTorqueRegressor
from blf_drake.model.trajectories import DrakeTrajectory, SineRamp, cubic_through_knots
from blf_drake.scenario import build_loop, load_scenario, prepare
from blf_drake.systems.diagram import MakeArmPlant, MakeRegressor
from blf_drake.systems.integrators import IntegratorSettings

# Measured at 500 random off-grid times over 10 s at a 1 ms grid (paper and
# automatic_base regressors of the two-link arm, automatic_base of the iiwa14),
# max |table − Yd| / max |Yd|: cubic 0.6e-12 to 1.6e-12, linear 0.9e-6 to
# 1.7e-6. The bounds below leave a factor 30 to 60.
CUBIC_RTOL = 1e-10
LINEAR_RTOL = 1e-4


def load_model(file_name: str) -> MultibodyPlant:
    plant = MultibodyPlant(0.0)
    Parser(plant).AddModels(str(files("blf_drake.models") / file_name))
    plant.Finalize()
    return plant


ARMS = {
    "two_link": lambda: load_model("two_link_direct_drive.urdf"),
    "iiwa14": lambda: load_model("iiwa14.urdf"),
    "random_RP": lambda: random_serial_arm("RP", seed=1),
    "random_PRRP": lambda: random_serial_arm("PRRP", seed=2),
    "random_RRPRRR": lambda: random_serial_arm("RRPRRR", seed=3),
    "random_PPRPRP": lambda: random_serial_arm("PPRPRP", seed=6),
    # First joint on the world frame itself, no welded base.
    "random_on_world_R5": lambda: random_revolute_arm(5, seed=7),
    # Rotor inertias and gear ratios: reflected-inertia columns Y[i, r_i] = vd_i.
    "driven_arm": driven_arm,
    "random_RPRP_drives": lambda: random_serial_arm("RPRP", seed=8, drives=True),
}


def random_states(plant: MultibodyPlant, count: int, seed: int):
    rng = np.random.default_rng(seed)
    lower = np.maximum(plant.GetPositionLowerLimits(), -np.pi)
    upper = np.minimum(plant.GetPositionUpperLimits(), np.pi)
    n = plant.num_velocities()
    shape = (count, n)
    return (
        rng.uniform(lower, upper, shape),
        2 * rng.standard_normal(shape),
        rng.standard_normal(shape),
    )


@pytest.mark.parametrize("base", [False, True], ids=["full", "base"])
@pytest.mark.parametrize("arm", ARMS)
def test_batched_regressor_equals_autodiff_regressor(arm, base):
    plant = ARMS[arm]()
    regressor = JointTorqueRegressor(plant, base=base)
    q, v, vd = random_states(plant, 20, seed=21)
    batched = BatchedJointTorqueRegressor(regressor).calc(q, v, vd)
    autodiff = np.array(
        [regressor.calc_autodiff(*state) for state in zip(q, v, vd, strict=True)]
    )
    assert batched.shape == autodiff.shape
    scale = np.max(np.abs(autodiff))
    np.testing.assert_allclose(batched, autodiff, rtol=1e-10, atol=1e-10 * scale)


@pytest.mark.parametrize("arm", ["random_PRRP", "driven_arm"])
def test_batched_regressor_times_theta_is_inverse_dynamics(arm):
    """Independent of the AutoDiff path: Y θ against Drake's inverse dynamics,
    for the driven arm in a context with other rotor inertias and gear ratios."""
    plant = ARMS[arm]()
    context = plant.CreateDefaultContext()
    for k, index in enumerate(plant.GetJointActuatorIndices()):
        actuator = plant.get_joint_actuator(index)
        if actuator.default_reflected_inertia() > 0:
            actuator.SetRotorInertia(context, 3.0e-5 * (k + 1))
            actuator.SetGearRatio(context, 80.0 + 20.0 * k)
    regressor = JointTorqueRegressor(plant, base=True)
    theta = regressor.parameters(context)
    q, v, vd = random_states(plant, 10, seed=22)
    Y = calc_regressor_batch(regressor, q, v, vd)
    for k in range(len(q)):
        tau = inverse_dynamics(plant, context, q[k], v[k], vd[k])
        np.testing.assert_allclose(
            Y[k] @ theta, tau, rtol=1e-10, atol=1e-10 * np.linalg.norm(tau)
        )


@pytest.fixture(scope="module")
def paper():
    return prepare(load_scenario("paper"))


def scenario_regressor(arm: str, kind: str):
    return MakeRegressor(MakeArmPlant(DiagramBuilder(), arm), kind)


IIWA_TRAJECTORY = SineRamp(
    [0.8, 0.5, 0.7, 0.6, 0.9, 0.7, 1.0], [0.7, 0.9, 1.1, 0.8, 1.3, 1.0, 1.5], 0.3
)
CASES = {
    "two_link_paper": ("two_link_direct_drive", "paper"),
    "two_link_base": ("two_link_direct_drive", "automatic_base"),
    "iiwa14_base": ("iiwa14", "automatic_base"),
}


def case_setup(name: str, paper_trajectory):
    arm, kind = CASES[name]
    trajectory = IIWA_TRAJECTORY if arm == "iiwa14" else paper_trajectory
    return scenario_regressor(arm, kind), trajectory


@pytest.mark.parametrize("interpolation", ["cubic", "linear"])
@pytest.mark.parametrize("case", CASES)
def test_table_is_the_regressor_at_grid_points(paper, case, interpolation):
    regressor, trajectory = case_setup(case, paper.trajectory)
    table = DesiredRegressorTable(regressor, trajectory, 2.0, 1e-3, interpolation)
    assert len(table.times) == 2001
    assert table.times[-1] == 2.0
    for t in [*table.times[::37].tolist(), 2.0]:
        Yd = regressor.calc(*trajectory.Eval(t))
        # Up to rounding of t / h (the weights of the neighbours are ~1e-16).
        np.testing.assert_allclose(
            table(t), Yd, rtol=1e-13, atol=1e-13 * np.max(np.abs(Yd))
        )


@pytest.mark.parametrize(
    ("interpolation", "rtol"), [("cubic", CUBIC_RTOL), ("linear", LINEAR_RTOL)]
)
@pytest.mark.parametrize("case", CASES)
def test_table_interpolation_error_off_grid(paper, case, interpolation, rtol):
    regressor, trajectory = case_setup(case, paper.trajectory)
    duration = 3.0
    table = DesiredRegressorTable(regressor, trajectory, duration, 1e-3, interpolation)
    times = np.random.default_rng(23).uniform(0.0, duration, 200)
    exact = np.array([regressor.calc(*trajectory.Eval(t)) for t in times])
    looked_up = np.array([table(t) for t in times])
    error = np.max(np.abs(looked_up - exact)) / np.max(np.abs(exact))
    assert error < rtol


@pytest.mark.parametrize("interpolation", ["cubic", "linear"])
def test_batched_lookup_is_the_lookup(paper, interpolation):
    regressor, trajectory = case_setup("iiwa14_base", paper.trajectory)
    table = DesiredRegressorTable(regressor, trajectory, 2.0, 1e-3, interpolation)
    times = np.r_[0.0, np.random.default_rng(25).uniform(0.0, 2.0, 100), 2.0]
    np.testing.assert_allclose(
        table.at(times), [table(t) for t in times], rtol=0, atol=1e-15
    )
    with pytest.raises(ValueError, match=r"t = 2.5 s is outside"):
        table.at(np.array([1.0, 2.5]))


def test_a_repeated_lookup_returns_the_same_read_only_array(paper):
    """An integrator's last stage and its next step's first share a time."""
    regressor, trajectory = case_setup("two_link_paper", paper.trajectory)
    table = DesiredRegressorTable(regressor, trajectory, 2.0)
    first = table(0.5)
    assert table(0.5) is first
    with pytest.raises(ValueError, match="read-only"):
        first[0, 0] = 1.0
    np.testing.assert_array_equal(table(0.5 + 1e-4), table.at([0.5 + 1e-4])[0])
    np.testing.assert_array_equal(table(0.5), first)


def test_cubic_table_error_is_fourth_order(paper):
    regressor, trajectory = case_setup("two_link_paper", paper.trajectory)
    times = np.random.default_rng(24).uniform(0.0, 4.0, 300)
    exact = np.array([regressor.calc(*trajectory.Eval(t)) for t in times])

    def error(period):
        table = DesiredRegressorTable(regressor, trajectory, 4.0, period)
        return np.max(np.abs(np.array([table(t) for t in times]) - exact))

    # h⁴: halving the step divides the error by about 16.
    assert 10.0 < error(2e-3) / error(1e-3) < 25.0


def test_table_of_a_drake_trajectory():
    knots = np.array([[0.0, 0.0], [0.6, -0.4], [0.2, 0.9], [0.0, 0.0]])
    trajectory = DrakeTrajectory(cubic_through_knots([0.0, 1.0, 2.0, 3.0], knots))
    regressor = scenario_regressor("two_link_direct_drive", "automatic")
    table = DesiredRegressorTable(regressor, trajectory, 3.0, 1e-3)
    for t in (0.0, 0.5, 1.0, 2.999, 3.0):
        Yd = regressor.calc(*trajectory.Eval(t))
        np.testing.assert_allclose(
            table(t), Yd, rtol=1e-12, atol=1e-12 * np.max(np.abs(Yd))
        )


@pytest.mark.parametrize("t", [-1e-12, 2.0 + 1e-9, np.inf, np.nan])
def test_table_refuses_times_outside_its_range(paper, t):
    regressor, trajectory = case_setup("two_link_paper", paper.trajectory)
    table = DesiredRegressorTable(regressor, trajectory, 2.0)
    with pytest.raises(
        ValueError, match=r"outside the desired-regressor table's range \[0, 2.0\]"
    ):
        table(t)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"duration": 0.0}, "duration = 0.0: must be > 0"),
        ({"period": -1e-3}, "period = -0.001"),
        ({"period": 3.0}, "period = 3.0"),
        ({"interpolation": "spline"}, "interpolation = 'spline'"),
    ],
)
def test_table_rejects_bad_arguments(paper, kwargs, message):
    regressor, trajectory = case_setup("two_link_paper", paper.trajectory)
    arguments = {"duration": 2.0, "period": 1e-3} | kwargs
    with pytest.raises(ValueError, match=message):
        DesiredRegressorTable(regressor, trajectory, **arguments)


def torque_and_rate(prepared, table, integrator: IntegratorSettings, duration):
    """τ and θ̂' every 10 ms of a closed loop of the paper scenario's tan design."""
    loop = build_loop(prepared, "tan", log_period=None, desired_regressor=table)
    simulator = Simulator(loop.diagram)
    ApplySimulatorConfig(integrator.to_simulator_config(), simulator)
    root = simulator.get_mutable_context()
    plant_context = loop.plant.GetMyMutableContextFromRoot(root)
    loop.plant.SetPositions(plant_context, prepared.q0)
    loop.plant.SetVelocities(plant_context, prepared.v0)
    controller = loop.controller
    context = controller.GetMyContextFromRoot(root)
    tau = controller.GetOutputPort("generalized_force")
    simulator.Initialize()
    samples = []
    for t in np.arange(1, round(duration / 0.01) + 1) * 0.01:
        simulator.AdvanceTo(t)
        theta_hat_dot = controller.EvalTimeDerivatives(context).CopyToVector()
        samples.append(np.concatenate([tau.Eval(context), theta_hat_dot]))
    return np.array(samples)


@pytest.mark.parametrize(
    ("integrator", "atol"),
    [
        # Fixed steps of 1 ms evaluate Yd on the grid only: the table is
        # exact there (measured difference 7e-15).
        (IntegratorSettings("runge_kutta2", 1e-6, 1e-3, False), 1e-12),
        # The error-controlled steps fall between grid points: the cubic's
        # 5e-12 N·m error on Yd θ̂ moves τ and θ̂' by 1e-11 (measured).
        (IntegratorSettings("runge_kutta3", 1e-6, 1e-3, True), 1e-9),
    ],
    ids=["rk2_fixed_1ms", "rk3_error_control"],
)
def test_closed_loop_with_the_table_is_the_online_closed_loop(paper, integrator, atol):
    duration = 2.0
    table = DesiredRegressorTable(
        scenario_regressor("two_link_direct_drive", "paper"),
        paper.trajectory,
        duration,
    )
    online = torque_and_rate(paper, None, integrator, duration)
    tabled = torque_and_rate(paper, table, integrator, duration)
    # τ reaches 8 N·m and θ̂' 1.2: atol is absolute on both.
    assert np.max(np.abs(online)) > 1.0
    np.testing.assert_allclose(tabled, online, rtol=0.0, atol=atol)
