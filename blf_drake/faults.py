"""What a real robot adds to the model: measurement noise, torque limits,
and a true arm other than the nominal one.

A different true arm — its parameters scaled (:func:`scale_true_parameters`),
or a payload picked up at a given time (:func:`add_payload`) — is a change of
the plant's parameters in the simulation's context at a given time:
:class:`TrueArm` lists them as the ``plant_changes`` of
:func:`blf_drake.simulation.Simulate`, which also gives the new parameters
to the controllers' analysis models (V, V̇, θ̃ of the true arm). The
controller itself still starts from the nominal model: θ̂(0) is
theta_hat0_scale × the nominal θ, and τ never reads the true parameters.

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
import typing

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import RigidBody, SpatialInertia, UnitInertia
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

from blf_drake.arms import moving_bodies, scale_parameters
from blf_drake.control_law import check_vector
from blf_drake.sampled import check_period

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


def add_payload(
    plant: MultibodyPlant,
    context: Context,
    body: RigidBody,
    mass: float,
    p_BoP_B: np.ndarray,
) -> None:
    """Adds a point mass ``mass`` at P (p_BoP_B, in body B's frame) to B in ``context``.

    The combined inertia about Bo: m = m_B + m_P, m c = m_B c_B + m_P p,
    m G = m_B G_B + m_P (|p|² I − p pᵀ) (unit inertias about Bo).

    The mass matrix becomes M + m_P J_Pᵀ J_P (J_P: P's translational
    velocity Jacobian). A payload picked up at time t during a run is the
    plant change ``(t, lambda plant, c: add_payload(plant, c, body, m, p))``
    of :func:`blf_drake.simulation.Simulate` (:class:`TrueArm` makes it).
    """
    if not (np.isfinite(mass) and mass >= 0):
        raise ValueError(f"payload mass = {mass}: must be >= 0")
    p = np.asarray(p_BoP_B, dtype=float)
    M_BBo_B = body.CalcSpatialInertiaInBodyFrame(context)
    m_B = M_BBo_B.get_mass()
    m = m_B + mass
    com = (m_B * M_BBo_B.get_com() + mass * p) / m
    G = (
        m_B * M_BBo_B.get_unit_inertia().CopyToFullMatrix3()
        + mass * (p @ p * np.eye(3) - np.outer(p, p))
    ) / m
    body.SetSpatialInertiaInBodyFrame(
        context,
        SpatialInertia(
            m,
            com,
            UnitInertia(G[0, 0], G[1, 1], G[2, 2], G[0, 1], G[0, 2], G[1, 2]),
        ),
    )


def damped_joints(plant: MultibodyPlant) -> list:
    """The joints with a velocity (those with a damping), in index order."""
    return [
        plant.get_joint(index)
        for index in plant.GetJointIndices()
        if plant.get_joint(index).num_velocities() > 0
    ]


class TrueThetaParts(typing.NamedTuple):
    """The parts of an arm that ``true_theta_scale`` scales one by one."""

    #: :func:`blf_drake.arms.moving_bodies` (their spatial inertia).
    bodies: list
    #: :func:`damped_joints` (their damping).
    joints: list
    #: The actuators whose default reflected inertia is not zero (their rotor
    #: inertia), in actuator index order.
    actuators: list

    @property
    def total(self) -> int:
        """How many per-part scales the arm takes."""
        return len(self.bodies) + len(self.joints) + len(self.actuators)

    def describe(self) -> str:
        """E.g. ``2 moving bodies, then 2 joints`` (``, then 2 actuators``)."""
        text = f"{len(self.bodies)} moving bodies, then {len(self.joints)} joints"
        if self.actuators:
            text += f", then {len(self.actuators)} actuators with a rotor inertia"
        return text


def true_theta_parts(plant: MultibodyPlant) -> TrueThetaParts:
    """The moving bodies, the joints with a velocity, the actuators with a
    reflected inertia (rotor_inertia · gear_ratio² ≠ 0 in the plant's
    defaults): the order of per-part scales (:func:`scale_true_parameters`)."""
    actuators = [
        plant.get_joint_actuator(index) for index in plant.GetJointActuatorIndices()
    ]
    return TrueThetaParts(
        moving_bodies(plant),
        damped_joints(plant),
        [a for a in actuators if a.default_reflected_inertia() != 0.0],
    )


def scale_true_parameters(
    plant: MultibodyPlant, context: Context, scales: typing.Sequence[float]
) -> None:
    """Scales the arm's parameters in ``context``, one scale or one per part.

    One value s: :func:`blf_drake.arms.scale_parameters` (every moving
    body's mass and rotational inertia, every joint's damping and every
    actuator's rotor inertia × s, so θ → s θ). Otherwise one value per part
    of :func:`true_theta_parts`, in its order: per moving body (m_B → s_B m_B
    with its centre of mass and unit inertia kept, so its whole spatial
    inertia × s_B), then per joint with a velocity (damping × s_j), then per
    actuator with a reflected inertia (rotor inertia × s_a, gear ratio kept,
    so reflected inertia × s_a). An arm without rotor inertias takes one
    value per body and per joint. Every s > 0.
    """
    scales = [float(s) for s in scales]
    parts = true_theta_parts(plant)
    if len(scales) == 1:
        scale_parameters(plant, context, scales[0])
        return
    if len(scales) != parts.total:
        raise ValueError(
            f"true_theta_scale has {len(scales)} values: give 1, or "
            f"{parts.total} ({parts.describe()})"
        )
    for i, s in enumerate(scales):
        if not (np.isfinite(s) and s > 0.0):
            raise ValueError(f"true_theta_scale[{i}] = {s}: must be > 0")
    body_scales = scales[: len(parts.bodies)]
    joint_scales = scales[len(parts.bodies) : len(parts.bodies) + len(parts.joints)]
    actuator_scales = scales[len(parts.bodies) + len(parts.joints) :]
    for body, s in zip(parts.bodies, body_scales, strict=True):
        M_BBo_B = body.CalcSpatialInertiaInBodyFrame(context)
        body.SetSpatialInertiaInBodyFrame(
            context,
            SpatialInertia(
                s * M_BBo_B.get_mass(), M_BBo_B.get_com(), M_BBo_B.get_unit_inertia()
            ),
        )
    for joint, s in zip(parts.joints, joint_scales, strict=True):
        joint.SetDampingVector(context, s * joint.GetDampingVector(context))
    for actuator, s in zip(parts.actuators, actuator_scales, strict=True):
        actuator.SetRotorInertia(context, s * actuator.rotor_inertia(context))


@dataclasses.dataclass(frozen=True)
class TrueArm:
    """How the simulated arm differs from the nominal one; defaults: not at all.

    ``theta_scale``: see :func:`scale_true_parameters` (empty: nominal),
    applied at t = 0. ``payload_mass`` [kg] at ``payload_position`` (in the
    frame of the last moving body) from ``payload_time`` [s] on
    (:func:`add_payload`; mass 0: none), after the scaling.
    """

    theta_scale: tuple[float, ...] = ()
    payload_mass: float = 0.0
    payload_time: float = 0.0
    payload_position: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def nominal(self) -> bool:
        return not self.theta_scale and self.payload_mass == 0.0

    def changes(self) -> list[tuple[float, typing.Callable]]:
        """The ``plant_changes`` of :func:`blf_drake.simulation.Simulate`."""
        changes: list[tuple[float, typing.Callable]] = []
        if self.theta_scale:
            changes.append(
                (
                    0.0,
                    lambda plant, c: scale_true_parameters(plant, c, self.theta_scale),
                )
            )
        if self.payload_mass > 0.0:
            changes.append(
                (
                    self.payload_time,
                    lambda plant, c: add_payload(
                        plant,
                        c,
                        moving_bodies(plant)[-1],
                        self.payload_mass,
                        np.array(self.payload_position),
                    ),
                )
            )
        return changes

    def segments(
        self, plant: MultibodyPlant, duration: float
    ) -> list[tuple[float, Context]]:
        """[(t_0 = 0, context), (t_1, context), …]: the true parameters in force
        from each t_k (changes at t ≤ 0 in the first; later ones before
        ``duration``, each on top of the previous), in new contexts of
        ``plant``. A sample logged at exactly t_k > 0 belongs to the segment
        before it (:func:`blf_drake.simulation.Simulate` logs it before the
        change)."""
        context = plant.CreateDefaultContext()
        changes = sorted(self.changes(), key=lambda change: change[0])
        for _, f in (c for c in changes if c[0] <= 0.0):
            f(plant, context)
        segments = [(0.0, context)]
        for t, f in (c for c in changes if 0.0 < c[0] < duration):
            context = context.Clone()  # each change on top of the previous
            f(plant, context)
            segments.append((float(t), context))
        return segments


def segment_index(times: np.ndarray, segments: typing.Sequence[tuple]) -> np.ndarray:
    """For each t, the index k of the segment in force: the last k with
    t_k < t (t_0 = 0 holds from t = 0 on, inclusive)."""
    starts = np.array([t for t, _ in segments[1:]])
    return np.searchsorted(starts, np.asarray(times), side="left")
