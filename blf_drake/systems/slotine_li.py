"""Slotine–Li adaptive control, the usual adaptive alternative (``slotine_li``).

    s = ė + Λ e, q̇r = q̇d + Λ e, q̈r = q̈d + Λ ė,
    τ = Y(q, q̇, q̇r, q̈r) θ̂ + K s, θ̂' = Γ Yᵀ s,

where Y(q, q̇, q̇r, q̈r) θ = M(q) q̈r + C(q, q̇) q̇r + G(q) + Fd q̇r
(:func:`slotine_li_regressor`). Its Lyapunov function
V = ½ sᵀ M s + ½ θ̃ᵀ Γ⁻¹ θ̃ has V̇ = −sᵀ (K + Fd) s ≤ 0; it bounds s and θ̃
but says nothing of |e_i| < Δ_i. Same four ports as the paper's controller.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import (
    BasicVector,
    Context,
    LeafSystem,
    ValueProducer,
)

from blf_drake.law.control_law import check_vector, filtered_error, tracking_error
from blf_drake.model.dynamics import coriolis_bilinear, inverse_dynamics, mass_matrix
from blf_drake.systems.controller import DeclareControllerInputPorts, TrueModel


@dataclasses.dataclass(frozen=True)
class SlotineLiGains:
    """Λ, K (n entries) and Γ (p entries), diagonals of positive matrices."""

    Lambda: np.ndarray
    K: np.ndarray
    Gamma: np.ndarray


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
    ``SetTrueParameters`` (of :class:`blf_drake.systems.controller.TrueModel`) makes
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
    :class:`blf_drake.systems.sampled.SampledSlotineLiController`.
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

    :func:`blf_drake.systems.diagram.ConnectClosedLoop` logs the analysis ports of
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
