"""Sampled controllers: the hold, the discrete update law, and the limit T → 0.

A sampled controller at 1 ms must track as the continuous one does (to a
stated tolerance); one sample of the discrete law must be the forward-Euler
step of the continuous one, computed here from the regressor directly.
"""

import dataclasses
import json

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Sine, VectorLogSink

from blf_drake.cli.main import main
from blf_drake.law.control_law import control_torque, filtered_error
from blf_drake.scenario import (
    ScenarioError,
    find_scenario,
    load_scenario,
    parse_scenario,
    prepare,
    report_design,
    run_design,
)
from blf_drake.sweep.period_search import bracket_threshold, largest_sample_period
from blf_drake.systems.diagram import MakeRegressor
from blf_drake.systems.sample_hold import SampleAndHold, check_period
from blf_drake.systems.sampled import SampledConstrainedAdaptiveController

#: Over 2 s of the paper scenario at T = 1 ms: |e_sampled − e_continuous|
#: (Δ = 0.1 rad; measured 1.3e-4 for log/tan, 2.1e-4 for idc_exact),
#: |θ̂_sampled − θ̂_continuous| (measured 1.4e-3) and |V̇_sampled −
#: V̇_continuous| (measured 0.018 where |V̇| reaches 4; |ΔV| 1.1e-3 of V ≈ 4).
E_TOLERANCE = 5e-4
THETA_TOLERANCE = 5e-3
VDOT_TOLERANCE = 0.05


@pytest.fixture(scope="module")
def compare():
    return prepare(load_scenario("compare"))


def test_sample_and_hold_holds_the_samples():
    """y(t) = u(t_k) = sin(t_k) for t_k ≤ t < t_k + T, and y(0) = u(0)."""
    period = 0.1
    builder = DiagramBuilder()
    source = builder.AddSystem(Sine(1.0, 1.0, 0.0, 1))
    hold = builder.AddSystem(SampleAndHold(1, period))
    builder.Connect(source.get_output_port(0), hold.GetInputPort("u"))
    # Logged every 35 ms: never at a sample time after t = 0 within 0.5 s.
    sink = builder.AddSystem(VectorLogSink(1, 0.035))
    builder.Connect(hold.GetOutputPort("y"), sink.get_input_port())
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(0.5)
    log = sink.FindLog(simulator.get_context())
    t_k = np.floor(log.sample_times() / period) * period
    np.testing.assert_allclose(log.data()[0], np.sin(t_k), atol=1e-12)
    with pytest.raises(ValueError, match=r"sample_period = 0.0: must be > 0"):
        check_period(0.0)


def test_one_sample_is_the_forward_euler_step_of_the_law(compare, two_link_plant):
    """τ_k = Yd θ̂[k] + Kr r + Ke e + vR and θ̂[k+1] = θ̂[k] + T Γ Ydᵀ r."""
    plant = two_link_plant
    regressor = MakeRegressor(plant, "paper")
    design, gains, T = compare.designs["tan"], compare.gains, 2e-3
    theta_hat0 = np.array([1.0, 0.5, 0.2, 3.0, 0.7])
    controller = SampledConstrainedAdaptiveController(
        plant, regressor, design, gains, theta_hat0, T
    )
    context = controller.CreateDefaultContext()
    x = np.array([0.2, -0.3, 0.4, 0.1])
    xd = np.array([0.25, -0.32, 0.5, 0.3])
    qdd = np.array([1.0, -2.0])
    controller.GetInputPort("estimated_state").FixValue(context, x)
    controller.GetInputPort("desired_state").FixValue(context, xd)
    controller.GetInputPort("desired_acceleration").FixValue(context, qdd)
    updated = controller.EvalUniquePeriodicDiscreteUpdate(context)
    Yd = regressor.calc(xd[:2], xd[2:], qdd)
    e = xd[:2] - x[:2]
    r = filtered_error(e, xd[2:] - x[2:], gains.alpha)
    np.testing.assert_allclose(
        updated.get_vector(0).get_value(),
        theta_hat0 + T * gains.Gamma * (Yd.T @ r),
        rtol=1e-14,
    )
    np.testing.assert_allclose(
        updated.get_vector(1).get_value(),
        control_torque(gains, Yd, theta_hat0, e, r, design.gain(e)),
        rtol=1e-14,
    )
    # Before the first sample the estimate is θ̂(0).
    np.testing.assert_allclose(
        controller.GetOutputPort("estimated_parameters").Eval(context), theta_hat0
    )


@pytest.mark.parametrize("design", ["tan", "slotine_li", "idc_exact"])
def test_sampled_at_1_ms_tracks_as_the_continuous_law(compare, design):
    continuous = run_design(compare, design, duration=2.0)
    sampled = run_design(
        dataclasses.replace(compare, sample_period=1e-3), design, duration=2.0
    )
    assert continuous.status == sampled.status == "ok"
    np.testing.assert_allclose(sampled.t, continuous.t)
    np.testing.assert_allclose(
        sampled.qd - sampled.q, continuous.qd - continuous.q, rtol=0, atol=E_TOLERANCE
    )
    np.testing.assert_allclose(
        sampled.theta_hat, continuous.theta_hat, rtol=0, atol=THETA_TOLERANCE
    )
    # The held torque is applied from t = 0: the log's first sample is τ(x(0)).
    np.testing.assert_allclose(sampled.tau[0], continuous.tau[0], rtol=1e-12)
    if continuous.Vdot is not None:
        np.testing.assert_allclose(
            sampled.Vdot, continuous.Vdot, rtol=0, atol=VDOT_TOLERANCE
        )
        np.testing.assert_allclose(sampled.V, continuous.V, rtol=0, atol=3e-3)
        assert sampled.Vdot.max() <= 0.0


