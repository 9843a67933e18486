"""The benchmark: its command runs and keeps its JSON contract; its baselines work."""

from __future__ import annotations

import gc
import itertools
import json
import math
import re
import statistics
import subprocess
import sys

import numpy as np
import pytest

from blf_drake.bench.rounds import interleave, quiet_gc, rounds_for, summarize
from blf_drake.bench.suite import (
    ANALYSIS_TARGET,
    BENCH_SCENARIOS,
    CONTRACT,
    INTEGRATORS,
    ONLINE_REGRESSOR_TARGET,
    OVERHEAD_TARGET,
    QUICK_ROUNDS,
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
from blf_drake.bench.sweep_overhead import PARTS, SectionClock, timed_sections
from blf_drake.scenario import load_scenario, prepare
from blf_drake.sweep import monte_carlo

ARMS = ("two_link_direct_drive", "iiwa14", "panda")
#: The closed-loop cases in the order a round runs them forward.
LOOP_CASES = ["this", "drake_idc", "python_floor", "plant_only"]
#: Closed-loop ratios: (row key, its stem, numerator, denominator, clock).
LOOP_RATIOS = [
    ("ratio_to_drake_idc", "ratio", "this", "drake_idc", "wall_s"),
    ("cpu_ratio_to_drake_idc", "cpu_ratio", "this", "drake_idc", "cpu_s"),
    ("ratio_to_plant_only", None, "this", "plant_only", "wall_s"),
    ("ratio_to_python_floor", None, "this", "python_floor", "wall_s"),
    ("python_floor_ratio_to_drake_idc", None, "python_floor", "drake_idc", "wall_s"),
]
#: How far a sweep run's parts may fall short of its wall time: what
#: run_one does outside the functions it calls (its record, its deadline).
UNACCOUNTED_TOLERANCE = (0.01, 2e-3)  # 1 % of the run, plus 2 ms


def assert_brackets(median, spread, iqr=None):
    """[min, max] (and the quartiles within it) around the median."""
    assert spread[0] <= median <= spread[1]
    if iqr is not None:
        assert spread[0] <= iqr[0] <= median <= iqr[1] <= spread[1]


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
    """One row per worker count, runs per second = runs / the median wall
    time, the speedup the median of the rounds' (W = 1's wall time over
    W's in the same round), the same records from every worker count and
    round (they depend on seed and run only)."""
    report, stdout = quick_report
    rows = report["sweep_scaling"]
    assert [row["workers"] for row in rows] == [1, 2]
    for row in rows:
        assert row["runs"] == 4 and row["simulations"] == 4 and row["failed"] == 0
        assert row["repetitions"] == len(row["wall_s_rounds"]) == QUICK_ROUNDS
        assert row["wall_s"] == statistics.median(row["wall_s_rounds"])
        assert row["runs_per_second"] == pytest.approx(row["runs"] / row["wall_s"])
        assert row["same_records"] is True
        speedups = [
            r["wall_s"]["1"] / r["wall_s"][str(row["workers"])] for r in row["rounds"]
        ]
        assert row["speedup_rounds"] == pytest.approx(speedups)
        assert row["speedup"] == pytest.approx(statistics.median(speedups))
        assert_brackets(row["speedup"], row["speedup_spread"], row["speedup_iqr"])
    assert rows[0]["speedup"] == 1.0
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
        assert row["wall_s_this"] == statistics.median(
            r["wall_s"]["this"] for r in row["rounds"]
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
    for row in report["analysis"]:
        for entry in row["rounds"]:  # the run is its three parts
            assert entry["wall_s"]["run"] == pytest.approx(
                sum(entry["parts_s"].values())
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
    assert cases("sweep_overhead") == {("paper tan", "")}
    assert limits["sweep_overhead"] == OVERHEAD_TARGET == 0.25
    assert report["targets"] == check_targets(
        report["closed_loop"],
        report["regressor"],
        report["analysis"],
        report["sweep_scaling"],
        report["sweep_overhead"],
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


# ---------------------------------------------------------------- rounds


def test_closed_loop_ratios_are_medians_of_the_rounds(quick_report):
    """Each ratio is recomputed from the per-round times in the JSON: every
    round's ratio within its round, the reported one their median, the
    spread [min, max] and the quartiles around it."""
    report, stdout = quick_report
    for row in report["closed_loop"]:
        rounds = row["rounds"]
        assert row["repetitions"] == len(rounds) == QUICK_ROUNDS
        for key, stem, numerator, denominator, clock in LOOP_RATIOS:
            stem = stem or key
            ratios = [r[clock][numerator] / r[clock][denominator] for r in rounds]
            assert row[f"{stem}_rounds"] == pytest.approx(ratios), key
            assert row[key] == pytest.approx(statistics.median(ratios)), key
            assert row[f"{stem}_spread"] == pytest.approx([min(ratios), max(ratios)])
            assert_brackets(row[key], row[f"{stem}_spread"], row[f"{stem}_iqr"])
        assert 0 < row["cpu_share"]
        for case in LOOP_CASES:
            assert row[f"cpu_s_{case}"] == statistics.median(
                r["cpu_s"][case] for r in rounds
            )
    assert "spread" in stdout and "cpu a/b" in stdout


def test_analysis_and_regressor_ratios_are_medians_of_the_rounds(quick_report):
    report, _ = quick_report
    for row in report["analysis"]:
        rounds = row["rounds"]
        assert row["repetitions"] == len(rounds) == QUICK_ROUNDS
        for key, stem, numerator, clock in (
            ("ratio_to_state_only", "ratio", "run", "wall_s"),
            ("cpu_ratio_to_state_only", "cpu_ratio", "run", "cpu_s"),
            ("ports_ratio_to_state_only", None, "ports", "wall_s"),
        ):
            stem = stem or key
            ratios = [r[clock][numerator] / r[clock]["state_only"] for r in rounds]
            assert row[key] == pytest.approx(statistics.median(ratios)), key
            assert_brackets(row[key], row[f"{stem}_spread"], row[f"{stem}_iqr"])
        simulate = [
            r["parts_s"]["simulate"] / r["wall_s"]["state_only"] for r in rounds
        ]
        assert row["simulate_ratio_to_state_only"] == pytest.approx(
            statistics.median(simulate)
        )
    for row in report["regressor"]:
        assert row["repetitions"] == QUICK_ROUNDS
        assert row["ratio_to_inverse_dynamics"] == pytest.approx(
            statistics.median(row["ratio_rounds"])
        )
        assert_brackets(row["ratio_to_inverse_dynamics"], row["ratio_spread"])


def _assert_interleaved(rounds, cases):
    """Every round runs every case once, in its recorded order (by the
    times they began), the order alternating, and no round overlaps the next."""
    for k, entry in enumerate(rounds):
        assert entry["round"] == k
        expected = cases if k % 2 == 0 else cases[::-1]
        assert entry["order"] == expected
        began = entry["began_s"]
        assert sorted(began, key=began.get) == expected
    for before, after in itertools.pairwise(rounds):
        assert max(before["began_s"].values()) < min(after["began_s"].values())


def test_the_rounds_interleave(quick_report):
    report, _ = quick_report
    for row in report["closed_loop"]:
        _assert_interleaved(row["rounds"], LOOP_CASES)
    for row in report["analysis"]:
        _assert_interleaved(row["rounds"], ["state_only", "run", "ports"])
    for row in report["sweep_scaling"]:
        _assert_interleaved(row["rounds"], ["1", "2"])


def test_targets_carry_the_spread(quick_report):
    """A timed target has its rounds' [min, max]; it held in every round
    only if the worst round met the limit too."""
    report, stdout = quick_report
    for t in report["targets"]:
        if t["target"] in ("steps_ratio_to_drake_idc", "stable"):
            assert t["spread"] is None and t["reached_in_every_round"] is None
            continue
        assert_brackets(t["value"], t["spread"])
        at_least = t["target"] == "sweep_speedup"
        worst = t["spread"][0] if at_least else t["spread"][1]
        held = worst >= t["limit"] if at_least else worst <= t["limit"]
        assert t["reached_in_every_round"] is (t["reached"] and held)
    assert "(rounds " in stdout


def test_sweep_overhead_parts_add_up_to_the_run(quick_report):
    """Each run's parts (exclusive times of the functions run_one calls, the
    record's write and transfer) add up to its wall time, timed around it
    apart, within UNACCOUNTED_TOLERANCE; the overhead is 1 - simulate/run."""
    report, stdout = quick_report
    (row,) = report["sweep_overhead"]
    assert row["runs"] == len(row["run_details"]) == 2 and row["failed"] == 0
    relative, absolute = UNACCOUNTED_TOLERANCE
    for run in row["run_details"]:
        assert set(run["parts_s"]) == set(PARTS)
        assert all(value >= 0 for value in run["parts_s"].values())
        parts = sum(run["parts_s"].values())
        assert abs(run["wall_s"] - parts) <= relative * run["wall_s"] + absolute
        assert run["unaccounted_s"] == pytest.approx(run["wall_s"] - parts)
    fractions = [1 - r["parts_s"]["simulate"] / r["wall_s"] for r in row["run_details"]]
    assert row["overhead_fraction"] == pytest.approx(statistics.median(fractions))
    assert_brackets(row["overhead_fraction"], row["overhead_fraction_spread"])
    for part in PARTS:
        assert row[f"wall_s_{part}"] == statistics.median(
            r["parts_s"][part] for r in row["run_details"]
        )
    assert row["wall_s_prepare_once"] > 0
    assert "one sweep run (paper tan" in stdout


def test_interleave_alternates_and_warms_up_each_case_once():
    calls = []

    def case(name):
        def call():
            calls.append(name)
            return {"wall_s": 1.0, "cpu_s": 0.5, "gc": gc.isenabled()}

        return call

    entries = interleave({n: case(n) for n in "abc"}, rounds=lambda spent: 3)
    assert calls == list("abc") + list("abc") + list("cba") + list("abc")
    assert [e["order"] for e in entries] == [list("abc"), list("cba"), list("abc")]
    assert not any(r["gc"] for e in entries for r in e["results"].values())
    assert gc.isenabled()
    assert entries[0]["wall_s"] == {"a": 1.0, "b": 1.0, "c": 1.0}
    collected = interleave({"a": case("a")}, 1, warmup=False, gc_off=False)
    assert collected[0]["results"]["a"]["gc"] is True


def test_round_counts_and_summaries():
    assert rounds_for(10.0) == 5  # a long round: the minimum
    assert rounds_for(1.0) == 15  # a short one: up to the maximum
    assert rounds_for(2.0) == 8  # 15 s of rounds
    summary = summarize([3.0, 1.0, 2.0, 10.0, 2.5])
    assert summary["median"] == 2.5 and summary["spread"] == [1.0, 10.0]
    assert_brackets(summary["median"], summary["spread"], summary["iqr"])
    with quiet_gc():
        assert not gc.isenabled()
    assert gc.isenabled()


def test_section_clock_charges_the_innermost_part():
    """On a fake clock: a nested section pauses the one around it."""
    ticks = iter(range(100))
    clock = SectionClock(now=lambda: float(next(ticks)))

    def inner():
        return None

    outer_calls = clock.wrap("prepare", lambda: clock.wrap("analysis", inner)())
    outer_calls()  # enter prepare 0, enter analysis 1, leave 2, leave 3
    parts = clock.take()
    assert parts["prepare"] == 2.0 and parts["analysis"] == 1.0
    assert sum(parts.values()) == 3.0


def test_timed_sections_put_the_functions_back():
    before = monte_carlo.run_design, monte_carlo.report_design
    with pytest.raises(RuntimeError), timed_sections(SectionClock()):
        assert monte_carlo.run_design is not before[0]
        raise RuntimeError
    assert (monte_carlo.run_design, monte_carlo.report_design) == before


def test_stability_compares_every_headline_across_runs(tmp_path, capsys):
    """Three reports: a headline 9 % apart agrees, one 11 % apart does not."""
    from blf_drake.bench import stability

    def report(loop, analysis):
        return {
            "closed_loop": [
                {
                    "arm": "panda",
                    "integrator": "rk2_fixed_1kHz",
                    "ratio_to_drake_idc": loop,
                    "cpu_share": 0.95,
                }
            ],
            "analysis": [{"arm": "panda", "ratio_to_state_only": analysis}],
        }

    paths = []
    for k, (loop, analysis) in enumerate([(1.0, 1.2), (1.09, 1.2), (1.05, 1.332)]):
        paths.append(tmp_path / f"bench{k}.json")
        paths[-1].write_text(json.dumps(report(loop, analysis)))
    rows = stability.compare([json.loads(p.read_text()) for p in paths])
    assert [(r["headline"], r["agree"]) for r in rows] == [
        ("(a)/(b) panda rk2_fixed_1kHz", True),
        ("analysis panda", False),
    ]
    assert rows[1]["apart"] == pytest.approx(0.11)
    assert stability.main([str(p) for p in paths]) == 1
    assert "every headline within 10%: NO (1 of 2)" in capsys.readouterr().out
    assert stability.main([str(p) for p in paths[:2]]) == 0
    assert stability.main([str(tmp_path / "missing.json")]) == 2
