"""Controllers to compare the paper's against, with the same four ports.

Symbols (n joints, p parameters; e = qd − q as in :mod:`blf_drake.control_law`):

- **Computed torque** (``idc_exact``, ``idc_nominal``): Drake's
  ``InverseDynamicsController`` on a model of the arm,
  τ = M̂(q) a + Ĉ(q, q̇) q̇ + Ĝ(q) + F̂d q̇ with a = q̈d + Kp e + Kd ė (+ Ki ∫e).
  With the exact model the error obeys ë + Kd ė + Kp e = 0; the nominal
  model is the arm with every inertial parameter and damping scaled by
  ``model_scale`` (θ̂(0) of the adaptive designs, for a regressor linear in
  θ): :func:`scaled_model_context`.
- **Slotine–Li adaptive control** (``slotine_li``):
  s = ė + Λ e, q̇r = q̇d + Λ e, q̈r = q̈d + Λ ė,
  τ = Y(q, q̇, q̇r, q̈r) θ̂ + K s, θ̂' = Γ Yᵀ s, where
  Y(q, q̇, q̇r, q̈r) θ = M(q) q̈r + C(q, q̇) q̇r + G(q) + Fd q̇r
  (:func:`slotine_li_regressor`). Its Lyapunov function
  V = ½ sᵀ M s + ½ θ̃ᵀ Γ⁻¹ θ̃ has V̇ = −sᵀ (K + Fd) s ≤ 0; it bounds s and
  θ̃ but says nothing of |e_i| < Δ_i.
- **CBF-QP safety filter** (``cbf_qp``): computed torque with the nominal
  model, filtered by a quadratic program: :class:`ControlBarrierFilter`.

Each is a System with input ports ``estimated_state``, ``desired_state``,
``desired_acceleration`` and output ports ``generalized_force`` and
``estimated_parameters`` (θ̂, or the constant θ of the controller's model),
so it runs in :func:`blf_drake.diagram.ConnectClosedLoop`.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import BodyIndex, SpatialInertia
from pydrake.solvers import ClarabelSolver, MathematicalProgram
from pydrake.systems.controllers import InverseDynamicsController
from pydrake.systems.framework import (
    BasicVector,
    Context,
    Diagram,
    DiagramBuilder,
    LeafSystem,
    ValueProducer,
)
from pydrake.systems.primitives import ConstantVectorSource

from blf_drake.control_law import check_vector, filtered_error, tracking_error
from blf_drake.controller import DeclareControllerInputPorts, TrueModel
from blf_drake.dynamics import coriolis_bilinear, inverse_dynamics, mass_matrix

#: Names of the baseline designs a scenario can list in ``controller.designs``.
BASELINES = ("idc_exact", "idc_nominal", "slotine_li", "cbf_qp")

_DESIRED_PORTS = ("estimated_state", "desired_state", "desired_acceleration")


# ------------------------------------------------------------------- gains


@dataclasses.dataclass(frozen=True)
class ComputedTorqueGains:
    """Kp, Kd, Ki (diagonals) and the model's scale (1: the exact model)."""

    kp: np.ndarray
    kd: np.ndarray
    ki: np.ndarray
    model_scale: float = 1.0


@dataclasses.dataclass(frozen=True)
class SlotineLiGains:
    """Λ, K (n entries) and Γ (p entries), diagonals of positive matrices."""

    Lambda: np.ndarray
    K: np.ndarray
    Gamma: np.ndarray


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


# ------------------------------------------------------------------- models


def moving_bodies(plant: MultibodyPlant) -> list:
    """The bodies not welded to the world (those whose inertia moves)."""
    welded = {b.index() for b in plant.GetBodiesWeldedTo(plant.world_body())}
    return [
        plant.get_body(BodyIndex(i))
        for i in range(plant.num_bodies())
        if BodyIndex(i) not in welded
    ]


def scale_parameters(plant: MultibodyPlant, context: Context, scale: float) -> None:
    """Multiplies every inertial parameter and damping in ``context`` by ``scale``.

    Every moving body's mass and rotational inertia are multiplied by
    ``scale`` (its centre of mass is kept), and so is every joint's viscous
    damping: M → s M, C → s C, G → s G, Fd → s Fd, hence θ → s θ for any
    regressor linear in the inertial parameters. ``scale`` must be > 0 (at
    0 the model has no mass).
    """
    if not (np.isfinite(scale) and scale > 0.0):
        raise ValueError(f"model scale = {scale}: must be > 0")
    for body in moving_bodies(plant):
        M_BBo_B = body.CalcSpatialInertiaInBodyFrame(context)
        body.SetSpatialInertiaInBodyFrame(
            context,
            SpatialInertia(
                scale * M_BBo_B.get_mass(),
                M_BBo_B.get_com(),
                M_BBo_B.get_unit_inertia(),
            ),
        )
    for index in plant.GetJointIndices():
        joint = plant.get_joint(index)
        if joint.num_velocities() > 0:
            joint.SetDampingVector(context, scale * joint.GetDampingVector(context))


