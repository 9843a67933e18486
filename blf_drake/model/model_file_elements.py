"""What a model file says about drives and mimic joints, read from its XML,
to compare with what Drake's parser made of it.

Drake reads a drive's ``drake:rotor_inertia`` and ``drake:gear_ratio`` in
one place only, ``//model/joint/drake:rotor_inertia`` with the value as the
element's text in SDFormat and ``/robot/transmission/actuator/
drake:rotor_inertia`` with a ``value=`` attribute in URDF, and drops any
other (inside ``<axis>``, a ``value=`` in an SDF file) without a word: the
arm then simulates with no reflected inertia at all. :func:`drive_elements`
lists every such element wherever it is, with the joint it sits under, so
that a caller can check that the plant holds each value
(:func:`blf_drake.scenario.physical.make_plant` does). A ``<mimic>`` joint
becomes a coupler constraint, which a continuous-time plant cannot
simulate; :func:`mimic_joints` names them.

The XML is read with expat without namespace processing (an SDF file may
use the ``drake:`` prefix without declaring it), at most
:data:`MAX_MODEL_BYTES`.
"""

from __future__ import annotations

import dataclasses
import xml.parsers.expat
from pathlib import Path

from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from blf_drake.model.arms import ArmSource, apply_package_map, find_model

#: A model file larger than this is not scanned (Drake parses it alone).
MAX_MODEL_BYTES = 64 * 1024 * 1024

DRIVE_TAGS = ("drake:rotor_inertia", "drake:gear_ratio")


@dataclasses.dataclass(frozen=True)
class DriveElement:
    """One ``drake:rotor_inertia`` or ``drake:gear_ratio`` element of a file.

    ``joint``: the joint it belongs to (the enclosing ``<joint name=>``, or
    in URDF the ``<joint>`` of the enclosing ``<transmission>``), "" if none;
    ``parent``: the tag it sits in; ``value``: its number as written (the
    text, else the ``value`` attribute), None if neither is a number;
    """

    tag: str
    file: str
    line: int
    joint: str
    parent: str
    value: float | None

    @property
    def quantity(self) -> str:
        return self.tag.removeprefix("drake:")

    def describe(self) -> str:
        return (
            f"<{self.tag}> at {Path(self.file).name}:{self.line} (in <{self.parent}>)"
        )


@dataclasses.dataclass(frozen=True)
class MimicJoint:
    """A ``<mimic>`` element: ``joint`` follows ``of``."""

    joint: str
    of: str
    file: str
    line: int


@dataclasses.dataclass
class _Open:
    tag: str
    attrs: dict
    line: int
    text: str = ""
    transmission_joint: str = ""


def _scan(path: Path) -> tuple[list[DriveElement], list[MimicJoint]]:
    data = path.read_bytes()
    if len(data) > MAX_MODEL_BYTES:
        return [], []
    stack: list[_Open] = []
    drives: list[dict] = []
    mimics: list[MimicJoint] = []
    parser = xml.parsers.expat.ParserCreate()

    def start(tag: str, attrs: dict) -> None:
        stack.append(_Open(tag, attrs, parser.CurrentLineNumber))
        if tag == "mimic":
            joint = _enclosing_joint(stack)
            line = parser.CurrentLineNumber
            mimics.append(MimicJoint(joint, attrs.get("joint", ""), str(path), line))
        if tag == "joint" and len(stack) > 1 and stack[-2].tag == "transmission":
            stack[-2].transmission_joint = attrs.get("name", "")
            for drive in drives:
                if drive["transmission"] is stack[-2]:
                    drive["joint"] = drive["joint"] or attrs.get("name", "")

    def text(data: str) -> None:
        if stack:
            stack[-1].text += data

    def end(tag: str) -> None:
        element = stack.pop()
        if tag in DRIVE_TAGS:
            drives.append(_drive(element, stack, path))

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    parser.CharacterDataHandler = text
    try:
        parser.Parse(data, True)
    except xml.parsers.expat.ExpatError:
        return [], []  # Drake's parser names what is wrong with the file.
    elements = [
        DriveElement(**{k: v for k, v in d.items() if k != "transmission"})
        for d in drives
    ]
    return elements, mimics


def _enclosing_joint(stack: list[_Open]) -> str:
    for element in reversed(stack):
        if element.tag == "joint" and "name" in element.attrs:
            return element.attrs["name"]
    return ""


def _drive(element: _Open, stack: list[_Open], path: Path) -> dict:
    parent = stack[-1].tag if stack else ""
    transmission = next((e for e in reversed(stack) if e.tag == "transmission"), None)
    if transmission is not None:
        joint = transmission.transmission_joint
    else:
        joint = _enclosing_joint(stack)
    written = element.text.strip() or element.attrs.get("value")
    try:
        value = float(written) if written is not None else None
    except ValueError:
        value = None
    return dict(
        tag=element.tag,
        file=str(path),
        line=element.line,
        joint=joint,
        parent=parent,
        value=value,
        transmission=transmission,
    )


def drive_elements(path: str | Path) -> list[DriveElement]:
    """Every drive element of the model file at ``path``, in file order."""
    return sorted(_scan(Path(path))[0], key=lambda d: d.line)


def mimic_joints(path: str | Path) -> list[MimicJoint]:
    """Every ``<mimic>`` of the model file at ``path``."""
    return _scan(Path(path))[1]


def model_files(source: ArmSource) -> list[Path]:
    """The model files of ``source`` that resolve to files here: its ``arm``,
    or each ``add_model`` file of its directives (nested ``add_directives``
    files are not followed)."""
    if source.arm:
        return [find_model(source.arm, source.folder)]
    parser = Parser(MultibodyPlant(0.0))
    apply_package_map(parser.package_map(), source)
    files = []
    for directive in source.directives:
        if directive.add_model is None:
            continue
        file = directive.add_model.file
        try:
            if "://" in file:
                path = Path(parser.package_map().ResolveUrl(file))
            else:
                path = Path(source.folder) / Path(file).expanduser()
        except Exception:  # Drake's own parse names an unresolved URL.
            continue
        if path.is_file():
            files.append(path)
    return files
