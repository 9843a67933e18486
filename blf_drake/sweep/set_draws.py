"""A sweep run drawn from the scenario's ``uncertainty:`` set: the very set
the a-priori certificate (:mod:`blf_drake.analysis.certificate`) covers.

Each coordinate of the arm box is drawn uniformly in its range (with
``sweep.vertices``, at one of its ends, each with probability ½): a body's
or a rotor's scale, a joint's damping; the payload's mass uniformly in its
range and its position uniformly in its box (or at a corner), on its body,
from t = 0; e(0) uniformly in ±initial_error · Δ_i and v(0) in the file's
v(0) ± initial_velocity_error (or at the ends). The set takes over what
``sweep.initial_error`` and ``sweep.true_theta_spread`` draw without it.
"""

from __future__ import annotations

import numpy as np

from blf_drake.model.true_arm import damped_joints, true_theta_parts
from blf_drake.scenario import PreparedScenario, Scenario
from blf_drake.scenario.uncertainty import initial_states, uncertainty_box


def _uniform(rng: np.random.Generator, low, high, vertices: bool):
    low, high = np.asarray(low, dtype=float), np.asarray(high, dtype=float)
    if vertices:
        return np.where(rng.random(low.shape) < 0.5, low, high)
    return rng.uniform(low, high)


def draw_from_set(
    scenario: Scenario,
    drawn: Scenario,
    prepared: PreparedScenario,
    rng: np.random.Generator,
) -> dict:
    """Writes one draw from the set into ``drawn`` (a copy of ``scenario``);
    returns the draws for the run's record."""
    u = scenario.uncertainty
    vertices = scenario.sweep.vertices
    plant = prepared.plant
    box = uncertainty_box(prepared)
    states = initial_states(prepared, u)
    draws: dict = {}

    e0 = _uniform(rng, -states.error, states.error, vertices)
    if not np.any(states.error > 0):
        e0 = states.own
    drawn.initial_state.q = (states.qd0 - e0).tolist()
    draws["e0"] = e0.tolist()
    if states.velocity > 0:
        w = np.full(len(states.v0), states.velocity)
        v0 = states.v0 + _uniform(rng, -w, w, vertices)
        drawn.initial_state.v = v0.tolist()
        draws["v0"] = v0.tolist()

    parts = true_theta_parts(plant)
    body_index = {int(b.index()): i for i, b in enumerate(parts.bodies)}
    actuator_index = {int(a.index()): i for i, a in enumerate(parts.actuators)}
    scales = np.ones(parts.total)
    offset = len(parts.bodies) + len(parts.joints)
    joint_index = {int(j.index()): i for i, j in enumerate(damped_joints(plant))}
    damping = [float(j.default_damping_vector()[0]) for j in damped_joints(plant)]
    damped = False
    for c in box.coordinates:
        if c.kind == "payload":
            continue
        value = float(_uniform(rng, c.low, c.high, vertices))
        if c.kind == "body":
            scales[body_index[c.index]] = value
        elif c.kind == "rotor":
            scales[offset + actuator_index[c.index]] = value
        else:
            damping[joint_index[c.index]] = value
            damped = True
    drawn.faults.true_theta_scale = scales.tolist()
    draws["true_theta_scale"] = drawn.faults.true_theta_scale
    if damped:
        drawn.faults.true_damping = damping
        draws["true_damping"] = damping

    p = u.payload
    if p.mass:
        mass = float(_uniform(rng, p.mass[0], p.mass[1], vertices))
        position = (
            _uniform(rng, p.position[0], p.position[1], vertices)
            if p.position
            else np.zeros(3)
        )
        drawn.faults.payload.mass = mass
        drawn.faults.payload.time = 0.0
        drawn.faults.payload.position = position.tolist()
        drawn.faults.payload.body = p.body
        draws["payload"] = {"mass": mass, "position": position.tolist(), "body": p.body}
    return draws
