"""Executes the project's notebooks: ``python -m blf_drake.outputs.notebook_runner``.

    python -m blf_drake.outputs.notebook_runner [NOTEBOOK ...] [--output-dir DIR]
                                        [--duration SECONDS]

Each notebook (default: ``notebooks/*.ipynb``) runs top to bottom with
nbclient in a kernel of this very interpreter, and its executed copy is
written to DIR (default ``results/notebooks``), which is also the kernel's
working folder, so files a notebook writes land there too. ``--duration``
sets ``BLF_NOTEBOOK_DURATION``, which the notebooks read to shorten their
runs. The run fails (exit 1) on an error, or on any output that went to
stderr or mentions a warning; each notebook's wall time is printed.

It needs Jupyter's nbclient, nbformat and ipykernel, which the ``notebooks``
extra installs (``pip install 'blf_drake[notebooks]'``, with JupyterLab to
open the notebooks; the ``test`` extra has them too). Without them the
command says so in one line and exits with status 2; this module imports
them only when it runs a notebook.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import tempfile
import time
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

from blf_drake.atomic_files import WriteError, write_file

if TYPE_CHECKING:
    import nbformat

PROG = "python -m blf_drake.outputs.notebook_runner"
#: The environment variable the notebooks read to shorten their runs.
DURATION_VARIABLE = "BLF_NOTEBOOK_DURATION"
KERNEL_NAME = "python3"
#: What running a notebook imports, and the extra that installs it.
REQUIRED_MODULES = ("nbformat", "nbclient", "ipykernel", "jupyter_client", "zmq")
EXTRA = "notebooks"


def missing_modules() -> list[str]:
    """The modules of :data:`REQUIRED_MODULES` that cannot be imported."""
    missing = []
    for name in REQUIRED_MODULES:
        try:
            importlib.import_module(name)
        except ImportError:
            missing.append(name)
    return missing


def execute_notebook(
    path: Path | str,
    *,
    cwd: Path | str | None = None,
    env: Mapping[str, str] | None = None,
    timeout: float | None = None,
) -> nbformat.NotebookNode:
    """Runs the notebook at ``path`` and returns it executed.

    The kernel runs ``sys.executable`` in ``cwd`` (default: the notebook's
    folder) with ``env`` added to this process's environment. Execution
    stops at the first cell that raises, whose error is then its last
    output; ``timeout`` is per cell in seconds (None: no limit).
    """
    import nbformat
    import zmq
    from ipykernel.kernelspec import write_kernel_spec
    from jupyter_client.kernelspec import KernelSpecManager
    from jupyter_client.manager import AsyncKernelManager
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError

    path = Path(path)
    notebook = nbformat.read(path, as_version=4)
    with tempfile.TemporaryDirectory(prefix="blf_kernels_") as kernels:
        # A kernel spec of our own, so that no 'python3' spec installed for
        # the user or the system picks another interpreter.
        write_kernel_spec(Path(kernels) / KERNEL_NAME)
        manager = AsyncKernelManager(
            kernel_name=KERNEL_NAME,
            kernel_spec_manager=KernelSpecManager(kernel_dirs=[kernels]),
            # Encrypted sockets where pyzmq can (the kernel warns without).
            transport_encryption="auto" if zmq.has("curve") else "disabled",
        )
        client = NotebookClient(notebook, km=manager, timeout=timeout)
        try:
            client.execute(
                cleanup_kc=True,  # shut the kernel down: it is ours, not the client's
                cwd=str(cwd if cwd is not None else path.parent),
                env={**os.environ, **(env or {})},
            )
        except CellExecutionError:
            pass  # the error is in the cell's outputs: see output_problems
    return notebook


def output_problems(notebook: nbformat.NotebookNode) -> list[str]:
    """Errors, stderr output and warnings in the outputs of an executed notebook.

    HTML outputs are not searched for warnings (an embedded page holds its
    own javascript, warnings included).
    """
    problems = []
    for index, cell in enumerate(notebook.cells):
        for output in cell.get("outputs", []):
            kind = output.get("output_type")
            where = f"cell {index}"
            if kind == "error":
                problems.append(f"{where}: {output['ename']}: {output['evalue']}")
            elif kind == "stream" and output.get("name") == "stderr":
                problems.append(f"{where}: stderr: {output['text'].strip()[:300]}")
            else:
                text = output.get("text", "") + output.get("data", {}).get(
                    "text/plain", ""
                )
                if "Warning" in text:
                    problems.append(f"{where}: warning: {text.strip()[:300]}")
    return problems


def unclean_cells(notebook: nbformat.NotebookNode) -> list[int]:
    """Indices of the code cells that hold outputs or an execution count."""
    return [
        index
        for index, cell in enumerate(notebook.cells)
        if cell.cell_type == "code"
        and (cell.get("outputs") or cell.get("execution_count") is not None)
    ]


def _arguments(argv) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("notebooks", nargs="*", type=Path)
    parser.add_argument("--output-dir", type=Path, default=Path("results/notebooks"))
    parser.add_argument("--duration", type=float, help=f"sets {DURATION_VARIABLE}")
    return parser.parse_args(argv)


def main(argv=None) -> int:
    args = _arguments(argv)
    missing = missing_modules()
    if missing:
        print(
            f"{PROG}: error: {', '.join(missing)} not installed: "
            f"pip install 'blf_drake[{EXTRA}]'",
            file=sys.stderr,
        )
        return 2
    import nbformat

    notebooks = args.notebooks or sorted(Path("notebooks").glob("*.ipynb"))
    if not notebooks:
        print(f"{PROG}: error: no notebooks to run", file=sys.stderr)
        return 2
    env = {} if args.duration is None else {DURATION_VARIABLE: str(args.duration)}
    args.output_dir.mkdir(parents=True, exist_ok=True)
    failed = False
    for path in notebooks:
        print(f"running {path}", file=sys.stderr)
        start = time.perf_counter()
        notebook = execute_notebook(path, cwd=args.output_dir, env=env)
        wall = time.perf_counter() - start
        out = args.output_dir / path.name
        try:
            write_file(out, nbformat.writes(notebook))
        except WriteError as error:
            print(
                f"{PROG}: error: {out}: not written ({error.strerror})", file=sys.stderr
            )
            return 3
        problems = output_problems(notebook)
        for problem in problems:
            print(f"{path}: {problem}", file=sys.stderr)
        failed |= bool(problems)
        print(f"wrote {out} ({wall:.0f} s)")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
