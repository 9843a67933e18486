"""The paper's position-constrained desired-compensation adaptive controller.

A LeafSystem with continuous state θ̂ (the parameter estimate). The law
itself lives in :mod:`blf_drake.law.control_law` and the gain designs in
:mod:`blf_drake.law.barriers`; this module wires them to ports.

Analysis outputs need the true model: the controller is given a plant (the
one it drives) and reads M(q), C, G, Fd and θ from a plant context of its
own. They are computed only when their ports are evaluated and never enter τ.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import BasicVector, Context, LeafSystem, ValueProducer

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


class TrueModel:
    """The true arm an analysis model follows: ``SetTrueParameters``.

    The system keeps ``_regressor``, ``_plant_context`` (a context of the
    plant it drives, for M, C, G, Fd in V and V̇) and ``_theta`` (θ in
    θ̃ = θ − θ̂). Only analysis reads them; τ and θ̂' never do.
    """

    def _InitTrueModel(self, plant: MultibodyPlant, regressor, theta) -> None:
        """The analysis model: a context of ``plant`` and θ, by default read
        from it through ``regressor.parameters``."""
        self._plant = plant
        self._regressor = regressor
        self._plant_context = plant.CreateDefaultContext()
        self._theta = (
            regressor.parameters(self._plant_context)
            if theta is None
            else check_vector("theta", theta, regressor.num_parameters, positive=False)
        )

    @property
    def true_arm_plant(self) -> MultibodyPlant:
        """The plant whose context :attr:`true_arm_context` is."""
        return self._plant

    @property
    def true_arm_context(self) -> Context:
        """The context of the plant that holds the true arm's parameters
        (the analysis reads it; its state is overwritten per evaluation)."""
        return self._plant_context

    def SetTrueParameters(self, plant_context: Context) -> None:
        """Copies the true arm's parameters from ``plant_context`` (of the same
        plant); θ is re-read from them, θ = regressor.parameters(context)."""
        # Parameters only: the analysis context's state is set per call.
        self._plant_context.get_mutable_parameters().SetFrom(
            plant_context.get_parameters()
        )
        self._theta = self._regressor.parameters(self._plant_context)


def DeclareControllerInputPorts(system: LeafSystem, n: int) -> tuple:
    """Declares ``estimated_state`` (q, v), ``desired_state`` (qd, qd') and
    ``desired_acceleration`` (qd'') on ``system``; returns the three ports."""
    return (
        system.DeclareVectorInputPort("estimated_state", 2 * n),
        system.DeclareVectorInputPort("desired_state", 2 * n),
        system.DeclareVectorInputPort("desired_acceleration", n),
    )


@dataclasses.dataclass(slots=True)
class _Signals:
    """What τ and θ̂' share at one context (one cache entry).

    ``x`` is the state (q, v) read; q and v are sliced from it only where
    the analysis asks (τ and θ̂' do not). ``theta_hat`` is a read-only view
    of the controller's continuous state: read the fields only while the
    entry is up to date, i.e. right after evaluating it (as every reader
    here does); a change of the state invalidates the entry.
    """

    x: np.ndarray
    e: np.ndarray
    e_dot: np.ndarray
    r: np.ndarray
    Ke: np.ndarray
    theta_hat: np.ndarray
    tau: np.ndarray
    theta_hat_dot: np.ndarray

    @property
    def q(self) -> np.ndarray:
        return self.x[: len(self.e)]

    @property
    def v(self) -> np.ndarray:
        return self.x[len(self.e) :]


class ConstrainedAdaptiveController(TrueModel, LeafSystem):
    """τ = Yd θ̂ + Kr r + Ke(e) e + (kn ρ1² + ρ2) r, θ̂' = Γ Ydᵀ r.

    .. pydrake_system::

        name: ConstrainedAdaptiveController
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

    ``estimated_state`` is (q, v), ``desired_state`` (qd, qd'),
    ``desired_acceleration`` qd''; ``generalized_force`` is τ in velocity
    order; ``estimated_parameters`` is θ̂; ``barrier_gain`` the diagonal of
    Ke(e) as τ uses it (held at its value at the cap for |e_i| past the
    cap, :meth:`blf_drake.law.barriers.GainDesign.gain`); ``lyapunov_value`` is
    V = ½ rᵀ M(q) r + (barrier term) + ½ θ̃ᵀ Γ⁻¹ θ̃ with θ̃ = θ − θ̂, and
    ``lyapunov_rate`` its exact time derivative along the closed loop.

    Parameters
    ----------
    plant : the finalized plant the controller drives (used for analysis
        ports only).
    regressor : object with ``calc(q, v, vd) -> (n, p)`` and
        ``parameters(plant_context) -> (p,)``; Yd = calc(qd, qd', qd'').
    design : the tracking-error gain design Ke(e).
    gains : α, Kr, Γ, kn, ρ1, ρ2.
    theta_hat0 : θ̂(0), p entries.
    desired_regressor : optional t ↦ Yd(t) for a desired trajectory known in
        advance (Yd depends on time only), e.g. a table precomputed along
        it; by default Yd is computed online from the desired input ports.
    theta : the true θ for the analysis ports; by default read from the
        plant through ``regressor.parameters``. A true arm other than the
        plant's defaults is given by :meth:`SetTrueParameters` (which then
        replaces ``theta``), e.g. by :func:`blf_drake.systems.simulation.Simulate`.
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        regressor,
        design: GainDesign,
        gains: ControlGains,
        theta_hat0: np.ndarray,
        theta: np.ndarray | None = None,
        desired_regressor: Callable[[float], np.ndarray] | None = None,
    ):
        super().__init__()
        n = plant.num_velocities()
        p = regressor.num_parameters
        for name, value, size in (
            ("alpha", gains.alpha, n),
            ("Kr", gains.Kr, n),
            ("Gamma", gains.Gamma, p),
            ("k", design.k, n),
            ("Delta", design.Delta, n),
        ):
            check_vector(name, value, size)
        self._n = n
        self._design = design
        self._gains = gains
        self._InitTrueModel(plant, regressor, theta)
        theta_hat0 = check_vector("theta_hat0", theta_hat0, p, positive=False)

        (
            self._estimated_state,
            self._desired_state,
            self._desired_acceleration,
        ) = DeclareControllerInputPorts(self, n)
        self.DeclareContinuousState(BasicVector(theta_hat0))

        desired = {self._desired_state.ticket(), self._desired_acceleration.ticket()}
        if desired_regressor is None:
            # Online: Yd from the desired inputs, cached apart from τ because
            # it does not change with the state (e.g. an implicit integrator's
            # Jacobian perturbs only the state).
            Yd_cache = self.DeclareCacheEntry(
                "desired regressor Yd",
                self._MakeValueProducer(self._CalcDesiredRegressor),
                prerequisites_of_calc=desired,
            )
            self._eval_Yd = Yd_cache.Eval
            Yd_ticket = Yd_cache.ticket()
        else:
            # Known in advance: a lookup by time, cheap enough to do in place.
            self._eval_Yd = None
            Yd_ticket = self.time_ticket()
        self._desired_regressor = desired_regressor
        self._signals_cache = self.DeclareCacheEntry(
            "control signals",
            self._MakeValueProducer(self._CalcSignals),
            prerequisites_of_calc={
                self._estimated_state.ticket(),
                self._desired_state.ticket(),
                Yd_ticket,
                self.xc_ticket(),
            },
        )
        self._eval_signals = self._signals_cache.Eval  # bound once: hot
        self._gain = design.gain
        signals = {self._signals_cache.ticket()}

        def vector_output(name, size, calc, prerequisites=signals):
            return self.DeclareVectorOutputPort(
                name, BasicVector(size), calc, prerequisites_of_calc=prerequisites
            )

        vector_output(
            "generalized_force",
            n,
            lambda c, out: out.SetFromVector(self._eval_signals(c).tau),
        )
        vector_output(
            "estimated_parameters",
            p,
            lambda c, out: out.SetFromVector(
                c.get_continuous_state_vector().CopyToVector()
            ),
            {self.xc_ticket()},
        )
        vector_output(
            "tracking_error", n, lambda c, out: out.SetFromVector(self._Signals(c).e)
        )
        vector_output(
            "filtered_error", n, lambda c, out: out.SetFromVector(self._Signals(c).r)
        )
        vector_output(
            "barrier_gain", n, lambda c, out: out.SetFromVector(self._Signals(c).Ke)
        )
        vector_output(
            "lyapunov_value",
            1,
            lambda c, out: out.SetAtIndex(0, self.CalcLyapunovValue(c)),
        )
        vector_output(
            "lyapunov_rate",
            1,
            lambda c, out: out.SetAtIndex(0, self.CalcLyapunovRate(c)),
            {self._signals_cache.ticket(), self._desired_acceleration.ticket()},
        )

    @staticmethod
    def _MakeValueProducer(calc):
        return ValueProducer(allocate=lambda: AbstractValue.Make(None), calc=calc)

    # Accessors for users of the controller.
    @property
    def design(self) -> GainDesign:
        return self._design

    @property
    def gains(self) -> ControlGains:
        return self._gains

    @property
    def regressor(self):
        return self._regressor

    @property
    def desired_regressor(self) -> Callable[[float], np.ndarray] | None:
        """The t ↦ Yd(t) given (e.g. a table), or None: Yd computed online."""
        return self._desired_regressor

    @property
    def theta(self) -> np.ndarray:
        """The true θ the analysis ports use (never used in τ)."""
        return self._theta.copy()

    # Calculations. τ and θ̂' are what every derivative evaluation of the
    # closed loop costs: _CalcSignals reads each input once, takes (e, ė) in
    # one subtraction and calls the law's functions directly (the bound
    # methods and the table are looked up once, in the constructor).
    def _CalcDesiredRegressor(self, context: Context, value: AbstractValue) -> None:
        n = self._n
        xd = self._desired_state.Eval(context)
        qdd = self._desired_acceleration.Eval(context)
        value.set_value(self._regressor.calc(xd[:n], xd[n:], qdd))

    def _CalcSignals(self, context: Context, value: AbstractValue) -> None:
        n, gains = self._n, self._gains
        x = self._estimated_state.Eval(context)
        # (qd, qd') − (q, v) = (e, ė): eq. (12) and its derivative at once.
        errors = tracking_error(self._desired_state.Eval(context), x)
        e, e_dot = errors[:n], errors[n:]
        r = filtered_error(e, e_dot, gains.alpha)
        Ke = self._gain(e)
        # A read-only view, not a copy (measured 2 % of an evaluation): any
        # change of the state makes this entry out of date (see _Signals).
        theta_hat = context.get_continuous_state_vector().value()
        # qd'' enters τ only through Yd (its own cache, or the table).
        Yd = (
            self._desired_regressor(context.get_time())
            if self._eval_Yd is None
            else self._eval_Yd(context)
        )
        value.set_value(
            _Signals(
                x,
                e,
                e_dot,
                r,
                Ke,
                theta_hat,
                control_torque(gains, Yd, theta_hat, e, r, Ke),
                parameter_rate(gains, Yd, r),
            )
        )

    def _Signals(self, context: Context) -> _Signals:
        return self._signals_cache.Eval(context)

    def DoCalcTimeDerivatives(self, context: Context, derivatives) -> None:
        derivatives.SetFromVector(self._eval_signals(context).theta_hat_dot)

    def CalcLyapunovValue(self, context: Context) -> float:
        """V = ½ rᵀ M(q) r + (barrier term) + ½ θ̃ᵀ Γ⁻¹ θ̃, eqs. (25), (34)."""
        s = self._Signals(context)
        M = mass_matrix(self._plant, self._plant_context, s.q)
        theta_tilde = self._theta - s.theta_hat
        return float(
            0.5 * s.r @ M @ s.r
            + self._design.potential(s.e)
            + 0.5 * theta_tilde @ (theta_tilde / self._gains.Gamma)
        )

    def CalcLyapunovRate(self, context: Context) -> float:
        """V̇ along the closed loop, exact, from the state derivative.

        With the plant's own dynamics M q̈ = τ − C v − G − Fd v,
        M ṙ = M(qd'' + α ė) + C v + G + Fd v − τ, which is Drake's inverse
        dynamics at acceleration qd'' + α ė minus τ; ½ rᵀ Ṁ r = rᵀ C(q, v) r
        (Property 2); the barrier term changes at (Ke e)ᵀ ė, its gradient
        (unheld: see :mod:`blf_drake.law.barriers`); and
        d/dt ½ θ̃ᵀ Γ⁻¹ θ̃ = −θ̃ᵀ Γ⁻¹ θ̂'. Hence (eqs. (26), (35))
        V̇ = rᵀ(ID(q, v, qd'' + α ė) − τ) + rᵀ C(q, v) r + (Ke e)ᵀ ė
            − θ̃ᵀ Γ⁻¹ θ̂'.
        """
        s = self._Signals(context)
        plant, plant_context = self._plant, self._plant_context
        alpha = self._gains.alpha
        M_r_dot = (
            inverse_dynamics(
                plant,
                plant_context,
                s.q,
                s.v,
                self._desired_acceleration.Eval(context) + alpha * s.e_dot,
            )
            - s.tau
        )
        half_r_Mdot_r = s.r @ coriolis_bilinear(plant, plant_context, s.q, s.v, s.r)
        theta_tilde = self._theta - s.theta_hat
        return float(
            s.r @ M_r_dot
            + half_r_Mdot_r
            + self._design.potential_gradient(s.e) @ s.e_dot
            - theta_tilde @ (s.theta_hat_dot / self._gains.Gamma)
        )
