"""`python -m blf_drake`: the JSON contract, the exit status (0, 1, 2), bad
input and output paths refused in one line before anything runs, the table."""

import json
import os
import subprocess
import sys
from types import SimpleNamespace

import pytest

from blf_drake.analysis.metrics import joints_at_cap
from blf_drake.cli.main import exit_status, main, record_status
from blf_drake.outputs.tables import (
    certificate_notes,
    display_width,
    format_table,
    theorem_cell,
)
from blf_drake.scenario import (
    find_scenario,
    load_scenario,
    prepare,
    report_design,
    run_design,
    shipped_scenarios,
)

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
ADDED_KEYS = {
    "rms_e",
    "peak_tau_over_effort_limit",
    "a_priori_e_bound",
    "V0_parameter_term",
}
THEOREM_KEYS = {
    "chi_bound_holds",
    "worst_chi_ratio",
    "beta_min",
    "vdot_bound_holds",
    "theorem_conditions_hold",
    "premises",
    "guarantee_observed",
    "guarantee_detail",
    "barrier_domain_samples",
    "barrier_domain_first_time",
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


def test_a_certified_bound_at_the_gains_cap_is_said_under_the_table(capsys):
    """The paper scenario's log (k = 0.01): V(0) ≈ 6 makes its certified
    bound Δ_i √(1 − e^(−2 V(0)/k)), Δ_i to double precision on both joints;
    tan's (k = 1) is short of the cap."""
    assert main(["run", "paper", "--duration", "0.2"]) == 0
    out = capsys.readouterr().out.splitlines()
    (line,) = [x for x in out if "certified no bound" in x]
    assert line == (
        "log: V(0) certified no bound short of the gain's cap, (1 − 1e-6) Δ_i "
        "(joints 1, 2):"
    )
    assert out[out.index(line) + 1].startswith("  the certificate leaves no margin")


def test_joints_at_cap_against_hand_set_bounds():
    Delta = [0.1, 0.2, 0.4]
    cap = [(1 - 1e-6) * d for d in Delta]
    report = {"certified_e_bound": [0.1, 0.999 * 0.2, cap[2]]}
    assert joints_at_cap(report, Delta) == [0, 2]
    assert joints_at_cap({"certified_e_bound": [0.05, 0.1, 0.2]}, Delta) == []
    assert joints_at_cap({"certified_e_bound": None}, Delta) is None
    notes = certificate_notes({"tan": report}, SimpleNamespace(Delta=Delta))
    assert notes[0].endswith("(joints 1, 3):")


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


def _blf(*argv, timeout=300):
    """``python -m blf_drake ARGV`` as a user runs it."""
    return subprocess.run(
        [sys.executable, "-m", "blf_drake", *argv],
        capture_output=True,
        text=True,
        timeout=timeout,
    )


@pytest.mark.parametrize(
    "argv, expected",
    [
        (
            ["run", "paper", "--plots", "{file}"],
            "--plots {file}: is a file, not a folder",
        ),
        (["run", "paper", "--plots", "{file}/figs"], "{file} is a file, not a folder"),
        (
            ["run", "paper", "--json", "{folder}"],
            "--json {folder}: is a folder, not a file",
        ),
        (
            ["run", "paper", "--json", "{file}/a/b.json"],
            "{file} is a file, not a folder",
        ),
        (["run", "paper", "--html", "{file}/a.html"], "{file} is a file, not a folder"),
        (["run", "paper", "--html-design", "log"], "--html-design: give --html too"),
        (["max-period", "paper", "--json", "{folder}"], "is a folder, not a file"),
        (
            ["sweep", "paper", "--runs", "1", "--json", "{file}/runs.jsonl"],
            "{file} is a file, not a folder",
        ),
    ],
    ids=lambda x: "-".join(x) if isinstance(x, list) else "",
)
def test_output_paths_are_checked_before_anything_runs(tmp_path, argv, expected):
    """One line, status 2, and nothing simulated (no 'scenario ...' line)."""
    names = {"file": str(tmp_path / "afile"), "folder": str(tmp_path)}
    (tmp_path / "afile").write_text("not a folder")
    done = _blf(*(arg.format(**names) for arg in argv))
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("python -m blf_drake: error: ")
    assert expected.format(**names) in lines[0]
    assert done.stdout == ""


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write in any folder")
def test_an_unwritable_output_folder_is_refused(tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o500)
    done = _blf("run", "paper", "--json", str(locked / "out" / "paper.json"))
    assert done.returncode == 2
    assert f"cannot create it in {locked} (not writable)" in done.stderr


def test_exit_status_0_when_only_const_leaves_its_bound(paper_json):
    """The fixture's run returned 0 while const left its bound: a result."""
    statuses = {name: r["status"] for name, r in paper_json["designs"].items()}
    assert statuses == {"log": "ok", "tan": "ok", "const": "constraint_violated"}


def test_exit_status_1_when_a_barrier_design_crosses(tmp_path):
    """At 5 N·m joint 1 cannot follow: the barrier designs are stopped at Δ."""
    path = tmp_path / "weak.yaml"
    path.write_text(
        find_scenario("paper").read_text() + "faults: {torque_limit: [5.0, 1.5]}\n"
    )
    report = tmp_path / "weak.json"
    done = _blf("run", str(path), "--duration", "2", "--json", str(report))
    assert done.returncode == 1, done.stderr
    statuses = {
        k: r["status"] for k, r in json.loads(report.read_text())["designs"].items()
    }
    assert "barrier_crossed" in (statuses["log"], statuses["tan"])
    period = _blf("max-period", str(path), "--designs", "tan", "--duration", "2")
    assert period.returncode == 1, period.stderr
    assert "tan: T = 0 (continuous time, no sampling) -> barrier_crossed" in (
        period.stderr
    )


def test_max_period_speaks_the_vocabulary_of_run():
    """const leaving its bound is 'constraint_violated' there too, and T = 0
    says what it is; a const failure is a result (status 0)."""
    done = _blf("max-period", "paper", "--designs", "const", "--duration", "1.5")
    assert done.returncode == 0, done.stderr
    assert "const: T = 0 (continuous time, no sampling) -> constraint_violated" in (
        done.stderr
    )
    assert "T = 0 is the continuous-time law (no sampling)" in done.stdout
    (row,) = [line for line in done.stdout.splitlines() if line.startswith("const")]
    assert row.split()[:2] == ["const", "constraint_violated"]
    assert "barrier_crossed" not in done.stdout + done.stderr


def test_a_sweep_reports_in_the_same_vocabulary(tmp_path, capsys):
    path = tmp_path / "runs.jsonl"
    argv = ["sweep", "paper", "--runs", "1", "--duration", "0.2", "--designs", "tan"]
    assert main([*argv, "--json", str(path)]) == 0
    assert "run 0 tan: ok" in capsys.readouterr().err
    prepared = prepare(load_scenario("paper"))
    unset = {"run": 0, "design": "tan", "error": "ValueError: x"}
    assert record_status(unset) == "failed"
    assert exit_status(prepared, [("tan", record_status(unset))]) == 1
    assert exit_status(prepared, [("const", "constraint_violated")]) == 0
    assert exit_status(prepared, [("const", "failed")]) == 1


@pytest.mark.parametrize("command", ["", "run", "max-period", "sweep"])
def test_help_lists_scenarios_defaults_and_the_exit_status(command):
    done = _blf(*command.split(), "--help", timeout=120)
    assert done.returncode == 0
    for name in shipped_scenarios():
        assert name in done.stdout
    assert "exit status:" in done.stdout
    for status in ("constraint_violated", "barrier_crossed", "failed"):
        assert status in done.stdout
    expected = {
        "max-period": ["(default: 0.001)", "(default: 0.256)", "(default: bound)"],
        "sweep": ["(default: 1)", "(default: 0)"],
        "run": ["(default: the scenario's", "(default: tan if"],
    }
    for text in expected.get(command, []):
        assert text in " ".join(done.stdout.split()), text


def test_html_records_the_run_the_table_reports(tmp_path, capsys, monkeypatch):
    """Each design is simulated once; the recorded one with Meshcat attached."""
    import blf_drake.scenario.run as run_module

    simulated = []
    simulate = run_module.simulate_design

    def counting(prepared, design, *args, **kwargs):
        simulated.append((design, kwargs.get("meshcat") is not None))
        return simulate(prepared, design, *args, **kwargs)

    monkeypatch.setattr(run_module, "simulate_design", counting)
    page, report = tmp_path / "paper.html", tmp_path / "paper.json"
    argv = ["run", "paper", "--duration", "0.2", "--html", str(page)]
    assert main([*argv, "--json", str(report)]) == 0
    assert sorted(simulated) == [("const", False), ("log", False), ("tan", True)]
    captured = capsys.readouterr()
    assert f"wrote {page} (tan)" in captured.out
    assert "tan: ok in" in captured.err and "(recorded)" in captured.err
    assert json.loads(report.read_text())["designs"]["tan"]["status"] == "ok"


def _table_lines(text: str, designs) -> list[str]:
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("design"))
    return lines[start : start + 3 + len(designs)]


