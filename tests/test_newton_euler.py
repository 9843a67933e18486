"""The Newton–Euler paths against the AutoDiff regressor and Drake's dynamics.

Two independent computations compared: ``JointTorqueRegressor.calc`` (spatial
Newton–Euler, :mod:`blf_drake.model.newton_euler`) against ``calc_autodiff``
(AutoDiffXd through Drake's own inverse dynamics), and Y θ and the batched
inverse dynamics (:mod:`blf_drake.model.batched_dynamics`) against Drake's
``CalcInverseDynamics``, ``CalcMassMatrix`` and ``CalcBiasTerm``.
"""

from __future__ import annotations

import numpy as np
import pytest
from arms import driven_arm, random_serial_arm
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import (
    FixedOffsetFrame,
    PrismaticJoint,
    RevoluteJoint,
    SpatialInertia,
)

from blf_drake.analysis.batched import uncertain_dynamics as uncertain_dynamics_batch
from blf_drake.bench.suite import random_revolute_arm
from blf_drake.model.arms import add_arm
from blf_drake.model.batched_dynamics import BatchedInverseDynamics
from blf_drake.model.dynamics import (
    coriolis_bilinear,
    inverse_dynamics,
    mass_matrix,
    uncertain_dynamics,
)
from blf_drake.model.regressor import JointTorqueRegressor

#: Measured: at most 2e-15 (relative to max |Y|, or to ‖τ‖) on these arms.
RTOL = 1e-12


def shipped(name: str) -> MultibodyPlant:
    plant = MultibodyPlant(0.0)
    add_arm(plant, name)
    plant.Finalize()
    return plant


def reversed_arm() -> MultibodyPlant:
    """Three links; joints 2 (revolute) and 3 (prismatic) have their parent
    frame on the body farther from the world (reversed joints)."""
    plant = MultibodyPlant(0.0)
    links = [
        plant.AddRigidBody(
            name,
            SpatialInertia.SolidBoxWithMass(m, 0.1, 0.2, 0.3).Shift(
                [-0.1, -0.02, 0.03]
            ),
        )
        for name, m in (("a", 2.0), ("b", 1.5), ("c", 1.0))
    ]

    def frame(name, body, rpy, xyz):
        return plant.AddFrame(
            FixedOffsetFrame(
                name, body.body_frame(), RigidTransform(RollPitchYaw(rpy), xyz)
            )
        )

    world = plant.world_body()
    joints = [
        RevoluteJoint(
            "j1",
            frame("fw", world, [0.1, 0.2, 0.3], [0.1, 0, 0.2]),
            links[0].body_frame(),
            [0, 0, 1],
            damping=0.3,
        ),
        RevoluteJoint(
            "j2",
            frame("fb", links[1], [0.3, -0.2, 0.5], [0.2, 0.1, 0]),
            frame("fa", links[0], [-0.1, 0.4, 0.2], [0.3, 0, 0.1]),
            [0, 1, 0],
            damping=0.2,
        ),
        PrismaticJoint(
            "j3",
            frame("fc", links[2], [0, 0, 0], [0.0, 0.1, 0.05]),
            frame("fb2", links[1], [0.2, 0.1, 0], [0.1, 0.2, 0]),
            [1, 0, 0],
            damping=0.5,
        ),
    ]
    for joint in joints:
        plant.AddJointActuator(joint.name() + "_motor", plant.AddJoint(joint))
    plant.Finalize()
    return plant


ARMS = {
    "two_link": lambda: shipped("two_link_direct_drive"),
    "iiwa14": lambda: shipped("iiwa14"),
    "panda": lambda: shipped("panda"),
    "random_PRRP": lambda: random_serial_arm("PRRP", seed=2),
    "random_PPRPRP": lambda: random_serial_arm("PPRPRP", seed=6),
    "random_on_world_R5": lambda: random_revolute_arm(5, seed=7),
    "driven_arm": driven_arm,
    "random_RPRP_drives": lambda: random_serial_arm("RPRP", seed=8, drives=True),
    "reversed_joints": reversed_arm,
}


def random_states(plant: MultibodyPlant, count: int, seed: int):
    rng = np.random.default_rng(seed)
    lower = np.maximum(plant.GetPositionLowerLimits(), -np.pi)
    upper = np.minimum(plant.GetPositionUpperLimits(), np.pi)
    n = plant.num_velocities()
    return (
        rng.uniform(lower, upper, (count, n)),
        2 * rng.standard_normal((count, n)),
        rng.standard_normal((count, n)),
    )


def context_with_other_drives(plant: MultibodyPlant):
    context = plant.CreateDefaultContext()
    for k, index in enumerate(plant.GetJointActuatorIndices()):
        actuator = plant.get_joint_actuator(index)
        actuator.SetRotorInertia(context, 2.0e-5 * (k + 1))
        actuator.SetGearRatio(context, 120.0 - 15.0 * k)
    return context


@pytest.mark.parametrize("base", [False, True], ids=["full", "base"])
@pytest.mark.parametrize("arm", ARMS)
def test_online_regressor_equals_the_autodiff_regressor(arm, base):
    plant = ARMS[arm]()
    regressor = JointTorqueRegressor(plant, base=base)
    for q, v, vd in zip(*random_states(plant, 10, seed=31), strict=True):
        online = regressor.calc(q, v, vd)
        autodiff = regressor.calc_autodiff(q, v, vd)
        assert online.shape == autodiff.shape == (len(v), regressor.num_parameters)
        np.testing.assert_allclose(
            online, autodiff, rtol=0, atol=RTOL * np.max(np.abs(autodiff))
        )


