"""Outputs that cannot lose data (issue 22, item 5): every file written whole
or not at all (a failed write leaves the destination's bytes as they were,
and no temporary behind), a failed write after the work is exit status 3
and one line naming the option and the path, a sweep file locked while a
sweep writes it (a second sweep refused, naming the holder), and no output
onto the command's input or onto a file of another kind.

A full disk is faked in-process (the writers' ``os`` made to run out of
room after a number of bytes) and, on Linux, is ``/dev/full``. The process
tests are deterministic: the test process holds the lock itself, or waits
for the sweep to name itself in it before killing it."""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from blf_drake import atomic_files
from blf_drake.atomic_files import WriteError, replacing, write_file
from blf_drake.cli.arguments import EXIT_WRITE_FAILED
from blf_drake.cli.main import main
from blf_drake.scenario import find_scenario, load_scenario
from blf_drake.sweep import records as sweep_records
from blf_drake.sweep.monte_carlo import run_sweep
from blf_drake.sweep.records import SweepFile, SweepSettings, sweep_header

# Processes, signals or timing: make test-stress runs these beside a CPU hog.
pytestmark = pytest.mark.concurrency

RUN = ["run", "paper", "--duration", "0.05"]
SWEEP = ["sweep", "paper", "--duration", "0.05", "--designs", "tan"]
FULL = "No space left on device"


class _FullFile:
    """A file whose disk fills up after ``room`` more bytes: a write past it
    writes what fits, then raises ENOSPC, as a real full disk does."""

    def __init__(self, file, disk: _FullDisk):
        self._file, self._disk = file, disk

    def write(self, data) -> int:
        data = bytes(data)
        fits = max(self._disk.room, 0)
        self._disk.room -= len(data)
        if len(data) > fits:
            self._file.write(data[:fits])
            raise OSError(errno.ENOSPC, FULL)
        return self._file.write(data)

    def __getattr__(self, name):
        return getattr(self._file, name)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self._file.close()


class _FullDisk:
    """Stands for ``os`` in a writer's module: its files (``fdopen``) and
    its ``write`` run out of room after ``room`` bytes in all."""

    def __init__(self, room: int):
        self.room = room

    def fdopen(self, fd, mode="r"):
        return _FullFile(os.fdopen(fd, mode), self)

    def write(self, fd, data) -> int:
        fits = max(self.room, 0)
        self.room -= len(data)
        if len(data) > fits:
            os.write(fd, data[:fits])
            raise OSError(errno.ENOSPC, FULL)
        return os.write(fd, data)

    def __getattr__(self, name):
        return getattr(os, name)


