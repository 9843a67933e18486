"""JointTorqueRegressor against Drake's inverse dynamics and the paper's closed form."""

from __future__ import annotations

from collections.abc import Callable
from importlib.resources import files

import numpy as np
import pytest
from arms import DRIVEN_ARM_REFLECTED_INERTIA, driven_arm, random_serial_arm
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.multibody.tree import (
    BallRpyJoint,
    MultibodyForces,
    PlanarJoint,
    RevoluteSpring,
    SpatialInertia,
    UniversalJoint,
)
from pydrake.systems.framework import DiagramBuilder

from blf_drake.model.dynamics import inverse_dynamics
from blf_drake.model.paper_regressor import TwoLinkPaperRegressor
from blf_drake.model.regressor import JointTorqueRegressor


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
    "driven_arm": driven_arm,
    "random_RPRR_drives": lambda: random_serial_arm("RPRR", seed=7, drives=True),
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
        # welded to the world does not enter. Then per joint its damping, then
        # per joint its reflected inertia (the arm has none: the columns stay).
        assert p == 4 * 10 + 3 + 3
        names = regressor.parameter_names
        assert names[:3] == ["link_1.m", "link_1.mcx", "link_1.mcy"]
        assert names[39] == "tool.Iyz"
        assert not any(name.startswith("base.") for name in names)
        assert names[40:] == [
            "joint_1.damping",
            "joint_2.damping",
            "joint_3.damping",
            "joint_1.reflected_inertia",
            "joint_2.reflected_inertia",
            "joint_3.reflected_inertia",
        ]
        assert regressor.rank_tolerance is None
        np.testing.assert_array_equal(
            regressor.parameters(plant.CreateDefaultContext())[43:], 0.0
        )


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


BASE_ARMS = ARMS | {
    "random_RRRRRRR": lambda: random_serial_arm("RRRRRRR", seed=5),
    "random_RRRRRRR_drives": lambda: random_serial_arm("RRRRRRR", seed=5, drives=True),
}


@pytest.mark.parametrize(
    ("arm", "rank"),
    [
        # ZZR1 = link_1.Izz + l1² m2 + I_r1, link_2.mcx, link_2.mcy, link_2.Izz,
        # 2 damping, I_r2 (joint 1's reflected inertia, about a fixed axis like
        # link_1's, merges with it; joint 2's does not).
        ("two_link", 7),
        # The iiwa14 model: 43 inertial + 7 damping + 5 reflected inertias (those
        # of joints 1 and 2 merge with link 1's and 2's inertia about the axis:
        # axis 2 is perpendicular to the fixed axis 1).
        ("iiwa14", 55),
        # A generic 7R arm whose first axis is not vertical: 3 parameters for
        # link 1, 7 for each further link, 7 damping, 6 reflected inertias
        # (joint 1's merges with link 1's): 3 + 6·7 + 7 + 6, with or without
        # drives in the model (the columns are there either way).
        ("random_RRRRRRR", 58),
        ("random_RRRRRRR_drives", 58),
        # 18 inertial, 4 damping; joint 1's and joint 2's reflected inertias
        # merge with link_1.Izz and link_2.Iyy (axis y ⊥ the fixed axis z).
        ("driven_arm", 25),
    ],
)
def test_base_parameters(arm, rank):
    plant = BASE_ARMS[arm]()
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


@pytest.mark.parametrize("arm", BASE_ARMS)
def test_base_count_is_the_rank_of_the_stacked_regressor(arm):
    """Independently of the pivoted QR: numpy's SVD rank of W = [Y(x_k)]_k.

    Other states than the base set's, columns scaled to unit norm, and
    numpy's default tolerance σ_max · max(W.shape) · ε, not √ε · σ_max.
    """
    plant = BASE_ARMS[arm]()
    full = JointTorqueRegressor(plant)
    base = JointTorqueRegressor(plant, base=True)
    W = np.vstack([full.calc(*state) for state in random_states(plant, 400, seed=15)])
    norms = np.linalg.norm(W, axis=0)
    nonzero = norms > 1e-9 * norms.max()  # e.g. the iiwa's link_2.mcz
    assert np.linalg.matrix_rank(W[:, nonzero] / norms[nonzero]) == base.num_parameters
    # Every column of the full regressor is a combination of the base ones.
    W_base = np.vstack([base.calc(*state) for state in random_states(plant, 400, 15)])
    coefficients = np.linalg.lstsq(W_base, W, rcond=None)[0]
    np.testing.assert_allclose(
        W_base @ coefficients, W, rtol=0, atol=1e-9 * np.abs(W).max()
    )


