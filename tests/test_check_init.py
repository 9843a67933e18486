"""The newcomer's helpers (issue 21, item 8): ``check SCENARIO`` reports
what a scenario passed and what follows from it without simulating, and
``init MODEL_OR_DIRECTIVES --write OUT.yaml`` writes a scenario for a new
arm that ``check`` and ``run`` take as it is."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from blf_drake.cli.main import main
from blf_drake.model.arms import shipped_models
from blf_drake.scenario import (
    find_scenario,
    load_scenario,
    prepare,
    run_design,
    shipped_scenarios,
)

MODELS = Path(__file__).parent / "models"
LIGHT_ARM = MODELS / "light_wrist_arm.urdf"


# ------------------------------------------------------------------ check


@pytest.mark.parametrize("name", shipped_scenarios())
def test_check_reports_every_shipped_scenario(name, capsys):
    assert main(["check", name]) == 0
    captured = capsys.readouterr()
    out = captured.out
    assert f"scenario {name}: arm " in out
    assert "checks passed: " in out
    assert "steps predicted (runge_kutta3, simulator.max_steps = 500000" in out
    prepared = prepare(load_scenario(name))
    for design in prepared.design_names:  # every design has its prediction
        assert re.search(rf"^  (\w+, )*{design}(, \w+)*: at least ", out, re.M)
    for design in ("log", "tan"):  # V(0) and its bound per barrier design
        assert re.search(
            rf"^  {design}: V\(0\) = \S+, certified \|e_i\|/Δ_i <=", out, re.M
        )
    assert "warning" not in out + captured.err


def test_checks_v0_is_the_one_the_run_starts_from(capsys):
    """V(0) printed by check (the designer's formula, nothing simulated)
    against V_initial of a run (the controller's, in the simulation)."""
    assert main(["check", "paper"]) == 0
    out = capsys.readouterr().out
    prepared = prepare(load_scenario("paper"))
    for design in ("log", "tan"):
        printed = float(re.search(rf"^  {design}: V\(0\) = (\S+),", out, re.M)[1])
        result = run_design(prepared, design, 0.01)
        np.testing.assert_allclose(printed, result.V_initial, rtol=1e-4)


def test_check_gives_the_a_priori_bound_with_an_uncertainty_section(tmp_path, capsys):
    path = tmp_path / "set.yaml"
    path.write_text(
        find_scenario("paper").read_text()
        + "uncertainty: {bodies: 0.1, initial_error: 0.5}\n"
    )
    assert main(["check", str(path)]) == 0
    out = capsys.readouterr().out
    assert out.count("a-priori over the uncertainty: set V(0) <= ") == 2


@pytest.mark.parametrize(
    "edit, message",
    [
        (("Delta: [0.1, 0.1]", "Delta: [5.73, 5.73]"), "did you give degrees?"),
        (
            ("duration: 20.0", "duration: 20.0\nsimulator: {max_steps: 1000}"),
            "more than simulator.max_steps = 1000",
        ),
    ],
)
def test_check_refuses_a_bad_scenario_in_one_line(tmp_path, capsys, edit, message):
    path = tmp_path / "bad.yaml"
    path.write_text(find_scenario("paper").read_text().replace(*edit))
    assert main(["check", str(path)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert len(captured.err.strip().splitlines()) == 1
    assert message in captured.err


def test_check_takes_the_runs_duration_and_budget(capsys):
    assert main(["check", "paper", "--duration", "1", "--max-steps", "5000"]) == 0
    captured = capsys.readouterr()
    assert "at least 1,000 steps for 1 s (20.0% of simulator.max_steps = 5000)" in (
        captured.out
    )
    assert "(warning)" in captured.out
    assert main(["check", "paper", "--max-steps", "100"]) == 2


# ------------------------------------------------------------------- init


def init_and_run(model: str, out: Path, capsys) -> str:
    """``init`` writes ``out``; it loads, prepares, checks and runs ok for
    0.5 s. Returns what init printed."""
    assert main(["init", model, "--write", str(out)]) == 0
    printed = capsys.readouterr().out
    assert f"wrote {out}" in printed
    prepared = prepare(load_scenario(str(out)))
    assert set(prepared.design_names) >= {"log", "tan"}
    assert main(["check", str(out)]) == 0
    assert main(["run", str(out), "--duration", "0.5"]) == 0
    return printed


@pytest.mark.slow
@pytest.mark.parametrize("model", shipped_models())
def test_init_on_each_shipped_model_writes_a_scenario_that_runs(
    model, tmp_path, capsys
):
    out = tmp_path / "scenarios" / f"{model}.yaml"
    init_and_run(model, out, capsys)
    text = out.read_text()
    assert text.startswith("# A scenario for arm ")
    s = load_scenario(str(out))
    prepared = prepare(s)
    plant = prepared.plant
    n = plant.num_velocities()
    assert len(s.controller.Delta) == len(s.trajectory.amplitude) == n
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    offset, amplitude = np.array(s.trajectory.offset), np.array(s.trajectory.amplitude)
    assert np.all(offset - amplitude > lower) and np.all(offset + amplitude < upper)


@pytest.mark.slow
def test_init_on_model_directives_with_a_package_map(tmp_path, capsys):
    directives = tmp_path / "my_arm.yaml"
    directives.write_text(
        "directives:\n"
        "- add_model: {name: arm, file: package://my_arm/urdf/three_link.urdf}\n"
        f"package_map: {{my_arm: {MODELS / 'my_arm_package'}}}\n"
    )
    printed = init_and_run(str(directives), tmp_path / "out" / "three.yaml", capsys)
    assert "3 joints" in printed


@pytest.mark.slow
def test_init_says_when_the_arm_it_writes_is_unrunnably_stiff(tmp_path, capsys):
    """design never writes a scenario it predicts to be unrunnable without
    saying so: printed, and at the top of the file; check then refuses it."""
    out = tmp_path / "light.yaml"
    assert main(["init", str(LIGHT_ARM), "--write", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "warning: run refuses the designed scenario as it is: design " in printed
    assert "# WARNING: run refuses this scenario as it is: design " in out.read_text()
    assert main(["check", str(out)]) == 2
    assert "the loop is stiff" in capsys.readouterr().err


def test_init_refuses_bad_input_in_one_line(tmp_path, capsys):
    assert main(["init", "no_such_arm", "--write", str(tmp_path / "a.yaml")]) == 2
    assert "not a shipped model" in capsys.readouterr().err
    directives = tmp_path / "d.yaml"
    directives.write_text("duration: 2.0\n")
    assert main(["init", str(directives), "--write", str(tmp_path / "a.yaml")]) == 2
    assert "names no arm" in capsys.readouterr().err
    # Not onto its own input, nor onto a file of another kind.
    assert main(["init", str(directives), "--write", str(directives)]) == 2
    assert "is the scenario file this command reads" in capsys.readouterr().err
    report = tmp_path / "report.json"
    report.write_text("{}")
    assert main(["init", "iiwa14", "--write", str(report)]) == 2
    assert "is a JSON file, not a YAML scenario" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exit_:
        main(["init", "iiwa14"])
    assert exit_.value.code == 2
