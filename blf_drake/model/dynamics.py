"""Rigid-body quantities of a MultibodyPlant that the paper's analysis needs.

Drake's ``CalcInverseDynamics`` with zero applied forces returns only
M(q) vd + C(q, v) v; gravity and joint damping enter through the plant's
force elements. These helpers give the full left side of the paper's model,
eq. (1): M(q) vd + C(q, v) v + G(q) + Fd v.
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import MultibodyForces
from pydrake.systems.framework import Context


def inverse_dynamics(
    plant: MultibodyPlant,
    context: Context,
    q: np.ndarray,
    v: np.ndarray,
    vd: np.ndarray,
) -> np.ndarray:
    """Returns M(q) vd + C(q, v) v + G(q) + Fd v, gravity and damping included.

    ``context`` is a context of ``plant`` whose positions and velocities are
    overwritten.
    """
    plant.SetPositions(context, q)
    plant.SetVelocities(context, v)
    forces = MultibodyForces(plant)
    plant.CalcForceElementsContribution(context, forces)
    return plant.CalcInverseDynamics(context, vd, forces)


def coriolis_bilinear(
    plant: MultibodyPlant,
    context: Context,
    q: np.ndarray,
    v: np.ndarray,
    w: np.ndarray,
) -> np.ndarray:
    """Returns C(q, v) w for the Christoffel-symbol Coriolis matrix.

    Drake gives the quadratic form C(q, x) x (``CalcBiasTerm``); the
    Christoffel factorization makes it a symmetric bilinear form
    B(v, w) = C(q, v) w, so by polarization
    B(v, w) = (C(q, v+w)(v+w) − C(q, v−w)(v−w)) / 4. With this C the
    skew-symmetry of Property 2 holds: ½ wᵀ Ṁ(q) w = wᵀ C(q, v) w.
    ``context`` is overwritten.
    """
    plant.SetPositions(context, q)
    plant.SetVelocities(context, v + w)
    plus = plant.CalcBiasTerm(context)
    plant.SetVelocities(context, v - w)
    minus = plant.CalcBiasTerm(context)
    return 0.25 * (plus - minus)


def mass_matrix(plant: MultibodyPlant, context: Context, q: np.ndarray) -> np.ndarray:
    """Returns M(q); ``context`` is overwritten."""
    plant.SetPositions(context, q)
    return plant.CalcMassMatrix(context)


def uncertain_dynamics(
    plant: MultibodyPlant,
    context: Context,
    q: np.ndarray,
    v: np.ndarray,
    qd: np.ndarray,
    qd_dot: np.ndarray,
    qd_ddot: np.ndarray,
    alpha: np.ndarray,
) -> np.ndarray:
    """χ of the paper's eq. (16), from the true model.

    χ = M(q)(qd'' + α ė) + C(q, q̇)(qd' + α e) + G(q) + Fd q̇ − Yd θ.
    With ID(q, v, a) = M a + C v + G + Fd v, r = ė + α e and Yd θ the
    inverse dynamics along the desired trajectory, this is
    χ = ID(q, v, qd'' + α ė) + C(q, v) r − ID(qd, qd', qd'').
    ``context`` is overwritten.
    """
    e, e_dot = qd - q, qd_dot - v
    r = e_dot + alpha * e
    return (
        inverse_dynamics(plant, context, q, v, qd_ddot + alpha * e_dot)
        + coriolis_bilinear(plant, context, q, v, r)
        - inverse_dynamics(plant, context, qd, qd_dot, qd_ddot)
    )
