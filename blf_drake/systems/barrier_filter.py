"""The CBF-QP safety filter (``cbf_qp``): computed torque with the nominal
model, filtered each step by a quadratic program that keeps |e_i| within a
margin of Δ_i (:class:`ControlBarrierFilter`, Drake's MathematicalProgram).
Same four ports as the paper's controller.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.solvers import ClarabelSolver, MathematicalProgram
from pydrake.systems.framework import (
    BasicVector,
    Context,
    LeafSystem,
    ValueProducer,
)

from blf_drake.formatting import seconds
from blf_drake.law.control_law import check_vector, tracking_error
from blf_drake.model.dynamics import inverse_dynamics, mass_matrix


@dataclasses.dataclass(frozen=True)
class BarrierFilterGains:
    """The nominal law's Kp, Kd and model scale; the CBF's poles and margin.

    ``poles`` (p1, p2) > 0 set the exponential CBF
    (d/dt + p1)(d/dt + p2) h ≥ 0; ``margin`` in (0, 1] is the fraction of
    Δ_i the filter keeps |e_i| within.
    """

    kp: np.ndarray
    kd: np.ndarray
    poles: tuple[float, float]
    margin: float
    model_scale: float


class ControlBarrierFilter(LeafSystem):
    r"""Computed torque with a (wrong) model, filtered by an exponential CBF QP.

    .. pydrake_system::

        name: ControlBarrierFilter
        input_ports:
        - estimated_state
        - desired_state
        - desired_acceleration
        output_ports:
        - generalized_force
        - estimated_parameters
        - nominal_generalized_force

    The model predicts q̈ = a with τ = M̂(q) a + b̂(q, q̇),
    b̂ = Ĉ q̇ + Ĝ + F̂d q̇ (``model_context``). The nominal law is computed
    torque, a_nom = q̈d + Kp e + Kd ė, τ_nom = M̂ a_nom + b̂. Each joint has two
    barrier functions of relative degree 2, with Δc_i = margin · Δ_i,

        h⁺_i = Δc_i − e_i ≥ 0,   h⁻_i = Δc_i + e_i ≥ 0,

    and the exponential CBF condition (d/dt + p1)(d/dt + p2) h ≥ 0, i.e.
    ḧ + k1 ḣ + k0 h ≥ 0 with k1 = p1 + p2, k0 = p1 p2. As ë = q̈d − a under
    the model, both sides together are a box on a:

        q̈d_i + k1 ė_i − k0 (Δc_i − e_i) ≤ a_i ≤ q̈d_i + k1 ė_i + k0 (Δc_i + e_i),

    never empty (its width is 2 k0 Δc_i). The filter solves, with Drake's
    ``MathematicalProgram`` and Clarabel at every evaluation,

        min_τ ‖τ − τ_nom‖²  s.t. the box on a = M̂⁻¹ (τ − b̂),

    written in a (τ = M̂ a + b̂): min ‖M̂ (a − a_nom)‖² over the box. With
    the exact model and h⁺, h⁻ ≥ 0 and ḣ + p1 h ≥ 0 at t = 0 this keeps
    |e_i| ≤ Δc_i; with a wrong model the plant's ë differs from the
    model's and the margin (Δc < Δ) is what absorbs the difference: no
    guarantee. ``nominal_generalized_force`` is τ_nom.
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        model_context: Context,
        gains: BarrierFilterGains,
        Delta: np.ndarray,
        parameters: np.ndarray,
    ):
        super().__init__()
        n = plant.num_velocities()
        self._n, self._plant, self._gains = n, plant, gains
        self._model_context = model_context
        self._Delta_c = gains.margin * check_vector("Delta", Delta, n)
        p1, p2 = gains.poles
        self._k0, self._k1 = p1 * p2, p1 + p2
        self._estimated_state = self.DeclareVectorInputPort("estimated_state", 2 * n)
        self._desired_state = self.DeclareVectorInputPort("desired_state", 2 * n)
        self._desired_acceleration = self.DeclareVectorInputPort(
            "desired_acceleration", n
        )
        self._prog = MathematicalProgram()
        self._a = self._prog.NewContinuousVariables(n, "a")
        self._cost = self._prog.AddQuadraticCost(
            np.eye(n), np.zeros(n), self._a, is_convex=True
        )
        self._box = self._prog.AddBoundingBoxConstraint(
            -np.ones(n), np.ones(n), self._a
        )
        self._solver = ClarabelSolver()
        self._torques_cache = self.DeclareCacheEntry(
            "nominal and filtered torques",
            ValueProducer(
                allocate=lambda: AbstractValue.Make(None), calc=self._CalcTorques
            ),
            prerequisites_of_calc={
                self._estimated_state.ticket(),
                self._desired_state.ticket(),
                self._desired_acceleration.ticket(),
            },
        )
        torques = {self._torques_cache.ticket()}
        self.DeclareVectorOutputPort(
            "generalized_force",
            BasicVector(n),
            lambda c, o: o.SetFromVector(self._torques_cache.Eval(c)[1]),
            prerequisites_of_calc=torques,
        )
        theta = np.asarray(parameters, dtype=float).copy()
        self.DeclareVectorOutputPort(
            "estimated_parameters",
            BasicVector(theta.size),
            lambda c, o: o.SetFromVector(theta),
            prerequisites_of_calc={self.nothing_ticket()},
        )
        self.DeclareVectorOutputPort(
            "nominal_generalized_force",
            BasicVector(n),
            lambda c, o: o.SetFromVector(self._torques_cache.Eval(c)[0]),
            prerequisites_of_calc=torques,
        )

    def acceleration_box(
        self, e: np.ndarray, e_dot: np.ndarray, qdd_desired: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The bounds on the model's q̈ = a from both CBFs of every joint."""
        center = qdd_desired + self._k1 * e_dot
        return (
            center - self._k0 * (self._Delta_c - e),
            center + self._k0 * (self._Delta_c + e),
        )

    def _CalcTorques(self, context: Context, value: AbstractValue) -> None:
        n, g = self._n, self._gains
        x = self._estimated_state.Eval(context)
        xd = self._desired_state.Eval(context)
        qdd = self._desired_acceleration.Eval(context)
        q, v = x[:n], x[n:]
        e = tracking_error(xd[:n], q)
        e_dot = tracking_error(xd[n:], v)
        a_nom = qdd + g.kp * e + g.kd * e_dot
        plant, model = self._plant, self._model_context
        M = mass_matrix(plant, model, q)
        bias = inverse_dynamics(plant, model, q, v, np.zeros(n))
        lower, upper = self.acceleration_box(e, e_dot, qdd)
        # ‖M (a − a_nom)‖² = aᵀ (MᵀM) a − 2 (MᵀM a_nom)ᵀ a + const.
        MtM = M.T @ M
        self._cost.evaluator().UpdateCoefficients(2.0 * MtM, -2.0 * MtM @ a_nom)
        self._box.evaluator().set_bounds(lower, upper)
        result = self._solver.Solve(self._prog, np.clip(a_nom, lower, upper))
        if not result.is_success():
            raise RuntimeError(
                f"cbf_qp: the QP failed at t = {seconds(context.get_time())} s "
                f"({result.get_solution_result()})"
            )
        a = result.GetSolution(self._a)
        value.set_value((M @ a_nom + bias, M @ a + bias))