def scaled_model_context(plant: MultibodyPlant, scale: float) -> Context:
    """A new context of ``plant``, its parameters × scale (:func:`scale_parameters`)."""
    context = plant.CreateDefaultContext()
    scale_parameters(plant, context, scale)
    return context


# ---------------------------------------------------------- computed torque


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


# --------------------------------------------------------------- Slotine–Li


def slotine_li_regressor(
    regressor, q: np.ndarray, v: np.ndarray, qr_dot: np.ndarray, qr_ddot: np.ndarray
) -> np.ndarray:
    """Y(q, q̇, q̇r, q̈r) with Y θ = M(q) q̈r + C(q, q̇) q̇r + G(q) + Fd q̇r.

    Built from ``regressor.calc`` (Y(q, x, a) θ = M a + B(x, x) + G + Fd x,
    with B(a, b) = C(q, a) b the symmetric bilinear form of the Christoffel
    C). ``calc(q, q̇r, q̈r)`` would give C(q, q̇r) q̇r, not C(q, q̇) q̇r. By
    polarization, with u = q̇/2 and w = 2 q̇r (so that B(u, w) = B(q̇, q̇r)),

        [Y(q, u + w, 0) − Y(q, u − w, 0)] θ = 4 B(q̇, q̇r) + 4 Fd q̇r,

    and Y(q, 0, q̈r) θ = M q̈r + G, so

        Y_SL = Y(q, 0, q̈r) + [Y(q, q̇/2 + 2 q̇r, 0) − Y(q, q̇/2 − 2 q̇r, 0)] / 4.

    Three calls are the fewest: no two combine the gravity, damping and
    Coriolis parts in the proportions needed.
    """
    zero = np.zeros_like(qr_ddot)
    u, w = 0.5 * v, 2.0 * qr_dot
    return regressor.calc(q, zero, qr_ddot) + 0.25 * (
        regressor.calc(q, u + w, zero) - regressor.calc(q, u - w, zero)
    )


@dataclasses.dataclass
class SlotineLiSignals:
    """What τ, θ̂' and the analysis share at one instant."""

    q: np.ndarray
    v: np.ndarray
    qdd_desired: np.ndarray
    e: np.ndarray
    e_dot: np.ndarray
    s: np.ndarray
    Y: np.ndarray
    theta_hat: np.ndarray
    tau: np.ndarray
    theta_hat_dot: np.ndarray


def slotine_li_signals(
    regressor,
    gains: SlotineLiGains,
    x: np.ndarray,
    xd: np.ndarray,
    qdd_desired: np.ndarray,
    theta_hat: np.ndarray,
) -> SlotineLiSignals:
    """s = ė + Λ e, τ = Y θ̂ + K s, θ̂' = Γ Yᵀ s at state x = (q, q̇)."""
    n = qdd_desired.size
    q, v = x[:n], x[n:]
    e = tracking_error(xd[:n], q)
    e_dot = tracking_error(xd[n:], v)
    s = filtered_error(e, e_dot, gains.Lambda)
    qr_dot = xd[n:] + gains.Lambda * e
    qr_ddot = qdd_desired + gains.Lambda * e_dot
    Y = slotine_li_regressor(regressor, q, v, qr_dot, qr_ddot)
    return SlotineLiSignals(
        q=q,
        v=v,
        qdd_desired=qdd_desired,
        e=e,
        e_dot=e_dot,
        s=s,
        Y=Y,
        theta_hat=theta_hat,
        tau=Y @ theta_hat + gains.K * s,
        theta_hat_dot=gains.Gamma * (Y.T @ s),
    )


