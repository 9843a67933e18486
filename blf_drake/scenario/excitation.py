"""The trajectory kind ``excitation`` (:mod:`blf_drake.model.excitation`):
its keys checked, its start pose found, its coefficients designed or read
(:mod:`blf_drake.model.excitation_design`). Errors name the field."""

import numpy as np
from pydrake.multibody.plant import MultibodyPlant

from blf_drake.model.excitation import FourierExcitation
from blf_drake.model.excitation_design import (
    ExcitationSettings,
    check_start,
    design_excitation,
    excitation_from_coefficients,
)
from blf_drake.scenario.schema import ScenarioError, TrajectoryConfig
from blf_drake.scenario.values import checked

#: The keys only an excitation has (other kinds refuse them).
EXCITATION_KEYS = (
    "period",
    "harmonics",
    "speed_fraction",
    "position_margin",
    "excitation_seed",
    "coefficients",
)
#: The keys of the other kinds, which an excitation refuses.
NOT_EXCITATION_KEYS = {
    "amplitude": "sine_ramp",
    "frequency": "sine_ramp",
    "ramp": "sine_ramp",
    "times": "piecewise_polynomial",
    "knots": "piecewise_polynomial",
    "knots_file": "piecewise_polynomial",
}


def changed_keys(t: TrajectoryConfig, keys) -> list[str]:
    """The ``keys`` of ``t`` that differ from their defaults."""
    default = TrajectoryConfig()
    return [key for key in keys if getattr(t, key) != getattr(default, key)]


def make_excitation(
    t: TrajectoryConfig, n: int, vector, plant: MultibodyPlant, start
) -> FourierExcitation:
    for key in changed_keys(t, NOT_EXCITATION_KEYS):
        raise ScenarioError(
            f"trajectory.{key} = {getattr(t, key)}: a key of kind "
            f"{NOT_EXCITATION_KEYS[key]}; an excitation has none (it would be "
            "ignored)"
        )
    offset = vector(
        "trajectory.offset", t.offset, 1 if len(t.offset) == 1 else n, positive=False
    )
    offset = np.broadcast_to(offset, (n,)).copy()
    if start is not None:
        where = "initial_state.q"
        pose = vector(where, start, n, positive=False)
        if changed_keys(t, ["offset"]) and not np.array_equal(offset, pose):
            raise ScenarioError(
                f"trajectory.offset = {t.offset}: an excitation starts at rest at "
                f"initial_state.q = {list(start)}; leave offset out (or give that "
                "pose)"
            )
    else:
        pose, where = offset, "trajectory.offset"
    designed = not t.coefficients
    if not designed:
        for key in changed_keys(
            t, ["speed_fraction", "position_margin", "excitation_seed"]
        ):
            raise ScenarioError(
                f"trajectory.{key} = {getattr(t, key)}: the coefficients are "
                "given, so nothing is designed (it would be ignored)"
            )
    try:
        settings = ExcitationSettings(
            period=t.period,
            harmonics=t.harmonics,
            speed_fraction=t.speed_fraction,
            position_margin=t.position_margin,
            seed=t.excitation_seed,
        )
    except ValueError as error:
        raise ScenarioError(f"trajectory.{error}") from None
    if designed:
        checked(check_start, plant, pose, settings, where)
        return design_excitation(plant, pose, settings)
    if len(t.coefficients) != n:
        raise ScenarioError(
            f"trajectory.coefficients has {len(t.coefficients)} rows: give one per "
            f"joint ({n})"
        )
    size = 2 * settings.harmonics
    for i, row in enumerate(t.coefficients):
        if len(row) != size:
            raise ScenarioError(
                f"trajectory.coefficients[{i}] = {row}: give 2 × trajectory."
                f"harmonics = {size} entries (a_i1..a_iL, b_i1..b_iL), not {len(row)}"
            )
        vector(f"trajectory.coefficients[{i}]", row, size, positive=False)
    try:
        return excitation_from_coefficients(plant, t.coefficients, t.period, pose)
    except ValueError as error:
        raise ScenarioError(f"trajectory.{error}") from None
