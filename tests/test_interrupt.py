"""Ctrl-C in any command: one line, status 130, and ``run --json`` keeps the
designs already finished, marked partial."""

from __future__ import annotations

import json
import signal
import subprocess
import sys

import pytest

from blf_drake.cli import run_command
from blf_drake.cli.main import main

# Processes, signals or timing: make test-stress runs these beside a CPU hog.
pytestmark = pytest.mark.concurrency


def test_run_keeps_the_finished_designs_when_interrupted(tmp_path, monkeypatch, capsys):
    real = run_command.run_design
    calls = []

    def interrupted_second(prepared, name, *args, **kwargs):
        calls.append(name)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(prepared, name, *args, **kwargs)

    monkeypatch.setattr(run_command, "run_design", interrupted_second)
    out = tmp_path / "r.json"
    status = main(["run", "paper", "--duration", "0.3", "--json", str(out)])
    assert status == 130
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1] == (
        f"python -m blf_drake: interrupted during tan; {out} keeps the 1 designs "
        "finished (log), marked partial"
    )
    data = json.loads(out.read_text())
    assert data["partial"] is True and data["interrupted_during"] == "tan"
    assert list(data["designs"]) == ["log"]


def test_interrupted_before_any_design_leaves_the_old_json(tmp_path, monkeypatch):
    out = tmp_path / "r.json"
    out.write_text('{"scenario": "before"}')

    def interrupt(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(run_command, "run_design", interrupt)
    assert main(["run", "paper", "--json", str(out)]) == 130
    assert out.read_text() == '{"scenario": "before"}'


@pytest.mark.parametrize(
    "argv", [["run", "iiwa14"], ["design", "iiwa14"], ["max-period", "paper"]]
)
def test_ctrl_c_from_the_terminal_is_one_line_and_130(argv):
    """A real SIGINT, once the command has started its work (the first line
    on stdout), lands inside Drake's callbacks or numpy: one line, 130."""
    process = subprocess.Popen(
        [sys.executable, "-u", "-m", "blf_drake", *argv],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    process.stdout.readline()  # started: the scenario is loaded
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=120)
    assert process.returncode == 130, err
    assert err.strip().splitlines()[-1].startswith("python -m blf_drake: interrupted")
    assert "Traceback" not in err


def test_a_reader_that_goes_away_is_status_141_without_a_traceback():
    """`run ... | head -1`: it printed 'error: [Errno 32] Broken pipe' and
    exited 2 (bad input), as if the scenario were wrong."""
    process = subprocess.Popen(
        [sys.executable, "-m", "blf_drake", "run", "paper", "--duration", "2"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    process.stdout.readline()  # the first line, then the pipe is closed
    process.stdout.close()
    with process.stderr:
        err = process.stderr.read()
    assert process.wait(timeout=300) == 141, err
    assert "Errno 32" not in err and "Traceback" not in err
