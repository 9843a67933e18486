"""A physical arm only: Drake's URDF parser replaces a negative mass or a
non-physical inertia by a default one with a warning only; that warning is
an error here. The mass matrix M(q0) must be positive definite (a massless
link is fine where it carries a massive one; a massless last link is not).
"""

import contextlib
import logging

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import DiagramBuilder

from blf_drake.model import limits
from blf_drake.model.arms import ArmSource, moving_bodies
from blf_drake.scenario.schema import ScenarioError
from blf_drake.scenario.values import checked
from blf_drake.systems.diagram import MakeArmPlant

#: M(q0) is singular when λmin ≤ this × λmax.
MASS_MATRIX_RCOND = 1e-12


@contextlib.contextmanager
def _inertia_warnings():
    """Collects (and keeps from printing) Drake's parser warnings about a
    mass or an inertia: Drake replaces the value and goes on."""
    found: list[str] = []

    def keep(record: logging.LogRecord) -> bool:
        text = record.getMessage()
        if record.levelno >= logging.WARNING and (
            "inertia" in text.lower() or "mass" in text.lower()
        ):
            found.append(text)
            return False
        return True

    # A filter of the logger sees a record before any other filter added
    # after it (blf_drake.model.arms hides the warnings of a model parsed again).
    logger = logging.getLogger("drake")
    logger.addFilter(keep)
    try:
        yield found
    finally:
        logger.removeFilter(keep)


def make_plant(source: ArmSource) -> MultibodyPlant:
    """The arm's plant, refused if its model has a non-physical inertia."""
    with _inertia_warnings() as warnings:
        plant = checked(MakeArmPlant, DiagramBuilder(), source)
    field = f"arm = '{source.arm}'" if source.arm else "directives"
    if warnings:
        first = warnings[0].strip().splitlines()[0]
        raise ScenarioError(
            f"{field}: a non-physical mass or inertia in the model, which Drake "
            f"replaced without an error: {first}"
        )
    context = plant.CreateDefaultContext()
    for body in moving_bodies(plant):
        inertia = body.CalcSpatialInertiaInBodyFrame(context)
        if body.default_mass() < 0 or not inertia.IsPhysicallyValid():
            raise ScenarioError(
                f"{field}: body '{body.name()}' has a non-physical mass "
                f"{body.default_mass():g} or inertia"
            )
    for index in plant.GetJointActuatorIndices():
        actuator = plant.get_joint_actuator(index)
        rotor, gear = actuator.default_rotor_inertia(), actuator.default_gear_ratio()
        if rotor < 0:
            raise ScenarioError(
                f"{field}: actuator '{actuator.name()}' has a negative rotor "
                f"inertia {rotor:g} kg·m²"
            )
        if rotor > 0 and gear == 0:
            raise ScenarioError(
                f"{field}: actuator '{actuator.name()}' has rotor inertia {rotor:g} "
                "kg·m² but gear ratio 0, so no reflected inertia (a drive written "
                "wrong? Drake reads rotor_inertia · gear_ratio²)"
            )
    return plant


def check_mass_matrix(plant: MultibodyPlant, q0: np.ndarray, source: ArmSource) -> None:
    """M(q0) positive definite: every joint moves some inertia."""
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q0)
    M = plant.CalcMassMatrix(context)
    eigenvalues, vectors = np.linalg.eigh(0.5 * (M + M.T))
    if eigenvalues[0] > MASS_MATRIX_RCOND * max(eigenvalues[-1], 0.0):
        return
    joint = limits.velocity_joint_names(plant)[int(np.argmax(np.abs(vectors[:, 0])))]
    field = f"arm = '{source.arm}'" if source.arm else "directives"
    raise ScenarioError(
        f"{field}: the mass matrix M(q0) at initial_state.q = {q0.tolist()} is "
        f"singular (eigenvalues {eigenvalues[0]:.3g} to {eigenvalues[-1]:.3g}): "
        f"joint '{joint}' moves no mass nor inertia (a massless link carrying "
        "nothing?)"
    )
