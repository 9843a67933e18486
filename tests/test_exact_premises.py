"""The premises decided exactly, not by a heuristic, and one truth per run
(issue 22, items 1 and 2).

``accurate_solution`` judges every log interval against the closed loop's
own solution from the interval's logged start (the log's V̇ where it
resolves the integral, the loop solved again at accuracy 1e-8 where it does
not), so a converged run holds at any accuracy that converged it, and a
step across Δ is judged, not left out. ``exact_measurement`` fails only
where the noise changed what the law read. A crossed run reports the
crossing the monitor saw between two log samples. Short horizons (≤ 1.3 s
of the paper scenario, runs 6 and 14 of its sweep reaching 0.9997 Δ_1 at
1.18 s and 1.14 s) keep the file to tens of seconds.
"""

import dataclasses
import re

import numpy as np
import pytest

from blf_drake.analysis.solution import SOLUTION_RTOL
from blf_drake.cli.main import main
from blf_drake.formatting import seconds
from blf_drake.law.barriers import BARRIER_CAP_MARGIN
from blf_drake.outputs.tables import theorem_cell
from blf_drake.scenario import (
    ScenarioError,
    find_scenario,
    load_scenario,
    parse_scenario,
    prepare,
    report_design,
    run_design,
)
from blf_drake.scenario.build import build_loop
from blf_drake.sweep.monte_carlo import draw_run
from blf_drake.systems.simulation import LoopSimulator

PAPER = find_scenario("paper").read_text()
RK2 = {"integrator": "runge_kutta2", "error_control": False, "max_step_size": 1e-3}


def paper(extra: str = "", duration: float = 1.3):
    text = PAPER.replace("duration: 20.0", f"duration: {duration}")
    return prepare(parse_scenario(text + extra))


def sweep_run(run: int, duration: float = 1.3, simulator=None, faults=None):
    """Run ``run`` of the paper scenario's sweep (seed 0): its initial error
    and true arm drawn as ``python -m blf_drake sweep paper`` draws them."""
    scenario = load_scenario("paper")
    scenario.duration = duration
    drawn, _ = draw_run(scenario, 0, run)
    for name, value in (simulator or {}).items():
        setattr(drawn.simulator, name, value)
    for name, value in (faults or {}).items():
        setattr(drawn.faults, name, value)
    return prepare(drawn)


def run(prepared, design):
    result = run_design(prepared, design)
    return result, report_design(prepared, result)


def premise(report, name):
    return report["premises"][name]


def trapezoid_gap(result) -> float:
    """|V(T) − V(0) − trapezoid ∫V̇ dt|, from the log alone."""
    h = np.diff(result.t)
    integral = np.sum(0.5 * h * (result.Vdot[1:] + result.Vdot[:-1]))
    return abs(result.V[-1] - result.V[0] - integral)


REPORTS: list[dict] = []  # every report made here, for the wording checks


@pytest.fixture(scope="module")
def near_barrier():
    """Run 6's log design at accuracy 1e-6 and 1e-10."""
    runs = {}
    for accuracy in (1e-6, 1e-10):
        prepared = sweep_run(6, simulator={"accuracy": accuracy})
        runs[accuracy] = run(prepared, "log")
        REPORTS.append(runs[accuracy][1])
    return runs


def test_a_converged_run_holds_at_1e_6_and_1e_10(near_barrier):
    results = [result for result, _ in near_barrier.values()]
    # Converged: V(T) − V(0) the same to 1e-7 at both accuracies.
    change = [r.V[-1] - r.V[0] for r in results]
    np.testing.assert_allclose(change[0], change[1], rtol=1e-7)
    tolerance = SOLUTION_RTOL * results[0].V[0]
    for result, report in near_barrier.values():
        assert np.max(np.abs(result.qd - result.q)[:, 0]) / 0.1 > 0.9997
        # Near the barrier V̇ peaks between samples: the log alone misses
        # ∫V̇ dt by more than the tolerance (what the old check called off).
        assert trapezoid_gap(result) > 100 * tolerance
        accurate = premise(report, "accurate_solution")
        assert accurate["holds"] is True, accurate["detail"]
        assert "the loop solved again from the logged start" in accurate["detail"]
        for name, p in report["premises"].items():
            if name != "certificate_margin":  # log's k = 0.01 leaves none
                assert p["holds"] is True, (name, p["detail"])