def test_table_gives_the_worst_joint_of_each_metric(paper_json):
    reports = paper_json["designs"]
    table = _table_lines(format_table(reports), reports)
    assert table[0].split()[:2] == ["design", "max"]
    rows = {line.split()[0]: line for line in table[3:]}
    for name, r in reports.items():
        for key, digits in (("max_abs_e_over_delta", ".3f"), ("max_abs_tau", ".2f")):
            j = max(range(len(r[key])), key=r[key].__getitem__)
            assert f"{r[key][j]:{digits}} j{j + 1}" in rows[name]
        assert rows[name].split()[-1] == r["status"]
    assert "none" in rows["const"]  # no certified bound without a barrier


def test_theorem_column_names_the_failed_premises(paper_json):
    report = dict(paper_json["designs"]["tan"])
    assert theorem_cell(report) == "holds"  # from chi_bound_holds and beta_min
    report["premises"] = {
        "chi_bound": {"holds": True, "detail": "worst ratio 0.59"},
        "unsaturated_torque": {"holds": False, "detail": "clipped at 5 N·m"},
        "exact_measurement": {"holds": False, "detail": "noise"},
        "accurate_solution": {"holds": None, "detail": "not decided under noise"},
    }
    report["guarantee_observed"] = False
    assert theorem_cell(report) == "no: τ limit, noise"  # undecided: not a failure
    for premise in report["premises"].values():
        premise["holds"] = True
    assert theorem_cell(report) == "holds; not kept"  # a contradiction, flagged
    baseline = {
        k: v
        for k, v in report.items()
        if k not in THEOREM_KEYS | {"premises", "guarantee_observed"}
    }
    assert theorem_cell(baseline) == "-"


def test_a_seven_joint_table_fits_100_columns(capsys):
    scenario = load_scenario("iiwa14")
    scenario.duration = 0.2
    prepared = prepare(scenario)
    reports = {
        name: report_design(prepared, run_design(prepared, name))
        for name in prepared.design_names
    }
    # The widest cells a run can have: the bound left, an effort limit
    # exceeded, a premise failed.
    reports["const"].update(
        status="constraint_violated", peak_tau_over_effort_limit=[1.25] * 7
    )
    reports["tan"]["premises"]["continuous_time_control"]["holds"] = False
    table = format_table(reports, prepared)
    assert "1.25! j1" in table and "no: sampled" in table
    for line in table.splitlines():
        assert display_width(line) <= 100, line
