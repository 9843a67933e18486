"""JointTorqueRegressor against Drake's inverse dynamics and the paper's closed form."""

from __future__ import annotations

from collections.abc import Callable
from importlib.resources import files

import numpy as np
import pytest
from arms import random_serial_arm
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.multibody.tree import (
    BallRpyJoint,
    PlanarJoint,
    RevoluteSpring,
    SpatialInertia,
    UniversalJoint,
)
from pydrake.systems.framework import DiagramBuilder

from blf_drake.dynamics import inverse_dynamics
from blf_drake.regressor import JointTorqueRegressor, TwoLinkPaperRegressor


def load_model(file_name: str, time_step: float = 0.0) -> MultibodyPlant:
    plant = MultibodyPlant(time_step)
    Parser(plant).AddModels(str(files("blf_drake.models") / file_name))
    plant.Finalize()
    return plant


ARMS: dict[str, Callable[[], MultibodyPlant]] = {
    "two_link": lambda: load_model("two_link_direct_drive.urdf"),
    "two_link_discrete": lambda: load_model("two_link_direct_drive.urdf", 1e-3),
    "iiwa14": lambda: load_model("iiwa14.urdf"),
    "random_RP": lambda: random_serial_arm("RP", seed=1),
    "random_PRRP": lambda: random_serial_arm("PRRP", seed=2),
    "random_RRPRRR": lambda: random_serial_arm("RRPRRR", seed=3),
}


def random_states(plant: MultibodyPlant, count: int, seed: int):
    """(q, v, vd) with q inside the joint limits (one turn where there are none)."""
    rng = np.random.default_rng(seed)
    lower = np.maximum(plant.GetPositionLowerLimits(), -np.pi)
    upper = np.minimum(plant.GetPositionUpperLimits(), np.pi)
    n = plant.num_velocities()
    for _ in range(count):
        yield (
            rng.uniform(lower, upper),
            2 * rng.standard_normal(n),
            rng.standard_normal(n),
        )


def assert_torques_close(actual: np.ndarray, desired: np.ndarray, rtol: float) -> None:
    # Relative to the torque vector as a whole: one entry may be near zero.
    np.testing.assert_allclose(
        actual, desired, rtol=rtol, atol=rtol * np.linalg.norm(desired)
    )


@pytest.mark.parametrize("base", [False, True], ids=["full", "base"])
@pytest.mark.parametrize("arm", ARMS)
def test_regressor_times_parameters_is_inverse_dynamics(arm, base):
    plant = ARMS[arm]()
    context = plant.CreateDefaultContext()
    regressor = JointTorqueRegressor(plant, base=base)
    theta = regressor.parameters(context)
    for q, v, vd in random_states(plant, 20, seed=10):
        tau = inverse_dynamics(plant, context, q, v, vd)
        assert_torques_close(regressor.calc(q, v, vd) @ theta, tau, rtol=1e-9)


@pytest.mark.parametrize("base", [False, True], ids=["full", "base"])
def test_shapes_and_names(base):
    plant = random_serial_arm("RPR", seed=4)
    regressor = JointTorqueRegressor(plant, base=base)
    p = regressor.num_parameters
    assert isinstance(p, int)
    q, v, vd = next(random_states(plant, 1, seed=0))
    assert regressor.calc(q, v, vd).shape == (3, p)
    assert regressor.parameters(plant.CreateDefaultContext()).shape == (p,)
    assert len(regressor.parameter_names) == len(set(regressor.parameter_names)) == p
    if not base:
        # Three links and the tool welded to the last one move; the base
        # welded to the world does not enter.
        assert p == 4 * 10 + 3
        assert regressor.parameter_names[:3] == ["link_1.m", "link_1.mcx", "link_1.mcy"]
        assert "tool.Iyz" in regressor.parameter_names
        assert not any(name.startswith("base.") for name in regressor.parameter_names)
        assert regressor.parameter_names[-1] == "joint_3.damping"
        assert regressor.rank_tolerance is None


