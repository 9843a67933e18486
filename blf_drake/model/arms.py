"""Arm models: find a model and load it into a MultibodyPlant.

An arm comes from one model file or from Drake model directives
(:class:`ArmSource`). A model file is named after a file in the project's
``models/`` folder (installed as the data package ``blf_drake.models``),
e.g. ``two_link_direct_drive``, or given as a path to a URDF or SDF file of
the user's own. Directives are Drake's ``ModelDirective`` list, as in
Drake's scenario files (``add_model`` with a ``package://`` URL,
``add_weld`` of the base to the world, ``add_frame``, ...); a package map
serves ``package://`` URLs from folders of the user's own. The project's
models are the package ``blf_drake`` (``package://blf_drake/iiwa14.urdf``).
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import importlib.resources
import logging
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_dump_typed
from pydrake.multibody.parsing import (
    ModelDirective,
    ModelDirectives,
    PackageMap,
    Parser,
    ProcessModelDirectives,
)
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import BodyIndex, SpatialInertia
from pydrake.systems.framework import Context

MODEL_SUFFIXES = (".urdf", ".sdf")
#: The package name of the project's own models in ``package://`` URLs.
MODELS_PACKAGE = "blf_drake"


@dataclasses.dataclass
class ArmSource:
    """Where an arm comes from: one model file, or Drake model directives.

    Exactly one of ``arm`` (a shipped model name or a model file path) and
    ``directives`` is given. ``package_map`` maps package names to folders;
    each replaces a package of that name the parser already knows (Drake's
    remote ``drake_models`` included). Relative paths (``arm``, the
    folders of ``package_map``, a plain path in an ``add_model``) start at
    ``folder``, the scenario file's folder.
    """

    arm: str = ""
    directives: list[ModelDirective] = dataclasses.field(default_factory=list)
    package_map: dict[str, str] = dataclasses.field(default_factory=dict)
    folder: str = "."

    def describe(self) -> str:
        """A short name for tables: the model file's, or the models added."""
        if not self.directives:
            return self.arm
        names = [d.add_model.name for d in self.directives if d.add_model]
        return "directives: " + ", ".join(names) if names else "directives"


def shipped_models() -> list[str]:
    """Names of the arm models shipped with the project."""
    folder = importlib.resources.files("blf_drake.models")
    return sorted(
        Path(f.name).stem for f in folder.iterdir() if f.name.endswith(MODEL_SUFFIXES)
    )


def shipped_models_folder() -> Path:
    """The folder of the shipped models (the package ``blf_drake``)."""
    return Path(str(importlib.resources.files("blf_drake.models")))


def find_model(arm: str, folder: str = ".") -> Path:
    """Returns the model file for a shipped model name or a file path.

    A relative path starts at ``folder``.
    """
    if not arm:
        raise ValueError(
            "arm = '': give a shipped model "
            f"({', '.join(shipped_models())}) or a .urdf/.sdf file"
        )
    for suffix in MODEL_SUFFIXES:
        candidate = shipped_models_folder() / f"{arm}{suffix}"
        if candidate.is_file():
            return candidate
    path = Path(folder) / Path(arm).expanduser()
    if path.suffix.lower() not in MODEL_SUFFIXES:
        raise ValueError(
            f"arm = '{arm}': not a shipped model ({', '.join(shipped_models())}) "
            "nor a .urdf/.sdf file"
        )
    if not path.is_file():
        raise ValueError(f"arm = '{arm}': model file not found ({path})")
    try:
        path.read_bytes()
    except OSError as error:
        raise ValueError(f"arm = '{arm}': model file unreadable ({error})") from None
    return path


