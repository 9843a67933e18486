"""Linear parameterizations of the arm dynamics, eq. (9) of the paper:

    Y(q, v, vd) θ = M(q) vd + C(q, v) v + G(q) + Fd v,

M including the actuators' reflected rotor inertias (Drake adds
rotor_inertia · gear_ratio² to its diagonal).

Each regressor has ``calc(q, v, vd) -> (n, p)``, ``parameters(plant_context)
-> (p,)`` (the plant's own θ) and ``parameter_names``. The controller uses
the desired regressor Yd = Y(qd, qd', qd'').

``TwoLinkPaperRegressor`` (:mod:`blf_drake.model.paper_regressor`) is the
paper's closed form for the two-link arm; ``JointTorqueRegressor`` is exact
for any fixed-base arm of revolute and prismatic joints, computed from the
plant by automatic differentiation, with either the full parameters
(inertial, damping, reflected inertia) or a base (identifiable) set.
"""

from __future__ import annotations

import numpy as np
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import (
    BodyIndex,
    ForceElementIndex,
    MultibodyForces_,
    SpatialInertia_,
    UnitInertia_,
)
from pydrake.systems.framework import Context

from blf_drake.model.arms import check_arm
from blf_drake.model.base_parameters import combination_name, find_base_parameters
from blf_drake.model.newton_euler import NewtonEulerRegressor

# Each moving body B contributes θ_B = [m, m c, I_BBo_B] in this order, with
# c = p_BoBcm_B and I_BBo_B its rotational inertia about the body origin Bo,
# expressed in B: about Bo (not Bcm) the dynamics are linear in θ_B.
_INERTIAL_NAMES = ("m", "mcx", "mcy", "mcz", "Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz")


