"""A box of arms around the nominal one, and θ and M(q) affine over it.

An :class:`ArmBox` has coordinates x_k ∈ [lo_k, hi_k], each one physical
parameter direction of the arm:

- ``body <name>``: s_b, body b's whole spatial inertia × s_b (its mass
  scaled, centre of mass and unit inertia kept, so its ten inertial
  parameters [m, m c, I_BBo_B] × s_b);
- ``damping <joint>``: the joint's viscous damping itself;
- ``rotor <actuator>``: s_a, its rotor inertia × s_a (gear ratio kept, so the
  reflected inertia × s_a);
- ``payload <param>``: one of the ten parameters [m, m p, I_BBo_B] of a point
  mass m at P in body B's frame (p = p_BoP_B), added to B's own. A payload
  of mass in [m_lo, m_hi] anywhere in a box of p is the set of
  φ(m, p) = [m, m p, m (|p|² 1 − p pᵀ)]; its coordinates here are the
  interval hull of φ over that set (each entry's exact range, by interval
  products of m ≥ 0 and the ranges of p_i, p_i², p_i p_j), a box that
  contains every such payload.

Every θ of a regressor linear in the parameters (eq. (9)), and the mass
matrix M(q), are affine in x: θ(x) = θ(c) + Σ_k (x_k − c_k) ∂θ/∂x_k, with c
the box's centre (:meth:`ArmBox.theta_affine`, :meth:`ArmBox.mass_affine`).
"""

from __future__ import annotations

import dataclasses
import functools
import itertools

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import (
    BodyIndex,
    JointActuatorIndex,
    JointIndex,
    SpatialInertia,
    UnitInertia,
)
from pydrake.systems.framework import Context

from blf_drake.model.arms import moving_bodies
from blf_drake.model.true_arm import damped_joints

#: The ten inertial parameters of a body, in the regressor's order.
PAYLOAD_PARAMETERS = (
    "m", "mpx", "mpy", "mpz", "Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz"
)


@dataclasses.dataclass(frozen=True)
class Coordinate:
    """One coordinate of an :class:`ArmBox`: what it changes and its range."""

    kind: str  # "body", "damping", "rotor" or "payload"
    name: str  # the body, joint or actuator; the payload parameter
    low: float
    high: float
    #: The body's, joint's or actuator's index (the payload's body's).
    index: int

    @property
    def label(self) -> str:
        return f"{self.kind} {self.name}"


def _interval_product(a: tuple[float, float], b: tuple[float, float]):
    products = [x * y for x in a for y in b]
    return min(products), max(products)


def _interval_square(a: tuple[float, float]):
    lo, hi = a
    if lo <= 0.0 <= hi:
        return 0.0, max(lo * lo, hi * hi)
    return min(lo * lo, hi * hi), max(lo * lo, hi * hi)


def payload_hull(
    mass: tuple[float, float], low: np.ndarray, high: np.ndarray
) -> list[tuple[float, float]]:
    """The range of each of the ten parameters φ(m, p) of a point mass with
    m ∈ ``mass`` (≥ 0) and p ∈ [low, high] (componentwise), in
    :data:`PAYLOAD_PARAMETERS` order: a box containing every such payload."""
    p = [(float(low[i]), float(high[i])) for i in range(3)]
    sq = [_interval_square(pi) for pi in p]
    cross = {
        (i, j): _interval_product(p[i], p[j]) for i, j in ((0, 1), (0, 2), (1, 2))
    }

    def plus(a, b):
        return a[0] + b[0], a[1] + b[1]

    def neg(a):
        return -a[1], -a[0]

    g = [
        (1.0, 1.0),
        *p,
        plus(sq[1], sq[2]),
        plus(sq[0], sq[2]),
        plus(sq[0], sq[1]),
        neg(cross[(0, 1)]),
        neg(cross[(0, 2)]),
        neg(cross[(1, 2)]),
    ]
    return [_interval_product(mass, gi) for gi in g]


def point_mass_parameters(mass: float, p: np.ndarray) -> np.ndarray:
    """φ(m, p) of a point mass, in :data:`PAYLOAD_PARAMETERS` order."""
    p = np.asarray(p, dtype=float)
    G = p @ p * np.eye(3) - np.outer(p, p)
    return mass * np.array(
        [1.0, *p, G[0, 0], G[1, 1], G[2, 2], G[0, 1], G[0, 2], G[1, 2]]
    )


