"""A sweep's JSON lines file: the header that identifies the experiment, then
one record per finished (run, design).

The header is ``{"sweep": {...}}`` with the scenario's name, the seed, the
duration simulated, the designs, the draws (the scenario's ``sweep:``
section) and the scenario's content (every other value of the file, as
loaded): two sweeps share a file only if all of them are equal, so a resume
never mixes two experiments. Only the client writes the file, one whole line
per record, appended (``O_APPEND``) and fsync'ed as it comes; a line cut
short (a sweep killed while writing it, a full disk) is removed when the
file is opened again, so that the file is always valid JSON lines. A new
file appears with its whole header (:mod:`blf_drake.atomic_files`).

One sweep at a time: while a sweep reads and writes the file it holds an
exclusive lock (``flock``) on the file ``OUT.jsonl.lock`` beside it, in
which it names itself (pid, host, since when); a second sweep on the file
is refused before it runs anything, naming the first. The lock goes with
the process that holds it (a killed sweep's lock file is stale and taken
over); a finished sweep removes it. A (run, design) recorded twice in the
file is read once: a file two sweeps wrote before this lock existed counts
each run once.
"""

from __future__ import annotations

import dataclasses
import datetime
import errno
import fcntl
import json
import os
import socket
import time
from pathlib import Path

from blf_drake.atomic_files import WriteError, write_file
from blf_drake.scenario.schema import Scenario, ScenarioError

#: Scenario fields the header holds apart (name, duration, draws) or that
#: say where the file was, not what it holds.
_NOT_CONTENT = ("name", "folder", "duration", "sweep")
#: How many differences a refusal names.
_SHOWN = 3
#: How long a refused sweep waits for the holder to have named itself (it
#: writes its name just after it takes the lock) [s].
_HOLDER_WAIT_S = 1.0


@dataclasses.dataclass(frozen=True)
class SweepSettings:
    """What every run of a sweep shares besides the scenario."""

    scenario: str
    seed: int
    duration: float
    designs: tuple[str, ...]


def without_timing(records: list[dict]) -> list[dict]:
    """Copies of ``records`` without what depends on the machine (each
    report's ``wall_time_s``): what two sweeps of one experiment share."""
    out = []
    for record in records:
        record = json.loads(json.dumps(record))
        record.get("report", {}).pop("wall_time_s", None)
        out.append(record)
    return out


def scenario_content(scenario: Scenario, *, every_field: bool = False) -> dict:
    """The scenario's values as JSON data (Drake's model directives as their
    YAML), without those of :data:`_NOT_CONTENT` unless ``every_field``."""
    state = scenario.__getstate__()
    content = {}
    for field in dataclasses.fields(scenario):
        if field.name in _NOT_CONTENT and not every_field:
            continue
        value = state[field.name]
        content[field.name] = (
            dataclasses.asdict(value) if dataclasses.is_dataclass(value) else value
        )
    return json.loads(json.dumps(content))


def scenario_identity(scenario: Scenario) -> str:
    """Every value of the scenario as one string: equal for equal scenarios,
    copies sent to another process included (their pickles may differ)."""
    return json.dumps(scenario_content(scenario, every_field=True), sort_keys=True)


def sweep_header(scenario: Scenario, settings: SweepSettings) -> dict:
    """The first line of a sweep file (see the module docstring)."""
    return {
        "sweep": {
            "scenario": settings.scenario,
            "seed": settings.seed,
            "duration": settings.duration,
            "designs": list(settings.designs),
            "draws": json.loads(json.dumps(dataclasses.asdict(scenario.sweep))),
            "content": scenario_content(scenario),
        }
    }


def _where(path: tuple[str, ...]) -> str:
    """A header key as the scenario file spells it (``controller.Delta``)."""
    if path[:1] == ("content",):
        path = path[1:]
    elif path[:1] == ("draws",):
        path = ("sweep", *path[1:])
    return ".".join(path)