def test_held_torque_changes_only_at_the_samples(compare):
    """Every change of the logged τ has a sample time t_k = k T since the last log."""
    period, duration = 5e-3, 0.2
    result = run_design(
        dataclasses.replace(compare, sample_period=period), "idc_exact", duration
    )
    changed = np.flatnonzero(np.any(np.diff(result.tau, axis=0) != 0.0, axis=1))
    before, after = result.t[changed], result.t[changed + 1]
    k = np.ceil(before / period - 1e-9)
    assert np.all(k * period <= after + 1e-9)
    assert len(changed) == pytest.approx(duration / period, abs=1)


def test_sampled_report_says_the_theorem_does_not_cover_it(compare):
    sampled = dataclasses.replace(compare, sample_period=2e-3)
    report = report_design(sampled, run_design(sampled, "log", duration=0.3))
    assert "sampled every 0.002 s" in report["message"]
    assert report["status"] == "ok" and isinstance(report["max_Vdot"], float)


def test_sample_period_in_the_scenario_file():
    text = find_scenario("paper").read_text()
    text = text.replace("kn: 0.25", "kn: 0.25\n  sample_period: 0.004")
    assert prepare(parse_scenario(text)).sample_period == 0.004
    with pytest.raises(
        ScenarioError, match=r"controller.sample_period = -0.001: must be >= 0"
    ):
        prepare(parse_scenario(text.replace("0.004", "-0.001")))


def test_bracket_of_a_monotone_predicate():
    calls = []

    def holds(T):
        calls.append(T)
        return T <= 0.0123

    lo, hi = bracket_threshold(holds, 1e-3, 1.0, 0.01)
    assert lo <= 0.0123 < hi <= lo * 1.01
    assert calls[:5] == [1e-3, 2e-3, 4e-3, 8e-3, 16e-3]
    assert bracket_threshold(lambda T: True, 1e-3, 5e-3, 0.01) == (5e-3, None)
    assert bracket_threshold(lambda T: False, 1e-3, 5e-3, 0.01) == (None, 1e-3)
    with pytest.raises(ValueError, match=r"start = 0.0, limit = 1.0"):
        bracket_threshold(holds, 0.0, 1.0, 0.01)


def test_a_bracket_of_two_adjacent_doubles_ends_the_bisection():
    """rel_tol below a double's resolution (bracket_threshold itself takes
    any > 0): the search ran 2,860 identical simulations in 200 s; it ends
    once no double lies between the bracket's ends."""
    calls = []

    def holds(T):
        calls.append(T)
        return T <= 0.0123

    lo, hi = bracket_threshold(holds, 1e-3, 1.0, 1e-300)
    assert hi == np.nextafter(lo, np.inf) and lo <= 0.0123 < hi
    assert len(calls) < 100 and len(set(calls)) == len(calls)


def test_largest_period_brackets_a_real_failure(compare):
    """idc_exact on 1.5 s: holds at T_lo, fails at T_hi, each checked again."""
    search = largest_sample_period(
        compare, "idc_exact", start=0.02, limit=0.32, rel_tol=0.25, duration=1.5
    )
    assert search.holds_continuous and search.trials[0] == (0.0, "ok")
    lo, hi = search.largest_holding, search.smallest_failing
    assert lo is not None and hi is not None and hi <= 1.25 * lo
    statuses = dict(search.trials)
    assert statuses[lo] == "ok" and statuses[hi] != "ok"


def test_max_period_command_line(tmp_path, capsys):
    path = tmp_path / "period.json"
    argv = ["max-period", "compare", "--designs", "idc_exact", "--duration", "1.5"]
    argv += ["--start", "0.05", "--limit", "0.4", "--rel-tol", "0.5"]
    assert main([*argv, "--json", str(path)]) == 0
    out = capsys.readouterr().out
    assert "idc_exact" in out and "holds" in out
    search = json.loads(path.read_text())["designs"]["idc_exact"]
    assert search["holds_continuous"] and search["largest_holding"] >= 0.05
    assert main(["max-period", "compare", "--designs", "nope"]) == 2
    assert "--designs: 'nope' is not a design" in capsys.readouterr().err
    assert (
        main(
            [
                "max-period",
                "compare",
                "--criterion",
                "lyapunov",
                "--designs",
                "idc_exact",
                "--duration",
                "0.8",
            ]
        )
        == 2
    )
    assert "has no Lyapunov function" in capsys.readouterr().err
    # A run shorter than 3 of the periods tried, and a tolerance no bracket
    # of doubles reaches, are refused before anything runs.
    short = ["max-period", "compare", "--designs", "tan", "--duration", "0.05"]
    assert main(short) == 2
    assert "--limit = 0.256 s: a run of 0.05 s holds fewer than 3" in (
        capsys.readouterr().err
    )
    assert main(["max-period", "compare", "--rel-tol", "1e-300"]) == 2
    assert "--rel-tol = 1e-300: must be >= 1e-06" in capsys.readouterr().err
