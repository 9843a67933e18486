"""The paper scenario in closed loop: the theorem's claims, checked on the run."""

import numpy as np
import pytest
from certified import assert_premises

from blf_drake.analysis.metrics import PREMISES, design_report
from blf_drake.scenario import (
    find_scenario,
    load_scenario,
    parse_scenario,
    prepare,
    report_design,
    run_design,
)

DESIGNS = ("log", "tan", "const")


@pytest.fixture(scope="module")
def paper():
    prepared = prepare(load_scenario("paper"))
    return prepared, {name: run_design(prepared, name) for name in DESIGNS}


def simpson(y, t):
    """Composite Simpson's rule on uniform samples (odd count), trapezoid tail."""
    h = t[1] - t[0]
    np.testing.assert_allclose(np.diff(t), h, rtol=1e-6)
    m = len(y) - 1 if len(y) % 2 == 0 else len(y)
    body = (
        h
        / 3
        * (y[0] + y[m - 1] + 4 * y[1 : m - 1 : 2].sum() + 2 * y[2 : m - 1 : 2].sum())
    )
    return body + (0.5 * h * (y[-2] + y[-1]) if m < len(y) else 0.0)


@pytest.mark.parametrize("design", DESIGNS)
def test_run_completes_on_the_1ms_grid(paper, design):
    prepared, results = paper
    result = results[design]
    assert result.status in ("ok", "constraint_violated"), result.message
    assert result.t[-1] == pytest.approx(prepared.scenario.duration)
    assert np.max(np.diff(result.t)) <= 1e-3 + 1e-12


@pytest.mark.parametrize("design", DESIGNS)
def test_lyapunov_rate_is_negative_at_every_sample(paper, design):
    # ρ1 = ρ2 = 6 bound χ on this run and λmin(Ke α) = 2 > 1/(4 kn) = 1.
    assert np.max(paper[1][design].Vdot) < 0.0


@pytest.mark.parametrize("design", ["log", "tan"])
def test_barrier_designs_keep_every_error_inside_its_bound(paper, design):
    result = paper[1][design]
    assert result.status == "ok"
    assert np.all(np.abs(result.qd - result.q) < result.Delta)


def test_constant_gain_leaves_the_bound_on_joint_1(paper):
    result = paper[1]["const"]
    ratio = np.max(np.abs(result.qd - result.q) / result.Delta, axis=0)
    assert result.status == "constraint_violated"
    assert ratio[0] > 1.0 and ratio[1] < 1.0
    assert 0.0 < result.first_violation_time < paper[0].scenario.duration


@pytest.mark.parametrize("design", DESIGNS)
def test_integral_of_lyapunov_rate_is_the_change_of_lyapunov_value(paper, design):
    result = paper[1][design]
    change = result.V[-1] - result.V[0]
    np.testing.assert_allclose(simpson(result.Vdot, result.t), change, rtol=1e-6)
    # The value at t = 0 is the one the certificate used.
    np.testing.assert_allclose(result.V[0], result.V_initial, rtol=1e-12)


@pytest.mark.parametrize("design", DESIGNS)
def test_lyapunov_rate_matches_difference_of_lyapunov_value(paper, design):
    """Central differences are second-order: 0.5 % of max |V̇| covers the
    first milliseconds, where V̇ changes by a third in 10 ms."""
    result = paper[1][design]
    difference = np.gradient(result.V, result.t)[1:-1]
    scale = np.max(np.abs(result.Vdot))
    np.testing.assert_allclose(result.Vdot[1:-1], difference, atol=5e-3 * scale)


@pytest.mark.parametrize("design", ["log", "tan"])
def test_certified_bound_is_never_exceeded(paper, design):
    prepared, results = paper
    result = results[design]
    bound = prepared.designs[design].certified_bound(result.V_initial)
    assert np.all(np.max(np.abs(result.qd - result.q), axis=0) <= bound)


@pytest.mark.parametrize("design", DESIGNS)
def test_tracking_error_shrinks(paper, design):
    """Asymptotic convergence, seen as: RMS error of the last 5 s < the first 5 s."""
    result = paper[1][design]
    e = result.qd - result.q
    first, last = result.t <= 5.0, result.t >= result.t[-1] - 5.0
    assert np.sqrt(np.mean(e[last] ** 2)) < 0.5 * np.sqrt(np.mean(e[first] ** 2))


@pytest.mark.parametrize("design", DESIGNS)
def test_report_agrees_with_the_run(paper, design):
    prepared, results = paper
    report = design_report(results[design], prepared.designs[design], prepared.gains)
    assert report["gain_condition_holds"]
    assert report["violated"] == (design == "const")
    assert report["max_Vdot"] < 0
    assert (report["certified_e_bound"] is None) == (design == "const")


@pytest.mark.parametrize("design", DESIGNS)
def test_every_premise_holds_on_the_paper_run(paper, design):
    """Over the 20 s: χ bounded, β > 0, no fault, V and V̇ consistent, the arm
    in the closed form's class, the certificate short of the cap where it is;
    and the promise kept (for const: V only)."""
    prepared, results = paper
    report = report_design(prepared, results[design])
    assert list(report["premises"]) == list(PREMISES)
    assert_premises(report, prepared, design)
    assert report["guarantee_observed"], report["guarantee_detail"]
    assert report["barrier_domain_samples"] == 0


def test_fixed_step_integrator_crossing_the_barrier_is_stopped():
    """RK2 at 1 kHz with a 2 rad/s initial velocity error steps across Δ."""
    text = find_scenario("paper").read_text().replace("v: [0.0, 0.0]", "v: [2.0, 0.0]")
    text += (
        "simulator: {integrator: runge_kutta2, max_step_size: 0.001,"
        " error_control: false}\n"
    )
    prepared = prepare(parse_scenario(text))
    result = run_design(prepared, "tan", duration=1.0)
    assert result.status == "barrier_crossed"
    assert "joint 1 reached the barrier at t = 0.028 s" in result.message
    assert result.t[-1] < 0.03
    const = run_design(prepared, "const", duration=0.2)
    assert const.status == "constraint_violated"
    assert const.t[-1] == pytest.approx(0.2)
