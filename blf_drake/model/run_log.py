"""A run log: the samples of a run an arm's parameters are identified from.

The format (:data:`FORMAT`, a contract) is an ``.npz`` of plain numpy arrays
(no pickles: strings are numpy unicode arrays), one row per sample, joints
in the plant's velocity order (:func:`blf_drake.model.limits.velocity_joint_names`):

========================  ===========  ==========================================
key                       shape        what
========================  ===========  ==========================================
``run_log_format``        ()           :data:`FORMAT`
``t``                     (N,)         time [s], strictly increasing, N ≥ 2
``q``                     (N, n)       joint positions [rad or m]
``v``                     (N, n)       joint velocities [rad/s or m/s]
``tau``                   (N, n)       joint torques [N*m or N], Drake's sign:
                                       positive τ accelerates the joint positively
``torque``                ()           what ``tau`` is: ``applied`` or ``sensor``
``joint_names``           (n,)         each velocity's joint name
``units``                 (n, 2)       per joint (position unit, torque unit):
                                       ``("rad", "N*m")`` or ``("m", "N")``
``source``                ()           optional free text: ``simulation``,
                                       ``iiwa``, ``panda``, …
========================  ===========  ==========================================

Other keys are allowed and ignored (the hardware log keeps its own beside
these). ``torque`` says which equation ``tau`` satisfies, with M(q) the
link inertia, C(q, v) v the Coriolis and centrifugal terms, G(q) gravity
(−Drake's gravity generalized forces), Fd the joint damping and
I_r = rotor inertia × gear ratio² the reflected rotor inertia:

- ``applied``: the total generalized force the actuators put on the joints,
  τ = M(q) v̇ + C(q, v) v + G(q) + Fd v + I_r v̇: what Drake's plant is
  driven by (its mass matrix holds I_r on the diagonal), and what a robot
  receives when the torque it is commanded is known in full (a robot that
  compensates gravity itself: its command plus its own G(q)).
- ``sensor``: the reading of a link-side joint torque sensor (between the
  gear and the link), τ = M(q) v̇ + C(q, v) v + G(q) + link-side damping:
  the rotor's reflected inertia and the gear's friction act before the
  sensor and are not in it.

:func:`load` reads a file and refuses (ValueError, one line naming the key
and the value) what is not a run log; :func:`check_log_against` refuses a
log of another arm than a plant's. Loading is safe on hostile files: a
folder, a device or a pipe, a file over :data:`MAX_FILE_BYTES` or whose
arrays would decompress past it, a file that is not an ``.npz``, an array
of pickled objects (refused from its header, before it is read).
"""

from __future__ import annotations

import dataclasses
import stat
import zipfile
from pathlib import Path

import numpy as np
from numpy.lib import format as npy_format
from pydrake.multibody.plant import MultibodyPlant

from blf_drake.atomic_files import replacing
from blf_drake.formatting import seconds
from blf_drake.model.limits import joint_units, velocity_joint_names

#: The value of the ``run_log_format`` key this version reads and writes.
FORMAT = "blf_drake.run_log/1"
#: The key holding :data:`FORMAT` (not ``format``: a hardware log's own).
FORMAT_KEY = "run_log_format"
#: What ``tau`` can be (see the module).
TORQUE_KINDS = ("applied", "sensor")
#: The unit scheme: each joint's position unit and its torque unit.
UNITS = {"rad": "N*m", "m": "N"}
#: The largest file :func:`load` opens, and the most its arrays may take
#: once decompressed [bytes]: 2 GiB (a 7-joint arm logged at 1 kHz for
#: 5 hours is 0.9 GiB).
MAX_FILE_BYTES = 2 * 1024**3
#: The keys every run log has.
REQUIRED_KEYS = (FORMAT_KEY, "t", "q", "v", "tau", "torque", "joint_names", "units")


