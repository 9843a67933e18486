"""The notebooks: committed without outputs, and run clean with short horizons.

Each notebook runs in a kernel of this interpreter (see
:mod:`blf_drake.outputs.notebook_runner`) in a temporary folder; any error, any
stderr output and any warning in an output fails it, and so does a file it
writes anywhere but its working folder (``make notebooks`` once wrote
``results/notebooks/results/``).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import nbformat
import pytest

from blf_drake.outputs.notebook_runner import (
    DURATION_VARIABLE,
    EXTRA,
    execute_notebook,
    output_problems,
    unclean_cells,
)

NOTEBOOK_DIR = Path(__file__).resolve().parents[1] / "notebooks"
NOTEBOOKS = sorted(NOTEBOOK_DIR.glob("*.ipynb"))
#: Simulated seconds per notebook under test: the 7-dof arm is slow.
DURATIONS = {"03_iiwa14": 0.2}
DEFAULT_DURATION = 0.5
#: Files a notebook writes, in its working folder.
WRITES = {"03_iiwa14": ["iiwa14_tan.html"]}
CELL_TIMEOUT_S = 120


def test_the_notebooks_are_there():
    assert {"01_paper_scenario", "02_gain_designs", "03_iiwa14"} <= {
        path.stem for path in NOTEBOOKS
    }


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda path: path.stem)
def test_notebook_is_committed_without_outputs(path):
    notebook = nbformat.read(path, as_version=4)
    nbformat.validate(notebook)
    assert unclean_cells(notebook) == [], "clear the outputs before committing"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda path: path.stem)
def test_notebook_runs_without_errors_or_warnings(path, tmp_path):
    duration = DURATIONS.get(path.stem, DEFAULT_DURATION)
    notebook = execute_notebook(
        path,
        cwd=tmp_path,
        env={DURATION_VARIABLE: str(duration)},
        timeout=CELL_TIMEOUT_S,
    )
    assert output_problems(notebook) == []
    code = [cell for cell in notebook.cells if cell.cell_type == "code"]
    assert all(cell.execution_count is not None for cell in code)
    figures = [
        output
        for cell in code
        for output in cell.outputs
        if "image/png" in output.get("data", {})
    ]
    assert figures, "no figure was displayed"
    written = sorted(p.name for p in tmp_path.iterdir())
    assert written == sorted(WRITES.get(path.stem, []))
    assert all((tmp_path / name).is_file() for name in written)


def test_kernel_runs_this_interpreter(tmp_path):
    path = tmp_path / "which_python.ipynb"
    nbformat.write(
        nbformat.v4.new_notebook(
            cells=[nbformat.v4.new_code_cell("import sys\nprint(sys.executable)")]
        ),
        path,
    )
    notebook = execute_notebook(path, timeout=60)
    (output,) = notebook.cells[0].outputs
    assert output["text"].strip() == sys.executable


def test_problems_are_found():
    notebook = nbformat.v4.new_notebook(
        cells=[nbformat.v4.new_code_cell("x") for _ in range(3)]
    )
    outputs = nbformat.v4
    notebook.cells[0].outputs = [
        outputs.new_output("error", ename="ValueError", evalue="bad", traceback=[])
    ]
    notebook.cells[1].outputs = [
        outputs.new_output("stream", name="stderr", text="INFO: something\n")
    ]
    notebook.cells[2].outputs = [
        outputs.new_output("stream", name="stdout", text="RuntimeWarning: x\n")
    ]
    notebook.cells[2].execution_count = 3
    assert output_problems(notebook) == [
        "cell 0: ValueError: bad",
        "cell 1: stderr: INFO: something",
        "cell 2: warning: RuntimeWarning: x",
    ]
    assert unclean_cells(notebook) == [0, 1, 2]


def test_the_runner_names_the_extra_it_needs():
    """As from an installed package without Jupyter: one line, status 2."""
    hide = "import sys, runpy; sys.modules['nbformat'] = None; sys.argv = ['x']; "
    run = "runpy.run_module('blf_drake.outputs.notebook_runner', run_name='__main__')"
    done = subprocess.run(
        [sys.executable, "-c", hide + run], capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 2
    (line,) = done.stderr.strip().splitlines()
    assert "nbformat" in line and f"pip install 'blf_drake[{EXTRA}]'" in line
    assert done.stdout == ""


def test_the_runner_writes_the_executed_copy_and_its_time(tmp_path):
    notebook = tmp_path / "tiny.ipynb"
    nbformat.write(
        nbformat.v4.new_notebook(
            cells=[nbformat.v4.new_code_cell("open('made.txt', 'w').write('x')")]
        ),
        notebook,
    )
    out = tmp_path / "out"
    runner = [sys.executable, "-m", "blf_drake.outputs.notebook_runner"]
    done = subprocess.run(
        [*runner, str(notebook), "--output-dir", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert f"wrote {out / 'tiny.ipynb'} (" in done.stdout and " s)" in done.stdout
    assert sorted(p.name for p in out.iterdir()) == ["made.txt", "tiny.ipynb"]


def test_an_executed_copy_that_cannot_be_written_is_one_line_and_status_3(
    tmp_path, monkeypatch, capsys
):
    """It was written in place by nbformat: a failure left a part of it and a
    traceback. Now whole or not at all: the earlier copy stays."""
    from blf_drake.outputs import notebook_runner

    notebook = tmp_path / "tiny.ipynb"
    nbformat.write(nbformat.v4.new_notebook(), notebook)
    out = tmp_path / "out"
    (out / "tiny.ipynb").mkdir(parents=True)  # a folder where the copy goes
    monkeypatch.setattr(
        notebook_runner, "execute_notebook", lambda path, **kw: nbformat.read(path, 4)
    )
    assert notebook_runner.main([str(notebook), "--output-dir", str(out)]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith(f"{notebook_runner.PROG}: error: {out / 'tiny.ipynb'}:")
    assert "not written" in err[-1]
    assert (out / "tiny.ipynb").is_dir()  # left as it was
