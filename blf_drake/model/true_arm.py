"""The true arm: how the simulated arm differs from the nominal one.

A different true arm — its parameters scaled (:func:`scale_true_parameters`),
or a payload picked up at a given time (:func:`add_payload`) — is a change of
the plant's parameters in the simulation's context at a given time:
:class:`TrueArm` lists them as the ``plant_changes`` of
:func:`blf_drake.systems.simulation.Simulate`, which also gives the new parameters
to the controllers' analysis models (V, V̇, θ̃ of the true arm). The
controller itself still starts from the nominal model: θ̂(0) is
theta_hat0_scale × the nominal θ, and τ never reads the true parameters.

:func:`true_theta_parts` lists the parts scaled one by one, and
:meth:`TrueArm.segments` with :func:`segment_index` say which true
parameters were in force at each logged sample.
"""

from __future__ import annotations

import dataclasses
import typing

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import RigidBody, SpatialInertia, UnitInertia
from pydrake.systems.framework import Context

from blf_drake.model.arms import moving_bodies, moving_body, scale_parameters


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
    of :func:`blf_drake.systems.simulation.Simulate` (:class:`TrueArm` makes it).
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


def set_damping(
    plant: MultibodyPlant, context: Context, damping: typing.Sequence[float]
) -> None:
    """Each joint of :func:`damped_joints` gets its damping from ``damping``."""
    joints = damped_joints(plant)
    if len(damping) != len(joints):
        raise ValueError(
            f"{len(damping)} dampings for the {len(joints)} joints with a velocity"
        )
    for joint, d in zip(joints, damping, strict=True):
        joint.SetDampingVector(context, [d] * joint.num_velocities())


def damped_joints(plant: MultibodyPlant) -> list:
    """The joints with a velocity (those with a damping), in index order."""
    return [
        plant.get_joint(index)
        for index in plant.GetJointIndices()
        if plant.get_joint(index).num_velocities() > 0
    ]


class TrueThetaParts(typing.NamedTuple):
    """The parts of an arm that ``true_theta_scale`` scales one by one."""

    #: :func:`blf_drake.model.arms.moving_bodies` (their spatial inertia).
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

    One value s: :func:`blf_drake.model.arms.scale_parameters` (every moving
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
    applied at t = 0; then ``damping``, each joint's damping itself (one per
    joint of :func:`damped_joints`; empty: as scaled). ``payload_mass`` [kg]
    at ``payload_position`` (in the frame of the moving body named
    ``payload_body``, default the last) from ``payload_time`` [s] on
    (:func:`add_payload`; mass 0: none), after the scaling.
    """

    theta_scale: tuple[float, ...] = ()
    payload_mass: float = 0.0
    payload_time: float = 0.0
    payload_position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    damping: tuple[float, ...] = ()
    payload_body: str = ""

    @property
    def nominal(self) -> bool:
        return not self.theta_scale and not self.damping and self.payload_mass == 0.0

    def changes(self) -> list[tuple[float, typing.Callable]]:
        """The ``plant_changes`` of :func:`blf_drake.systems.simulation.Simulate`."""
        changes: list[tuple[float, typing.Callable]] = []
        if self.theta_scale:
            changes.append(
                (
                    0.0,
                    lambda plant, c: scale_true_parameters(plant, c, self.theta_scale),
                )
            )
        if self.damping:
            changes.append((0.0, lambda plant, c: set_damping(plant, c, self.damping)))
        if self.payload_mass > 0.0:
            changes.append(
                (
                    self.payload_time,
                    lambda plant, c: add_payload(
                        plant,
                        c,
                        moving_body(plant, self.payload_body),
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
        before it (:func:`blf_drake.systems.simulation.Simulate` logs it before the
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