@dataclasses.dataclass(frozen=True, eq=False)
class RunLog:
    """One run's samples (see the module for each field's meaning and units).

    Made from arrays (or lists) and checked at once: ValueError, naming the
    field and the value, for anything :func:`load` would refuse.
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    torque: str
    joint_names: np.ndarray
    units: np.ndarray
    source: str = ""

    def __post_init__(self):
        for name, value in _checked(self).items():
            object.__setattr__(self, name, value)

    @property
    def num_samples(self) -> int:
        return len(self.t)

    @property
    def num_joints(self) -> int:
        return len(self.joint_names)

    @classmethod
    def ForPlant(
        cls, plant: MultibodyPlant, t, q, v, tau, torque: str, source: str = ""
    ) -> RunLog:
        """A log of ``plant``'s arm: its joint names and units filled in."""
        return cls(
            t, q, v, tau, torque, velocity_joint_names(plant), arm_units(plant), source
        )

    def arrays(self) -> dict[str, np.ndarray]:
        """The file's arrays, by key (:func:`run_log_arrays`)."""
        fields = dataclasses.fields(self)
        return run_log_arrays(**{f.name: getattr(self, f.name) for f in fields})

    def save(self, path: str | Path) -> None:
        """Writes the log to ``path`` as it is named (no ``.npz`` added),
        whole or not at all (:mod:`blf_drake.atomic_files`)."""
        with replacing(path) as stream:
            np.savez(stream, **self.arrays())

    def check_arm(self, plant: MultibodyPlant) -> None:
        """:func:`check_log_against` this log and ``plant``."""
        check_log_against(self, plant)


def run_log_arrays(
    t, q, v, tau, torque: str, joint_names, units, source: str = ""
) -> dict[str, np.ndarray]:
    """The arrays of a run log file, by key, unchecked: for a writer that
    must write what it has (a hardware run stopped before two samples);
    :func:`load` refuses on reading what is not a run log."""
    return {
        FORMAT_KEY: np.array(FORMAT),
        "t": np.asarray(t),
        "q": np.asarray(q),
        "v": np.asarray(v),
        "tau": np.asarray(tau),
        "torque": np.array(str(torque)),
        "joint_names": np.asarray(joint_names, dtype=str),
        "units": np.asarray(units, dtype=str),
        "source": np.array(str(source)),
    }


def arm_units(plant: MultibodyPlant) -> list[tuple[str, str]]:
    """Each joint's (position unit, torque unit) in the log's scheme
    (:data:`UNITS`), from :func:`blf_drake.model.limits.joint_units`."""
    return [(position, UNITS[position]) for position, _ in joint_units(plant)]


def check_log_against(log: RunLog, plant: MultibodyPlant) -> None:
    """Refuses (ValueError, one line) a log whose joint count, joint names
    (in order) or units are not those of ``plant``'s arm."""
    if plant.num_positions() != plant.num_velocities():
        raise ValueError(
            f"the arm has {plant.num_positions()} positions and "
            f"{plant.num_velocities()} velocities: a run log holds arms with one "
            "position per velocity"
        )
    names, units = velocity_joint_names(plant), arm_units(plant)
    if log.num_joints != len(names):
        raise ValueError(
            f"run log: {log.num_joints} joints "
            f"{_show([str(name) for name in log.joint_names])}; the arm has "
            f"{len(names)} {names}"
        )
    for i, (logged, name) in enumerate(zip(log.joint_names, names, strict=True)):
        if logged != name:
            raise ValueError(
                f"run log: joint_names[{i}] = {_show(str(logged))}; the arm's "
                f"joint {i} (velocity order) is '{name}'"
            )
    for i, (logged, unit) in enumerate(zip(log.units, units, strict=True)):
        if tuple(logged) != unit:
            raise ValueError(
                f"run log: units[{i}] = {_show(tuple(map(str, logged)))} for joint "
                f"'{names[i]}'; the arm's are {unit}"
            )


