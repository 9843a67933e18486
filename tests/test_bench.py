"""The benchmark: its command runs and keeps its JSON contract; its baselines work."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from blf_drake.bench import (
    CONTRACT,
    INTEGRATORS,
    iiwa14_scenario,
    make_drake_idc_loop,
    make_plant_only,
    simulate_once,
)
from blf_drake.scenario import load_scenario, prepare

ARMS = ("two_link_direct_drive", "iiwa14")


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


def test_every_arm_and_integrator_is_measured(quick_report):
    report, _ = quick_report
    cases = {(row["arm"], row["integrator"]) for row in report["closed_loop"]}
    assert cases == {(arm, name) for arm in ARMS for name in INTEGRATORS}
    assert {row["arm"] for row in report["yd_table"]} == set(ARMS)
    variants = {(row["arm"], row["variant"]) for row in report["regressor"]}
    for arm in ARMS:
        assert {(arm, "inverse_dynamics"), (arm, "table_lookup")} <= variants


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
    for row in report["regressor"]:
        if row["variant"] == "inverse_dynamics":
            assert row["ratio_to_inverse_dynamics"] == 1.0
    assert "closed loop" in stdout and "(a)/(b)" in stdout


@pytest.mark.parametrize("arm", ARMS)
def test_drake_idc_baseline_tracks_the_desired_trajectory(arm):
    """The exact-model inverse-dynamics loop is wired right: it tracks."""
    scenario = iiwa14_scenario() if arm == "iiwa14" else load_scenario("paper")
    prepared = prepare(scenario)
    diagram, plant = make_drake_idc_loop(arm, prepared.trajectory)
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
