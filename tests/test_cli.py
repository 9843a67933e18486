"""`python -m blf_drake run`: the JSON contract; bad input is one line, status 2."""

import json
import subprocess
import sys

import pytest

from blf_drake.cli import main
from blf_drake.scenario import find_scenario

# The keys of each design's entry, as the CLI contract lists them.
CONTRACT_KEYS = {
    "max_abs_e_over_delta",
    "violated",
    "first_violation_time",
    "final_abs_e",
    "max_abs_tau",
    "theta_hat_final",
    "V_initial",
    "V_final",
    "max_Vdot",
    "certified_e_bound",
    "gain_condition_holds",
    "steps",
    "wall_time_s",
    "status",
    "message",
}
# Keys added since, a compatible extension of the contract.
ADDED_KEYS = {"rms_e", "peak_tau_over_effort_limit"}
THEOREM_KEYS = {
    "chi_bound_holds",
    "worst_chi_ratio",
    "beta_min",
    "vdot_bound_holds",
    "theorem_conditions_hold",
}


@pytest.fixture(scope="module")
def paper_json(tmp_path_factory):
    path = tmp_path_factory.mktemp("cli") / "out" / "paper.json"
    assert main(["run", "paper", "--duration", "1.5", "--json", str(path)]) == 0
    return json.loads(path.read_text())


def test_json_has_the_contract_keys(paper_json):
    assert paper_json["scenario"] == "paper"
    assert list(paper_json["designs"]) == ["log", "tan", "const"]
    for report in paper_json["designs"].values():
        assert CONTRACT_KEYS <= set(report)
        assert set(report) - CONTRACT_KEYS <= THEOREM_KEYS | ADDED_KEYS


def test_json_values_have_the_contract_types(paper_json):
    for name, r in paper_json["designs"].items():
        for key in ("max_abs_e_over_delta", "final_abs_e", "max_abs_tau"):
            assert len(r[key]) == 2 and all(isinstance(x, float) for x in r[key])
        assert len(r["theta_hat_final"]) == 5
        assert isinstance(r["violated"], bool)
        assert isinstance(r["gain_condition_holds"], bool)
        assert isinstance(r["steps"], int) and r["steps"] >= 1500
        for key in ("V_initial", "V_final", "max_Vdot", "wall_time_s"):
            assert isinstance(r[key], float)
        assert r["status"] in ("ok", "constraint_violated", "barrier_crossed", "failed")
        assert isinstance(r["message"], str)
        if name == "const":
            assert r["certified_e_bound"] is None
            assert r["violated"] and isinstance(r["first_violation_time"], float)
        else:
            assert len(r["certified_e_bound"]) == 2
            assert r["first_violation_time"] is None
        assert r["chi_bound_holds"] and r["vdot_bound_holds"]


def test_table_has_a_row_per_design(capsys):
    assert main(["run", "paper", "--duration", "0.2"]) == 0
    out = capsys.readouterr().out.splitlines()
    rows = [line.split()[0] for line in out if line.split()]
    for name in ("log", "tan", "const"):
        assert name in rows


def bad_scenario(tmp_path, old, new):
    text = find_scenario("paper").read_text()
    assert old in text
    path = tmp_path / "bad.yaml"
    path.write_text(text.replace(old, new))
    return str(path)


@pytest.mark.parametrize(
    "old, new, expected",
    [
        ("Kr: [1.0, 1.0]", "Kr: [1.0, -1.0]", "controller.Kr = [1.0, -1.0]"),
        ("duration: 20.0", "duration: -3.0", "duration = -3.0"),
        ("kn: 0.25", "kn: 0.25\n  typo: 1", "unknown key 'controller.typo'"),
        ("q: [0.05, -0.05]", "q: [0.5, -0.05]", "initial_state.q[0] = 0.5"),
    ],
)
def test_bad_input_is_one_line_and_status_2(tmp_path, capsys, old, new, expected):
    assert main(["run", bad_scenario(tmp_path, old, new)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and expected in lines[0]
    assert "Traceback" not in captured.err


@pytest.mark.parametrize(
    "argv, expected",
    [
        (["run", "no_such_scenario"], "no such file nor shipped scenario"),
        (["run", "paper", "--duration", "-1"], "--duration = -1.0: must be > 0"),
        (["run", "paper", "--bogus"], "unrecognized arguments: --bogus"),
        (["fly"], "invalid choice: 'fly'"),
    ],
)
def test_command_line_errors_as_a_process(argv, expected):
    done = subprocess.run(
        [sys.executable, "-m", "blf_drake", *argv],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and expected in lines[0], done.stderr
    assert done.stdout == ""


def test_html_animation_of_a_run(tmp_path, capsys):
    path = tmp_path / "anim" / "paper.html"
    argv = ["run", "paper", "--duration", "0.2", "--html", str(path)]
    assert main([*argv, "--html-design", "log"]) == 0
    assert f"wrote {path} (log)" in capsys.readouterr().out
    page = path.read_text()
    assert page.lstrip().lower().startswith("<!doctype html") or "<html" in page[:500]
    assert len(page) > 100_000  # meshcat.js and the recording are inlined
    assert main([*argv, "--html-design", "square"]) == 2
    assert "--html-design = 'square'" in capsys.readouterr().err