class JointTorqueRegressor:
    r"""The exact regressor of a fixed-base arm, computed from the plant.

    The inverse dynamics with gravity, joint damping and the actuators'
    reflected rotor inertias,

        τ = M(q) vd + C(q, v) v + G(q) + Fd v = Y(q, v, vd) θ,

    is linear in the full parameters θ, in this order:

    1. for every moving body B (every body not welded to the world)
       θ_B = [m, m cx, m cy, m cz, Ixx, Iyy, Izz, Ixy, Ixz, Iyz], with
       c = p_BoBcm_B and the rotational inertia I_BBo_B about the body
       origin Bo (names ``link_1.m`` … ``link_1.Iyz``);
    2. one viscous damping coefficient per joint with a velocity
       (``joint_1.damping``), whether or not the model gives one;
    3. one reflected inertia per joint, I_r = Σ rotor_inertia · gear_ratio²
       over its actuators (``joint_1.reflected_inertia``), whether or not
       the model gives one: Drake adds I_r vd_i to τ_i (to M's diagonal).

    The parts come in the order of ``true_theta_scale``
    (:func:`blf_drake.model.true_arm.true_theta_parts`). Y = ∂τ/∂θ is exact at any
    θ. :meth:`calc` evaluates it by spatial Newton–Euler
    (:class:`blf_drake.model.newton_euler.NewtonEulerRegressor`, a few times one
    inverse dynamics); :meth:`calc_autodiff` is the reference it is tested
    against, independent of it: the inertial columns taken by AutoDiffXd
    through Drake's own inverse dynamics (with damping and rotor inertias
    zeroed there), so no kinematics is re-derived. The damping columns are
    Y[i, d_i] = v_i and the reflected-inertia columns Y[i, r_i] = vd_i, i
    the joint's velocity index. The base parameters below are found with
    the AutoDiff path.

    With ``base=True`` the columns are reduced to a base (identifiable) set.
    W = [Y(x_1); …; Y(x_K)] stacked over K random states has rank r; a
    column-pivoted QR of W (columns scaled to unit norm) picks r
    independent columns I, and the others satisfy Y_D = Y_I β at every
    state, β = R11⁻¹ R12. Hence

        Y θ = Y_I θ_b,   θ_b = θ_I + β θ_D,

    and ``calc`` returns Y_I (n × r), ``parameters`` returns θ_b. Reflected
    inertias can merge with link inertias: a revolute joint 1's does, with
    link 1's inertia about the fixed axis 1 (``link_1.Izz + … +
    joint_1.reflected_inertia`` for an axis along link_1's z), and joint 2's
    does when axis 2 is perpendicular to axis 1 (the iiwa, the Panda).

    Attributes
    ----------
    rank_tolerance, singular_values
        For ``base=True``: the singular values σ of W with its columns
        scaled to unit norm, and the threshold √ε · σ_max below which they
        count as zero (r = #{σ > threshold}). ``None`` for the full regressor.

    Raises
    ------
    ValueError
        If the plant is not finalized, has a floating base, a joint with
        dofs that is neither revolute nor prismatic, a joint without an
        actuator, or a force element besides gravity: the model Y θ would
        not cover those terms.

    Notes
    -----
    Any time step is accepted: inverse dynamics is the continuous model
    whatever the plant's discretization. Kinematics (joint frames) and
    gravity are those of the plant when the regressor is built; masses,
    inertias, damping, rotor inertias and gear ratios are read from the
    context given to ``parameters``.
    """

    def __init__(self, plant: MultibodyPlant, base: bool = False):
        _check_supported(plant)
        self._plant = plant
        world_weld = {b.index() for b in plant.GetBodiesWeldedTo(plant.world_body())}
        self._bodies = [
            plant.get_body(BodyIndex(i))
            for i in range(plant.num_bodies())
            if BodyIndex(i) not in world_weld
        ]
        self._joints = [
            plant.get_joint(j)
            for j in plant.GetJointIndices()
            if plant.get_joint(j).num_velocities() > 0
        ]
        self._velocities = [joint.velocity_start() for joint in self._joints]
        # check_arm: every joint with a velocity has one actuator or more.
        self._actuators_of_joint = [
            [
                plant.get_joint_actuator(a)
                for a in plant.GetJointActuatorIndices()
                if plant.get_joint_actuator(a).joint().index() == joint.index()
            ]
            for joint in self._joints
        ]
        joint_names = _readable_names(plant, self._joints)
        full_names = (
            [
                f"{body_name}.{name}"
                for body_name in _readable_names(plant, self._bodies)
                for name in _INERTIAL_NAMES
            ]
            + [f"{name}.damping" for name in joint_names]
            + [f"{name}.reflected_inertia" for name in joint_names]
        )

        self._plant_ad = plant.ToAutoDiffXd()
        self._context_ad = self._plant_ad.CreateDefaultContext()
        self._forces_ad = MultibodyForces_[AutoDiffXd](self._plant_ad)
        self._seed_inertial_parameters()

        self._full_names = full_names
        p = len(full_names)
        self.rank_tolerance: float | None = None
        self.singular_values: np.ndarray | None = None
        if base:
            (
                self._columns,
                self._theta_map,
                self.singular_values,
                self.rank_tolerance,
            ) = find_base_parameters(plant, self._calc_full, p)
            self.parameter_names = [
                combination_name(i, row, full_names)
                for i, row in zip(self._columns, self._theta_map, strict=True)
            ]
        else:
            self._columns = np.arange(p)
            self._theta_map = np.eye(p)
            self.parameter_names = full_names
        self._newton_euler = NewtonEulerRegressor(
            plant, self._bodies, self._joints, self._columns
        )

    @property
    def num_parameters(self) -> int:
        return len(self._columns)

    @property
    def plant(self) -> MultibodyPlant:
        return self._plant

    @property
    def bodies(self) -> list:
        """The moving bodies, in the order of their parameter blocks."""
        return list(self._bodies)

    @property
    def joints(self) -> list:
        """The joints with degrees of freedom, in the order of their damping
        and reflected-inertia columns."""
        return list(self._joints)

    @property
    def actuators_of_joint(self) -> list[list]:
        """Per joint of :attr:`joints`, the actuators that drive it."""
        return [list(actuators) for actuators in self._actuators_of_joint]

    @property
    def columns(self) -> np.ndarray:
        """Columns of the full regressor that this one keeps (all for full)."""
        return self._columns.copy()

    @property
    def theta_map(self) -> np.ndarray:
        """T with θ_b = T θ (num_parameters × full count): the base map
        θ_b = θ_I + β θ_D (the identity for the full regressor)."""
        return self._theta_map.copy()

    @property
    def full_parameter_names(self) -> list[str]:
        """The names of the full parameters, whatever ``base`` is."""
        return list(self._full_names)

    def calc(self, q: np.ndarray, v: np.ndarray, vd: np.ndarray) -> np.ndarray:
        """Returns Y(q, v, vd), shape (n, num_parameters), by Newton–Euler."""
        return self._newton_euler.calc(
            np.asarray(q, dtype=float),
            np.asarray(v, dtype=float),
            np.asarray(vd, dtype=float),
        )

    def calc_autodiff(self, q: np.ndarray, v: np.ndarray, vd: np.ndarray) -> np.ndarray:
        """Returns Y(q, v, vd) by AutoDiffXd through Drake's inverse dynamics:
        the reference :meth:`calc` equals (to rounding), 10 to 40 times slower."""
        return self._calc_full(q, v, vd)[:, self._columns]

    def parameters(self, plant_context: Context) -> np.ndarray:
        """Returns the plant's θ (or θ_b = θ_I + β θ_D) read from ``plant_context``."""
        plant = self._plant
        plant.ValidateContext(plant_context)
        theta = [
            x for body in self._bodies for x in body_parameters(body, plant_context)
        ]
        theta += [joint.GetDampingVector(plant_context)[0] for joint in self._joints]
        theta += [
            reflected_inertia(actuators, plant_context)
            for actuators in self._actuators_of_joint
        ]
        return self._theta_map @ np.array(theta)

    def _seed_inertial_parameters(self) -> None:
        """Makes every moving body's inertia in the AutoDiff context a seed.

        Inverse dynamics is linear in θ, so its gradient is Y at any value of
        θ: the nominal point m = 1, m c = 0, I_BBo_B = 1 keeps m away from
        zero (SpatialInertia stores c = h/m and I/m). Damping and rotor
        inertias are zeroed here and their columns added in closed form: as
        unseeded constants they would not enter the gradient anyway, but
        zeroed, τ_ad is the inertial part Y_inertial θ_ad alone, value and
        gradient, and nothing is counted twice whatever reads it.
        """
        num_inertial = 10 * len(self._bodies)
        nominal = (1.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0)
        for k, body in enumerate(self._bodies):
            theta_B = []
            for i, value in enumerate(nominal):
                derivatives = np.zeros(num_inertial)
                derivatives[10 * k + i] = 1.0
                theta_B.append(AutoDiffXd(value, derivatives))
            m, h, I_BBo_B = theta_B[0], theta_B[1:4], theta_B[4:]
            M_BBo_B = SpatialInertia_[AutoDiffXd](
                m,
                np.array([h_i / m for h_i in h]),
                UnitInertia_[AutoDiffXd](*[I_ij / m for I_ij in I_BBo_B]),
                skip_validity_check=True,
            )
            self._plant_ad.get_body(body.index()).SetSpatialInertiaInBodyFrame(
                self._context_ad, M_BBo_B
            )
        for joint in self._joints:
            self._plant_ad.get_joint(joint.index()).SetDampingVector(
                self._context_ad, np.zeros(joint.num_velocities())
            )
        for actuators in self._actuators_of_joint:
            for actuator in actuators:
                self._plant_ad.get_joint_actuator(actuator.index()).SetRotorInertia(
                    self._context_ad, 0.0
                )

    def _calc_full(self, q: np.ndarray, v: np.ndarray, vd: np.ndarray) -> np.ndarray:
        plant_ad, context_ad = self._plant_ad, self._context_ad
        plant_ad.SetPositions(context_ad, q)
        plant_ad.SetVelocities(context_ad, v)
        plant_ad.CalcForceElementsContribution(context_ad, self._forces_ad)
        tau = plant_ad.CalcInverseDynamics(context_ad, vd, self._forces_ad)
        n, k = len(v), len(self._joints)
        Y_joints = np.zeros((n, 2 * k))  # damping columns, then reflected inertia
        Y_joints[self._velocities, np.arange(k)] = np.take(v, self._velocities)
        Y_joints[self._velocities, k + np.arange(k)] = np.take(vd, self._velocities)
        return np.hstack([ExtractGradient(tau), Y_joints])