def _entries(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def _one_error_line(err: str) -> str:
    """The one line of stderr that is not progress (an indented line)."""
    lines = [x for x in err.splitlines() if not x.startswith("  ")]
    assert len(lines) == 1, err
    assert lines[0].startswith("python -m blf_drake: error: ")
    return lines[0]


# -- the atomic writer ---------------------------------------------------------


def test_a_write_replaces_the_file_whole_and_keeps_its_mode_and_links(tmp_path):
    target = tmp_path / "real" / "out.json"
    write_file(target, "old")
    target.chmod(0o640)
    link = tmp_path / "link.json"
    link.symlink_to(target)
    write_file(link, '{"new": 1}')
    assert link.is_symlink() and target.read_text() == '{"new": 1}'
    assert target.stat().st_mode & 0o777 == 0o640
    assert _entries(target.parent) == ["out.json"]  # no temporary left
    fresh = write_file(tmp_path / "a" / "b" / "new.txt", "é")  # folders made
    assert fresh.read_bytes() == "é".encode()
    umask = os.umask(0)
    os.umask(umask)
    assert fresh.stat().st_mode & 0o777 == 0o666 & ~umask


@pytest.mark.parametrize("room", [0, 10, 1000])
def test_a_full_disk_leaves_the_destination_as_it_was(tmp_path, monkeypatch, room):
    target = tmp_path / "out.npz"
    before = b"the previous run log " * 10
    target.write_bytes(before)
    monkeypatch.setattr(atomic_files, "os", _FullDisk(room))
    with pytest.raises(WriteError) as failed:
        with replacing(target) as stream:
            np.savez(stream, q=np.zeros((500, 2)))
    assert failed.value.errno == errno.ENOSPC
    assert failed.value.filename == str(target)
    assert target.read_bytes() == before
    assert _entries(tmp_path) == ["out.npz"]


def test_an_error_inside_the_block_leaves_the_destination_and_goes_on(tmp_path):
    target = tmp_path / "fig.png"
    target.write_bytes(b"old figure")
    for error in (ValueError("bad figure"), KeyboardInterrupt()):
        with pytest.raises(type(error)):
            with replacing(target) as stream:
                stream.write(b"half a figure")
                raise error
        assert target.read_bytes() == b"old figure"
        assert _entries(tmp_path) == ["fig.png"]


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="no /dev/full here")
def test_a_device_is_written_directly_and_dev_full_fails_cleanly():
    assert write_file("/dev/null", "x" * 10_000) == Path("/dev/null")
    with pytest.raises(WriteError, match=FULL) as failed:
        write_file("/dev/full", "x" * 10_000)
    assert failed.value.filename == "/dev/full"


# -- a failed write after the work: status 3, one line --------------------------


def test_help_documents_the_write_failure_status(capsys):
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    text = capsys.readouterr().out
    assert "  3  an output could not be written" in text