def test_two_link_base_parameters_are_the_textbook_ones():
    plant = ARMS["two_link"]()
    base = JointTorqueRegressor(plant, base=True)
    assert base.parameter_names == [
        # l1² = 0.484²; a rotor on joint 1 would add to p1 alike.
        "link_1.Izz + 0.234256*link_2.m + joint_1.reflected_inertia",
        "link_2.mcx",
        "link_2.mcy",
        "link_2.Izz",
        "joint_1.damping",
        "joint_2.damping",
        "joint_2.reflected_inertia",
    ]


def test_driven_arm_base_set_merges_reflected_inertias():
    base = JointTorqueRegressor(driven_arm(), base=True)
    names = base.parameter_names
    assert names[0] == (
        "link_1.Izz + link_2.Ixx + link_3.Ixx + joint_1.reflected_inertia"
    )
    assert names[-3].startswith("joint_2.reflected_inertia + link_2.Iyy")
    assert names[-2:] == ["joint_3.reflected_inertia", "joint_4.reflected_inertia"]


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
    # Four joints: their damping, then their reflected inertia.
    assert regressor.parameter_names[-5:] == [
        "two_link_direct_drive_1::joint_2.damping",
        "two_link_direct_drive::joint_1.reflected_inertia",
        "two_link_direct_drive::joint_2.reflected_inertia",
        "two_link_direct_drive_1::joint_1.reflected_inertia",
        "two_link_direct_drive_1::joint_2.reflected_inertia",
    ]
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
    ],
    ids=[
        "not_finalized",
        "floating",
        "ball",
        "universal",
        "planar",
        "unactuated",
        "spring",
    ],
)
def test_unsupported_plant_raises(make_plant, match):
    plant = make_plant()
    with pytest.raises(ValueError, match=match):
        JointTorqueRegressor(plant)


def drake_inverse_dynamics(plant, context, q, v, vd) -> np.ndarray:
    """Drake's M vd + C v + G + Fd v, reflected inertia included (written out
    here, independent of blf_drake.model.dynamics)."""
    plant.SetPositions(context, q)
    plant.SetVelocities(context, v)
    forces = MultibodyForces(plant)
    plant.CalcForceElementsContribution(context, forces)
    return plant.CalcInverseDynamics(context, vd, forces)


def context_with_other_drives(plant: MultibodyPlant):
    """A context whose rotor inertias and gear ratios all differ from the
    defaults (motor_3 of the driven arm, a direct drive by default, gets one)."""
    context = plant.CreateDefaultContext()
    for k, index in enumerate(plant.GetJointActuatorIndices()):
        actuator = plant.get_joint_actuator(index)
        actuator.SetRotorInertia(context, 2.0e-5 * (k + 1))
        actuator.SetGearRatio(context, 120.0 - 15.0 * k)
    return context


@pytest.mark.parametrize("base", [False, True], ids=["full", "base"])
@pytest.mark.parametrize("arm", ["driven_arm", "random_RPRR_drives", "iiwa14"])
def test_reflected_inertia_is_read_from_the_context(arm, base):
    plant = ARMS[arm]()
    context = context_with_other_drives(plant)
    regressor = JointTorqueRegressor(plant, base=base)
    theta = regressor.parameters(context)
    default = regressor.parameters(plant.CreateDefaultContext())
    assert np.linalg.norm(theta - default) > 0.5  # the context's drives are read
    if not base:
        reflected = theta[-plant.num_velocities() :]
        expected = [
            2.0e-5 * (k + 1) * (120.0 - 15.0 * k) ** 2
            for k in range(plant.num_actuators())
        ]
        np.testing.assert_allclose(reflected, expected, rtol=1e-15)
    errors = []
    for q, v, vd in random_states(plant, 20, seed=16):
        tau = drake_inverse_dynamics(plant, context, q, v, vd)
        Y_theta = regressor.calc(q, v, vd) @ theta
        errors.append(np.linalg.norm(Y_theta - tau) / np.linalg.norm(tau))
        assert_torques_close(Y_theta, tau, rtol=1e-9)
    # Measured over 200 states: at most 5.3e-15 (full and base, all three arms).
    assert max(errors) < 1e-12


