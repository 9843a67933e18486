"""Output paths checked before anything runs: a path that cannot be written
is refused with one line naming the option and the path, and so is one
whose file would be lost: the command's own input, another output of the
same command, or an existing file of another kind than the option writes
(a scenario under ``--json``, a sweep's records under ``run --json``).

Files are then written whole or not at all (:mod:`blf_drake.atomic_files`):
through a temporary file in the destination's folder, which must be
writable for that. A destination that is no regular file (``/dev/null``,
``/dev/stdout``) is written directly; a failure there, as any failed write,
is exit status 3 (:func:`output_option` names the option) with the outputs
written before it kept. A sweep's ``--json`` must be a regular file (it is
read back to resume).
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from blf_drake.scenario import ScenarioError, find_scenario

#: Each output option and its attribute in the parsed arguments.
OUTPUT_OPTIONS = (
    ("--json", "json"),
    ("--plots", "plots"),
    ("--html", "html"),
    ("--write", "write"),
    ("--log", "log"),
)
#: How many bytes of an existing file tell its kind (:func:`_kind`).
_SNIFFED = 512
#: Each kind of file :func:`_kind` tells, as a refusal names it.
_KINDS = {
    "sweep": "a sweep's records file",
    "json": "a JSON file",
    "npz": "a zip archive (a run log?)",
    "png": "a PNG image",
    "html": "an HTML page",
    "xml": "an XML file (an arm model?)",
    "text": "a text file (a scenario?)",
    "binary": "a binary file",
}
#: What an option writes, by the kind of file it may replace.
_WRITES = {
    "json": "a JSON report",
    "npz": "a run log (.npz)",
    "html": "an HTML page",
    "text": "a YAML scenario",
}


def check_output_path(path: Path | None, option: str, folder: bool = False) -> None:
    """Refuses, before anything runs, an output path that cannot be written.

    ``folder``: the path is a folder to write files in (else a file). It must
    not be an existing entry of the other kind, nor lie under a file, and
    the folder it is (or the nearest existing one above it) must be
    writable. Raises ScenarioError naming the option and the path.
    """
    if path is None:
        return
    where = f"{option} {path}"
    if path.exists():
        if folder and not path.is_dir():
            raise ScenarioError(f"{where}: is a file, not a folder")
        if not folder and path.is_dir():
            raise ScenarioError(f"{where}: is a folder, not a file")
        if not os.access(path, os.W_OK | (os.X_OK if folder else 0)):
            raise ScenarioError(f"{where}: not writable")
        above = path.resolve().parent
        if path.is_file() and not os.access(above, os.W_OK | os.X_OK):
            raise ScenarioError(
                f"{where}: cannot replace it, {above} is not writable (the new "
                "file is written beside it, then renamed onto it)"
            )
        return
    for above in path.parents:
        if not above.exists():
            continue
        if not above.is_dir():
            raise ScenarioError(f"{where}: {above} is a file, not a folder")
        if not os.access(above, os.W_OK | os.X_OK):
            raise ScenarioError(f"{where}: cannot create it in {above} (not writable)")
        return


def check_outputs(args: argparse.Namespace) -> None:
    """Every output path of the command (:func:`check_output_path`): each
    writable, no two options naming one path (links and ``..`` resolved),
    none naming a file the command reads (its scenario file, a shipped
    one's too; identify's logs), none an existing file of another kind than
    the option writes (:func:`_kind`), a sweep's ``--json`` a regular file."""
    outputs = {option: getattr(args, name, None) for option, name in OUTPUT_OPTIONS}
    for option, path in outputs.items():
        check_output_path(path, option, folder=option == "--plots")
    given = [(option, path) for option, path in outputs.items() if path is not None]
    for i, (option, path) in enumerate(given):
        for other, other_path in given[i + 1 :]:
            if _same_path(path, other_path):
                raise ScenarioError(f"{option} and {other} both name {path}")
    scenario = _scenario_file(getattr(args, "scenario", None))
    for option, path in given:
        if scenario is not None and _same_path(path, scenario):
            raise ScenarioError(
                f"{option} {path}: is the scenario file this command reads "
                "(writing there would replace it)"
            )
        for log in getattr(args, "logs", None) or ():
            if _same_path(path, log):
                raise ScenarioError(f"{option} {path}: is a log this command reads")
    command = getattr(args, "command", None)
    json_path = outputs["--json"]
    if command != "sweep" and _is_sweep_file(json_path):
        raise ScenarioError(
            f"--json {json_path}: is a sweep's records file (writing there would "
            "replace its runs)"
        )
    if command == "sweep" and json_path is not None and json_path.exists():
        if not json_path.is_file():
            raise ScenarioError(
                f"--json {json_path}: is not a regular file (a sweep's records "
                "are read back to resume)"
            )
    for option, path in given:
        expected = _expected_kind(command, option)
        kind = _kind(path) if expected is not None else None
        if kind is not None and kind not in expected:
            raise ScenarioError(
                f"{option} {path}: is {_KINDS[kind]}, not {_WRITES[expected[0]]}: "
                "writing there would replace it; delete it or give another path"
            )
    html = outputs["--html"]
    if getattr(args, "html_design", None) and html is None:
        raise ScenarioError("--html-design: give --html too (the file to record to)")


