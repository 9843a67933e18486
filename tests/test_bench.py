"""The benchmark: its command runs and keeps its JSON contract; its baselines work."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys

import numpy as np
import pytest

from blf_drake.bench.suite import (
    ANALYSIS_TARGET,
    BENCH_SCENARIOS,
    CONTRACT,
    INTEGRATORS,
    ONLINE_REGRESSOR_TARGET,
    RATIO_TARGET,
    SWEEP_SPEEDUP_TARGET,
    TARGET_ARMS,
    PythonFloorController,
    check_targets,
    format_report,
    make_drake_idc_loop,
    make_plant_only,
    make_python_floor_loop,
    simulate_once,
    timing_validity,
)
from blf_drake.scenario import load_scenario, prepare

ARMS = ("two_link_direct_drive", "iiwa14", "panda")


@pytest.fixture(scope="module")
def quick_report(tmp_path_factory):
    path = tmp_path_factory.mktemp("bench") / "bench.json"
    completed = subprocess.run(
        [
            sys.executable,
            "-m",
            "blf_drake.bench",
            "--quick",
            "--scaling",
            "--json",
            str(path),
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert completed.returncode == 0, completed.stderr
    return json.loads(path.read_text()), completed.stdout


def test_json_has_every_contract_key(quick_report):
    report, _ = quick_report
    for section, keys in CONTRACT.items():
        assert report[section], section
        for row in report[section]:
            assert set(keys) <= set(row), (section, set(keys) - set(row))
    assert {"n", "p", "controller_eval_us"} <= set(report["scaling"][0])


def test_sweep_scaling_rows_add_up(quick_report):
    """One row per worker count, runs per second = runs / wall time, the
    same records from every worker count (they depend on seed and run only)."""
    report, stdout = quick_report
    rows = report["sweep_scaling"]
    assert [row["workers"] for row in rows] == [1, 2]
    for row in rows:
        assert row["runs"] == 4 and row["simulations"] == 4 and row["failed"] == 0
        assert row["runs_per_second"] == pytest.approx(row["runs"] / row["wall_s"])
        assert row["same_records"] is True
    assert rows[1]["speedup"] == pytest.approx(
        rows[1]["runs_per_second"] / rows[0]["runs_per_second"]
    )
    assert "sweep (python -m blf_drake sweep paper --runs 4" in stdout


def test_every_arm_and_integrator_is_measured(quick_report):
    report, _ = quick_report
    cases = {(row["arm"], row["integrator"]) for row in report["closed_loop"]}
    assert cases == {(arm, name) for arm in ARMS for name in INTEGRATORS}
    assert {row["arm"] for row in report["yd_table"]} == set(ARMS)
    variants = {(row["arm"], row["variant"]) for row in report["regressor"]}
    for arm in ARMS:
        assert {
            (arm, "inverse_dynamics"),
            (arm, "table_lookup"),
            (arm, "online"),
            (arm, "autodiff_base"),
        } <= variants
    assert [row["arm"] for row in report["analysis"]] == list(ARMS)


def test_numbers_are_consistent(quick_report):
    report, stdout = quick_report
    for row in report["closed_loop"]:
        assert row["wall_s_this"] > 0 and row["wall_s_drake_idc"] > 0
        assert row["ratio_to_drake_idc"] == pytest.approx(
            row["wall_s_this"] / row["wall_s_drake_idc"]
        )
        if row["integrator"] == "rk3_error_control_1e-6":
            # Error-controlled steps keep every joint inside its bound (fixed
            # steps need not: DRAKE-NOTES, "Simulating near the barrier").
            assert row["final_error_over_delta"] < 1.0
        else:
            # Fixed steps: the same count for all three, two evaluations each.
            assert row["steps_this"] == row["steps_drake_idc"]
            assert row["derivative_evaluations_this"] == 2 * row["steps_this"]
        assert row["ratio_to_drake_idc"] == pytest.approx(
            row["evaluations_ratio_to_drake_idc"]
            * row["cost_per_evaluation_ratio_to_drake_idc"]
        )
        assert row["ratio_to_python_floor"] == pytest.approx(
            row["wall_s_this"] / row["wall_s_python_floor"]
        )
    for row in report["regressor"]:
        if row["variant"] == "inverse_dynamics":
            assert row["ratio_to_inverse_dynamics"] == 1.0
    for row in report["analysis"]:
        parts = row["wall_s_simulate"] + row["wall_s_lyapunov_batched"]
        assert row["ratio_to_state_only"] == pytest.approx(
            (parts + row["wall_s_report"]) / row["wall_s_state_only"]
        )
        assert row["samples"] == round(row["duration_s"] / 1e-3) + 1
    assert "closed loop" in stdout and "(a)/(b)" in stdout and "(a)/(d)" in stdout


def test_steps_are_compared_with_drake_idc(quick_report):
    report, stdout = quick_report
    for row in report["closed_loop"]:
        for key in ("steps_this", "steps_drake_idc", "steps_plant_only"):
            assert isinstance(row[key], int) and row[key] > 0, key
        ratio = row["steps_ratio_to_drake_idc"]
        assert math.isfinite(ratio) and ratio > 0
        assert ratio == pytest.approx(row["steps_this"] / row["steps_drake_idc"])
    assert "steps a/b" in stdout


def test_validity_follows_the_final_error(quick_report):
    report, _ = quick_report
    for row in report["closed_loop"]:
        ratio = row["final_error_over_delta"]
        assert row["valid"] is (math.isfinite(ratio) and ratio < 1.0)
        assert (row["invalid_reason"] == "") is row["valid"]


def test_targets_cover_each_arm_and_integrator(quick_report):
    report, stdout = quick_report

    def cases(*names):
        return {
            (t["arm"], t["integrator"])
            for t in report["targets"]
            if t["target"] in names
        }

    assert cases("steps_ratio_to_drake_idc", "stable") == {
        (arm, name) for arm in TARGET_ARMS for name in INTEGRATORS
    }
    assert cases("ratio_to_drake_idc") == {
        (arm, name) for arm in ARMS for name in INTEGRATORS
    }
    assert cases("online_regressor") == {(arm, "") for arm in TARGET_ARMS}
    assert cases("analysis_ratio_to_state_only") == {(arm, "") for arm in ARMS}
    limits = {t["target"]: t["limit"] for t in report["targets"]}
    assert limits["ratio_to_drake_idc"] == RATIO_TARGET == 1.5
    assert limits["online_regressor"] == ONLINE_REGRESSOR_TARGET == 10.0
    assert limits["analysis_ratio_to_state_only"] == ANALYSIS_TARGET == 1.25
    assert cases("sweep_speedup") == {("2 workers", "")}
    assert limits["sweep_speedup"] == SWEEP_SPEEDUP_TARGET == 1.7
    assert report["targets"] == check_targets(
        report["closed_loop"],
        report["regressor"],
        report["analysis"],
        report["sweep_scaling"],
    )
    assert "targets" in stdout and "online regressor" in stdout


@pytest.mark.parametrize(
    ("final_error_over_delta", "reason"),
    [
        (0.0, None),
        (0.999, None),
        (1.0, "past the barrier"),
        (4.4, "4.4 ≥ 1"),
        (math.nan, "nan"),
        (math.inf, "inf"),
    ],
)
def test_timing_validity(final_error_over_delta, reason):
    """Inside the barrier: a timing; past it (≥ 1) or not finite: diverged."""
    valid, why = timing_validity(final_error_over_delta)
    if reason is None:
        assert valid is True and why == ""
    else:
        assert valid is False
        assert why.startswith("diverged") and re.search(reason, why)


def test_a_diverged_run_is_reported_as_invalid(quick_report):
    """A synthetic diverged RK2 row: no timing printed, a failed target."""
    report, _ = quick_report
    report = json.loads(json.dumps(report))
    row = next(
        r
        for r in report["closed_loop"]
        if r["arm"] == "iiwa14" and r["integrator"] == "rk2_fixed_1kHz"
    )
    row["final_error_over_delta"] = 4.4
    row["valid"], row["invalid_reason"] = timing_validity(4.4)
    report["targets"] = check_targets(report["closed_loop"])
    text = format_report(report)
    line = next(
        line
        for line in text.splitlines()
        if line.split()[:3] == ["iiwa14", "rk2_fixed_1kHz", "NO"]
    )
    assert "invalid" in line and f"{row['wall_s_this']:.3f}" not in line.split()
    assert "iiwa14, rk2_fixed_1kHz: not a valid timing" in text
    assert "iiwa14, rk2_fixed_1kHz: stable, |e|/Δ end = 4.400 (< 1): NOT reached" in (
        text
    )
    target = next(
        t
        for t in report["targets"]
        if (t["arm"], t["integrator"]) == ("iiwa14", "rk2_fixed_1kHz")
    )
    assert target["reached"] is False


@pytest.mark.parametrize("arm", ARMS)
def test_drake_idc_baseline_tracks_the_desired_trajectory(arm):
    """The exact-model inverse-dynamics loop is wired right: it tracks."""
    prepared = prepare(load_scenario(BENCH_SCENARIOS[arm]))
    diagram, plant = make_drake_idc_loop(
        prepared.scenario.arm_source(), prepared.trajectory
    )
    _, simulator = simulate_once(
        diagram, plant, prepared.q0, prepared.v0, 1.5, INTEGRATORS["rk2_fixed_1kHz"]
    )
    q = plant.GetPositions(plant.GetMyContextFromRoot(simulator.get_context()))
    qd = prepared.trajectory.Eval(1.5)[0]
    # kp = 100, kd = 20 on an exact model: e = e^{-10 t}(1 + 10 t) e(0) with
    # |e(0)| ≤ 0.05, i.e. 5e-6 · e(0) at 1.5 s.
    assert np.max(np.abs(qd - q)) < 1e-5


def test_plant_only_loses_energy_to_damping():
    """Zero torque on the horizontal arm: kinetic energy only decays."""
    diagram, plant = make_plant_only("two_link_direct_drive")
    v0 = np.array([1.0, -0.5])
    context = plant.CreateDefaultContext()
    plant.SetVelocities(context, v0)
    energy0 = plant.CalcKineticEnergy(context)
    _, simulator = simulate_once(
        diagram, plant, np.zeros(2), v0, 0.5, INTEGRATORS["rk3_error_control_1e-6"]
    )
    final = plant.GetMyContextFromRoot(simulator.get_context())
    assert 0.0 < plant.CalcKineticEnergy(final) < energy0


@pytest.mark.parametrize("arm", ["two_link_direct_drive", "iiwa14"])
def test_python_floor_holds_the_initial_pose(arm):
    """τ = G(q0) from rest: the arm stays at q0, an equilibrium."""
    prepared = prepare(load_scenario(BENCH_SCENARIOS[arm]))
    diagram, plant = make_python_floor_loop(
        prepared.scenario.arm_source(), prepared.trajectory, prepared.q0
    )
    zero = np.zeros_like(prepared.v0)
    _, simulator = simulate_once(
        diagram, plant, prepared.q0, zero, 0.5, INTEGRATORS["rk2_fixed_1kHz"]
    )
    q = plant.GetPositions(plant.GetMyContextFromRoot(simulator.get_context()))
    np.testing.assert_allclose(q, prepared.q0, rtol=0, atol=1e-9)
    floor = diagram.GetSubsystemByName("controller")
    assert isinstance(floor, PythonFloorController)
    context = floor.GetMyContextFromRoot(simulator.get_context())
    assert floor.GetOutputPort("generalized_force").Eval(context).shape == zero.shape


def test_an_unwritable_json_path_is_refused_before_measuring(tmp_path):
    done = subprocess.run(
        [sys.executable, "-m", "blf_drake.bench", "--quick", "--json", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 2
    assert f"--json {tmp_path}: is a folder, not a file" in done.stderr
    assert done.stdout == ""  # nothing was measured


def test_a_report_that_cannot_be_written_is_one_line_and_status_3(monkeypatch, capsys):
    """After the benchmark ran, a failed write (a full disk) lost the results
    with a traceback; now the report is printed and the exit status is the
    commands' 3 (written nothing; the write is atomic_files', tested there)."""
    from blf_drake.bench import suite

    monkeypatch.setattr(suite, "run", lambda **kw: {"measured": 1})
    monkeypatch.setattr(suite, "format_report", lambda report: "the report")
    assert suite.main(["--json", "/dev/full"]) == 3
    captured = capsys.readouterr()
    assert captured.out.strip() == "the report"
    assert captured.err.strip() == (
        "python -m blf_drake.bench: error: --json /dev/full: not written (No space "
        "left on device); the report is above"
    )
