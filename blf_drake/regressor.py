"""Linear parameterizations of the arm dynamics, eq. (9) of the paper:

    Y(q, v, vd) θ = M(q) vd + C(q, v) v + G(q) + Fd v,

M including the actuators' reflected rotor inertias (Drake adds
rotor_inertia · gear_ratio² to its diagonal).

Each regressor has ``calc(q, v, vd) -> (n, p)``, ``parameters(plant_context)
-> (p,)`` (the plant's own θ) and ``parameter_names``. The controller uses
the desired regressor Yd = Y(qd, qd', qd'').

``TwoLinkPaperRegressor`` is the paper's closed form for the two-link arm;
``JointTorqueRegressor`` is exact for any fixed-base arm of revolute and
prismatic joints, computed from the plant by automatic differentiation,
with either the full parameters (inertial, damping, reflected inertia) or a
base (identifiable) set.
"""

from __future__ import annotations

from typing import ClassVar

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

from blf_drake.arms import check_arm
from blf_drake.dynamics import mass_matrix


class TwoLinkPaperRegressor:
    """The closed-form regressor of the planar two-link direct-drive arm.

    θ = [p1, p2, p3, fd1, fd2] with
    M(q) = [[p1 + 2 p3 cos q2, p2 + p3 cos q2], [p2 + p3 cos q2, p2]] and
    Fd = diag(fd1, fd2); the arm moves in the horizontal plane (G = 0):

        Y = [[a1, a2, cos q2 (2 a1 + a2) − sin q2 (2 v1 v2 + v2²), v1, 0],
             [0, a1 + a2, cos q2 a1 + sin q2 v1², 0, v2]].

    A reflected rotor inertia I_r1 on joint 1 adds to M11 only, so p1 absorbs
    it exactly (p1 is read off M). One on joint 2 adds to M22 only, while p2
    enters M12 and M22 alike: no θ of this form holds it, and an arm with one
    is refused (:class:`JointTorqueRegressor` has a column for it).

    Raises
    ------
    ValueError
        If the arm has not two joints, or joint 2's actuator has a reflected
        inertia (in the plant's defaults, or in the context ``parameters``
        reads).
    """

    parameter_names: ClassVar[list[str]] = ["p1", "p2", "p3", "fd1", "fd2"]

    def __init__(self, plant: MultibodyPlant):
        if plant.num_velocities() != 2:
            raise ValueError(
                "regressor 'paper' is the closed form of the two-link arm; "
                f"this arm has {plant.num_velocities()} joints (use 'automatic')"
            )
        self._plant = plant
        _check_paper_rotor_inertia(plant, plant.CreateDefaultContext())

    @property
    def num_parameters(self) -> int:
        return 5

    def calc(self, q: np.ndarray, v: np.ndarray, vd: np.ndarray) -> np.ndarray:
        c2, s2 = np.cos(q[1]), np.sin(q[1])
        a1, a2 = vd
        v1, v2 = v
        return np.array(
            [
                [a1, a2, c2 * (2 * a1 + a2) - s2 * (2 * v1 * v2 + v2 * v2), v1, 0.0],
                [0.0, a1 + a2, c2 * a1 + s2 * v1 * v1, 0.0, v2],
            ]
        )

    def parameters(self, plant_context: Context) -> np.ndarray:
        """θ read off the plant: p's from M(q) at q2 = 0 and π/2, fd from damping."""
        plant = self._plant
        _check_paper_rotor_inertia(plant, plant_context)
        q = plant.GetPositions(plant_context).copy()
        M0 = mass_matrix(plant, plant_context, np.array([0.0, 0.0]))
        M90 = mass_matrix(plant, plant_context, np.array([0.0, np.pi / 2]))
        plant.SetPositions(plant_context, q)
        p2 = M90[1, 1]
        p1 = M90[0, 0]
        p3 = M0[0, 1] - p2
        damping = [
            plant.get_joint(j).GetDampingVector(plant_context)[0]
            for j in plant.GetJointIndices()
            if plant.get_joint(j).num_velocities() == 1
        ]
        return np.array([p1, p2, p3, damping[0], damping[1]])