def output_option(args: argparse.Namespace, filename: str | Path) -> str:
    """The option whose output ``filename`` is, with its path (``--json
    out.json``; ``--plots figs: torques.png`` for a figure in its folder);
    ``filename`` alone if no option names it. For the line of a failed write."""
    written = Path(filename)
    for option, name in OUTPUT_OPTIONS:
        path = getattr(args, name, None)
        if path is None:
            continue
        if _same_path(path, written):
            return f"{option} {path}"
        if option == "--plots" and _same_path(path, written.parent):
            return f"{option} {path}: {written.name}"
    return str(filename)


def _same_path(a: Path, b: Path) -> bool:
    """Whether ``a`` and ``b`` name one file: the same path once links and
    ``..`` are resolved, or two links (hard or symbolic) to one file."""
    a, b = Path(a), Path(b)
    if a.resolve() == b.resolve():
        return True
    try:
        return os.path.samefile(a, b)
    except OSError:  # one of them does not exist (yet)
        return False


def _scenario_file(scenario: str | None) -> Path | None:
    """The file the command's scenario is read from (a shipped name's too);
    None if there is none (loading the scenario then says so)."""
    if scenario is None:
        return None
    try:
        return find_scenario(scenario)
    except ScenarioError:
        return None


def _expected_kind(command: str | None, option: str) -> tuple[str, ...] | None:
    """The kinds (:func:`_kind`) of existing file ``option`` may replace;
    None: not checked here (a folder; a sweep's file, which
    :class:`blf_drake.sweep.records.SweepFile` checks itself)."""
    if option == "--json":
        return None if command == "sweep" else ("json",)
    if option == "--write":  # design, init: a scenario; identify: its JSON result
        return ("text",) if command in ("design", "init") else ("json",)
    return {"--log": ("npz",), "--html": ("html",)}.get(option)


def _kind(path: Path) -> str | None:
    """What an existing regular file holds, told by its first bytes (keys of
    :data:`_KINDS`); None if it is empty, not there or no regular file
    (nothing of it to lose, or nothing to tell)."""
    if not path.is_file():
        return None
    try:
        with path.open("rb") as file:
            head = file.read(_SNIFFED)
    except OSError:
        return None
    text = head.lstrip()
    if not text:
        return None
    if text.startswith(b'{"sweep"'):
        return "sweep"
    if head.startswith(b"\x89PNG"):
        return "png"
    if head.startswith((b"PK\x03\x04", b"PK\x05\x06")):
        return "npz"
    if text[:1] in (b"{", b"["):
        return "json"
    if text[:14].lower() == b"<!doctype html" or text[:5].lower() == b"<html":
        return "html"
    if text[:1] == b"<":
        return "xml"
    try:  # (a character cut by the 512 bytes is no binary file)
        head[: len(head) - 3 if len(head) == _SNIFFED else None].decode("utf-8")
    except UnicodeDecodeError:
        return "binary"
    return "binary" if b"\0" in head else "text"


def _is_sweep_file(path: Path | None) -> bool:
    """Whether ``path`` is a sweep's JSON lines file (its first line the
    header ``{"sweep": ...}``, :mod:`blf_drake.sweep.records`)."""
    if path is None or not path.is_file():
        return False
    try:
        with path.open("rb") as file:
            head = file.read(64).lstrip()
    except OSError:
        return False
    return head.startswith(b'{"sweep"')