def header_differences(theirs, mine, path: tuple[str, ...] = ()) -> list[str]:
    """What differs between two headers' ``sweep`` entries, key by key."""
    if isinstance(theirs, dict) and isinstance(mine, dict):
        found = []
        for key in [*theirs, *(k for k in mine if k not in theirs)]:
            where = (*path, key)
            if key not in mine:
                found.append(f"{_where(where)}: only in the file")
            elif key not in theirs:
                found.append(f"{_where(where)}: not in the file")
            else:
                found += header_differences(theirs[key], mine[key], where)
        return found
    if theirs == mine:
        return []
    return [
        f"{_where(path)}: {json.dumps(theirs)} in the file, {json.dumps(mine)} here"
    ]


def _record(line: bytes) -> dict | None:
    """A record line's record; None if it is not one (e.g. cut short)."""
    try:
        record = json.loads(line)
    except (json.JSONDecodeError, UnicodeDecodeError):
        return None
    if not isinstance(record, dict) or not {"run", "design"} <= record.keys():
        return None
    return record


class SweepFile:
    """A sweep's JSON lines file at ``path`` for the sweep with ``header``.

    :meth:`lock` takes the file for this sweep (refusing it if another
    holds it); :meth:`read` checks the file and returns its records (without
    writing); :meth:`open` then makes it ready to append (writes the header
    of a new file, removes a line cut short); :meth:`append` writes one
    record; :meth:`close` closes it and lets the lock go. A failed write
    raises :class:`~blf_drake.atomic_files.WriteError`, the records before
    it kept.
    """

    def __init__(self, path: Path, header: dict):
        self.path = Path(path)
        self.header = header
        self._keep_bytes: int | None = None  # what open() keeps of the file
        self._cut_short = False
        self._end_line = False  # the last record kept lacks its newline
        self._fd: int | None = None  # the file, open to append
        self._lock_fd: int | None = None

    @property
    def lock_path(self) -> Path:
        """The lock file beside the records: ``OUT.jsonl.lock`` (beside the
        file a link names: one lock whichever name a sweep is given)."""
        records = self.path.resolve()
        return records.with_name(records.name + ".lock")

    def lock(self) -> None:
        """Takes the file for this sweep until :meth:`close`; refuses
        (ScenarioError) a file another sweep holds, naming it."""
        where = self.lock_path
        try:
            where.parent.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            raise ScenarioError(f"{self.path}: cannot lock it ({error})") from None
        while True:
            try:
                fd = os.open(where, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o666)
            except OSError as error:
                raise ScenarioError(
                    f"{self.path}: cannot lock it ({where}: {error.strerror})"
                ) from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as error:
                held = error.errno in _HELD
                holder = _holder(fd) if held else None
                os.close(fd)
                if not held:  # e.g. a file system without locks
                    raise ScenarioError(
                        f"{self.path}: cannot lock it ({where}: {error.strerror})"
                    ) from None
                raise ScenarioError(
                    f"{self.path}: another sweep is writing it ({holder}; "
                    f"{where}): wait for it to end, or give another file"
                ) from None
            try:  # the one at the path still? (a holder removes it as it ends)
                same = os.path.samestat(os.fstat(fd), os.stat(where))
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        me = {
            "pid": os.getpid(),
            "host": socket.gethostname(),
            "since": datetime.datetime.now().astimezone().isoformat("T", "seconds"),
        }
        self._lock_fd = fd
        try:
            os.ftruncate(fd, 0)
            os.pwrite(fd, (json.dumps(me) + "\n").encode(), 0)
        except OSError:  # (a full disk: held all the same, but unnamed)
            pass

    def read(self) -> list[dict]:
        """The records in the file; refuses (ScenarioError) a file of another
        experiment, naming what differs, or one that is not a sweep file."""
        if not self.path.exists() or self.path.stat().st_size == 0:
            return []
        *whole, tail = self.path.read_bytes().split(b"\n")
        try:
            header = json.loads(whole[0]) if whole else None
        except (json.JSONDecodeError, UnicodeDecodeError):
            header = None
        if not isinstance(header, dict) or "sweep" not in header:
            raise ScenarioError(
                f"{self.path}: its first line is not a whole sweep header (a file "
                "cut short as it was created, or not a sweep file): delete it or "
                "give another file"
            )
        differences = header_differences(header["sweep"], self.header["sweep"])
        if differences:
            more = len(differences) - _SHOWN
            raise ScenarioError(
                f"{self.path}: holds another experiment ("
                + "; ".join(differences[:_SHOWN])
                + (f"; {more} more" if more > 0 else "")
                + "): give another file, or the same scenario, seed, duration, "
                "designs and draws"
            )
        records, self._keep_bytes = [], len(whole[0]) + 1
        seen: set[str] = set()

        def add(record: dict) -> None:
            task = json.dumps([record["run"], record["design"]])
            if task not in seen:  # a run twice in the file counts once
                seen.add(task)
                records.append(record)

        for number, line in enumerate(whole[1:], start=2):
            if line.strip():
                record = _record(line)
                if record is None:
                    raise ScenarioError(
                        f"{self.path}: line {number} is not JSON (the file was "
                        "not written by a sweep alone): give another file"
                    )
                add(record)
            self._keep_bytes += len(line) + 1
        if tail.strip():  # the last line has no end: the sweep was killed
            self._cut_short = True
            record = _record(tail)
            if record is not None:  # whole but for its newline: open() ends it
                add(record)
                self._keep_bytes += len(tail)
                self._end_line = True
            # else cut short: open() removes it, and the run is run again
        return records

    @property
    def cut_short(self) -> bool:
        """Whether :meth:`read` found the last line without its end."""
        return self._cut_short

    def open(self) -> None:
        """Ready to append: a new file gets the header, a line cut short goes."""
        if self._keep_bytes is None:  # new (or empty): it appears with a header
            write_file(self.path, json.dumps(self.header) + "\n")
        try:
            if self._keep_bytes is not None:
                os.truncate(self.path, self._keep_bytes)
            self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CLOEXEC)
        except OSError as error:
            raise WriteError(error.errno, error.strerror, str(self.path)) from None
        if self._keep_bytes is not None and self._end_line:
            self._write(b"\n")

    def append(self, record: dict) -> None:
        """Appends ``record`` as one line and syncs it to the disk."""
        self._write((json.dumps(record) + "\n").encode())

    def _write(self, data: bytes) -> None:
        try:
            while data:  # one write but for a signal or a disk filling up
                data = data[os.write(self._fd, data) :]
            os.fsync(self._fd)
        except OSError as error:
            raise WriteError(error.errno, error.strerror, str(self.path)) from None

    def close(self) -> None:
        """Closes the file and lets the lock go (removing the lock file)."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None
        if self._lock_fd is not None:
            fd, self._lock_fd = self._lock_fd, None
            try:
                os.unlink(self.lock_path)  # while held: no one took it yet
            except OSError:
                pass
            # (LOCK_UN too: a worker forked meanwhile shares the lock.)
            fcntl.flock(fd, fcntl.LOCK_UN)
            os.close(fd)


#: The errors ``flock(LOCK_NB)`` gives for a lock another process holds.
_HELD = (errno.EWOULDBLOCK, errno.EAGAIN)


def _holder(fd: int) -> str:
    """Who holds the lock file ``fd``, as it wrote itself there: ``pid 4242
    on host, since ...``. Waits :data:`_HOLDER_WAIT_S` for a holder that
    has just taken it."""
    deadline = time.monotonic() + _HOLDER_WAIT_S
    while True:
        try:
            holder = json.loads(os.pread(fd, 4096, 0))
            return (
                f"pid {int(holder['pid'])} on {holder['host']}, since "
                f"{holder['since']}"
            )
        except (OSError, ValueError, KeyError, TypeError):
            if time.monotonic() > deadline:
                return "a process that did not name itself"
            time.sleep(0.05)
