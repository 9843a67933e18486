"""The import contracts of pyproject.toml ([tool.importlinter]) hold on the
package, and each one fails on a copy of it that breaks it: a contract that
cannot fail would let the layers rot unseen."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
LINT_IMPORTS = Path(sys.executable).with_name("lint-imports")


def lint_imports(root: Path) -> subprocess.CompletedProcess:
    """``lint-imports`` on the package under ``root`` with ``root``'s config."""
    env = {**os.environ, "PYTHONPATH": str(root), "NO_COLOR": "1"}
    return subprocess.run(
        [str(LINT_IMPORTS), "--no-cache"],
        cwd=root,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )


@pytest.fixture
def package_copy(tmp_path):
    shutil.copytree(
        ROOT / "blf_drake",
        tmp_path / "blf_drake",
        ignore=shutil.ignore_patterns("__pycache__"),
    )
    shutil.copy(ROOT / "pyproject.toml", tmp_path)
    return tmp_path


def test_the_package_keeps_every_contract():
    out = lint_imports(ROOT)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "4 kept, 0 broken" in out.stdout


@pytest.mark.parametrize(
    ("module", "line", "broken"),
    [
        # a lower layer importing a higher one
        ("model/limits.py", "from blf_drake.scenario import prepare", "Layers"),
        # two siblings of one layer that must not know each other
        ("design/load.py", "from blf_drake.sweep import records", "Layers"),
        # a circle inside a subpackage
        ("analysis/premises.py", "from blf_drake.analysis import guarantee", "circle"),
        # Drake in the paper's math
        ("law/barriers.py", "import pydrake.math", "numpy only"),
        # a figure outside outputs
        ("scenario/report.py", "import matplotlib.figure", "Figures only"),
    ],
)
def test_each_contract_fails_on_an_import_that_breaks_it(
    package_copy, module, line, broken
):
    path = package_copy / "blf_drake" / module
    path.write_text(path.read_text() + f"\n{line}  # noqa\n")
    out = lint_imports(package_copy)
    assert out.returncode == 1, out.stdout + out.stderr
    verdicts = [v for v in out.stdout.splitlines() if v.endswith(("KEPT", "BROKEN"))]
    assert len(verdicts) == 4
    (verdict,) = [v for v in verdicts if broken in v]
    assert verdict.endswith("BROKEN"), out.stdout
