"""A sweep's JSON lines file: the header that identifies the experiment, then
one record per finished (run, design).

The header is ``{"sweep": {...}}`` with the scenario's name, the seed, the
duration simulated, the designs, the draws (the scenario's ``sweep:``
section) and the scenario's content (every other value of the file, as
loaded): two sweeps share a file only if all of them are equal, so a resume
never mixes two experiments. Only the client writes the file, one whole line
per record, flushed as it comes; a line cut short (a sweep killed while
writing it) is removed when the file is opened again, so that the file is
always valid JSON lines.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import IO

from blf_drake.scenario.schema import Scenario, ScenarioError

#: Scenario fields the header holds apart (name, duration, draws) or that
#: say where the file was, not what it holds.
_NOT_CONTENT = ("name", "folder", "duration", "sweep")
#: How many differences a refusal names.
_SHOWN = 3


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

    :meth:`read` checks the file and returns its records (without writing);
    :meth:`open` then makes it ready to append (writes the header of a new
    file, removes a line cut short); :meth:`append` writes one record.
    """

    def __init__(self, path: Path, header: dict):
        self.path = Path(path)
        self.header = header
        self._keep_bytes: int | None = None  # what open() keeps of the file
        self._cut_short = False
        self._end_line = False  # the last record kept lacks its newline
        self._out: IO[str] | None = None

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
        for number, line in enumerate(whole[1:], start=2):
            if line.strip():
                record = _record(line)
                if record is None:
                    raise ScenarioError(
                        f"{self.path}: line {number} is not JSON (the file was "
                        "not written by a sweep alone): give another file"
                    )
                records.append(record)
            self._keep_bytes += len(line) + 1
        if tail.strip():  # the last line has no end: the sweep was killed
            self._cut_short = True
            record = _record(tail)
            if record is not None:  # whole but for its newline: open() ends it
                records.append(record)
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
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if self._keep_bytes is None:  # new (or empty): start it
            self._out = self.path.open("w")
            self._write(self.header)
            return
        with self.path.open("r+b") as existing:
            existing.truncate(self._keep_bytes)
        self._out = self.path.open("a")
        if self._end_line:
            self._out.write("\n")

    def append(self, record: dict) -> None:
        self._write(record)

    def _write(self, data: dict) -> None:
        self._out.write(json.dumps(data) + "\n")
        self._out.flush()

    def close(self) -> None:
        if self._out is not None:
            self._out.close()
            self._out = None