def test_a_full_disk_under_log_is_status_3_and_keeps_every_output(
    tmp_path, monkeypatch, capsys
):
    report, log = tmp_path / "paper.json", tmp_path / "paper.npz"
    report.write_text('{"previous": "report"}')
    log.write_bytes(b"PK\x03\x04 the previous log")
    old_log = log.read_bytes()
    disk = _FullDisk(10**9)
    monkeypatch.setattr(atomic_files, "os", disk)
    real_fdopen = disk.fdopen
    opened = []

    def fdopen(fd, mode="r"):  # the second file written (the log) fills the disk
        opened.append(fd)
        if len(opened) == 2:
            disk.room = 100
        return real_fdopen(fd, mode)

    disk.fdopen = fdopen
    argv = [*RUN, "--json", str(report), "--log", str(log)]
    assert main(argv) == EXIT_WRITE_FAILED == 3
    line = _one_error_line(capsys.readouterr().err)
    assert f"--log {log}: not written ({FULL})" in line
    assert log.read_bytes() == old_log  # the destination as it was
    assert set(json.loads(report.read_text())["designs"]) == {"log", "tan", "const"}
    assert _entries(tmp_path) == ["paper.json", "paper.npz"]


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="no /dev/full here")
def test_json_onto_dev_full_is_status_3_as_a_user_runs_it():
    done = subprocess.run(
        [sys.executable, "-m", "blf_drake", *RUN, "--json", "/dev/full"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 3, done.stderr
    line = _one_error_line(done.stderr)
    assert f"--json /dev/full: not written ({FULL})" in line


def test_a_figure_on_a_full_disk_names_plots_and_the_figure(
    tmp_path, monkeypatch, capsys
):
    folder = tmp_path / "figs"
    monkeypatch.setattr(atomic_files, "os", _FullDisk(1000))
    assert main([*RUN, "--plots", str(folder)]) == 3
    line = _one_error_line(capsys.readouterr().err)
    assert f"--plots {folder}: " in line and ".png: not written" in line
    assert [p for p in folder.iterdir()] == []  # no figure cut short


# -- the sweep's records file -----------------------------------------------------


def _header(duration=0.05):
    return sweep_header(
        load_scenario("paper"), SweepSettings("paper", 0, duration, ("tan",))
    )


def test_a_sweep_on_a_file_another_holds_is_refused_naming_the_holder(
    tmp_path, capsys
):
    path = tmp_path / "runs.jsonl"
    holder = SweepFile(path, _header())
    holder.lock()
    try:
        assert main([*SWEEP, "--runs", "2", "--json", str(path)]) == 2
        line = _one_error_line(capsys.readouterr().err)
        assert f"{path}: another sweep is writing it (pid {os.getpid()} on " in line
        assert not path.exists()  # nothing written, nothing run
    finally:
        holder.close()
    assert not holder.lock_path.exists()
    assert main([*SWEEP, "--runs", "2", "--json", str(path)]) == 0
    assert len(path.read_text().splitlines()) == 3
    assert not holder.lock_path.exists()  # let go at the end


def test_a_second_sweep_process_is_refused_while_the_first_holds_the_file(tmp_path):
    """As two users run it: this process is the first sweep (it holds the
    lock), a real second sweep on the same new file exits 2 naming it."""
    path = tmp_path / "runs.jsonl"
    holder = SweepFile(path, _header())
    holder.lock()
    try:
        done = subprocess.run(
            [sys.executable, "-m", "blf_drake", *SWEEP, "--runs", "2", "--json",
             str(path)],
            capture_output=True, text=True, timeout=300,
        )  # fmt: skip
    finally:
        holder.close()
    assert done.returncode == 2, done.stderr
    line = _one_error_line(done.stderr)
    assert f"pid {os.getpid()} on " in line and "another sweep is writing it" in line
    assert done.stdout == "" and not path.exists()


def test_a_lock_of_a_killed_sweep_is_taken_over_and_its_file_resumes(tmp_path):
    """kill -9 in the middle: the lock goes with the process, the records
    stay valid JSON lines (at most the last cut short), and a resume reads
    them."""
    path = tmp_path / "runs.jsonl"
    sweep = subprocess.Popen(
        [sys.executable, "-m", "blf_drake", *SWEEP, "--runs", "5000", "--json",
         str(path)],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    lock = path.with_name("runs.jsonl.lock")
    try:
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline:
            named = lock.exists() and f'"pid": {sweep.pid}' in lock.read_text()
            if named and path.exists() and len(path.read_bytes().split(b"\n")) > 2:
                break
            assert sweep.poll() is None, "the sweep ended before it was killed"
            time.sleep(0.05)
        else:
            pytest.fail("the sweep did not start writing in 240 s")
    finally:
        sweep.send_signal(signal.SIGKILL)
        sweep.wait(timeout=60)
    taker = SweepFile(path, _header())
    taker.lock()  # the killed sweep's lock is no lock
    records = taker.read()
    taker.close()
    assert records and [r["run"] for r in records] == list(range(len(records)))
    done = subprocess.run(
        [sys.executable, "-m", "blf_drake", *SWEEP, "--runs", "1", "--json",
         str(path)],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    for line in path.read_text().splitlines():
        json.loads(line)


def test_a_full_disk_in_a_sweep_is_status_3_and_the_resume_completes_it(
    tmp_path, monkeypatch, capsys
):
    path = tmp_path / "runs.jsonl"
    assert main([*SWEEP, "--runs", "1", "--json", str(path)]) == 0
    first = path.read_bytes()
    # Room for one more record and half of the next: the next write fails.
    record = len(first.split(b"\n")[1]) + 1
    monkeypatch.setattr(sweep_records, "os", _FullDisk(record + record // 2))
    capsys.readouterr()
    assert main([*SWEEP, "--runs", "4", "--json", str(path)]) == 3
    line = _one_error_line(capsys.readouterr().err)
    assert f"--json {path}: not written ({FULL})" in line
    lines = path.read_bytes().split(b"\n")
    assert path.read_bytes().startswith(first) and len(lines) == 4  # +1, +½
    assert not path.with_name("runs.jsonl.lock").exists()
    monkeypatch.undo()
    assert main([*SWEEP, "--runs", "4", "--json", str(path)]) == 0
    out = capsys.readouterr().out
    kept = [json.loads(x) for x in path.read_text().splitlines()]
    assert [r["run"] for r in kept[1:]] == [0, 1, 2, 3]
    assert "tan     4 " in out


def test_a_run_recorded_twice_counts_once(tmp_path, capsys):
    """The issue's case: two sweeps (before the lock) wrote one file and the
    summary counted 7 runs for --runs 4."""
    path = tmp_path / "runs.jsonl"
    assert main([*SWEEP, "--runs", "2", "--json", str(path)]) == 0
    header, *runs = path.read_text().splitlines()
    path.write_text("\n".join([header, *runs, runs[1], runs[0]]) + "\n")
    capsys.readouterr()
    assert main([*SWEEP, "--runs", "2", "--json", str(path)]) == 0
    assert "tan     2 " in capsys.readouterr().out
    scenario = load_scenario("paper")
    again = run_sweep(scenario, 2, duration=0.05, designs=["tan"], path=path)
    assert [r["run"] for r in again] == [0, 1]


# -- refused before anything runs ----------------------------------------------------


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        ([*RUN, "--json", "{other}"], "--json {other}: is a text file (a scenario?)"),
        ([*RUN, "--json", "{link}"], "is the scenario file this command reads"),
        (["run", "{mine}", "--json", "{link}"], "is the scenario file this"),
        ([*RUN, "--json", "{log}"], "--json {log}: is a zip archive (a run log?)"),
        ([*RUN, "--log", "{report}"], "--log {report}: is a JSON file, not a run log"),
        ([*RUN, "--html", "{other}"], "is a text file (a scenario?), not an HTML"),
        ([*RUN, "--json", "{sweep}"], "is a sweep's records file"),
        ([*RUN, "--json", "{out}", "--plots", "{dots}"], "--json and --plots both"),
        (["design", "paper", "--write", "{report}"], "is a JSON file, not a YAML"),
        (["design", "paper", "--write", "{shipped}"], "is the scenario file this"),
        (["certify", "paper", "--json", "{other}"], "is a text file (a scenario?)"),
        (["max-period", "paper", "--json", "{log}"], "is a zip archive"),
        ([*SWEEP, "--runs", "1", "--json", "{report}"], "not a whole sweep header"),
        ([*SWEEP, "--runs", "1", "--json", "/dev/null"], "is not a regular file"),
    ],
    ids=lambda x: "-".join(x)[:60] if isinstance(x, list) else "",
)
def test_no_output_onto_an_input_or_a_file_of_another_kind(
    tmp_path, capsys, argv, message
):
    mine = tmp_path / "mine.yaml"
    mine.write_text(find_scenario("paper").read_text())
    files = {
        "mine": mine,
        "other": tmp_path / "other.yaml",
        "log": tmp_path / "run.npz",
        "report": tmp_path / "report.json",
        "sweep": tmp_path / "runs.jsonl",
        "link": tmp_path / "link.json",
    }
    files["other"].write_text(mine.read_text())
    np.savez(files["log"], t=np.zeros(3))
    files["report"].write_text('{"scenario": "paper", "designs": {}}')
    files["sweep"].write_text(json.dumps(_header()) + "\n")
    link_to = mine if "{mine}" in argv else find_scenario("paper")
    files["link"].symlink_to(link_to)
    before = {name: path.read_bytes() for name, path in files.items()}
    names = {
        **files,
        "out": tmp_path / "out",
        "dots": tmp_path / "x" / ".." / "out",
        "shipped": find_scenario("paper"),
    }
    argv = [a.format(**names) for a in argv]
    assert main(argv) == 2
    captured = capsys.readouterr()
    line = _one_error_line(captured.err)
    assert message.format(**names) in line
    assert "scenario paper:" not in captured.out  # nothing ran
    assert {name: path.read_bytes() for name, path in files.items()} == before
    assert _entries(tmp_path) == sorted(p.name for p in files.values())