def slotine_li_lyapunov(
    plant: MultibodyPlant,
    plant_context: Context,
    gains: SlotineLiGains,
    theta: np.ndarray,
    signals: SlotineLiSignals,
    tau: np.ndarray,
    theta_hat_dot: np.ndarray,
) -> tuple[float, float]:
    """(V, V̇) of Slotine–Li, V = ½ sᵀ M(q) s + ½ θ̃ᵀ Γ⁻¹ θ̃, θ̃ = θ − θ̂.

    V̇ along the true plant with the applied ``tau`` and the estimate's rate
    ``theta_hat_dot``: M ṡ = M(q̈d + Λ ė) + C q̇ + G + Fd q̇ − τ, the inverse
    dynamics at q̈d + Λ ė minus τ, and ½ sᵀ Ṁ s = sᵀ C(q, q̇) s, so

        V̇ = sᵀ (ID(q, q̇, q̈d + Λ ė) − τ) + sᵀ C(q, q̇) s − θ̃ᵀ Γ⁻¹ θ̂'.

    For the continuous law this equals −sᵀ (K + Fd) s.
    """
    g = signals
    M = mass_matrix(plant, plant_context, g.q)
    theta_tilde = theta - g.theta_hat
    V = 0.5 * g.s @ M @ g.s + 0.5 * theta_tilde @ (theta_tilde / gains.Gamma)
    M_s_dot = (
        inverse_dynamics(
            plant, plant_context, g.q, g.v, g.qdd_desired + gains.Lambda * g.e_dot
        )
        - tau
    )
    Vdot = (
        g.s @ M_s_dot
        + g.s @ coriolis_bilinear(plant, plant_context, g.q, g.v, g.s)
        - theta_tilde @ (theta_hat_dot / gains.Gamma)
    )
    return float(V), float(Vdot)


class SlotineLiLyapunov(TrueModel):
    """V and V̇ of Slotine–Li control, for its continuous and sampled systems.

    The system provides ``_regressor``, ``_gains``, ``_plant``,
    ``_plant_context``, ``_theta`` and ``CalcLyapunov(context) -> (V, V̇)``;
    ``SetTrueParameters`` (of :class:`blf_drake.controller.TrueModel`) makes
    V and V̇ those of a true arm other than the plant's defaults.
    """

    def CalcLyapunovValue(self, context: Context) -> float:
        """V = ½ sᵀ M(q) s + ½ θ̃ᵀ Γ⁻¹ θ̃ (what Simulate records as V(0))."""
        return self.CalcLyapunov(context)[0]

    def LyapunovAt(
        self,
        x: np.ndarray,
        xd: np.ndarray,
        qdd_desired: np.ndarray,
        theta_hat: np.ndarray,
        tau: np.ndarray,
    ) -> tuple[float, float]:
        """(V, V̇) at given signals with the applied ``tau`` (e.g. logged, or
        held by a sampled controller), θ̂' = Γ Yᵀ s at these signals."""
        signals = slotine_li_signals(
            self._regressor, self._gains, x, xd, qdd_desired, theta_hat
        )
        return slotine_li_lyapunov(
            self._plant,
            self._plant_context,
            self._gains,
            self._theta,
            signals,
            tau,
            signals.theta_hat_dot,
        )