def add_arm(plant: MultibodyPlant, arm: str | ArmSource) -> None:
    """Parses the arm into ``plant`` (not finalized).

    ``arm`` is a shipped model name or a model file path, or an
    :class:`ArmSource`. Errors are ValueErrors naming the scenario field.
    """
    source = arm if isinstance(arm, ArmSource) else ArmSource(arm=arm)
    if bool(source.arm) == bool(source.directives):
        raise ValueError(
            "give exactly one of arm (a model file) and directives (Drake model "
            "directives)"
            + (", not both" if source.arm else "")
        )
    with _warnings_once(source):
        parser = Parser(plant)
        apply_package_map(parser.package_map(), source)
        if not source.arm:
            _add_directives(plant, parser, source)
            return
        path = find_model(source.arm, source.folder)
        try:
            parser.AddModels(str(path))
        except Exception as error:  # Drake raises RuntimeError with its text
            raise ValueError(
                f"arm = '{source.arm}': cannot parse the model ({_first_line(error)})"
            ) from None


#: The arms parsed so far in this process (their parser warnings were shown).
_PARSED: set[str] = set()


@contextlib.contextmanager
def _warnings_once(source: ArmSource):
    """Drake's parser warnings about a model, shown the first time it is
    parsed in this process only (a scenario parses its arm once per design)."""
    key = repr(
        (
            source.arm,
            yaml_dump_typed(ModelDirectives(directives=source.directives)),
            sorted(source.package_map.items()),
            str(Path(source.folder).resolve()),
        )
    )
    logger = logging.getLogger("drake")
    quiet = key in _PARSED
    if quiet:
        logger.addFilter(_below_error)
    try:
        yield
        _PARSED.add(key)
    finally:
        if quiet:
            logger.removeFilter(_below_error)


def _below_error(record: logging.LogRecord) -> bool:
    return record.levelno >= logging.ERROR


def _first_line(error: Exception) -> str:
    text = str(error).strip()
    return text.splitlines()[0] if text else type(error).__name__


def apply_package_map(package_map: PackageMap, source: ArmSource) -> None:
    """The project's models as ``blf_drake``, then the user's packages."""
    packages = {MODELS_PACKAGE: str(shipped_models_folder())}
    for name, folder in source.package_map.items():
        path = (Path(source.folder) / Path(folder).expanduser()).resolve()
        if not path.is_dir():
            raise ValueError(
                f"package_map.{name} = '{folder}': folder {path} does not exist"
            )
        packages[name] = str(path)
    for name, folder in packages.items():
        if package_map.Contains(name):
            # A known package (even Drake's remote drake_models) is replaced.
            package_map.Remove(name)
        package_map.Add(name, folder)


def _add_directives(plant: MultibodyPlant, parser: Parser, source: ArmSource) -> None:
    """Checks every directive, then applies them in one call.

    One call, because Drake requires a welded child's model to be added by
    the same call (else it aborts the process); the checks before it find
    the directive at fault, which Drake's own errors do not name.
    """
    models: list[str] = []
    directives = [
        _checked_directive(parser, directive, f"directives[{i}]", source, models)
        for i, directive in enumerate(source.directives)
    ]
    try:
        ProcessModelDirectives(ModelDirectives(directives=directives), plant, parser)
    except Exception as error:  # Drake raises RuntimeError with its text
        message = _first_line(error).removeprefix("error: ")
        raise ValueError(
            f"directives{_culprit(source.directives, message)}: {message}"
        ) from None


def _checked_directive(
    parser: Parser,
    directive: ModelDirective,
    where: str,
    source: ArmSource,
    models: list[str],
) -> ModelDirective:
    """The directive as Drake takes it (a plain path made a file:// URL);
    raises for a file that does not resolve or a weld Drake cannot make."""
    if directive.add_model is not None:
        models.append(directive.add_model.name)
        file = directive.add_model.file
        where += f".add_model.file = '{file}'"
        if "://" not in file:
            # A plain path starts at the scenario's folder (Drake needs a URL).
            path = (Path(source.folder) / Path(file).expanduser()).resolve()
            if not path.is_file():
                raise ValueError(f"{where}: {path} not found")
            return _with_file(directive, path.as_uri())
        try:
            parser.package_map().ResolveUrl(file)
        except Exception as error:
            text, message = str(error), _first_line(error).removeprefix("error: ")
            if "download" in text:
                package = file.split("://", 1)[-1].split("/", 1)[0]
                raise ValueError(
                    f"{where}: Drake could not download the remote package "
                    f"'{package}' (no network?); map it to your own copy with "
                    f"package_map: {{{package}: <folder>}}"
                ) from None
            if "unknown package" in text:
                message += "; map it to a folder with package_map"
            raise ValueError(f"{where}: {message}") from None
    if directive.add_model_instance is not None:
        models.append(directive.add_model_instance.name)
    if directive.add_weld is not None:
        child = directive.add_weld.child
        scope = child.rsplit("::", 1)[0] if "::" in child else ""
        nested = any(d.add_directives is not None for d in source.directives)
        if not nested and scope not in models:
            raise ValueError(
                f"{where}.add_weld.child = '{child}': must be a frame of a model "
                "added before it ('<model name>::<frame>', the model named in an "
                f"add_model; so far: {', '.join(models) or 'none'})"
            )
    return directive


