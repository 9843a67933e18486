"""A scenario skeleton for a new arm: ``python -m blf_drake init``.

:func:`skeleton_scenario` takes an arm (a shipped model, a URDF/SDF file,
or a YAML file whose ``directives:`` and ``package_map:`` name it) and
writes out what a scenario needs before the designer can choose its
gains: per joint a sine ramp about the middle of the joint's range
(:data:`FREQUENCIES`, distinct per joint), its amplitude within
:data:`RANGE_FRACTION` of the half-range and its speed within
:data:`SPEED_FRACTION` of the velocity limit, the bound Δ
(:data:`DELTA_REVOLUTE` or :data:`DELTA_PRISMATIC`, at most a quarter of
the travel), the initial error ±Δ/3 (a sweep's ±:data:`INITIAL_ERROR` Δ),
θ̂(0) = 0 and the exact base-parameter regressor.
:func:`blf_drake.design.gains.design_gains` then gives α, Kr, k and kn
(``init`` writes the result with
:func:`blf_drake.design.scenario_file.write_scenario`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from blf_drake.model import limits
from blf_drake.model.arms import MODEL_SUFFIXES, shipped_models
from blf_drake.scenario import ScenarioError, load_scenario
from blf_drake.scenario.physical import make_plant
from blf_drake.scenario.schema import Scenario

#: Each joint's sine frequency [rad/s], the shipped 7-dof scenarios' (cycled).
FREQUENCIES = (0.7, 0.9, 1.1, 0.8, 1.3, 1.0, 1.5)
#: The ramp of qd = offset + a sin(ωt)(1 − exp(−ramp t³)).
RAMP = 0.3
#: The largest amplitude [rad, m], and its largest fraction of the half-range.
AMPLITUDE_REVOLUTE, AMPLITUDE_PRISMATIC = 0.5, 0.1
RANGE_FRACTION = 0.3
#: The largest |qd'_i| as a fraction of the velocity limit: a sine ramp's
#: |qd'| ≤ a (ω + 0.79) for ramp 0.3 (the ramp's own rate adds 0.79 a).
SPEED_FRACTION = 0.5
RAMP_RATE = 0.79
#: The bound on each joint's error [rad, m] (the shipped 7-dof arms' 0.03 rad).
DELTA_REVOLUTE, DELTA_PRISMATIC = 0.03, 0.01
#: The default length of a run [s].
DURATION = 5.0
#: The initial errors the designer designs for, ±this × Δ (a sweep's draws):
#: the default 0.9 left the Panda about the middle of its range without gains
#: whose τ(0) fits its effort limits.
INITIAL_ERROR = 0.5


def arm_scenario(model: str) -> Scenario:
    """A scenario naming only the arm of ``model``: a shipped model, a
    .urdf/.sdf file, or a YAML file (a scenario, or Drake's model
    directives with an optional package_map: its arm is taken)."""
    if model in shipped_models():
        return Scenario(arm=model, name=model)
    path = Path(model).expanduser()
    if path.suffix.lower() in MODEL_SUFFIXES:
        return Scenario(arm=model, name=path.stem, folder=str(Path.cwd()))
    if path.suffix.lower() in (".yaml", ".yml") and path.is_file():
        source = load_scenario(model)
        if not source.arm and not source.directives:
            raise ScenarioError(
                f"{model}: names no arm (give arm: or directives:, Drake's model "
                "directives with an optional package_map:)"
            )
        return Scenario(
            arm=source.arm,
            directives=source.directives,
            package_map=source.package_map,
            name=source.name,
            folder=source.folder,
        )
    raise ScenarioError(
        f"MODEL_OR_DIRECTIVES = '{model}': not a shipped model "
        f"({', '.join(shipped_models())}), a .urdf/.sdf file, nor a YAML file with "
        "directives: (a scenario's arm is taken too)"
    )


def skeleton_scenario(model: str, duration: float = DURATION) -> Scenario:
    """The skeleton of a scenario for the arm ``model`` (module docstring):
    everything but α, Kr, k, kn and ρ, which the designer chooses."""
    s = arm_scenario(model)
    plant = make_plant(s.arm_source())
    n = plant.num_velocities()
    if plant.num_positions() != n:
        raise ScenarioError(
            f"{model}: {plant.num_positions()} positions for {n} velocities: "
            "every joint needs one of each (revolute or prismatic)"
        )
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    speed = np.minimum(
        np.abs(plant.GetVelocityLowerLimits()), plant.GetVelocityUpperLimits()
    )
    revolute = np.array([unit == "rad" for unit, _ in limits.joint_units(plant)])
    bounded = np.isfinite(lower) & np.isfinite(upper)
    low, high = np.where(bounded, lower, 0.0), np.where(bounded, upper, 0.0)
    offset = 0.5 * (low + high)  # 0 for a joint without limits
    half = np.where(bounded, 0.5 * (high - low), np.inf)
    frequency = np.array([FREQUENCIES[i % len(FREQUENCIES)] for i in range(n)])
    amplitude = np.minimum.reduce(
        [
            np.where(revolute, AMPLITUDE_REVOLUTE, AMPLITUDE_PRISMATIC),
            RANGE_FRACTION * half,
            SPEED_FRACTION * speed / (frequency + RAMP_RATE),
        ]
    )
    Delta = np.minimum(np.where(revolute, DELTA_REVOLUTE, DELTA_PRISMATIC), 0.5 * half)
    signs = np.where(np.arange(n) % 2 == 0, 1.0, -1.0)
    s.regressor = "automatic_base"
    s.duration = float(duration)
    t = s.trajectory
    t.kind, t.ramp = "sine_ramp", RAMP
    t.amplitude = [_round(a) for a in amplitude]
    t.frequency = frequency.tolist()
    t.offset = [_round(x) for x in offset]
    s.initial_state.q = [_round(x) for x in np.array(t.offset) - signs * Delta / 3]
    s.initial_state.v = [0.0] * n
    s.theta_hat0_scale = 0.0
    s.sweep.initial_error = INITIAL_ERROR
    c = s.controller
    c.Delta = [_round(x) for x in Delta]
    c.Gamma = [1.0]
    return s


def _round(x: float) -> float:
    """4 significant digits (a file a person reads)."""
    return float(f"{x:.4g}")