@pytest.mark.parametrize("arm", ARMS)
def test_online_regressor_times_theta_is_drakes_inverse_dynamics(arm):
    """In a context whose rotor inertias and gear ratios are not the defaults.

    The full parameters: with base parameters Y θ_b also carries the
    rounding of the base map β (up to 6e-12 of ‖τ‖ measured here, the same
    through either path; test_regressor bounds it).
    """
    plant = ARMS[arm]()
    context = context_with_other_drives(plant)
    regressor = JointTorqueRegressor(plant)
    theta = regressor.parameters(context)
    for q, v, vd in zip(*random_states(plant, 10, seed=32), strict=True):
        tau = inverse_dynamics(plant, context, q, v, vd)
        np.testing.assert_allclose(
            regressor.calc(q, v, vd) @ theta,
            tau,
            rtol=0,
            atol=RTOL * np.linalg.norm(tau),
        )


def test_online_regressor_returns_its_own_array():
    """Its buffers are reused between calls; what it returns is not."""
    plant = ARMS["iiwa14"]()
    regressor = JointTorqueRegressor(plant, base=True)
    (q1, q2), (v1, v2), (vd1, vd2) = random_states(plant, 2, seed=33)
    first = regressor.calc(q1, v1, vd1)
    kept = first.copy()
    regressor.calc(q2, v2, vd2)
    np.testing.assert_array_equal(first, kept)


@pytest.mark.parametrize("arm", ["two_link", "iiwa14", "panda", "driven_arm"])
def test_batched_inverse_dynamics_is_drakes(arm):
    """ID, M(q) r and C(q, v) r at many states against Drake, one by one."""
    plant = ARMS[arm]()
    context = context_with_other_drives(plant)
    dynamics = BatchedInverseDynamics(plant)
    dynamics.SetParameters(context)
    q, v, vd = random_states(plant, 12, seed=34)
    r = np.random.default_rng(35).standard_normal(q.shape)
    positions = dynamics.positions(q)
    zero = np.zeros_like(v)
    full = dynamics.torque(positions, v, vd)
    M_r = dynamics.torque(positions, zero, r, gravity=False, damping=False)
    plus, minus = dynamics.torque(
        positions,
        np.stack([v + r, v - r]),
        np.stack([zero, zero]),
        gravity=[False, False],
        damping=[False, False],
    )
    for k in range(len(q)):
        tau = inverse_dynamics(plant, context, q[k], v[k], vd[k])
        np.testing.assert_allclose(
            full[k], tau, rtol=0, atol=RTOL * np.linalg.norm(tau)
        )
        Mr = mass_matrix(plant, context, q[k]) @ r[k]
        np.testing.assert_allclose(M_r[k], Mr, rtol=0, atol=RTOL * np.linalg.norm(Mr))
        Cr = coriolis_bilinear(plant, context, q[k], v[k], r[k])
        np.testing.assert_allclose(
            0.25 * (plus[k] - minus[k]), Cr, rtol=0, atol=RTOL * np.linalg.norm(Mr)
        )


@pytest.mark.parametrize("arm", ["two_link", "iiwa14", "driven_arm", "reversed_joints"])
def test_quadratic_forms_are_drakes(arm):
    """rᵀ M(q) r and rᵀ C(q, v) r from the bodies' kinetic energy against
    Drake's mass matrix and the polarized bias term."""
    plant = ARMS[arm]()
    context = context_with_other_drives(plant)
    dynamics = BatchedInverseDynamics(plant)
    dynamics.SetParameters(context)
    q, v, r = random_states(plant, 12, seed=36)
    r_M_r, r_C_r = dynamics.quadratic_forms(dynamics.positions(q), v, r)
    for k in range(len(q)):
        M = mass_matrix(plant, context, q[k])
        scale = r[k] @ M @ r[k]
        np.testing.assert_allclose(r_M_r[k], scale, rtol=RTOL)
        Cr = coriolis_bilinear(plant, context, q[k], v[k], r[k])
        np.testing.assert_allclose(
            r_C_r[k], r[k] @ Cr, rtol=0, atol=RTOL * scale * np.linalg.norm(v[k])
        )


@pytest.mark.parametrize(
    "arm",
    ["two_link", "random_PRRP", "driven_arm", "random_RPRP_drives", "reversed_joints"],
)
def test_batched_chi_is_drakes(arm):
    """χ of eq. (16) for many states at once (what ρ auto and the theorem
    check use; C(q, v) r folded into the inverse dynamics at v + r/2)
    against Drake's inverse dynamics and bias term per sample."""
    plant = ARMS[arm]()
    context = context_with_other_drives(plant)
    dynamics = BatchedInverseDynamics(plant)
    dynamics.SetParameters(context)
    q, v, _ = random_states(plant, 12, seed=16)
    qd, qd_dot, qd_ddot = random_states(plant, 12, seed=17)
    alpha = np.linspace(1.0, 3.0, plant.num_velocities())
    chi = uncertain_dynamics_batch(dynamics, alpha, q, v, qd, qd_dot, qd_ddot)
    for k in range(len(q)):
        expected = uncertain_dynamics(
            plant, context, q[k], v[k], qd[k], qd_dot[k], qd_ddot[k], alpha
        )
        scale = max(1.0, float(np.linalg.norm(expected)))
        np.testing.assert_allclose(chi[k], expected, rtol=0, atol=RTOL * scale)