def test_a_loose_accuracy_fails_where_the_fine_one_holds():
    """The same run at accuracy 1e-2 (below what a scenario file accepts,
    set in Python): one interval near the barrier ends 7e-4 off the loop's
    own solution from its start."""
    prepared = sweep_run(6)
    prepared.integrator = dataclasses.replace(prepared.integrator, accuracy=1e-2)
    result, report = run(prepared, "log")
    REPORTS.append(report)
    assert result.status == "ok"
    accurate = premise(report, "accurate_solution")
    assert accurate["holds"] is False
    match = re.search(
        r"ends at V = \S+: (\S+) apart, more than the tolerance (\S+)",
        accurate["detail"],
    )
    assert match, accurate["detail"]
    assert float(match.group(1)) > float(match.group(2)) > 0
    assert "simulator.accuracy" in accurate["detail"]


def test_a_fixed_step_across_delta_fails_accurate_solution():
    """RK2 at 1 ms steps joint 1 of run 14 to 1.00014 Δ_1 at t = 1.142 s;
    solved again from t = 1.141 s the loop stays inside. Error-controlled
    RK3 keeps the same run inside Δ."""
    prepared = sweep_run(14, simulator=RK2)
    result, report = run(prepared, "log")
    REPORTS.append(report)
    assert result.status == "barrier_crossed"
    accurate = premise(report, "accurate_solution")
    assert accurate["holds"] is False
    assert "the step crossed the barrier numerically" in accurate["detail"]
    ratio = report["max_abs_e_over_delta"][0]
    assert ratio >= 1.0
    assert f"put |e_1| at {ratio:.7g} Δ_1" in accurate["detail"]
    inside = re.search(r"stays within (\S+) Δ_1", accurate["detail"])
    assert inside and float(inside.group(1)) < 1.0 - BARRIER_CAP_MARGIN
    assert "accurate_solution: " in report["message"]
    result, report = run(sweep_run(14), "log")
    assert result.status == "ok"
    assert premise(report, "accurate_solution")["holds"] is True


@pytest.fixture(scope="module")
def crossed():
    """σ_q = 0.003: at t = 1.281 s a noise sample puts joint 1's measured
    error past the cap; the held gain throws joint 2 across Δ_2 within
    20 µs, between two log samples (README, "Simulating near the barrier")."""
    prepared = paper("faults: {noise_q: 0.003}\n")
    result, report = run(prepared, "tan")
    REPORTS.append(report)
    return prepared, result, report


def test_a_crossed_run_reports_the_crossing_the_monitor_saw(crossed):
    prepared, result, report = crossed
    assert result.status == "barrier_crossed"
    crossing = result.crossing
    assert crossing["time"] > result.t[-1]  # after the last log sample
    logged = np.abs(result.qd - result.q) / prepared.Delta
    assert np.max(logged) < 1.0
    # The report's maximum is the crossing's, the monitor's |e_2| in the
    # message; joint 1's is its logged maximum.
    e2 = float(re.search(r"\|e\| = (\S+) >=", result.message).group(1))
    ratio = report["max_abs_e_over_delta"]
    assert ratio[1] == crossing["abs_e_over_delta"][1] >= 1.0
    np.testing.assert_allclose(ratio[1], e2 / 0.1, rtol=1e-5)
    assert ratio[0] == max(np.max(logged[:, 0]), crossing["abs_e_over_delta"][0])
    # Past the cap between two samples only: counted, where the log saw none.
    assert not np.any(prepared.designs["tan"].held_at_cap(result.e))
    assert report["barrier_domain_samples"] == len(result.cap_times) > 0
    assert report["barrier_domain_first_time"] == result.cap_times[0] > result.t[-1]
    assert "reached the barrier's cap" in report["message"]
    assert report["guarantee_observed"] is False
    crossed_at = f"reached Δ_i at t = {seconds(crossing['time'])} s"
    assert crossed_at in report["guarantee_detail"]


def test_a_real_crossing_is_judged_not_left_out():
    """Torque limits clip joint 1 until it crosses Δ_1 at t = 1.224 s under
    RK3 at 1e-6 and under a fixed RK2 step: solved again from the last
    sample before, the loop crosses too, so the solution is accurate and
    only unsaturated_torque fails."""
    for simulator in (
        "",
        "simulator: {integrator: runge_kutta2, error_control: false}\n",
    ):
        prepared = paper("faults: {torque_limit: [5.0, 1.2]}\n" + simulator)
        result, report = run(prepared, "tan")
        REPORTS.append(report)
        assert result.status == "barrier_crossed"
        assert report["max_abs_e_over_delta"][0] >= 1.0
        accurate = premise(report, "accurate_solution")
        assert accurate["holds"] is True, accurate["detail"]
        assert "the crossing is the loop's own" in accurate["detail"]
        failed = {n for n, p in report["premises"].items() if p["holds"] is False}
        assert failed == {"unsaturated_torque"}