def _culprit(directives: list[ModelDirective], message: str) -> str:
    """'[i]' of the first directive naming the frame in Drake's message."""
    for i, directive in enumerate(directives):
        names = []
        if directive.add_weld is not None:
            names = [directive.add_weld.parent, directive.add_weld.child]
        elif directive.add_frame is not None:
            names = [directive.add_frame.name, directive.add_frame.X_PF.base_frame]
        for name in names:
            if name and f"named '{name.rsplit('::', 1)[-1]}'" in message:
                return f"[{i}]"
    return ""


def _with_file(directive: ModelDirective, uri: str) -> ModelDirective:
    """A copy of an ``add_model`` directive with its file replaced."""
    directive = copy.deepcopy(directive)
    model = directive.add_model
    model.file = uri
    directive.add_model = model
    return directive


def check_arm(plant: MultibodyPlant, *, revolute_only: bool = False) -> None:
    """Raises ValueError unless ``plant`` is a fixed-base, fully actuated arm.

    Every joint with degrees of freedom must be revolute or prismatic (only
    revolute if ``revolute_only``) and driven by an actuator.
    """
    if not plant.is_finalized():
        raise ValueError(
            "the arm needs a finalized MultibodyPlant: call plant.Finalize()"
        )
    if plant.GetFloatingBaseBodies():
        body = plant.get_body(min(plant.GetFloatingBaseBodies(), key=int))
        scoped = f"{plant.GetModelInstanceName(body.model_instance())}::{body.name()}"
        raise ValueError(
            f"floating base: body '{body.name()}' is free; only fixed-base arms "
            "are supported: weld the base to the world (in directives, add "
            f"'- add_weld: {{parent: world, child: {scoped}}}'; in a URDF, a "
            "fixed joint to a link named world)"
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


def moving_body(plant: MultibodyPlant, name: str = ""):
    """The moving body called ``name``; the last moving body for ``""``.
    KeyError naming the moving bodies where none is called so."""
    bodies = moving_bodies(plant)
    if not name:
        return bodies[-1]
    for body in bodies:
        if body.name() == name:
            return body
    raise KeyError(
        f"no moving body '{name}' (the arm's: {', '.join(b.name() for b in bodies)})"
    )


def scale_parameters(plant: MultibodyPlant, context: Context, scale: float) -> None:
    """Multiplies every inertial parameter, damping and rotor inertia by ``scale``.

    Every moving body's mass and rotational inertia are multiplied by
    ``scale`` (its centre of mass is kept), and so are every joint's viscous
    damping and every actuator's rotor inertia (its gear ratio is kept, so
    its reflected inertia rotor_inertia · gear_ratio² × s too): M → s M,
    C → s C, G → s G, Fd → s Fd, hence θ → s θ for any regressor linear in
    the parameters. ``scale`` must be > 0 (at 0 the model has no mass).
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
    for index in plant.GetJointActuatorIndices():
        actuator = plant.get_joint_actuator(index)
        actuator.SetRotorInertia(context, scale * actuator.rotor_inertia(context))


def scaled_model_context(plant: MultibodyPlant, scale: float) -> Context:
    """A new context of ``plant``, its parameters × scale (:func:`scale_parameters`)."""
    context = plant.CreateDefaultContext()
    scale_parameters(plant, context, scale)
    return context


# ---------------------------------------------------------- computed torque
