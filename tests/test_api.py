"""The top-level API: ``from blf_drake import ...`` gives the library's entry
points, ``import blf_drake`` alone stays cheap, and the package docstring's
way in through your own diagram runs as written (with a shorter run)."""

from __future__ import annotations

import importlib
import subprocess
import sys

import numpy as np
import pytest

import blf_drake


@pytest.mark.parametrize("name", [n for n in blf_drake.__all__ if n != "__version__"])
def test_each_exported_name_is_its_modules_object(name):
    home = importlib.import_module(blf_drake._HOMES[name])
    assert getattr(blf_drake, name) is getattr(home, name)
    assert name in dir(blf_drake)


def test_the_names_the_readme_and_notebooks_use_are_exported():
    used = {
        "ArmSource",
        "ConstantGain",
        "ConstrainedAdaptiveController",
        "ControlGains",
        "DesignConfig",
        "JointTorqueRegressor",
        "LogBarrier",
        "MakeClosedLoop",
        "MakeRegressor",
        "Simulate",
        "SineRamp",
        "TanBarrier",
        "build_loop",
        "format_table",
        "load_scenario",
        "prepare",
        "report_design",
        "run_design",
    }
    assert used <= set(blf_drake.__all__)
    from blf_drake.outputs import animation, plots  # submodules still import as such

    assert callable(plots.plot_tracking_errors) and callable(animation.record_run)


def test_an_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="has no attribute 'no_such_name'"):
        blf_drake.no_such_name  # noqa: B018


def test_import_loads_neither_drake_nor_matplotlib():
    done = subprocess.run(
        [
            sys.executable,
            "-c",
            "import sys, blf_drake; "
            "print(sorted({m.split('.')[0] for m in sys.modules} "
            "& {'pydrake', 'matplotlib', 'numpy'}))",
        ],
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    )
    assert done.stdout.strip() == "[]"


def test_the_docstring_shows_the_three_ways_in():
    doc = blf_drake.__doc__
    for way in ("python -m blf_drake run", "load_scenario(", "MakeClosedLoop("):
        assert way in doc


def test_your_own_diagram_as_the_docstring_builds_it():
    """The docstring's third way, 1 s instead of 20: |e_i| < Δ_i and V̇ < 0."""
    from blf_drake import ControlGains, MakeClosedLoop, Simulate, SineRamp, TanBarrier

    gains = ControlGains(
        alpha=[2, 2],
        Kr=[1, 1],
        Gamma=[5, 1, 1, 5, 1],
        kn=0.25,
        rho1=(6, 0),
        rho2=(6, 0),
    )
    loop = MakeClosedLoop(
        "two_link_direct_drive",
        SineRamp([0.7, 1.2], 1.0, 0.3),
        TanBarrier(k=[1, 1], Delta=[0.1, 0.1]),
        gains,
        regressor="paper",
    )
    result = Simulate(loop, 1.0, q0=[0.05, -0.05], v0=[0, 0])
    assert result.status == "ok"
    assert np.all(np.abs(result.qd - result.q) < 0.1)
    assert result.Vdot.max() < 0
    assert loop.controller.GetInputPort("estimated_state").size() == 4
