"""Linear parameterizations of the arm dynamics, eq. (prop5) of the paper:

    Y(q, v, vd) θ = M(q) vd + C(q, v) v + G(q) + Fd v.

Each regressor has ``calc(q, v, vd) -> (n, p)``, ``parameters(plant_context)
-> (p,)`` (the plant's own θ) and ``parameter_names``. The controller uses
the desired regressor Yd = Y(qd, qd', qd'').
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Context

from blf_drake.dynamics import mass_matrix


class TwoLinkPaperRegressor:
    """The closed-form regressor of the planar two-link direct-drive arm.

    θ = [p1, p2, p3, fd1, fd2] with
    M(q) = [[p1 + 2 p3 cos q2, p2 + p3 cos q2], [p2 + p3 cos q2, p2]] and
    Fd = diag(fd1, fd2); the arm moves in the horizontal plane (G = 0):

        Y = [[a1, a2, cos q2 (2 a1 + a2) − sin q2 (2 v1 v2 + v2²), v1, 0],
             [0, a1 + a2, cos q2 a1 + sin q2 v1², 0, v2]].
    """

    parameter_names = ["p1", "p2", "p3", "fd1", "fd2"]

    def __init__(self, plant: MultibodyPlant):
        if plant.num_velocities() != 2:
            raise ValueError(
                "regressor 'paper' is the closed form of the two-link arm; "
                f"this arm has {plant.num_velocities()} joints (use 'automatic')"
            )
        self._plant = plant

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

