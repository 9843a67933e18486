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
    """Every output path of the command (:func:`check_output_path`)."""
    check_output_path(args.json, "--json")
    check_output_path(getattr(args, "plots", None), "--plots", folder=True)
    html = getattr(args, "html", None)
    check_output_path(html, "--html")
    if (
        html is not None
        and args.json is not None
        and html.absolute() == args.json.absolute()
    ):
        raise ScenarioError(f"--json and --html both name {html}")
    write = getattr(args, "write", None)
    check_output_path(write, "--write")
    if write is not None and args.json is not None:
        if write.absolute() == args.json.absolute():
            raise ScenarioError(f"--write and --json both name {write}")
    if getattr(args, "html_design", None) and html is None:
        raise ScenarioError("--html-design: give --html too (the file to record to)")