def test_two_link_matches_paper_regressor_at_random_states():
    plant = ARMS["two_link"]()
    context = plant.CreateDefaultContext()
    automatic = JointTorqueRegressor(plant)
    paper = TwoLinkPaperRegressor(plant)
    theta, theta_paper = automatic.parameters(context), paper.parameters(context)
    for q, v, vd in random_states(plant, 50, seed=11):
        assert_torques_close(
            automatic.calc(q, v, vd) @ theta,
            paper.calc(q, v, vd) @ theta_paper,
            rtol=1e-10,
        )


def test_two_link_matches_paper_regressor_along_sine_trajectory():
    """qd_i(t) = a_i sin(t) (1 − exp(−0.3 t³)), derivatives by hand.

    With f = 1 − E, E = exp(−0.3 t³): f' = 0.9 t² E, f'' = (1.8 t − 0.81 t⁴) E,
    so qd' = a (cos t f + sin t f') and qd'' = a (−sin t f + 2 cos t f' + sin t f'').
    """
    plant = ARMS["two_link"]()
    context = plant.CreateDefaultContext()
    automatic = JointTorqueRegressor(plant)
    paper = TwoLinkPaperRegressor(plant)
    theta, theta_paper = automatic.parameters(context), paper.parameters(context)
    a = np.array([0.7, 1.2])
    for t in np.linspace(0.0, 10.0, 101):
        E = np.exp(-0.3 * t**3)
        f, df, ddf = 1.0 - E, 0.9 * t**2 * E, (1.8 * t - 0.81 * t**4) * E
        qd = a * np.sin(t) * f
        qd_dot = a * (np.cos(t) * f + np.sin(t) * df)
        qd_ddot = a * (-np.sin(t) * f + 2.0 * np.cos(t) * df + np.sin(t) * ddf)
        assert_torques_close(
            automatic.calc(qd, qd_dot, qd_ddot) @ theta,
            paper.calc(qd, qd_dot, qd_ddot) @ theta_paper,
            rtol=1e-10,
        )


@pytest.mark.parametrize(
    ("arm", "rank"),
    [
        # ZZR1 = link_1.Izz + l1² m2, link_2.mcx, link_2.mcy, link_2.Izz, 2 damping.
        ("two_link", 6),
        # What the project finds for its iiwa14 model: 43 inertial + 7 damping.
        ("iiwa14", 50),
        # A generic 7R arm whose first axis is not vertical: 3 parameters for
        # link 1, 7 for each further link, 7 damping: 3 + 6·7 + 7.
        ("random_RRRRRRR", 52),
    ],
)
def test_base_parameters(arm, rank):
    plant = (
        random_serial_arm("RRRRRRR", seed=5) if arm == "random_RRRRRRR" else ARMS[arm]()
    )
    context = plant.CreateDefaultContext()
    full = JointTorqueRegressor(plant)
    base = JointTorqueRegressor(plant, base=True)
    assert base.num_parameters == rank
    # A clean gap: the r-th singular value is real, the next is rounding.
    assert base.singular_values[rank - 1] > 1e-4 * base.singular_values[0]
    assert base.singular_values[rank] < 1e-12 * base.singular_values[0]
    states = list(random_states(plant, 100, seed=12))
    W_base = np.vstack([base.calc(*state) for state in states])
    assert np.linalg.cond(W_base / np.linalg.norm(W_base, axis=0)) < 1e4
    theta, theta_base = full.parameters(context), base.parameters(context)
    for state in states:
        assert_torques_close(
            base.calc(*state) @ theta_base, full.calc(*state) @ theta, 1e-9
        )


def test_two_link_base_parameters_are_the_textbook_ones():
    plant = ARMS["two_link"]()
    base = JointTorqueRegressor(plant, base=True)
    assert base.parameter_names == [
        "link_1.Izz + 0.234256*link_2.m",  # l1² = 0.484²
        "link_2.mcx",
        "link_2.mcy",
        "link_2.Izz",
        "joint_1.damping",
        "joint_2.damping",
    ]


