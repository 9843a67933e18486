"""The paper's closed-form regressor of the planar two-link direct-drive arm
(the arm of its simulations): Y(q, v, vd) θ of eq. (9) with
θ = [p1, p2, p3, fd1, fd2]. Same interface as
:class:`blf_drake.model.regressor.JointTorqueRegressor`."""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Context

from blf_drake.model.dynamics import mass_matrix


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