def load(path: str | Path) -> RunLog:
    """Reads a run log; refuses (ValueError, one line starting with the path
    and naming the key and the value) a file that is not one (see the
    module)."""
    path = Path(path)
    try:
        status = path.stat()
    except FileNotFoundError:
        raise ValueError(f"{path}: no such file") from None
    except OSError as error:
        raise ValueError(f"{path}: cannot read it ({error.strerror})") from None
    if stat.S_ISDIR(status.st_mode):
        raise ValueError(f"{path}: is a folder, not a run log file")
    if not stat.S_ISREG(status.st_mode):
        raise ValueError(f"{path}: not a regular file (a device or a pipe?)")
    if status.st_size > MAX_FILE_BYTES:
        raise ValueError(
            f"{path}: {status.st_size} bytes, over the {MAX_FILE_BYTES} bytes "
            "a run log may take (MAX_FILE_BYTES)"
        )
    try:
        arrays = _read_arrays(path)
    except ValueError as error:
        raise ValueError(f"{path}: {error}") from None
    missing = [key for key in REQUIRED_KEYS if key not in arrays]
    if missing:
        also = (
            f" (its 'format' is {_show(arrays['format'][()])})"
            if "format" in arrays
            and arrays["format"].shape == ()
            and arrays["format"].dtype.kind == "U"
            else ""
        )
        raise ValueError(
            f"{path}: no key '{missing[0]}'{also}: a run log has the keys "
            f"{', '.join(REQUIRED_KEYS)}"
        )
    fields = {}
    for key in (FORMAT_KEY, "torque", "source"):
        if key not in arrays:
            continue
        value = arrays[key]
        if value.shape != () or value.dtype.kind != "U":
            raise ValueError(
                f"{path}: {key}: a {value.dtype} array of shape {value.shape}, "
                "not a string"
            )
        fields[key] = str(value[()])
    if fields[FORMAT_KEY] != FORMAT:
        raise ValueError(
            f"{path}: {FORMAT_KEY} = {_show(fields[FORMAT_KEY])}: this blf_drake "
            f"reads '{FORMAT}'"
        )
    try:
        return RunLog(
            arrays["t"],
            arrays["q"],
            arrays["v"],
            arrays["tau"],
            fields["torque"],
            arrays["joint_names"],
            arrays["units"],
            fields.get("source", ""),
        )
    except ValueError as error:
        raise ValueError(f"{path}: {error}") from None


#: The keys :func:`load` reads (others are only checked, from their headers).
_READ = (*REQUIRED_KEYS, "source", "format")


def _read_arrays(path: Path) -> dict[str, np.ndarray]:
    """The arrays of the archive :func:`load` needs, every array's header
    checked first (no pickles, no more data declared than held)."""
    if not zipfile.is_zipfile(path):
        raise ValueError("not an .npz file (a zip archive of .npy arrays)")
    arrays = {}
    try:
        with zipfile.ZipFile(path) as archive:
            members = [m for m in archive.infolist() if m.filename.endswith(".npy")]
            total = sum(member.file_size for member in members)
            if total > MAX_FILE_BYTES:
                raise ValueError(
                    f"its arrays take {total} bytes uncompressed, over the "
                    f"{MAX_FILE_BYTES} bytes a run log may take (MAX_FILE_BYTES)"
                )
            for member in members:
                with archive.open(member) as stream:
                    _check_header(stream, member.filename[:-4], member.file_size)
            for member in members:
                key = member.filename[:-4]  # without ".npy"
                if key in _READ:
                    with archive.open(member) as stream:
                        arrays[key] = npy_format.read_array(stream, allow_pickle=False)
    except (zipfile.BadZipFile, OSError, EOFError, MemoryError) as error:
        raise ValueError(f"not a readable .npz file ({_first_line(error)})") from None
    return arrays


