"""A scenario's ``uncertainty:`` section checked against its arm, and the
certificate it asks for (:mod:`blf_drake.analysis.certificate`).

Every value is refused with the field and the value before anything is
computed: a fraction outside [0, 1), an empty or inverted range, a body the
arm does not have, a payload box whose low corner is above its high one,
and a set the scenario's regressor cannot represent (Y θ(x) must equal
Drake's inverse dynamics of every arm x of the set: checked at the box's
vertices, up to 16 of them, at random states).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from blf_drake.analysis.certificate import (
    Certificate,
    InitialStates,
    certify,
    parameter_term,
)
from blf_drake.analysis.chi_bound import check_rho_over
from blf_drake.model.arms import moving_bodies, moving_body
from blf_drake.model.dynamics import inverse_dynamics
from blf_drake.model.uncertainty import ArmBox, arm_box
from blf_drake.scenario.prepared import PreparedScenario
from blf_drake.scenario.schema import ScenarioError, UncertaintyConfig
from blf_drake.systems.diagram import MakeRegressor

#: Arms of the set (the centre, then corners) ρ1, ρ2 are checked at.
RHO_ARMS = 9

#: Largest relative ‖Y θ(x) − ID(x)‖ for which the regressor represents arm x.
REPRESENTATION_RTOL = 1e-8


def _fraction(value, where: str) -> float:
    if not (isinstance(value, int | float) and math.isfinite(value)) or not (
        0.0 <= value < 1.0
    ):
        raise ScenarioError(f"{where} = {value!r}: must be a fraction in [0, 1)")
    return float(value)


def _range(values, where: str, size: int | None = None) -> np.ndarray:
    array = np.asarray(values, dtype=float)
    if array.shape != (2,) + (() if size is None else (size,)):
        shape = "[low, high]" if size is None else "[[x, y, z] low, [x, y, z] high]"
        raise ScenarioError(f"{where} = {values!r}: must be {shape}")
    if not np.all(np.isfinite(array)):
        raise ScenarioError(f"{where} = {values!r}: must be finite")
    if np.any(array[0] > array[1]):
        raise ScenarioError(f"{where} = {values!r}: low is above high")
    return array


def _moving_body(plant, name: str, where: str):
    try:
        return moving_body(plant, name)
    except KeyError as error:
        raise ScenarioError(f"{where}: {error.args[0]}") from None


def uncertainty_box(
    prepared: PreparedScenario, u: UncertaintyConfig | None = None
) -> ArmBox:
    """The arm box the section ``u`` (default: the scenario's) states
    (checked; ScenarioError naming the field), its arms checked inside the
    regressor's model class; made once per prepared scenario and section."""
    u = prepared.scenario.uncertainty if u is None else u
    cached = prepared._certificates.get("box")
    if cached is not None and cached[0] is u:
        return cached[1]
    return adopt_box(prepared, u, plant_box(prepared.plant, u))


def adopt_box(prepared: PreparedScenario, u: UncertaintyConfig, box: ArmBox) -> ArmBox:
    """``box`` (the :func:`plant_box` of ``u``) checked inside the regressor's
    model class and kept as ``prepared``'s (:func:`uncertainty_box`)."""
    _check_representable(prepared, box)
    prepared._certificates["box"] = (u, box)
    return box


def plant_box(plant, u: UncertaintyConfig) -> ArmBox:
    """The arm box the section states for ``plant``, its values checked."""
    fractions = {}
    bodies = _fraction(u.bodies, "uncertainty.bodies")
    for body in moving_bodies(plant):
        fractions[body.name()] = bodies
    for name, value in u.body_fractions.items():
        body = _moving_body(plant, name, f"uncertainty.bodies.{name}")
        fractions[body.name()] = _fraction(value, f"uncertainty.bodies.{name}")
    rotor = _fraction(u.rotor_inertia, "uncertainty.rotor_inertia")
    damping = None
    if u.damping:
        damping = tuple(_range(u.damping, "uncertainty.damping"))
        if damping[0] < 0:
            raise ScenarioError(
                f"uncertainty.damping = {u.damping!r}: damping must be >= 0"
            )
    payload = None
    p = u.payload
    if p.mass:
        mass = _range(p.mass, "uncertainty.payload.mass")
        if mass[0] < 0:
            raise ScenarioError(
                f"uncertainty.payload.mass = {p.mass!r}: a mass must be >= 0"
            )
        position = (
            _range(p.position, "uncertainty.payload.position", 3)
            if p.position
            else np.zeros((2, 3))
        )
        body = _moving_body(plant, p.body, "uncertainty.payload.body")
        payload = (body, tuple(mass), position[0], position[1])
    elif p.position or p.body:
        raise ScenarioError(
            "uncertainty.payload: give its mass [low, high] (position and body "
            "without a mass carry nothing)"
        )
    return arm_box(plant, fractions, rotor, damping, payload)


def _check_representable(prepared: PreparedScenario, box: ArmBox) -> None:
    s, plant = prepared.scenario, prepared.plant
    regressor = MakeRegressor(plant, s.regressor)
    rng = np.random.default_rng(0)
    n = plant.num_velocities()
    # Half-way to the vertices: inside the box, where a payload's mass is > 0.
    for vertex in box.vertices(limit=16, seed=1):
        context = box.context(0.5 * (box.centre + vertex))
        theta = regressor.parameters(context)
        for _ in range(3):
            q, v, vd = rng.uniform(-1.0, 1.0, (3, n))
            ID = inverse_dynamics(plant, context, q, v, vd)
            residual = np.linalg.norm(regressor.calc(q, v, vd) @ theta - ID)
            if residual > REPRESENTATION_RTOL * max(np.linalg.norm(ID), 1e-12):
                raise ScenarioError(
                    f"uncertainty: the regressor '{s.regressor}' cannot represent "
                    f"every arm of the set (relative residual "
                    f"{residual / np.linalg.norm(ID):.2g} at a vertex of the box); "
                    "use regressor 'automatic'"
                )


def initial_states(prepared: PreparedScenario, u: UncertaintyConfig) -> InitialStates:
    """The initial states the section states (checked)."""
    fraction = _fraction(u.initial_error, "uncertainty.initial_error")
    w = u.initial_velocity_error
    if not (isinstance(w, int | float) and math.isfinite(w) and w >= 0):
        raise ScenarioError(
            f"uncertainty.initial_velocity_error = {w!r}: must be a number >= 0"
        )
    qd0, qd_dot0, _ = prepared.trajectory.Eval(0.0)
    return InitialStates(
        qd0=qd0,
        qd_dot0=qd_dot0,
        v0=prepared.v0,
        own=qd0 - prepared.q0,
        error=fraction * prepared.Delta,
        velocity=float(w),
    )


def certify_scenario(prepared: PreparedScenario) -> dict[str, Certificate] | None:
    """Each paper design's certificate over the scenario's ``uncertainty:``
    set; None where the scenario has no such section."""
    u = prepared.scenario.uncertainty
    if u is None:
        return None
    if "all" in prepared._certificates:
        return prepared._certificates["all"]
    box = uncertainty_box(prepared)
    states = initial_states(prepared, u)
    s = prepared.scenario
    regressor = MakeRegressor(prepared.plant, s.regressor)
    identified = prepared.identified
    ellipsoid = None
    if identified is not None and u.identified:
        ellipsoid = (
            identified.ellipsoid_centre,
            identified.ellipsoid_shape,
            identified.confidence,
        )
    certificates = certify(
        box,
        regressor,
        prepared.designs,
        prepared.gains.alpha,
        prepared.gains.Gamma,
        prepared.theta_hat0,
        states,
        ellipsoid,
    )
    arms = box.physical_corners(RHO_ARMS)
    for name, c in certificates.items():
        if c.e_bound is None:
            continue
        check = check_rho_over(
            prepared.plant,
            arms,
            prepared.trajectory,
            prepared.gains,
            c.e_bound,
            c.V0_bound,
            s.duration,
        )
        verdict = "holds" if check.holds else "does NOT hold"
        line = (
            f"rho1, rho2 of eq. (17): ‖χ‖ ≤ ρ1‖e‖ + ρ2‖r‖ {verdict} at {check.arms} "
            f"arms × {check.states} states of the region V ≤ V0_bound (|e_i| ≤ the "
            f"bound, ‖r‖ ≤ {check.r_max:.3g}): worst ratio {check.worst_ratio:.3g}"
        )
        certificates[name] = dataclasses.replace(
            c, rho=check, sampled=[*c.sampled, line]
        )
    prepared._certificates["all"] = certificates
    return certificates


def parameter_term_from_zero(prepared: PreparedScenario) -> float:
    """The parameter term of V̄(0) over the set's box had θ̂(0) been 0: what
    an identification is measured against."""
    regressor = MakeRegressor(prepared.plant, prepared.scenario.regressor)
    bound, _ = parameter_term(
        uncertainty_box(prepared),
        regressor,
        np.zeros(regressor.num_parameters),
        prepared.gains.Gamma,
    )
    return bound.value
