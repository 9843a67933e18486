"""A physical arm only: Drake's URDF parser replaces a negative mass or a
non-physical inertia by a default one with a warning only; that warning is
an error here. The mass matrix M(q0) must be positive definite (a massless
link is fine where it carries a massive one; a massless last link is not).
A drive element Drake dropped (written where it does not read it) and a
``<mimic>`` joint (a constraint a continuous plant cannot simulate) are
refused with the line of the file.
"""

import contextlib
import logging
from pathlib import Path

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import DiagramBuilder

from blf_drake.model import limits
from blf_drake.model.arms import ArmSource, moving_bodies
from blf_drake.model.model_file_elements import (
    DriveElement,
    drive_elements,
    mimic_joints,
    model_files,
)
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
    files = checked(model_files, source)
    _check_constraints(plant, files, field)
    for file in files:
        for element in drive_elements(file):
            _check_drive_read(plant, element, field)
    return plant


#: Where Drake reads a drive element, per file format.
_DRIVE_PLACES = {
    ".sdf": "as a child of the <joint> with the value as its text, e.g. "
    "<joint ...><drake:{q}>VALUE</drake:{q}></joint>",
    ".urdf": "inside the joint's <transmission><actuator>, e.g. "
    '<actuator name="..."><drake:{q} value="VALUE"/></actuator>',
}


def _check_drive_read(plant: MultibodyPlant, element: DriveElement, field: str) -> None:
    """Refuses a drive element whose value the plant does not hold."""
    default = {"rotor_inertia": 0.0, "gear_ratio": 1.0}[element.quantity]
    if element.value is None or element.value == default:
        return  # Not a number: Drake's parser refuses it; the default: no effect.
    actuators = [plant.get_joint_actuator(i) for i in plant.GetJointActuatorIndices()]
    held = [
        getattr(actuator, f"default_{element.quantity}")()
        for actuator in actuators
        if actuator.joint().name() == element.joint
    ]
    if any(abs(value - element.value) <= 1e-12 * abs(element.value) for value in held):
        return
    suffix = Path(element.file).suffix.lower()
    place = _DRIVE_PLACES.get(suffix, _DRIVE_PLACES[".sdf"]).format(q=element.quantity)
    joint = f"joint '{element.joint}'" if element.joint else "no joint"
    raise ScenarioError(
        f"{field}: {element.describe()} of {joint} = {element.value:g} was "
        f"dropped by Drake's parser without a word (the arm would run with "
        f"{element.quantity} {held[0] if held else default:g}): Drake reads it "
        f"only {place}"
    )


def _check_constraints(plant: MultibodyPlant, files: list[Path], field: str) -> None:
    """Refuses a model with constraints (a URDF/SDF <mimic> joint)."""
    if plant.num_constraints() == 0:
        return
    mimics = [m for file in files for m in mimic_joints(file)]
    named = "; ".join(
        f"joint '{m.joint}' mimics '{m.of}' ({Path(m.file).name}:{m.line})"
        for m in mimics
    )
    raise ScenarioError(
        f"{field}: {named or f'{plant.num_constraints()} constraints in the model'}: "
        "a coupled joint is a constraint, which a continuous-time plant cannot "
        "simulate and the controller does not model; remove the <mimic> and "
        "drive the joint with its own actuator"
    )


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