def test_two_arms_in_a_diagram_get_scoped_names():
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, 0.0)
    parser = Parser(plant)
    parser.SetAutoRenaming(True)
    for _ in range(2):
        parser.AddModels(str(files("blf_drake.models") / "two_link_direct_drive.urdf"))
    plant.Finalize()
    diagram = builder.Build()
    context = plant.GetMyContextFromRoot(diagram.CreateDefaultContext())
    regressor = JointTorqueRegressor(plant)
    assert regressor.parameter_names[0] == "two_link_direct_drive::link_1.m"
    assert regressor.parameter_names[-1] == "two_link_direct_drive_1::joint_2.damping"
    theta = regressor.parameters(context)
    for q, v, vd in random_states(plant, 5, seed=14):
        tau = inverse_dynamics(plant, context, q, v, vd)
        assert_torques_close(regressor.calc(q, v, vd) @ theta, tau, rtol=1e-9)


@pytest.mark.parametrize("base", [False, True], ids=["full", "base"])
def test_parameters_follow_the_context(base):
    plant = ARMS["iiwa14"]()
    context = plant.CreateDefaultContext()
    regressor = JointTorqueRegressor(plant, base=base)
    theta_before = regressor.parameters(context)
    link_3 = plant.GetBodyByName("link_3")
    link_3.SetMass(context, 2.0 * link_3.get_mass(context))
    plant.GetJointByName("joint_5").SetDampingVector(context, [3.0])
    theta = regressor.parameters(context)
    # link_3.m goes 3.5 -> 7 kg, joint_5.damping 0.5 -> 3 N m s.
    assert np.linalg.norm(theta - theta_before) > 1.0
    for q, v, vd in random_states(plant, 10, seed=13):
        tau = inverse_dynamics(plant, context, q, v, vd)
        assert_torques_close(regressor.calc(q, v, vd) @ theta, tau, rtol=1e-9)


def plant_with_joint_to_world(make_joint) -> MultibodyPlant:
    plant = MultibodyPlant(0.0)
    body = plant.AddRigidBody("body", SpatialInertia.SolidSphereWithMass(1.0, 0.1))
    plant.AddJoint(make_joint("joint", plant.world_frame(), body.body_frame()))
    plant.Finalize()
    return plant


def free_body_plant() -> MultibodyPlant:
    plant = MultibodyPlant(0.0)
    plant.AddRigidBody("free_body", SpatialInertia.SolidSphereWithMass(1.0, 0.1))
    plant.Finalize()
    return plant


def spring_plant() -> MultibodyPlant:
    plant = random_serial_arm("RR", seed=6, finalize=False)
    plant.AddForceElement(RevoluteSpring(plant.GetJointByName("joint_1"), 0.0, 10.0))
    plant.Finalize()
    return plant


def rotor_plant() -> MultibodyPlant:
    plant = load_model("two_link_direct_drive.urdf")
    plant.GetJointActuatorByName("motor_2").set_default_rotor_inertia(0.01)
    return plant


@pytest.mark.parametrize(
    ("make_plant", "match"),
    [
        (lambda: random_serial_arm("RR", seed=0, finalize=False), "finalized"),
        (free_body_plant, "floating base: body 'free_body'"),
        (lambda: plant_with_joint_to_world(BallRpyJoint), "'joint' of type 'ball_rpy'"),
        (lambda: plant_with_joint_to_world(UniversalJoint), "type 'universal'"),
        (lambda: plant_with_joint_to_world(PlanarJoint), "type 'planar'"),
        (
            lambda: random_serial_arm("RPR", seed=0, unactuated={2}),
            "'joint_2' has no actuator",
        ),
        (spring_plant, "RevoluteSpring"),
        (rotor_plant, "'motor_2' of joint 'joint_2' has reflected inertia"),
    ],
    ids=[
        "not_finalized",
        "floating",
        "ball",
        "universal",
        "planar",
        "unactuated",
        "spring",
        "rotor_inertia",
    ],
)
def test_unsupported_plant_raises(make_plant, match):
    plant = make_plant()
    with pytest.raises(ValueError, match=match):
        JointTorqueRegressor(plant)


def test_reflected_inertia_set_in_context_raises():
    plant = ARMS["two_link"]()
    context = plant.CreateDefaultContext()
    regressor = JointTorqueRegressor(plant)
    plant.GetJointActuatorByName("motor_1").SetRotorInertia(context, 0.01)
    with pytest.raises(ValueError, match="'motor_1' of joint 'joint_1'"):
        regressor.parameters(context)
