"""Arm models: find a model file and load it into a MultibodyPlant.

An arm is named after a file in the project's ``models/`` folder (installed
as the data package ``blf_drake.models``), e.g. ``two_link_direct_drive``,
or given as a path to a URDF or SDF file of the user's own.
"""

from __future__ import annotations

import importlib.resources
from pathlib import Path

import numpy as np
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import BodyIndex, SpatialInertia
from pydrake.systems.framework import Context

MODEL_SUFFIXES = (".urdf", ".sdf")


def shipped_models() -> list[str]:
    """Names of the arm models shipped with the project."""
    folder = importlib.resources.files("blf_drake.models")
    return sorted(
        Path(f.name).stem for f in folder.iterdir() if f.name.endswith(MODEL_SUFFIXES)
    )


def find_model(arm: str) -> Path:
    """Returns the model file for a shipped model name or a file path."""
    folder = importlib.resources.files("blf_drake.models")
    for suffix in MODEL_SUFFIXES:
        candidate = folder / f"{arm}{suffix}"
        if candidate.is_file():
            return Path(str(candidate))
    path = Path(arm).expanduser()
    if path.suffix.lower() not in MODEL_SUFFIXES:
        raise ValueError(
            f"arm = '{arm}': not a shipped model ({', '.join(shipped_models())}) "
            "nor a .urdf/.sdf file"
        )
    if not path.is_file():
        raise ValueError(f"arm = '{arm}': model file not found")
    try:
        path.read_bytes()
    except OSError as error:
        raise ValueError(f"arm = '{arm}': model file unreadable ({error})") from None
    return path


def add_arm(plant: MultibodyPlant, arm: str) -> Path:
    """Parses the arm into ``plant`` (not finalized); returns the model file."""
    path = find_model(arm)
    try:
        Parser(plant).AddModels(str(path))
    except Exception as error:  # Drake raises RuntimeError with the parser's text
        message = str(error).strip().splitlines()[0] if str(error).strip() else ""
        raise ValueError(f"arm = '{arm}': cannot parse the model ({message})") from None
    return path


def check_arm(plant: MultibodyPlant, *, revolute_only: bool = False) -> None:
    """Raises ValueError unless ``plant`` is a fixed-base, fully actuated arm.

    Every joint with degrees of freedom must be revolute or prismatic (only
    revolute if ``revolute_only``) and driven by an actuator.
    """
    if not plant.is_finalized():
        raise ValueError(
            "the arm needs a finalized MultibodyPlant: call plant.Finalize()"
        )
    floating = [plant.get_body(i).name() for i in plant.GetFloatingBaseBodies()]
    if floating:
        raise ValueError(
            f"floating base: body '{floating[0]}' is free; only fixed-base arms "
            "are supported (weld the base link to the world)"
        )
    if plant.num_velocities() == 0:
        raise ValueError("the arm has no joints with degrees of freedom")
    actuated = {
        plant.get_joint_actuator(i).joint().index()
        for i in plant.GetJointActuatorIndices()
    }
    supported = ("revolute",) if revolute_only else ("revolute", "prismatic")
    for index in plant.GetJointIndices():
        joint = plant.get_joint(index)
        if joint.num_velocities() == 0:
            continue
        if joint.type_name() not in supported:
            raise ValueError(
                f"joint '{joint.name()}' of type '{joint.type_name()}' is not "
                f"supported: only {' and '.join(supported)} (and weld) joints"
            )
        if index not in actuated:
            raise ValueError(
                f"joint '{joint.name()}' has no actuator: every joint must be "
                "driven (add a URDF <transmission> or plant.AddJointActuator)"
            )


def moving_bodies(plant: MultibodyPlant) -> list:
    """The bodies not welded to the world (those whose inertia moves)."""
    welded = {b.index() for b in plant.GetBodiesWeldedTo(plant.world_body())}
    return [
        plant.get_body(BodyIndex(i))
        for i in range(plant.num_bodies())
        if BodyIndex(i) not in welded
    ]


def scale_parameters(plant: MultibodyPlant, context: Context, scale: float) -> None:
    """Multiplies every inertial parameter and damping in ``context`` by ``scale``.

    Every moving body's mass and rotational inertia are multiplied by
    ``scale`` (its centre of mass is kept), and so is every joint's viscous
    damping: M → s M, C → s C, G → s G, Fd → s Fd, hence θ → s θ for any
    regressor linear in the inertial parameters. ``scale`` must be > 0 (at
    0 the model has no mass).
    """
    if not (np.isfinite(scale) and scale > 0.0):
        raise ValueError(f"model scale = {scale}: must be > 0")
    for body in moving_bodies(plant):
        M_BBo_B = body.CalcSpatialInertiaInBodyFrame(context)
        body.SetSpatialInertiaInBodyFrame(
            context,
            SpatialInertia(
                scale * M_BBo_B.get_mass(),
                M_BBo_B.get_com(),
                M_BBo_B.get_unit_inertia(),
            ),
        )
    for index in plant.GetJointIndices():
        joint = plant.get_joint(index)
        if joint.num_velocities() > 0:
            joint.SetDampingVector(context, scale * joint.GetDampingVector(context))


def scaled_model_context(plant: MultibodyPlant, scale: float) -> Context:
    """A new context of ``plant``, its parameters × scale (:func:`scale_parameters`)."""
    context = plant.CreateDefaultContext()
    scale_parameters(plant, context, scale)
    return context


# ---------------------------------------------------------- computed torque