@pytest.mark.parametrize("sigma", [1e-20, 1e-3])
def test_noise_fails_exact_measurement_only_where_the_law_reads_it(sigma):
    """σ = 1e-20 is below the state's rounding: the law reads the true state
    bit for bit and the premises are decided as without noise (run 6 near
    the barrier: intervals solved again, with the noise in the loop); σ =
    1e-3 changes e and r by that."""
    prepared = sweep_run(6, faults={"noise_q": sigma, "noise_v": sigma})
    result, report = run(prepared, "log")
    REPORTS.append(report)
    e = result.qd - result.q
    r = result.qd_dot - result.v + 2.0 * e
    offset = max(np.max(np.abs(result.e - e)), np.max(np.abs(result.r - r)))
    exact = premise(report, "exact_measurement")
    accurate = premise(report, "accurate_solution")
    if sigma == 1e-20:
        assert offset < 1e-15
        assert exact["holds"] is True, exact["detail"]
        assert accurate["holds"] is True, accurate["detail"]
        assert "solved again" in accurate["detail"]
    else:
        assert offset > 1e-3
        assert exact["holds"] is False
        assert f"r off by up to {np.max(np.abs(result.r - r)):.3g}" in exact["detail"]
        assert accurate["holds"] is None


@pytest.mark.parametrize("fraction", [1.0 - BARRIER_CAP_MARGIN, 1.0 - 5e-7])
def test_a_start_at_or_past_the_cap_is_refused(tmp_path, capsys, fraction):
    q0 = -fraction * 0.1  # qd(0) = 0
    text = PAPER.replace("q: [0.05, -0.05]", f"q: [{q0!r}, -0.05]")
    with pytest.raises(ScenarioError, match=r"initial_state.q\[0\] .* cap"):
        prepare(parse_scenario(text))
    path = tmp_path / "cap.yaml"
    path.write_text(text)
    assert main(["run", str(path)]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and "the gain's cap" in lines[0], captured.err
    # Just inside the cap, the scenario is accepted; a loop of it started
    # from the cap in Python is refused as well.
    inside = PAPER.replace("q: [0.05, -0.05]", "q: [-0.0999998, -0.05]")
    loop = build_loop(prepare(parse_scenario(inside)), "tan")
    with pytest.raises(ValueError, match=r"\|e_1\(0\)\| = .* the barrier gain's cap"):
        LoopSimulator(loop, [q0, -0.05], [0.0, 0.0])


def test_table_words_and_json_flags_agree(crossed, near_barrier):
    reports = [crossed[2], *(r for _, r in near_barrier.values()), *REPORTS]
    undecided = dict(crossed[2])
    undecided["premises"] = {
        name: dict(p, holds=True if name != "accurate_solution" else None)
        for name, p in crossed[2]["premises"].items()
    }
    undecided["theorem_conditions_hold"] = False
    reports.append(undecided)
    for report in reports:
        held = [p["holds"] for p in report["premises"].values()]
        assert report["theorem_conditions_hold"] is all(h is True for h in held)
        cell = theorem_cell(report)
        assert cell.startswith("holds") is report["theorem_conditions_hold"], cell
        assert cell.startswith("no: ") is (False in held), cell
        assert cell.startswith("undecided: ") is (False not in held and None in held), (
            cell
        )
    assert theorem_cell(undecided) == "undecided: solver"


def test_no_detail_calls_an_in_range_value_off_nor_a_negative_rise(
    crossed, near_barrier
):
    """Over every report made in this file (the tests above add theirs)."""
    assert len(REPORTS) >= 3
    for report in REPORTS:
        texts = [p["detail"] for p in report["premises"].values()]
        texts += [report["guarantee_detail"], report["message"]]
        assert "off by" not in premise(report, "accurate_solution")["detail"]
        for text in texts:
            assert not re.search(r"rose[^;]*? [−-]\d", text), text
            values = re.findall(r"off by up to ([-+.e\d]+)", text)
            if values:  # each above the threshold the detail states
                bound = re.search(r"\(more than [^=]*= ([-+.e\d]+),", text)
                assert bound, text
                assert min(map(float, values)) > float(bound.group(1)), text
