"""What the sweep tests on processes and clusters share: the small sweep they
run (the paper scenario for 0.4 s, a few seeded runs of two designs), the
pools the command line names, reading a sweep file, and a command started
in a session of its own (as a terminal starts it).
"""

from __future__ import annotations

import json
import subprocess

from blf_drake.scenario import load_scenario
from blf_drake.sweep.monte_carlo import run_sweep

DURATION = 0.4
DESIGNS = ("tan", "const")
RUNS = 3
SEED = 5

#: The command line's pools of two local workers.
POOLS = {
    "process pool": ["--workers", "2"],
    "local cluster": ["--scheduler", "local:2"],
}


def sweep(executor=None, path=None, **options):
    """The small sweep, run from Python."""
    return run_sweep(
        load_scenario("paper"),
        RUNS,
        seed=SEED,
        duration=DURATION,
        designs=DESIGNS,
        executor=executor,
        path=path,
        **options,
    )


def file_records(path):
    """Every record line of a sweep file (each line must be JSON)."""
    lines = path.read_text().splitlines()
    assert "sweep" in json.loads(lines[0])
    return [json.loads(line) for line in lines[1:]]


def start_in_session(command: list[str]) -> subprocess.Popen:
    """``command`` in a session (and process group) of its own, its output
    read as text."""
    return subprocess.Popen(
        command,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
