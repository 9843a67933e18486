"""Controllers to compare the paper's against, with the same four ports.

Symbols (n joints, p parameters; e = qd − q as in :mod:`blf_drake.law.control_law`):

- **Computed torque** (``idc_exact``, ``idc_nominal``): Drake's
  ``InverseDynamicsController`` on a model of the arm,
  τ = M̂(q) a + Ĉ(q, q̇) q̇ + Ĝ(q) + F̂d q̇ with a = q̈d + Kp e + Kd ė (+ Ki ∫e).
  With the exact model the error obeys ë + Kd ė + Kp e = 0; the nominal
  model is the arm with every inertial parameter and damping scaled by
  ``model_scale`` (θ̂(0) of the adaptive designs, for a regressor linear in
  θ): :func:`blf_drake.model.arms.scaled_model_context`.
- **Slotine–Li adaptive control** (``slotine_li``):
  s = ė + Λ e, q̇r = q̇d + Λ e, q̈r = q̈d + Λ ė,
  τ = Y(q, q̇, q̇r, q̈r) θ̂ + K s, θ̂' = Γ Yᵀ s, where
  Y(q, q̇, q̇r, q̈r) θ = M(q) q̈r + C(q, q̇) q̇r + G(q) + Fd q̇r
  (:mod:`blf_drake.systems.slotine_li`). Its Lyapunov function
  V = ½ sᵀ M s + ½ θ̃ᵀ Γ⁻¹ θ̃ has V̇ = −sᵀ (K + Fd) s ≤ 0; it bounds s and
  θ̃ but says nothing of |e_i| < Δ_i.
- **CBF-QP safety filter** (``cbf_qp``): computed torque with the nominal
  model, filtered by a quadratic program (:mod:`blf_drake.systems.barrier_filter`).

Each is a System with input ports ``estimated_state``, ``desired_state``,
``desired_acceleration`` and output ports ``generalized_force`` and
``estimated_parameters`` (θ̂, or the constant θ of the controller's model),
so it runs in :func:`blf_drake.systems.diagram.ConnectClosedLoop`.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.controllers import InverseDynamicsController
from pydrake.systems.framework import (
    Context,
    Diagram,
    DiagramBuilder,
)
from pydrake.systems.primitives import ConstantVectorSource

#: Names of the baseline designs a scenario can list in ``controller.designs``.
BASELINES = ("idc_exact", "idc_nominal", "slotine_li", "cbf_qp")

_DESIRED_PORTS = ("estimated_state", "desired_state", "desired_acceleration")


@dataclasses.dataclass(frozen=True)
class ComputedTorqueGains:
    """Kp, Kd, Ki (diagonals) and the model's scale (1: the exact model)."""

    kp: np.ndarray
    kd: np.ndarray
    ki: np.ndarray
    model_scale: float = 1.0


class ComputedTorqueController(Diagram):
    """Drake's ``InverseDynamicsController`` on a model, with θ as an output.

    .. pydrake_system::

        name: ComputedTorqueController
        input_ports:
        - estimated_state
        - desired_state
        - desired_acceleration
        output_ports:
        - generalized_force
        - estimated_parameters

    τ = ID_model(q, q̇, q̈d + Kp e + Kd ė + Ki ∫e), where
    ID_model(q, v, a) = M̂ a + Ĉ v + Ĝ + F̂d v is the inverse dynamics of
    ``plant`` at the parameters of ``model_context``; ``estimated_parameters``
    is the model's θ (constant), for comparison with the adaptive estimates.
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        model_context: Context,
        gains: ComputedTorqueGains,
        parameters: np.ndarray,
    ):
        super().__init__()
        builder = DiagramBuilder()
        controller = builder.AddNamedSystem(
            "inverse_dynamics_controller",
            InverseDynamicsController(
                plant,
                kp=gains.kp,
                ki=gains.ki,
                kd=gains.kd,
                has_reference_acceleration=True,
                plant_context=model_context,
            ),
        )
        for name in _DESIRED_PORTS:
            builder.ExportInput(controller.GetInputPort(name), name)
        builder.ExportOutput(
            controller.GetOutputPort("generalized_force"), "generalized_force"
        )
        theta = builder.AddNamedSystem(
            "model_parameters", ConstantVectorSource(np.asarray(parameters, float))
        )
        builder.ExportOutput(theta.get_output_port(), "estimated_parameters")
        builder.BuildInto(self)