@dataclasses.dataclass(frozen=True)
class ArmBox:
    """The arms x ∈ [lo, hi] of ``plant`` (its default parameters nominal)."""

    plant: MultibodyPlant
    coordinates: tuple[Coordinate, ...]
    #: The payload the hull's coordinates contain: (body index, (m_lo, m_hi),
    #: p_lo, p_hi), or None.
    payload: tuple | None = None

    @property
    def low(self) -> np.ndarray:
        return np.array([c.low for c in self.coordinates])

    @property
    def high(self) -> np.ndarray:
        return np.array([c.high for c in self.coordinates])

    @property
    def centre(self) -> np.ndarray:
        return 0.5 * (self.low + self.high)

    @property
    def half_width(self) -> np.ndarray:
        return 0.5 * (self.high - self.low)

    def nominal(self) -> np.ndarray:
        """x of the nominal arm (scales 1, the model's damping, no payload)."""
        x = []
        for c in self.coordinates:
            if c.kind in ("body", "rotor"):
                x.append(1.0)
            elif c.kind == "damping":
                joint = self.plant.get_joint(JointIndex(c.index))
                x.append(float(joint.default_damping_vector()[0]))
            else:
                x.append(0.0)
        return np.array(x)

    def context(self, x: np.ndarray) -> Context:
        """A new context of the plant holding the arm x."""
        plant = self.plant
        context = plant.CreateDefaultContext()
        payload = {}
        for c, value in zip(self.coordinates, x, strict=True):
            if c.kind == "body":
                body = plant.get_body(BodyIndex(c.index))
                M = body.CalcSpatialInertiaInBodyFrame(context)
                body.SetSpatialInertiaInBodyFrame(
                    context,
                    SpatialInertia(
                        value * M.get_mass(), M.get_com(), M.get_unit_inertia()
                    ),
                )
            elif c.kind == "damping":
                joint = plant.get_joint(JointIndex(c.index))
                joint.SetDampingVector(context, [value])
            elif c.kind == "rotor":
                actuator = plant.get_joint_actuator(JointActuatorIndex(c.index))
                actuator.SetRotorInertia(
                    context, value * actuator.default_rotor_inertia()
                )
            else:
                payload.setdefault(c.index, np.zeros(10))[
                    PAYLOAD_PARAMETERS.index(c.name)
                ] = value
        for index, phi in payload.items():
            _add_parameters(plant, context, plant.get_body(BodyIndex(index)), phi)
        return context

    def theta_affine(self, regressor) -> tuple[np.ndarray, np.ndarray]:
        """(θ(c), D) with θ(x) = θ(c) + D (x − c) for ``regressor``."""
        return self._affine(lambda context: regressor.parameters(context))

    def mass_affine(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(M(q; c), dM) with M(q; x) = M(q; c) + Σ_k (x_k − c_k) dM[k]."""
        plant = self.plant

        def mass(context):
            plant.SetPositions(context, q)
            return plant.CalcMassMatrix(context)

        return self._affine(mass)

    @functools.cached_property
    def _stencil(self) -> tuple[Context, list[tuple[Context, float]]]:
        """The contexts of the centre and of one step along each coordinate
        (its half-width, or 1 where the range is a point), made once: every
        affine map is read off them (mass_affine at each q(0) sampled)."""
        c = self.centre
        steps = []
        for k, h in enumerate(self.half_width):
            step = h if h > 0 else 1.0
            x = c.copy()
            x[k] += step
            steps.append((self.context(x), step))
        return self.context(c), steps

    def _affine(self, f):
        # Affine by physics: each coordinate is one direction of parameters
        # that every quantity here is linear in; one step of its half-width
        # gives its exact slope.
        centre, steps = self._stencil
        base = np.asarray(f(centre), dtype=float)
        slopes = [
            (np.asarray(f(context), dtype=float) - base) / step
            for context, step in steps
        ]
        if not slopes:
            return base, np.zeros((0, *base.shape))
        stacked = np.stack(slopes)
        if base.ndim == 1:
            return base, stacked.T
        return base, stacked

    def physical_corners(self, count: int, seed: int = 0) -> list[Context]:
        """Contexts of ``count`` arms at corners of the set: each body, rotor
        and damping coordinate at one of its ends, the payload a point mass
        at an end of its mass range and a corner of its box (a real rigid
        body, where the hull's corners need not be); the first is the centre."""
        rng = np.random.default_rng(seed)
        contexts = [self.context(self._physical(self.centre, None))]
        for _ in range(count - 1):
            x = np.where(rng.random(len(self.coordinates)) < 0.5, self.low, self.high)
            point = None
            if self.payload is not None:
                _, (m_lo, m_hi), p_lo, p_hi = self.payload
                mass = m_lo if rng.random() < 0.5 else m_hi
                point = (mass, np.where(rng.random(3) < 0.5, p_lo, p_hi))
            contexts.append(self.context(self._physical(x, point)))
        return contexts

    def _physical(self, x: np.ndarray, point) -> np.ndarray:
        """x with its payload coordinates those of the point mass ``point``
        ((mass, p); None: the payload's middle mass at its box's centre)."""
        if self.payload is None:
            return x
        _, (m_lo, m_hi), p_lo, p_hi = self.payload
        if point is None:
            point = (0.5 * (m_lo + m_hi), 0.5 * (p_lo + p_hi))
        x = x.copy()
        phi = point_mass_parameters(*point)
        for k, c in enumerate(self.coordinates):
            if c.kind == "payload":
                x[k] = phi[PAYLOAD_PARAMETERS.index(c.name)]
        return x

    def vertices(self, limit: int | None = None, seed: int = 0) -> np.ndarray:
        """Every vertex of the box, or ``limit`` of them drawn at random."""
        k = len(self.coordinates)
        if limit is None or 2**k <= limit:
            signs = np.array(list(itertools.product((-1.0, 1.0), repeat=k)))
        else:
            rng = np.random.default_rng(seed)
            signs = rng.choice((-1.0, 1.0), size=(limit, k))
        return self.centre + signs * self.half_width


def _add_parameters(plant, context, body, phi: np.ndarray) -> None:
    """Adds the ten parameters ``phi`` to ``body``'s own in ``context``
    (ValueError where the sum has no mass but a first moment or an inertia:
    a corner of a payload's box that no rigid body is)."""
    if not np.any(phi):
        return
    M = body.CalcSpatialInertiaInBodyFrame(context)
    m0 = M.get_mass()
    if not m0 + phi[0] > 0.0:
        raise ValueError(
            f"body '{body.name()}': its parameters plus {phi.tolist()} have no mass"
        )
    h = m0 * M.get_com() + phi[1:4]
    I0 = m0 * M.get_unit_inertia().CopyToFullMatrix3()
    Ixx, Iyy, Izz, Ixy, Ixz, Iyz = phi[4:]
    inertia = I0 + np.array([[Ixx, Ixy, Ixz], [Ixy, Iyy, Iyz], [Ixz, Iyz, Izz]])
    m = m0 + phi[0]
    G = inertia / m
    body.SetSpatialInertiaInBodyFrame(
        context,
        SpatialInertia(
            m,
            h / m,
            UnitInertia(G[0, 0], G[1, 1], G[2, 2], G[0, 1], G[0, 2], G[1, 2]),
            skip_validity_check=True,
        ),
    )


def arm_box(
    plant: MultibodyPlant,
    body_fractions: dict[str, float],
    rotor_fraction: float,
    damping: tuple[float, float] | None,
    payload: tuple[object, tuple[float, float], np.ndarray, np.ndarray] | None,
) -> ArmBox:
    """The box of ``plant``'s arms: each named body's inertia within ± its
    fraction, each reflected inertia within ± ``rotor_fraction``, each
    joint's damping in ``damping`` (None: the model's), and a payload
    (a body of the plant, (m_lo, m_hi), p_lo, p_hi) or None. Values checked
    by the caller; bodies not named in ``body_fractions`` are exact."""
    coordinates = []
    for body in moving_bodies(plant):
        f = body_fractions.get(body.name(), 0.0)
        if f > 0.0 and body.default_mass() > 0.0:  # a massless body has no θ
            coordinates.append(
                Coordinate("body", body.name(), 1.0 - f, 1.0 + f, int(body.index()))
            )
    if damping is not None:
        for joint in damped_joints(plant):
            if joint.num_velocities() == 1:
                coordinates.append(
                    Coordinate(
                        "damping", joint.name(), *damping, int(joint.index())
                    )
                )
    if rotor_fraction > 0.0:
        for index in plant.GetJointActuatorIndices():
            actuator = plant.get_joint_actuator(index)
            if actuator.default_reflected_inertia() != 0.0:
                coordinates.append(
                    Coordinate(
                        "rotor",
                        actuator.name(),
                        1.0 - rotor_fraction,
                        1.0 + rotor_fraction,
                        int(index),
                    )
                )
    hull_of = None
    if payload is not None:
        body, mass, low, high = payload
        hull_of = (int(body.index()), tuple(mass), np.asarray(low), np.asarray(high))
        for name, (lo, hi) in zip(
            PAYLOAD_PARAMETERS, payload_hull(mass, low, high), strict=True
        ):
            coordinates.append(
                Coordinate("payload", name, lo, hi, int(body.index()))
            )
    return ArmBox(plant, tuple(coordinates), hull_of)