def test_reflected_inertia_columns_are_vd():
    plant = driven_arm()
    regressor = JointTorqueRegressor(plant)
    q, v, vd = next(random_states(plant, 1, seed=17))
    Y = regressor.calc(q, v, vd)
    np.testing.assert_array_equal(Y[:, -4:], np.diag(vd))
    np.testing.assert_array_equal(Y[:, -8:-4], np.diag(v))
    # The default θ holds the transmissions' rotor_inertia · gear_ratio².
    theta = regressor.parameters(plant.CreateDefaultContext())
    np.testing.assert_allclose(theta[-4:], DRIVEN_ARM_REFLECTED_INERTIA, rtol=1e-14)


def test_rotor_inertia_set_in_a_context_of_a_direct_drive_arm():
    """The columns exist whether or not the model has drives: a context that
    gives the two-link arm rotors is read like any other."""
    plant = ARMS["two_link"]()
    context = plant.CreateDefaultContext()
    regressor = JointTorqueRegressor(plant, base=True)
    plant.GetJointActuatorByName("motor_1").SetRotorInertia(context, 0.01)
    plant.GetJointActuatorByName("motor_2").SetRotorInertia(context, 1e-4)
    plant.GetJointActuatorByName("motor_2").SetGearRatio(context, 30.0)
    for q, v, vd in random_states(plant, 10, seed=18):
        tau = drake_inverse_dynamics(plant, context, q, v, vd)
        assert_torques_close(
            regressor.calc(q, v, vd) @ regressor.parameters(context), tau, 1e-9
        )


def two_link_with_rotor(motor: str) -> MultibodyPlant:
    plant = load_model("two_link_direct_drive.urdf")
    plant.GetJointActuatorByName(motor).set_default_rotor_inertia(0.01)
    return plant


def test_paper_regressor_absorbs_a_rotor_on_joint_1():
    """I_r1 adds to M11 only: p1 (read off M) holds it exactly."""
    plant = two_link_with_rotor("motor_1")
    context = plant.CreateDefaultContext()
    paper = TwoLinkPaperRegressor(plant)
    theta = paper.parameters(context)
    nominal = ARMS["two_link"]()
    theta_nominal = TwoLinkPaperRegressor(nominal).parameters(
        nominal.CreateDefaultContext()
    )
    np.testing.assert_allclose(theta - theta_nominal, [0.01, 0, 0, 0, 0], atol=1e-12)
    for q, v, vd in random_states(plant, 20, seed=19):
        tau = drake_inverse_dynamics(plant, context, q, v, vd)
        assert_torques_close(paper.calc(q, v, vd) @ theta, tau, rtol=1e-10)


def test_paper_regressor_refuses_a_rotor_on_joint_2():
    match = (
        r"regressor 'paper': actuator 'motor_2' of joint 'joint_2' has reflected "
        r"inertia 0.01, which adds to M22 alone.*use regressor 'automatic'"
    )
    with pytest.raises(ValueError, match=match):
        TwoLinkPaperRegressor(two_link_with_rotor("motor_2"))
    # Set in the context that parameters reads (gear ratio 10: 1e-4 · 10²).
    plant = ARMS["two_link"]()
    paper = TwoLinkPaperRegressor(plant)
    context = plant.CreateDefaultContext()
    plant.GetJointActuatorByName("motor_2").SetRotorInertia(context, 1e-4)
    plant.GetJointActuatorByName("motor_2").SetGearRatio(context, 10.0)
    with pytest.raises(ValueError, match=match):
        paper.parameters(context)
