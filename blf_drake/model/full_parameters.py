"""The full parameters θ of :class:`~blf_drake.model.regressor.JointTorqueRegressor`
as an arm: written into a plant context, and checked for physical consistency.

Each moving body's block θ_B = [m, h = m c, Ixx, Iyy, Izz, Ixy, Ixz, Iyz]
(c = p_BoBcm_B, the rotational inertia Ī = I_BBo_B about the body origin)
is physically consistent (Wensing, Kim & Slotine, RA-L 2018) exactly when
its pseudo-inertia

    J(θ_B) = [[½ tr(Ī) 1₃ − Ī,  h],
              [hᵀ,              m]]  ⪰ 0,

the second moments ∫ p pᵀ dm and first moment ∫ p dm of a non-negative
mass density: m ≥ 0 and the central principal moments obey the triangle
inequality (what Drake's ``SpatialInertia.IsPhysicallyValid`` checks). J
is linear in θ_B, so consistency is a linear matrix inequality
(:func:`pseudo_inertia_basis`). Damping and reflected inertia are
consistent when ≥ 0.
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import SpatialInertia, UnitInertia
from pydrake.systems.framework import Context

from blf_drake.model.arms import moving_bodies
from blf_drake.model.true_arm import damped_joints

#: Parameters per moving body.
BODY_PARAMETERS = 10


def pseudo_inertia(theta_B: np.ndarray) -> np.ndarray:
    """J(θ_B), 4 × 4 (module docstring)."""
    return sum(
        (x * F for x, F in zip(theta_B, pseudo_inertia_basis(), strict=True)),
        np.zeros((4, 4)),
    )


def pseudo_inertia_basis() -> list[np.ndarray]:
    """F_k with J(θ_B) = Σ_k θ_B[k] F_k, in the order of θ_B."""
    basis = []
    for k in range(BODY_PARAMETERS):
        F = np.zeros((4, 4))
        if k == 0:
            F[3, 3] = 1.0
        elif k <= 3:
            F[k - 1, 3] = F[3, k - 1] = 1.0
        elif k <= 6:  # a moment I_aa: ½ tr(Ī) 1 − Ī has ½ I_aa everywhere, −I_aa at a
            i = k - 4
            F[:3, :3] = 0.5 * np.eye(3)
            F[i, i] -= 1.0
        else:  # a product: −Ī's off-diagonal pair
            i, j = {7: (0, 1), 8: (0, 2), 9: (1, 2)}[k]
            F[i, j] = F[j, i] = -1.0
        basis.append(F)
    return basis


def smallest_pseudo_inertia_eigenvalue(theta_B: np.ndarray) -> float:
    """λ_min(J(θ_B)): ≥ 0 for a physically consistent body."""
    return float(np.linalg.eigvalsh(pseudo_inertia(theta_B))[0])


def body_spatial_inertia(theta_B: np.ndarray) -> SpatialInertia | None:
    """θ_B as Drake's SpatialInertia about Bo in B (unchecked), or None
    where m ≤ 0 (no centre of mass to write; not physically valid)."""
    m = float(theta_B[0])
    if not m > 0.0:
        return None
    Ixx, Iyy, Izz, Ixy, Ixz, Iyz = np.asarray(theta_B[4:], dtype=float) / m
    return SpatialInertia(
        m,
        np.asarray(theta_B[1:4], dtype=float) / m,
        UnitInertia(Ixx, Iyy, Izz, Ixy, Ixz, Iyz),
        skip_validity_check=True,
    )


def body_is_physically_valid(theta_B: np.ndarray) -> bool:
    """Drake's ``SpatialInertia.IsPhysicallyValid`` of θ_B (False for m ≤ 0)."""
    M = body_spatial_inertia(theta_B)
    return M is not None and bool(M.IsPhysicallyValid())


def write_full_parameters(
    plant: MultibodyPlant, context: Context, theta_full: np.ndarray
) -> None:
    """Writes θ (the full parameters of
    :class:`~blf_drake.model.regressor.JointTorqueRegressor` on ``plant``, in
    its full column order: the moving bodies, then each joint's damping,
    then each joint's reflected inertia) into ``context``: each body's
    spatial inertia, each joint's damping, and each joint's reflected
    inertia as its first actuator's rotor inertia I_r / gear_ratio² (its
    other actuators' set to 0).

    Raises ValueError for a wrong length, a body without mass (m ≤ 0: not
    an inertia Drake can hold), a negative damping or reflected inertia, or
    a reflected inertia on a joint whose actuator has no gear ratio.
    """
    theta = np.asarray(theta_full, dtype=float)
    bodies, joints = moving_bodies(plant), damped_joints(plant)
    expected = BODY_PARAMETERS * len(bodies) + 2 * len(joints)
    if theta.shape != (expected,):
        raise ValueError(
            f"full parameters: {theta.size} values; the arm has {expected} "
            f"({len(bodies)} bodies × {BODY_PARAMETERS}, then damping and "
            f"reflected inertia of {len(joints)} joints)"
        )
    for k, body in enumerate(bodies):
        block = theta[BODY_PARAMETERS * k : BODY_PARAMETERS * (k + 1)]
        M = body_spatial_inertia(block)
        if M is None:
            raise ValueError(
                f"body '{body.name()}': mass {block[0]:.6g} kg; an arm's body needs > 0"
            )
        body.SetSpatialInertiaInBodyFrame(context, M)
    damping = theta[BODY_PARAMETERS * len(bodies) :][: len(joints)]
    reflected = theta[BODY_PARAMETERS * len(bodies) + len(joints) :]
    actuators = [plant.get_joint_actuator(a) for a in plant.GetJointActuatorIndices()]
    for joint, d, I_r in zip(joints, damping, reflected, strict=True):
        if d < 0.0 or I_r < 0.0:
            raise ValueError(
                f"joint '{joint.name()}': damping {d:.6g}, reflected inertia "
                f"{I_r:.6g}; both must be >= 0"
            )
        joint.SetDampingVector(context, [d] * joint.num_velocities())
        own = [a for a in actuators if a.joint().index() == joint.index()]
        for i, actuator in enumerate(own):
            gear = actuator.gear_ratio(context)
            if i == 0 and I_r > 0.0 and gear == 0.0:
                raise ValueError(
                    f"joint '{joint.name()}': reflected inertia {I_r:.6g} but its "
                    f"actuator '{actuator.name()}' has gear ratio 0"
                )
            actuator.SetRotorInertia(context, I_r / gear**2 if i == 0 and I_r else 0.0)
