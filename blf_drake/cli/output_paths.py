"""Output paths checked before anything runs: a path that cannot be written
is refused with one line naming the option and the path."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from blf_drake.scenario import ScenarioError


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
    writable, no two options naming one path, none naming the scenario file
    the command reads (the report would replace it)."""
    outputs = {
        option: getattr(args, name, None)
        for option, name in (
            ("--json", "json"),
            ("--plots", "plots"),
            ("--html", "html"),
            ("--write", "write"),
            ("--log", "log"),
        )
    }
    for option, path in outputs.items():
        check_output_path(path, option, folder=option == "--plots")
    given = [(option, path) for option, path in outputs.items() if path is not None]
    for i, (option, path) in enumerate(given):
        for other, other_path in given[i + 1 :]:
            if path.absolute() == other_path.absolute():
                raise ScenarioError(f"{option} and {other} both name {path}")
    scenario = getattr(args, "scenario", None)
    if scenario is not None and Path(scenario).is_file():
        source = Path(scenario).absolute()
        for option, path in given:
            if path.absolute() == source:
                raise ScenarioError(
                    f"{option} {path}: is the scenario file this command reads "
                    "(writing there would replace it)"
                )
    json_path = outputs["--json"]
    if getattr(args, "command", None) != "sweep" and _is_sweep_file(json_path):
        raise ScenarioError(
            f"--json {json_path}: is a sweep's records file (writing there would "
            "replace its runs)"
        )
    html = outputs["--html"]
    if getattr(args, "html_design", None) and html is None:
        raise ScenarioError("--html-design: give --html too (the file to record to)")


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