def _check_paper_rotor_inertia(plant: MultibodyPlant, plant_context: Context) -> None:
    """Raises ValueError if joint 2 (velocity 1) has a reflected inertia."""
    for index in plant.GetJointActuatorIndices():
        actuator = plant.get_joint_actuator(index)
        reflected = actuator.calc_reflected_inertia(plant_context)
        if actuator.joint().velocity_start() == 1 and reflected != 0.0:
            raise ValueError(
                f"regressor 'paper': actuator '{actuator.name()}' of joint "
                f"'{actuator.joint().name()}' has reflected inertia {reflected:g}, "
                "which adds to M22 alone; the closed form has no parameter for "
                "it (use regressor 'automatic')"
            )


# Each moving body B contributes θ_B = [m, m c, I_BBo_B] in this order, with
# c = p_BoBcm_B and I_BBo_B its rotational inertia about the body origin Bo,
# expressed in B: about Bo (not Bcm) the dynamics are linear in θ_B.
_INERTIAL_NAMES = ("m", "mcx", "mcy", "mcz", "Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz")
# Random states stacked to find the base parameters; the seed is fixed so that
# the base set (and its names) is the same on every run.
_BASE_SAMPLES = 300
_BASE_SEED = 0
# Singular values of the scaled W fall in two groups twelve orders apart:
# rounding noise (1e-16 to 1e-14 of σ_max, more where scaling amplifies small
# columns) and real ones (above 1e-2 of σ_max for the arms tested). √ε sits
# in the middle of that gap, far from both.
_RANK_RTOL = float(np.sqrt(np.finfo(float).eps))
# β entries below this are rounding noise of dependencies that are exact.
_BETA_ZERO = 1e-10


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
    (:func:`blf_drake.faults.true_theta_parts`). Y = ∂τ/∂θ is exact at any
    θ: the inertial columns are taken by AutoDiffXd through Drake's own
    inverse dynamics (with damping and rotor inertias zeroed there), so no
    kinematics is re-derived here; the damping columns are Y[i, d_i] = v_i
    and the reflected-inertia columns Y[i, r_i] = vd_i, i the joint's
    velocity index.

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

        p = len(full_names)
        self.rank_tolerance: float | None = None
        self.singular_values: np.ndarray | None = None
        if base:
            self._columns, self._theta_map = self._find_base_parameters(p)
            self.parameter_names = [
                _combination_name(i, row, full_names)
                for i, row in zip(self._columns, self._theta_map, strict=True)
            ]
        else:
            self._columns = np.arange(p)
            self._theta_map = np.eye(p)
            self.parameter_names = full_names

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
    def columns(self) -> np.ndarray:
        """Columns of the full regressor that this one keeps (all for full)."""
        return self._columns.copy()

    def calc(self, q: np.ndarray, v: np.ndarray, vd: np.ndarray) -> np.ndarray:
        """Returns Y(q, v, vd), shape (n, num_parameters)."""
        return self._calc_full(q, v, vd)[:, self._columns]

    def parameters(self, plant_context: Context) -> np.ndarray:
        """Returns the plant's θ (or θ_b = θ_I + β θ_D) read from ``plant_context``."""
        plant = self._plant
        plant.ValidateContext(plant_context)
        theta = []
        for body in self._bodies:
            M_BBo_B = body.CalcSpatialInertiaInBodyFrame(plant_context)
            I_BBo_B = M_BBo_B.CalcRotationalInertia()
            m = M_BBo_B.get_mass()
            theta += [m, *(m * M_BBo_B.get_com())]
            theta += [*I_BBo_B.get_moments(), *I_BBo_B.get_products()]
        theta += [joint.GetDampingVector(plant_context)[0] for joint in self._joints]
        theta += [
            sum(a.calc_reflected_inertia(plant_context) for a in actuators)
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

    def _find_base_parameters(self, p: int) -> tuple[np.ndarray, np.ndarray]:
        """Returns the independent columns I and the map θ ↦ θ_b = θ_I + β θ_D."""
        plant = self._plant
        rng = np.random.default_rng(_BASE_SEED)
        # Joint limits where there are any, one turn otherwise.
        lower = np.maximum(plant.GetPositionLowerLimits(), -np.pi)
        upper = np.minimum(plant.GetPositionUpperLimits(), np.pi)
        n = plant.num_velocities()
        W = np.vstack(
            [
                self._calc_full(
                    rng.uniform(lower, upper),
                    rng.standard_normal(n),
                    rng.standard_normal(n),
                )
                for _ in range(max(_BASE_SAMPLES, p))
            ]
        )
        # Unit columns make the rank decision independent of units (kg, kg m,
        # kg m², N m s). A column below the tolerance is structurally zero (the
        # iiwa's link_2.mcz: a first moment along an axis through a fixed
        # point): scaled up, its rounding noise would count as an independent
        # direction, so it is zeroed instead.
        scale = np.linalg.norm(W, axis=0)
        zero = scale <= _RANK_RTOL * scale.max()
        scale[zero] = 1.0
        W_scaled = W / scale
        W_scaled[:, zero] = 0.0
        self.singular_values = np.linalg.svd(W_scaled, compute_uv=False)
        self.rank_tolerance = float(_RANK_RTOL * self.singular_values[0])
        r = int(np.sum(self.singular_values > self.rank_tolerance))
        # QR of the tall W first: the pivoted QR then runs on a p × p matrix
        # with the same column norms and inner products.
        R, order = _pivoted_qr(np.linalg.qr(W_scaled, mode="r"))
        beta_scaled = np.linalg.solve(R[:r, :r], R[:r, r:])
        independent, dependent = order[:r], order[r:]
        beta = beta_scaled / scale[independent][:, None] * scale[dependent]
        beta[np.abs(beta) < _BETA_ZERO] = 0.0
        residual = np.linalg.norm(W[:, dependent] - W[:, independent] @ beta)
        if residual > 1e-8 * np.linalg.norm(W):
            raise RuntimeError(
                f"base parameters: rank {r} leaves a residual {residual:.3g}; "
                "the rank tolerance does not separate the singular values"
            )
        # Base parameters in the order of the full ones, which reads best.
        rows = np.argsort(independent)
        theta_map = np.zeros((r, p))
        theta_map[np.arange(r), independent[rows]] = 1.0
        theta_map[:, dependent] = beta[rows]
        return independent[rows], theta_map


def _pivoted_qr(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Householder QR with column pivoting, A[:, order] = Q R.

    At step k the remaining column of largest norm (after projecting out the
    first k) is moved to k, so |R_00| ≥ |R_11| ≥ …: a greedy pick of
    well-conditioned independent columns (numpy has no pivoted QR).
    """
    R = np.array(A, dtype=float)
    rows, cols = R.shape
    order = np.arange(cols)
    for k in range(min(rows, cols)):
        j = k + int(np.argmax(np.linalg.norm(R[k:, k:], axis=0)))
        R[:, [k, j]] = R[:, [j, k]]
        order[[k, j]] = order[[j, k]]
        x = R[k:, k]
        norm_x = np.linalg.norm(x)
        if norm_x == 0.0:
            break
        u = x.copy()
        u[0] += np.copysign(norm_x, x[0])
        u /= np.linalg.norm(u)
        R[k:, k:] -= 2.0 * np.outer(u, u @ R[k:, k:])
    return np.triu(R), order


def _combination_name(column: int, theta_map_row: np.ndarray, names: list[str]) -> str:
    """Returns e.g. ``link_2.Izz + 0.484*link_2.mcx``, θ_b = θ_I + Σ β θ_D."""
    terms = [names[column]]
    for j in np.flatnonzero(theta_map_row):
        if j == column:
            continue
        coefficient = theta_map_row[j]
        sign = "-" if coefficient < 0 else "+"
        magnitude = abs(coefficient)
        factor = "" if np.isclose(magnitude, 1.0, rtol=1e-12) else f"{magnitude:.6g}*"
        terms.append(f"{sign} {factor}{names[j]}")
    return " ".join(terms)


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
