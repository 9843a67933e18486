"""What a real robot adds to the model: measurement noise and torque limits.

(A true arm other than the nominal one, scaled or with a payload, is
:mod:`blf_drake.model.true_arm`.)

:class:`FaultyController` wraps any controller with the four ports:

- measurement noise: the controller reads x̃ = x + w, w = (w_q, w_v)
  Gaussian, zero-mean, standard deviations ``noise_q`` (every q_i) and
  ``noise_v`` (every v_i), a new sample every ``noise_period`` held in
  between (:class:`MeasurementNoise`);
- torque limits: the plant receives sat(τ), |sat(τ)_i| ≤ ``torque_limit_i``
  (Drake's ``Saturation``).

The loggers of the closed loop see the plant's true state and the applied
(saturated) τ; the controller's own analysis ports (e, r, V, V̇) are
computed from what it measures and the τ it asks for.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.systems.framework import (
    BasicVector,
    Context,
    Diagram,
    DiagramBuilder,
    DiscreteValues,
    LeafSystem,
    System,
)
from pydrake.systems.primitives import Adder, Saturation

from blf_drake.law.control_law import check_vector
from blf_drake.systems.sample_hold import check_period

_INPUTS = ("estimated_state", "desired_state", "desired_acceleration")


@dataclasses.dataclass(frozen=True)
class Faults:
    """Noise and torque limits; the defaults are no fault at all."""

    noise_q: float = 0.0
    noise_v: float = 0.0
    noise_period: float = 1e-3
    noise_seed: int = 0
    #: Per joint, > 0; empty: no limit.
    torque_limit: tuple[float, ...] = ()

    @property
    def noisy(self) -> bool:
        return self.noise_q > 0 or self.noise_v > 0

    @property
    def active(self) -> bool:
        return self.noisy or bool(self.torque_limit)


def noise_sample(n: int, noise_q: float, noise_v: float, seed: int, k: int):
    """w_k = (σ_q z_q, σ_v z_v), z ~ N(0, I), the k-th sample of stream ``seed``.

    Drawn from ``numpy.random.default_rng([seed, k])``: a function of
    (seed, k) only, so the same in any process and for any run length.
    """
    z = np.random.default_rng([seed, k]).standard_normal(2 * n)
    return z * np.r_[np.full(n, noise_q), np.full(n, noise_v)]


class MeasurementNoise(LeafSystem):
    """Outputs w(t) = w_k for k T ≤ t < (k + 1) T (:func:`noise_sample`).

    .. pydrake_system::

        name: MeasurementNoise
        output_ports:
        - noise
    """

    def __init__(self, n: int, faults: Faults):
        super().__init__()
        self._n, self._faults = n, faults
        self._period = check_period(faults.noise_period)
        self.DeclareDiscreteState(self.Sample(0))
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._Update)
        self.DeclareVectorOutputPort(
            "noise",
            BasicVector(2 * n),
            lambda c, out: out.SetFromVector(c.get_discrete_state(0).get_value()),
            prerequisites_of_calc={self.xd_ticket()},
        )

    @property
    def period(self) -> float:
        """The time between two samples [s]."""
        return self._period

    def Sample(self, k: int) -> np.ndarray:
        f = self._faults
        return noise_sample(self._n, f.noise_q, f.noise_v, f.noise_seed, k)

    def _Update(self, context: Context, discrete_state: DiscreteValues) -> None:
        # The event at t_k sets the sample held on [t_k, t_k+1).
        discrete_state.set_value(
            0, self.Sample(round(context.get_time() / self._period))
        )


class FaultyController(Diagram):
    """``controller`` reading a noisy state and driving through torque limits.

    .. pydrake_system::

        name: FaultyController
        input_ports:
        - estimated_state
        - desired_state
        - desired_acceleration
        output_ports:
        - generalized_force
        - (every other output port of the controller, by its name)

    Other attributes (``LyapunovAt``, ``gains``, ``CalcLyapunovValue``…)
    are the wrapped controller's; ``CalcLyapunovValue`` takes this
    diagram's context.
    """

    def __init__(self, controller: System, faults: Faults):
        super().__init__()
        builder = DiagramBuilder()
        self._controller = builder.AddNamedSystem("controller", controller)
        n = controller.GetInputPort("desired_acceleration").size()
        for name in _INPUTS[1:]:
            builder.ExportInput(controller.GetInputPort(name), name)
        if faults.noisy:
            noise = builder.AddNamedSystem(
                "measurement_noise", MeasurementNoise(n, faults)
            )
            adder = builder.AddNamedSystem("noisy_state", Adder(2, 2 * n))
            builder.Connect(noise.GetOutputPort("noise"), adder.get_input_port(1))
            builder.Connect(
                adder.get_output_port(), controller.GetInputPort("estimated_state")
            )
            builder.ExportInput(adder.get_input_port(0), "estimated_state")
        else:
            builder.ExportInput(
                controller.GetInputPort("estimated_state"), "estimated_state"
            )
        torque = controller.GetOutputPort("generalized_force")
        if faults.torque_limit:
            limit = check_vector("torque_limit", faults.torque_limit, n)
            saturation = builder.AddNamedSystem(
                "torque_limit", Saturation(-limit, limit)
            )
            builder.Connect(torque, saturation.get_input_port())
            torque = saturation.get_output_port()
        builder.ExportOutput(torque, "generalized_force")
        for i in range(controller.num_output_ports()):
            port = controller.get_output_port(i)
            if port.get_name() != "generalized_force":
                builder.ExportOutput(port, port.get_name())
        builder.BuildInto(self)

    @property
    def controller(self) -> System:
        return self._controller

    def __getattr__(self, name: str):
        # Only for names this diagram lacks: the wrapped controller's.
        if name.startswith("_"):
            raise AttributeError(name)
        attribute = getattr(self._controller, name)
        if name == "CalcLyapunovValue":  # V at the (noisy) input, for V(0)
            return lambda context: attribute(
                self.GetSubsystemContext(self._controller, context)
            )
        return attribute


def replay_lyapunov(controller: System, result, trajectory) -> None:
    """Sets ``result.V`` and ``result.Vdot`` along the true state, applied τ.

    Under faults the controller's own ``lyapunov_rate`` is taken at its
    measured state and with the τ it asked for. Here each logged sample
    (true q, v; logged θ̂; applied τ) is replayed through the controller at
    a context of its own: V is its ``lyapunov_value`` there, and

        V̇ = lyapunov_rate + rᵀ (τ_law − τ_applied)
             + θ̃ᵀ Γ⁻¹ (θ̂'_law − θ̂'_measured),

    since V̇ depends on τ only through rᵀ M ṙ = rᵀ (… − τ), and on θ̂' only
    through −θ̃ᵀ Γ⁻¹ θ̂'. θ̂'_measured is the continuous law's rate at the
    state the controller read, q̃ = qd − e, ṽ = qd' − (r − α e) from its
    own logged ``tracking_error`` e and ``filtered_error`` r (equal to the
    true state without noise, where the last term is 0); where those logs
    are not at hand (or do not match the samples) θ̂' is the law's at the
    true state, which omits the estimate's response to noise. For a sampled
    controller the held τ is set to the applied one (the second term is 0)
    and θ̂ moves in steps (the third term is not added). ``controller`` is a
    paper controller (continuous or sampled), not wrapped.
    """
    if len(result.t) == 0:
        return
    context = controller.CreateDefaultContext()
    ports = {
        name: controller.GetInputPort(name)
        for name in ("estimated_state", "desired_state", "desired_acceleration")
    }
    sampled = controller.num_discrete_state_groups() > 0
    measured = (
        not sampled
        and result.e is not None
        and result.r is not None
        and len(result.e) == len(result.t) == len(result.r)
    )
    if measured:
        measured_context = controller.CreateDefaultContext()
        alpha, Gamma = controller.gains.alpha, controller.gains.Gamma
    V, Vdot = [], []
    for k, t in enumerate(result.t):
        qdd = trajectory.Eval(t)[2]
        context.SetTime(t)
        ports["estimated_state"].FixValue(context, np.r_[result.q[k], result.v[k]])
        ports["desired_state"].FixValue(context, np.r_[result.qd[k], result.qd_dot[k]])
        ports["desired_acceleration"].FixValue(context, qdd)
        if sampled:
            context.SetDiscreteState(0, result.theta_hat[k])
            context.SetDiscreteState(1, result.tau[k])
        else:
            context.SetContinuousState(result.theta_hat[k])
        rate = controller.GetOutputPort("lyapunov_rate").Eval(context)[0]
        r = controller.GetOutputPort("filtered_error").Eval(context)
        tau_law = controller.GetOutputPort("generalized_force").Eval(context)
        V.append(controller.GetOutputPort("lyapunov_value").Eval(context)[0])
        rate += r @ (tau_law - result.tau[k])
        if measured:
            e_m, r_m = result.e[k], result.r[k]
            measured_context.SetTime(t)
            ports["estimated_state"].FixValue(
                measured_context,
                np.r_[result.qd[k] - e_m, result.qd_dot[k] - (r_m - alpha * e_m)],
            )
            ports["desired_state"].FixValue(
                measured_context, np.r_[result.qd[k], result.qd_dot[k]]
            )
            ports["desired_acceleration"].FixValue(measured_context, qdd)
            measured_context.SetContinuousState(result.theta_hat[k])
            theta_tilde = controller.theta - result.theta_hat[k]
            law = controller.EvalTimeDerivatives(context).CopyToVector()
            read = controller.EvalTimeDerivatives(measured_context).CopyToVector()
            rate += theta_tilde @ ((law - read) / Gamma)
        Vdot.append(rate)
    result.V = np.array(V)
    result.Vdot = np.array(Vdot)