def _check_header(stream, key: str, size: int) -> None:
    try:
        version = npy_format.read_magic(stream)
        read = (
            npy_format.read_array_header_1_0
            if version == (1, 0)
            else npy_format.read_array_header_2_0
        )
        shape, _, dtype = read(stream)
    except ValueError as error:
        raise ValueError(f"{key}: not a .npy array ({_first_line(error)})") from None
    if dtype.hasobject:
        raise ValueError(
            f"{key}: an array of pickled Python objects ({dtype}), refused: a run "
            "log holds only numbers and strings"
        )
    declared = int(np.prod(shape, dtype=object)) * dtype.itemsize
    if declared > size:
        raise ValueError(
            f"{key}: its header declares {declared} bytes of data, the file holds "
            f"{size}"
        )


def _checked(log: RunLog) -> dict:
    """Each field converted to its array, or ValueError naming the field."""
    t = _numbers("t", log.t)
    if t.ndim != 1:
        raise ValueError(f"t: shape {t.shape}, expected (N,)")
    if len(t) < 2:
        raise ValueError(f"t: {len(t)} samples; a run log needs at least 2")
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        raise ValueError(f"t[{bad[0]}] = {t[bad[0]]}: samples must be finite")
    steps = np.flatnonzero(np.diff(t) <= 0)
    if steps.size:
        k = steps[0] + 1
        raise ValueError(
            f"t[{k}] = {float(t[k])!r} s is not after t[{k - 1}] = "
            f"{float(t[k - 1])!r} s: "
            "times must increase strictly"
        )
    names = np.asarray(log.joint_names)
    if names.ndim != 1 or names.size == 0 or names.dtype.kind != "U":
        raise ValueError(
            f"joint_names: a {names.dtype} array of shape {names.shape}, expected "
            "(n,) strings, n ≥ 1"
        )
    for i, name in enumerate(names):
        if not name:
            raise ValueError(f"joint_names[{i}] = '': a joint needs a name")
    N, n = len(t), len(names)
    series = {"t": t, "joint_names": names}
    for key in ("q", "v", "tau"):
        values = _numbers(key, getattr(log, key))
        if values.shape != (N, n):
            raise ValueError(
                f"{key}: shape {values.shape}, expected (N, n) = ({N}, {n}) "
                "(N samples of t, n joint_names)"
            )
        bad = np.argwhere(~np.isfinite(values))
        if bad.size:
            k, i = bad[0]
            raise ValueError(
                f"{key}[{k}, {i}] = {values[k, i]} (t = {seconds(t[k])} s, joint "
                f"{_show(str(names[i]))}): samples must be finite"
            )
        series[key] = values
    if not isinstance(log.torque, str) or log.torque not in TORQUE_KINDS:
        raise ValueError(
            f"torque = {_show(log.torque)}: choose 'applied' (the total "
            "generalized force on the joints) or 'sensor' (a link-side joint "
            "torque sensor's reading)"
        )
    units = np.asarray(log.units)
    if units.shape != (n, 2) or units.dtype.kind != "U":
        raise ValueError(
            f"units: a {units.dtype} array of shape {units.shape}, expected "
            f"(n, 2) = ({n}, 2) strings (position unit, torque unit)"
        )
    for i, (position, force) in enumerate(units):
        if UNITS.get(position) != force:
            raise ValueError(
                f"units[{i}] = {_show((str(position), str(force)))} (joint "
                f"{_show(str(names[i]))}): choose ('rad', 'N*m') or ('m', 'N')"
            )
    if not isinstance(log.source, str):
        raise ValueError(f"source = {_show(log.source)}: must be a string")
    return series | {"units": units}


def _numbers(key: str, value) -> np.ndarray:
    array = np.asarray(value)
    if array.dtype.kind not in "fiu":
        raise ValueError(f"{key}: a {array.dtype} array, not real numbers")
    return array.astype(float)


def _show(value, limit: int = 60) -> str:
    """A value from a file, quoted on one line and cut to ``limit`` characters."""
    if isinstance(value, np.generic):  # np.str_('x') shown as 'x'
        value = value.item()
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _first_line(error: Exception) -> str:
    text = str(error).strip()
    return text.splitlines()[0] if text else type(error).__name__


#: :func:`load` under the name ``blf_drake`` exports it by.
load_run_log = load