def body_parameters(body, plant_context: Context) -> list[float]:
    """θ_B = [m, m c, Ixx, Iyy, Izz, Ixy, Ixz, Iyz] of ``body`` in the context,
    c = p_BoBcm_B and the rotational inertia I_BBo_B about the body origin."""
    M_BBo_B = body.CalcSpatialInertiaInBodyFrame(plant_context)
    I_BBo_B = M_BBo_B.CalcRotationalInertia()
    m = M_BBo_B.get_mass()
    return [
        m,
        *(m * M_BBo_B.get_com()),
        *I_BBo_B.get_moments(),
        *I_BBo_B.get_products(),
    ]


def reflected_inertia(actuators, plant_context: Context) -> float:
    """Σ rotor_inertia · gear_ratio² of the actuators of one joint."""
    return sum(a.calc_reflected_inertia(plant_context) for a in actuators)


def _readable_names(plant: MultibodyPlant, elements: list) -> list[str]:
    """Body or joint names, all scoped by model instance if any repeats."""
    names = [element.name() for element in elements]
    if len(set(names)) == len(names):
        return names
    return [
        f"{plant.GetModelInstanceName(element.model_instance())}::{element.name()}"
        for element in elements
    ]


def _check_supported(plant: MultibodyPlant) -> None:
    """Raises ValueError for a plant whose inverse dynamics Y θ cannot cover."""
    check_arm(plant)
    # Index 0 is the plant's own gravity field, linear in the masses; any other
    # force element (a spring, a bushing) adds torque that no column holds.
    others = [
        type(plant.get_force_element(ForceElementIndex(i))).__name__
        for i in range(1, plant.num_force_elements())
    ]
    if others:
        raise ValueError(
            f"force element {', '.join(others)} is not supported: only gravity "
            "and joint damping enter Y θ"
        )
