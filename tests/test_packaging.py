"""A non-editable install finds its models and shipped scenarios."""

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--quiet",
            "-w",
            str(out),
            str(ROOT),
        ],
        check=True,
        capture_output=True,
        timeout=600,
    )
    (path,) = out.glob("blf_drake-*.whl")
    return path


def test_wheel_holds_models_and_scenarios(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    for member in (
        "blf_drake/models/two_link_direct_drive.urdf",
        "blf_drake/models/iiwa14.urdf",
        "blf_drake/scenarios/paper.yaml",
        "blf_drake/scenarios/iiwa14.yaml",
    ):
        assert member in names
    # Every module of every subpackage (a subpackage left out of
    # pyproject.toml's list would be missing from the wheel).
    source = Path(__file__).parents[1] / "blf_drake"
    modules = {f"blf_drake/{p.relative_to(source)}" for p in source.rglob("*.py")}
    assert "blf_drake/systems/controller.py" in modules
    assert modules - names == set()


def test_installed_package_runs_the_paper_scenario(wheel, tmp_path):
    target = tmp_path / "site"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--no-deps",
            "--quiet",
            "--target",
            str(target),
            str(wheel),
        ],
        check=True,
        capture_output=True,
        timeout=600,
    )
    # Run from an empty folder with the installed copy first on the path, so
    # nothing comes from the source tree.
    env = dict(os.environ, PYTHONPATH=str(target))
    done = subprocess.run(
        [
            sys.executable,
            "-c",
            "import blf_drake, sys; print(blf_drake.__file__);"
            "from blf_drake.cli.main import main; sys.exit(main(['run', 'paper',"
            " '--duration', '0.05']))",
        ],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines()[0].startswith(str(target))
    assert "tan" in done.stdout