class SlotineLiController(SlotineLiLyapunov, LeafSystem):
    """τ = Y(q, q̇, q̇r, q̈r) θ̂ + K s, θ̂' = Γ Yᵀ s (Slotine and Li, 1987).

    .. pydrake_system::

        name: SlotineLiController
        input_ports:
        - estimated_state
        - desired_state
        - desired_acceleration
        output_ports:
        - generalized_force
        - estimated_parameters
        - tracking_error
        - filtered_error
        - lyapunov_value
        - lyapunov_rate

    Continuous state θ̂. ``filtered_error`` is s = ė + Λ e;
    ``lyapunov_value`` and ``lyapunov_rate`` are V and V̇ of
    :func:`slotine_li_lyapunov` (they need the true model: ``plant`` and
    ``theta``, read from the plant through ``regressor.parameters`` by
    default; neither enters τ). For the sampled law see
    :class:`blf_drake.sampled.SampledSlotineLiController`.
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        regressor,
        gains: SlotineLiGains,
        theta_hat0: np.ndarray,
        theta: np.ndarray | None = None,
    ):
        super().__init__()
        n, p = plant.num_velocities(), regressor.num_parameters
        for name, value, size in (
            ("Lambda", gains.Lambda, n),
            ("K", gains.K, n),
            ("Gamma", gains.Gamma, p),
        ):
            check_vector(name, value, size)
        self._n, self._gains = n, gains
        self._InitTrueModel(plant, regressor, theta)
        theta_hat0 = check_vector("theta_hat0", theta_hat0, p, positive=False)
        (
            self._estimated_state,
            self._desired_state,
            self._desired_acceleration,
        ) = DeclareControllerInputPorts(self, n)
        self.DeclareContinuousState(BasicVector(theta_hat0))
        self._signals_cache = self.DeclareCacheEntry(
            "control signals",
            ValueProducer(
                allocate=lambda: AbstractValue.Make(None), calc=self._CalcSignals
            ),
            prerequisites_of_calc={
                self._estimated_state.ticket(),
                self._desired_state.ticket(),
                self._desired_acceleration.ticket(),
                self.xc_ticket(),
            },
        )
        signals = {self._signals_cache.ticket()}

        def output(name, size, calc, prerequisites=signals):
            self.DeclareVectorOutputPort(
                name, BasicVector(size), calc, prerequisites_of_calc=prerequisites
            )

        output("generalized_force", n, lambda c, o: o.SetFromVector(self._S(c).tau))
        output(
            "estimated_parameters",
            p,
            lambda c, o: o.SetFromVector(
                c.get_continuous_state_vector().CopyToVector()
            ),
            {self.xc_ticket()},
        )
        output("tracking_error", n, lambda c, o: o.SetFromVector(self._S(c).e))
        output("filtered_error", n, lambda c, o: o.SetFromVector(self._S(c).s))
        output(
            "lyapunov_value", 1, lambda c, o: o.SetAtIndex(0, self.CalcLyapunov(c)[0])
        )
        output(
            "lyapunov_rate", 1, lambda c, o: o.SetAtIndex(0, self.CalcLyapunov(c)[1])
        )

    @property
    def gains(self) -> SlotineLiGains:
        return self._gains

    @property
    def theta(self) -> np.ndarray:
        """The true θ the analysis ports use (never used in τ)."""
        return self._theta.copy()

    def _CalcSignals(self, context: Context, value: AbstractValue) -> None:
        value.set_value(
            slotine_li_signals(
                self._regressor,
                self._gains,
                self._estimated_state.Eval(context),
                self._desired_state.Eval(context),
                self._desired_acceleration.Eval(context),
                context.get_continuous_state_vector().CopyToVector(),
            )
        )

    def _S(self, context: Context) -> SlotineLiSignals:
        return self._signals_cache.Eval(context)

    def DoCalcTimeDerivatives(self, context: Context, derivatives) -> None:
        derivatives.get_mutable_vector().SetFromVector(self._S(context).theta_hat_dot)

    def CalcLyapunov(self, context: Context) -> tuple[float, float]:
        """(V, V̇) at ``context``; see :func:`slotine_li_lyapunov`."""
        g = self._S(context)
        return slotine_li_lyapunov(
            self._plant,
            self._plant_context,
            self._gains,
            self._theta,
            g,
            g.tau,
            g.theta_hat_dot,
        )


def fill_slotine_li_analysis(controller, result, trajectory) -> None:
    """Sets ``result.e``, ``r`` (s), ``V``, ``Vdot`` of a Slotine–Li run from its logs.

    :func:`blf_drake.diagram.ConnectClosedLoop` logs the analysis ports of
    the paper's controller only (``barrier_gain`` among them), so V and V̇
    are evaluated here at every logged sample, by the controller's own
    ``LyapunovAt``, from the logged state, estimate and applied torque.
    """
    if len(result.t) == 0:
        return
    n = result.q.shape[1]
    V, Vdot, s = [], [], []
    for k, t in enumerate(result.t):
        x = np.concatenate([result.q[k], result.v[k]])
        xd = np.concatenate([result.qd[k], result.qd_dot[k]])
        qdd = trajectory.Eval(t)[2]
        V_k, Vdot_k = controller.LyapunovAt(
            x, xd, qdd, result.theta_hat[k], result.tau[k]
        )
        V.append(V_k)
        Vdot.append(Vdot_k)
        e, e_dot = xd[:n] - x[:n], xd[n:] - x[n:]
        s.append(filtered_error(e, e_dot, controller.gains.Lambda))
    result.e = result.qd - result.q
    result.r = np.array(s)
    result.V = np.array(V)
    result.Vdot = np.array(Vdot)


# ------------------------------------------------------------ CBF-QP filter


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
                f"cbf_qp: the QP failed at t = {context.get_time():.6g} s "
                f"({result.get_solution_result()})"
            )
        a = result.GetSolution(self._a)
        value.set_value((M @ a_nom + bias, M @ a + bias))


# ----------------------------------------------------------------- building


def MakeBaselineController(
    name: str,
    plant: MultibodyPlant,
    regressor,
    gains: ComputedTorqueGains | SlotineLiGains | BarrierFilterGains,
    *,
    Delta: np.ndarray,
    theta_hat0: np.ndarray,
):
    """The continuous-time baseline called ``name`` (one of :data:`BASELINES`)."""
    if name == "slotine_li":
        return SlotineLiController(plant, regressor, gains, theta_hat0)
    if name not in BASELINES:
        raise ValueError(f"unknown baseline '{name}'; choose one of {BASELINES}")
    model_context = scaled_model_context(plant, gains.model_scale)
    parameters = regressor.parameters(model_context)
    if name == "cbf_qp":
        return ControlBarrierFilter(plant, model_context, gains, Delta, parameters)
    return ComputedTorqueController(plant, model_context, gains, parameters)
