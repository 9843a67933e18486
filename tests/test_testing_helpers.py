"""blf_drake.testing: each assertion passes on a run that keeps its claim and
fails on one that does not, naming the joint, the time, the value and the
bound (checked here against the run's own logs)."""

import dataclasses

import numpy as np
import pytest

from blf_drake import load_scenario, prepare, report_design, run_design
from blf_drake.formatting import seconds
from blf_drake.testing import (
    assert_lyapunov_decreasing,
    assert_theorem_conditions,
    assert_within_a_priori_bound,
    assert_within_bounds,
)


@pytest.fixture(scope="module")
def paper():
    s = load_scenario("paper")
    s.duration = 2.0
    prepared = prepare(s)
    return prepared, {d: run_design(prepared, d) for d in ("log", "tan", "const")}


def test_a_run_that_keeps_its_claims_passes(paper):
    prepared, results = paper
    assert_within_bounds(results["tan"])
    assert_lyapunov_decreasing(results["tan"])
    assert_theorem_conditions(report_design(prepared, results["tan"]))


def test_leaving_the_bound_names_the_joint_time_value_and_bound(paper):
    result = paper[1]["const"]
    e = np.abs(result.qd - result.q)
    k = int(np.argmax(np.any(e >= result.Delta, axis=1)))  # the first sample out
    with pytest.raises(AssertionError) as raised:
        assert_within_bounds(result)
    text = str(raised.value)
    assert text.startswith(f"const: |e_1| = {e[k, 0]:.6g} >= Δ_1 = 0.1 at t = ")
    assert f"t = {seconds(result.t[k])} s" in text


def test_a_rise_of_v_names_the_interval(paper):
    result = paper[1]["tan"]
    V = result.V.copy()
    V[500] += 1e-3
    rise = f"{V[500] - V[499]:.6g}"
    expected = rf"tan: V rose by {rise} from t = 0.499 s"
    with pytest.raises(AssertionError, match=expected):
        assert_lyapunov_decreasing(dataclasses.replace(result, V=V))
    Vdot = result.Vdot.copy()
    Vdot[7] = 0.5
    with pytest.raises(AssertionError, match=r"tan: V̇ = 0.5 > 1e-09 at t = 0.007 s"):
        assert_lyapunov_decreasing(dataclasses.replace(result, Vdot=Vdot))


def test_failed_premises_are_listed_with_their_detail(paper):
    prepared, results = paper
    report = report_design(prepared, results["log"])  # its bound is at the cap
    with pytest.raises(AssertionError, match=r"1 of the theorem's 8 premises") as e:
        assert_theorem_conditions(report)
    assert "certificate_margin (failed): the bound V(0)" in str(e.value)


def test_the_a_priori_bound_is_checked_per_joint():
    report = {"a_priori_e_bound": [0.05, 0.09], "max_abs_e_over_delta": [0.4, 0.95]}
    with pytest.raises(AssertionError, match=r"max \|e_2\| = 0.095 > .* 0.09"):
        assert_within_a_priori_bound(report, [0.1, 0.1])
    assert_within_a_priori_bound(report, [0.1, 0.05])
