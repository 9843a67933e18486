"""Sampled-data versions of the controllers: τ computed every T and held.

A digital controller reads the state at t_k = k T, computes τ_k, and holds
it (zero-order hold) until t_{k+1}. An adaptive law is then discrete too:
its estimate is updated at the samples by forward Euler,

    θ̂[k+1] = θ̂[k] + T θ̂'(t_k),   e.g. θ̂[k+1] = θ̂[k] + T Γ Ydᵀ r_k,

and τ_k uses θ̂[k]. Two systems here, on the common
:class:`SampledAdaptiveController`:

- :class:`SampledConstrainedAdaptiveController`: the paper's law (from
  :mod:`blf_drake.law.control_law` and :mod:`blf_drake.law.barriers`), discrete
  state θ̂ and the held τ;
- :class:`SampledSlotineLiController`: Slotine–Li the same way.

A controller without adaptation (computed torque, the CBF filter) is
sampled by :class:`blf_drake.systems.sample_hold.SampledTorqueController`, a
:class:`~blf_drake.systems.sample_hold.SampleAndHold` on its ``generalized_force``.

The paper's theorem is for the continuous-time law: between samples τ is
not the law's τ(x(t)), so V̇ ≤ −β‖x‖² no longer follows, and where |e| is
near Δ the barrier gain Ke(e) is large and a held torque can step the error
across the bound. The analysis ports report V, and V̇ along the true plant
with the held τ and with θ̂ moving at the rate its updates advance it,
θ̂' = Γ Ydᵀ r evaluated now. (θ̂ itself jumps at the samples, and so does V:
the jumps sum to −∫ θ̃ᵀ Ydᵀ r dt + O(T); between samples V alone has the
uncancelled rᵀ Yd θ̃ and rises about half the time even at tiny T.) This V̇
tends to the continuous law's as T → 0, and its excess over −β‖x‖² is
where sampling starts to cost the guarantee.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import BasicVector, Context, DiscreteValues, LeafSystem

from blf_drake.law.barriers import GainDesign
from blf_drake.law.control_law import (
    ControlGains,
    check_vector,
    control_torque,
    filtered_error,
    parameter_rate,
    tracking_error,
)
from blf_drake.model.dynamics import coriolis_bilinear, inverse_dynamics, mass_matrix
from blf_drake.systems.controller import DeclareControllerInputPorts, TrueModel
from blf_drake.systems.sample_hold import check_period
from blf_drake.systems.slotine_li import (
    SlotineLiGains,
    SlotineLiLyapunov,
    slotine_li_signals,
)


class SampledAdaptiveController(LeafSystem):
    """Common part: discrete θ̂ and held τ, updated every ``period``.

    At every sample t_k (and at initialization, τ only) the subclass's
    :meth:`CalcLaw` gives (τ_k, θ̂'_k) from the inputs at t_k and θ̂[k];
    the update stores τ_k and θ̂[k+1] = θ̂[k] + T θ̂'_k. Input ports
    ``estimated_state``, ``desired_state``, ``desired_acceleration``;
    output ports ``generalized_force`` (held τ) and ``estimated_parameters``
    (θ̂[k]).
    """

    def __init__(self, n: int, theta_hat0: np.ndarray, period: float):
        super().__init__()
        self._n = n
        self._period = check_period(period)
        (
            self._estimated_state,
            self._desired_state,
            self._desired_acceleration,
        ) = DeclareControllerInputPorts(self, n)
        self._theta_hat_index = self.DeclareDiscreteState(theta_hat0)
        self._tau_index = self.DeclareDiscreteState(n)
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._Sample)
        self.DeclareInitializationDiscreteUpdateEvent(self._Initialize)
        self.DeclareVectorOutputPort(
            "generalized_force",
            BasicVector(n),
            lambda c, out: out.SetFromVector(self.held_torque(c)),
            prerequisites_of_calc={self.xd_ticket()},
        )
        self.DeclareVectorOutputPort(
            "estimated_parameters",
            BasicVector(theta_hat0.size),
            lambda c, out: out.SetFromVector(self.theta_hat(c)),
            prerequisites_of_calc={self.xd_ticket()},
        )

    @property
    def period(self) -> float:
        return self._period

    def inputs(self, context: Context) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x, xd, qd'') at ``context``."""
        return (
            self._estimated_state.Eval(context),
            self._desired_state.Eval(context),
            self._desired_acceleration.Eval(context),
        )

    def theta_hat(self, context: Context) -> np.ndarray:
        return context.get_discrete_state(self._theta_hat_index).get_value().copy()

    def held_torque(self, context: Context) -> np.ndarray:
        return context.get_discrete_state(self._tau_index).get_value().copy()

    def CalcLaw(
        self, context: Context, theta_hat: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(τ, θ̂') of the continuous law at the inputs of ``context``."""
        raise NotImplementedError

    def _Initialize(self, context: Context, discrete_state: DiscreteValues) -> None:
        tau, _ = self.CalcLaw(context, self.theta_hat(context))
        discrete_state.set_value(self._tau_index, tau)

    def _Sample(self, context: Context, discrete_state: DiscreteValues) -> None:
        theta_hat = self.theta_hat(context)
        tau, theta_hat_dot = self.CalcLaw(context, theta_hat)
        discrete_state.set_value(self._tau_index, tau)
        discrete_state.set_value(
            self._theta_hat_index, theta_hat + self._period * theta_hat_dot
        )

    def _DeclareAnalysisPort(self, name: str, size: int, calc) -> None:
        self.DeclareVectorOutputPort(
            name,
            BasicVector(size),
            calc,
            prerequisites_of_calc={
                self.xd_ticket(),
                self._estimated_state.ticket(),
                self._desired_state.ticket(),
                self._desired_acceleration.ticket(),
            },
        )


class SampledConstrainedAdaptiveController(TrueModel, SampledAdaptiveController):
    """The paper's law sampled every T: τ_k = Yd θ̂[k] + Kr r_k + Ke(e_k) e_k + vR,
    θ̂[k+1] = θ̂[k] + T Γ Ydᵀ r_k.

    .. pydrake_system::

        name: SampledConstrainedAdaptiveController
        input_ports:
        - estimated_state
        - desired_state
        - desired_acceleration
        output_ports:
        - generalized_force
        - estimated_parameters
        - tracking_error
        - filtered_error
        - barrier_gain
        - lyapunov_value
        - lyapunov_rate

    The ports and arguments are those of
    :class:`blf_drake.systems.controller.ConstrainedAdaptiveController`, plus
    ``period`` T (``desired_regressor``: t ↦ Yd(t), read at the samples).
    The analysis ports are evaluated at the current time (not
    the last sample): e, r and Ke(e) of the plant's state now,
    V = ½ rᵀ M r + (barrier term) + ½ θ̃ᵀ Γ⁻¹ θ̃ with θ̂[k], and V̇ between
    samples with the held τ_k and θ̂ advancing at Γ Ydᵀ r (see the module),
    V̇ = rᵀ (ID(q, q̇, qd'' + α ė) − τ_k) + rᵀ C(q, q̇) r + (Ke e)ᵀ ė
        − θ̃ᵀ Ydᵀ r.
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        regressor,
        design: GainDesign,
        gains: ControlGains,
        theta_hat0: np.ndarray,
        period: float,
        theta: np.ndarray | None = None,
        desired_regressor: Callable[[float], np.ndarray] | None = None,
    ):
        n, p = plant.num_velocities(), regressor.num_parameters
        for name, value, size in (
            ("alpha", gains.alpha, n),
            ("Kr", gains.Kr, n),
            ("Gamma", gains.Gamma, p),
            ("k", design.k, n),
            ("Delta", design.Delta, n),
        ):
            check_vector(name, value, size)
        theta_hat0 = check_vector("theta_hat0", theta_hat0, p, positive=False)
        super().__init__(n, theta_hat0, period)
        self._design, self._gains = design, gains
        self._desired_regressor = desired_regressor
        self._InitTrueModel(plant, regressor, theta)
        self._DeclareAnalysisPort(
            "tracking_error", n, lambda c, o: o.SetFromVector(self._Errors(c)[0])
        )
        self._DeclareAnalysisPort(
            "filtered_error", n, lambda c, o: o.SetFromVector(self._Errors(c)[2])
        )
        self._DeclareAnalysisPort(
            "barrier_gain",
            n,
            lambda c, o: o.SetFromVector(self._design.gain(self._Errors(c)[0])),
        )
        self._DeclareAnalysisPort(
            "lyapunov_value", 1, lambda c, o: o.SetAtIndex(0, self.CalcLyapunovValue(c))
        )
        self._DeclareAnalysisPort(
            "lyapunov_rate", 1, lambda c, o: o.SetAtIndex(0, self.CalcLyapunovRate(c))
        )

    @property
    def design(self) -> GainDesign:
        return self._design

    @property
    def gains(self) -> ControlGains:
        return self._gains

    @property
    def theta(self) -> np.ndarray:
        return self._theta.copy()

    def _Errors(self, context: Context):
        n = self._n
        x, xd, _ = self.inputs(context)
        e = tracking_error(xd[:n], x[:n])
        e_dot = tracking_error(xd[n:], x[n:])
        return e, e_dot, filtered_error(e, e_dot, self._gains.alpha)

    def _DesiredRegressor(self, context: Context) -> np.ndarray:
        if self._desired_regressor is not None:
            return self._desired_regressor(context.get_time())
        n = self._n
        _, xd, qdd = self.inputs(context)
        return self._regressor.calc(xd[:n], xd[n:], qdd)

    def CalcLaw(
        self, context: Context, theta_hat: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        e, _, r = self._Errors(context)
        Yd = self._DesiredRegressor(context)
        Ke = self._design.gain(e)
        return (
            control_torque(self._gains, Yd, theta_hat, e, r, Ke),
            parameter_rate(self._gains, Yd, r),
        )

    def CalcLyapunovValue(self, context: Context) -> float:
        """V = ½ rᵀ M(q) r + (barrier term) + ½ θ̃ᵀ Γ⁻¹ θ̃ with θ̂[k]."""
        n = self._n
        x, _, _ = self.inputs(context)
        e, _, r = self._Errors(context)
        M = mass_matrix(self._plant, self._plant_context, x[:n])
        theta_tilde = self._theta - self.theta_hat(context)
        return float(
            0.5 * r @ M @ r
            + self._design.potential(e)
            + 0.5 * theta_tilde @ (theta_tilde / self._gains.Gamma)
        )

    def CalcLyapunovRate(self, context: Context) -> float:
        """V̇ with the held τ; see the class docstring."""
        n, plant, plant_context = self._n, self._plant, self._plant_context
        x, _, qdd = self.inputs(context)
        q, v = x[:n], x[n:]
        e, e_dot, r = self._Errors(context)
        M_r_dot = inverse_dynamics(
            plant, plant_context, q, v, qdd + self._gains.alpha * e_dot
        ) - self.held_torque(context)
        theta_tilde = self._theta - self.theta_hat(context)
        return float(
            r @ M_r_dot
            + r @ coriolis_bilinear(plant, plant_context, q, v, r)
            + self._design.potential_gradient(e) @ e_dot
            - theta_tilde @ (self._DesiredRegressor(context).T @ r)
        )


class SampledSlotineLiController(SlotineLiLyapunov, SampledAdaptiveController):
    """Slotine–Li sampled every T: τ_k = Y_k θ̂[k] + K s_k,
    θ̂[k+1] = θ̂[k] + T Γ Y_kᵀ s_k.

    .. pydrake_system::

        name: SampledSlotineLiController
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

    As :class:`blf_drake.systems.slotine_li.SlotineLiController`; V̇ is with the held
    τ_k and θ̂ advancing at Γ Yᵀ s evaluated now (see the module).
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        regressor,
        gains: SlotineLiGains,
        theta_hat0: np.ndarray,
        period: float,
        theta: np.ndarray | None = None,
    ):
        n, p = plant.num_velocities(), regressor.num_parameters
        for name, value, size in (
            ("Lambda", gains.Lambda, n),
            ("K", gains.K, n),
            ("Gamma", gains.Gamma, p),
        ):
            check_vector(name, value, size)
        theta_hat0 = check_vector("theta_hat0", theta_hat0, p, positive=False)
        super().__init__(n, theta_hat0, period)
        self._gains = gains
        self._InitTrueModel(plant, regressor, theta)
        self._DeclareAnalysisPort(
            "tracking_error", n, lambda c, o: o.SetFromVector(self._Signals(c).e)
        )
        self._DeclareAnalysisPort(
            "filtered_error", n, lambda c, o: o.SetFromVector(self._Signals(c).s)
        )
        self._DeclareAnalysisPort(
            "lyapunov_value", 1, lambda c, o: o.SetAtIndex(0, self.CalcLyapunov(c)[0])
        )
        self._DeclareAnalysisPort(
            "lyapunov_rate", 1, lambda c, o: o.SetAtIndex(0, self.CalcLyapunov(c)[1])
        )

    @property
    def gains(self) -> SlotineLiGains:
        return self._gains

    @property
    def theta(self) -> np.ndarray:
        return self._theta.copy()

    def _Signals(self, context: Context, theta_hat: np.ndarray | None = None):
        x, xd, qdd = self.inputs(context)
        if theta_hat is None:
            theta_hat = self.theta_hat(context)
        return slotine_li_signals(self._regressor, self._gains, x, xd, qdd, theta_hat)

    def CalcLaw(
        self, context: Context, theta_hat: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        signals = self._Signals(context, theta_hat)
        return signals.tau, signals.theta_hat_dot

    def CalcLyapunov(self, context: Context) -> tuple[float, float]:
        """(V, V̇) now, with the held τ; see :meth:`LyapunovAt`."""
        return self.LyapunovAt(
            *self.inputs(context), self.theta_hat(context), self.held_torque(context)
        )
