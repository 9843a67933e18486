"""Stiffness caught before the run (issue 21, item 3): the steps a run will
take, predicted from the loop linearized along the trajectory against the
integrator's stability region, and a run past its step budget refused with
the cause and the remedies.

The stiff arm is tests/models/light_wrist_arm.urdf, a Jaco-like 7-dof arm
without drives (Drake's remote models are not downloaded here): under the
iiwa 14 scenario's gains its loop is as fast as 6e5 1/s, RK3's stable step
4 µs, 1.2 million steps for 5 s.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.primitives import LinearSystem

from blf_drake.cli.main import main
from blf_drake.scenario import (
    ScenarioError,
    find_scenario,
    load_scenario,
    parse_scenario,
    prepare,
    report_design,
    run_design,
)
from blf_drake.scenario.stiffness import (
    STIFF_SCHEME,
    WARN_FRACTION,
    check_steps,
    predict_steps,
)
from blf_drake.systems.integrators import (
    STABILITY_POLYNOMIALS,
    explicit_stable_step,
    stable_step,
)

LIGHT_ARM = Path(__file__).parent / "models" / "light_wrist_arm.urdf"

#: The iiwa 14 scenario's gains on the light arm, about a bent pose.
STIFF = """\
arm: {arm}
regressor: automatic_base
duration: {duration}
trajectory:
  kind: sine_ramp
  offset: [0.0, 0.5, 0.0, 1.0, 0.0, 0.5, 0.0]
  amplitude: [0.5, 0.3, 0.5, 0.4, 0.6, 0.4, 0.6]
  frequency: [0.7, 0.9, 1.1, 0.8, 1.3, 1.0, 1.5]
  ramp: 0.3
initial_state:
  q: [0.01, 0.49, 0.01, 0.99, 0.01, 0.49, 0.01]
  v: [0, 0, 0, 0, 0, 0, 0]
controller:
  alpha: [2.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0]
  Kr: [{Kr}, {Kr}, {Kr}, {Kr}, {Kr}, {Kr}, {Kr}]
  Delta: [0.03, 0.03, 0.03, 0.03, 0.03, 0.03, 0.03]
  Gamma: [1.0]
  kn: 0.003
  rho: auto
  designs:
    tan: {{k: [200.0, 200.0, 200.0, 200.0, 200.0, 200.0, 200.0]}}
"""


def stiff_text(duration: float = 5.0, Kr: float = 5.0, arm: Path = LIGHT_ARM) -> str:
    return STIFF.format(arm=arm, duration=duration, Kr=Kr)


def stiff_prepared(extra: str = "", **kw):
    return prepare(parse_scenario(stiff_text(**kw) + extra))


def with_drives(tmp_path: Path) -> Path:
    """The light arm with a drive on every joint: gear 100, rotor 1e-4 kg m²
    (a reflected inertia of 1 kg m², the iiwa's are 1.2 to 3.4)."""
    drive = (
        "<mechanicalReduction>1</mechanicalReduction>\n      <drake:gear_ratio "
        'value="100"/>\n      <drake:rotor_inertia value="1e-4"/>'
    )
    text = LIGHT_ARM.read_text().replace(
        '<robot name="light_wrist_arm">',
        '<robot name="light_wrist_arm" xmlns:drake="http://drake.mit.edu">',
    )
    path = tmp_path / "driven_light_arm.urdf"
    path.write_text(text.replace("<mechanicalReduction>1</mechanicalReduction>", drive))
    return path


# ----------------------------------------------- the integrators' stability


@pytest.mark.parametrize("scheme", sorted(STABILITY_POLYNOMIALS))
def test_each_stability_polynomial_is_the_one_drake_steps_with(scheme):
    """One fixed step h = 1 of Drake's integrator on ẋ = z x multiplies x by
    R(z): the polynomial the step prediction uses."""
    for z in (-0.5, -1.0, -2.0, -2.5, -3.2):
        system = LinearSystem(
            A=[[z]], B=np.zeros((1, 0)), C=np.zeros((0, 1)), D=np.zeros((0, 0))
        )
        simulator = Simulator(system)
        config = SimulatorConfig(
            integration_scheme=scheme,
            max_step_size=1.0,
            use_error_control=False,
            publish_every_time_step=False,
        )
        ApplySimulatorConfig(config, simulator)
        simulator.get_mutable_integrator().set_fixed_step_mode(True)
        context = simulator.get_mutable_context()
        context.SetContinuousState([1.0])
        simulator.AdvanceTo(1.0)
        assert simulator.get_integrator().get_num_steps_taken() == 1
        expected = np.polynomial.polynomial.polyval(z, STABILITY_POLYNOMIALS[scheme])
        stepped = context.get_continuous_state_vector().CopyToVector()[0]
        np.testing.assert_allclose(stepped, expected, rtol=1e-12)


def test_stable_steps_on_the_known_boundaries():
    rk3 = STABILITY_POLYNOMIALS["runge_kutta3"]
    # 1 + z + z²/2 + z³/6 = −1 at z = −2.5127; |R(iy)| = 1 at y = √3.
    np.testing.assert_allclose(explicit_stable_step([-1.0], rk3), 2.5127453266, 1e-9)
    np.testing.assert_allclose(explicit_stable_step([3j, -3j], rk3), math.sqrt(3) / 3)
    np.testing.assert_allclose(
        explicit_stable_step([-4.0], STABILITY_POLYNOMIALS["explicit_euler"]), 0.5
    )
    assert explicit_stable_step([0.5], rk3) == 0.0  # a growing mode: none
    assert explicit_stable_step([0.0], rk3) == math.inf
    assert stable_step("radau3", np.array([-1e9])) == math.inf
    assert stable_step("cenic", np.array([-1.0])) is None


@pytest.mark.parametrize("scheme", ["runge_kutta2", "runge_kutta3", "runge_kutta5"])
def test_the_stable_step_is_where_the_step_stops_being_stable(scheme, rng):
    """|R(hλ)| ≤ 1 for every λ at the step returned, > 1 for one just past it."""
    a = STABILITY_POLYNOMIALS[scheme]
    for _ in range(20):
        lam = -rng.uniform(0.1, 1e4, 6) + 1j * rng.uniform(-1e4, 1e4, 6)
        h = explicit_stable_step(lam, a)
        gain = np.abs(np.polynomial.polynomial.polyval(h * lam, a))
        assert np.all(gain <= 1.0 + 1e-9)
        past = np.abs(np.polynomial.polynomial.polyval(1.001 * h * lam, a))
        assert np.max(past) > 1.0


# -------------------------------------------------------- the prediction


def test_the_stiff_arm_is_refused_in_seconds_with_the_cause_and_the_remedies(
    tmp_path, capsys
):
    """The issue's Jaco: 8 minutes, then failed at t = 0.176 s of 5. Now one
    line, exit 2, before anything is simulated."""
    path = tmp_path / "light_wrist_arm.yaml"
    path.write_text(stiff_text())
    start = time.perf_counter()
    status = main(["run", str(path)])
    elapsed = time.perf_counter() - start
    err = capsys.readouterr().err
    assert status == 2
    assert len(err.strip().splitlines()) == 1
    assert elapsed < 60.0  # a run of it takes minutes
    for words in (
        "1.2 million steps, more than simulator.max_steps = 500000",
        "the loop is stiff",
        "M(q)'s smallest eigenvalue along the trajectory is 1.08e-05 kg·m² "
        "(joint 'joint_7'; the model has no drives",
        "<drake:rotor_inertia>",
        "gains about 2.4 times smaller",
        f"simulator: {{integrator: {STIFF_SCHEME}}}",
        "--max-steps",
    ):
        assert words in err


def test_run_design_refuses_it_too():
    prepared = stiff_prepared()
    with pytest.raises(ScenarioError, match=r"design tan: a run of 5 s .* stiff"):
        run_design(prepared, "tan")
    # A short run fits the budget: the prediction follows the duration.
    assert predict_steps(prepared, "tan", 0.1).steps == pytest.approx(24_100, rel=0.01)


def test_a_runaway_adaptation_gain_is_refused_naming_gamma():
    """Γ = 1e8 on the paper arm ran for hours in steps of 1e-6 s (then to
    its budget, status failed); its loop is stiff through the adaptation,
    not M(q) against the gains, and the refusal says so."""
    text = (
        find_scenario("paper")
        .read_text()
        .replace("duration: 20.0", "duration: 1.0")
        .replace("Gamma: [5.0, 1.0, 1.0, 5.0, 1.0]", "Gamma: [1e8]")
    )
    prepared = prepare(parse_scenario(text + "simulator: {max_steps: 3000}\n"))
    with pytest.raises(ScenarioError, match="Cause: the adaptation") as refused:
        run_design(prepared, "tan")
    assert "a smaller controller.Gamma" in str(refused.value)
    assert "drives" not in str(refused.value)


def test_the_fastest_rate_is_the_damping_over_the_lightest_inertia():
    """The fast mode of M ë + D ė + K e = 0 with D² ≫ 4 M K is D/m: the
    prediction's rate against the hand-derived one."""
    p = predict_steps(stiff_prepared(), "tan")
    assert p.stiff and not p.drives
    np.testing.assert_allclose(p.fastest_rate, p.damping / p.mass_min, rtol=0.02)
    np.testing.assert_allclose(
        p.stable_step, 2.5127453266 / p.fastest_rate, rtol=0.02
    )  # RK3 on the real axis


@pytest.mark.slow
def test_predicted_steps_against_the_actual_on_the_stiff_arm():
    """Where stability sets the step, error-controlled RK3 takes the steps
    predicted to within 5 % (measured 1.3 % over 0.05 s, 0.4 % over 0.5 s)."""
    prepared = stiff_prepared(duration=0.05)
    predicted = predict_steps(prepared, "tan").steps
    result = run_design(prepared, "tan")
    assert result.status == "ok"
    np.testing.assert_allclose(result.steps, predicted, rtol=0.05)


@pytest.mark.parametrize("name", ["paper", "iiwa14"])
def test_predicted_steps_against_the_actual_on_a_shipped_scenario(name):
    """Where the events (1 ms) and the accuracy set the step, the prediction
    is the floor: the actual is 1 to 1.5 times it (measured 1.18 on paper,
    1.16–1.21 on the 7-dof arms)."""
    scenario = load_scenario(name)
    scenario.duration = 1.0
    prepared = prepare(scenario)
    prediction = predict_steps(prepared, "tan")
    assert prediction.at_least and not prediction.stiff
    steps = run_design(prepared, "tan").steps
    assert prediction.steps <= steps <= 1.5 * prediction.steps


@pytest.mark.parametrize("name", ["paper", "compare", "iiwa14", "panda"])
def test_no_shipped_scenario_is_refused_or_warned(name):
    for prediction in check_steps(prepare(load_scenario(name))):
        assert not prediction.refused and not prediction.warned
        assert prediction.fraction < 0.05


# ------------------------------------------------------------ the remedies


def test_remedy_drives_the_arm_with_drives_runs(tmp_path):
    prepared = stiff_prepared(duration=0.5, arm=with_drives(tmp_path))
    prediction = predict_steps(prepared, "tan")
    assert prediction.drives and not prediction.stiff
    assert prediction.mass_min > 0.9  # the reflected 1 kg m² on every joint
    result = run_design(prepared, "tan")
    assert result.status == "ok"
    assert prediction.steps <= result.steps <= 1.5 * prediction.steps


def test_remedy_smaller_gains_fit_the_budget_the_message_names():
    """With a budget of 10,000 steps a 0.1 s run (24,100) is refused, asking
    for gains about 2.4 times smaller; Kr from 5 to 0.5 takes the damping
    Kr + kn ρ1² + ρ2 from 6.63 to 2.13 (ρ2 = 1.44 is the model's): the run
    fits, and takes the steps predicted."""
    budget = "simulator: {max_steps: 10000}\n"
    with pytest.raises(ScenarioError, match=r"gains about 2\.4 times smaller"):
        check_steps(stiff_prepared(budget, duration=0.1))
    prepared = stiff_prepared(budget, duration=0.1, Kr=0.5)
    (prediction,) = check_steps(prepared)
    assert prediction.stiff and prediction.steps < 10_000
    result = run_design(prepared, "tan")
    assert result.status == "ok"
    np.testing.assert_allclose(result.steps, prediction.steps, rtol=0.05)


@pytest.mark.slow
def test_remedy_the_implicit_integrator_runs_the_jaco_like_loop():
    """Kr 60: the loop as fast as the issue's Jaco (5.7e6 1/s, RK3's stable
    step 0.44 µs, 11 million steps for 5 s) is refused; with radau3 the
    prediction is the 1 ms floor (a lower bound: the accuracy sets an
    A-stable step) and the run ends ok, every premise held, in 6,241 steps
    (measured)."""
    with pytest.raises(ScenarioError, match=r"about 11\.2 million steps"):
        check_steps(stiff_prepared(Kr=60.0))
    prepared = stiff_prepared(f"simulator: {{integrator: {STIFF_SCHEME}}}\n", Kr=60.0)
    (prediction,) = check_steps(prepared)
    assert prediction.stable_step == math.inf and prediction.at_least
    result = run_design(prepared, "tan")
    report = report_design(prepared, result)
    assert result.status == "ok" and report["theorem_conditions_hold"]
    assert prediction.steps <= result.steps < 11.2e6 / 100


def test_remedy_implicit_euler_runs_the_stiff_arm():
    """implicit_euler, first order: no stall, 3,058 steps for 0.1 s where RK3
    takes 24,100 (radau3 stalled there: 77,000)."""
    prepared = stiff_prepared("simulator: {integrator: implicit_euler}\n", duration=0.1)
    (prediction,) = check_steps(prepared)
    assert prediction.at_least
    result = run_design(prepared, "tan")
    assert result.status == "ok"
    assert prediction.steps <= result.steps < 24_100 / 3


def test_remedy_a_larger_budget_with_max_steps(tmp_path, capsys):
    path = tmp_path / "stiff.yaml"
    path.write_text(stiff_text(duration=0.02) + "simulator: {max_steps: 2000}\n")
    assert main(["check", str(path)]) == 2
    assert "more than simulator.max_steps = 2000" in capsys.readouterr().err
    # 4,840 steps predicted: under 40,000 but above 10 % of it, warned of.
    assert main(["run", str(path), "--max-steps", "40000"]) == 0
    captured = capsys.readouterr()
    assert "warning: tan: about 4,840 steps for 0.02 s (12.1% of" in captured.err
    assert WARN_FRACTION == 0.1


# ------------------------------------------------------------- --max-steps


def test_max_steps_refuses_a_run_whose_floor_passes_it(capsys):
    assert main(["run", "paper", "--duration", "0.5", "--max-steps", "100"]) == 2
    err = capsys.readouterr().err
    assert "more than simulator.max_steps = 100" in err
    assert main(["run", "paper", "--max-steps", "0"]) == 2
    assert "--max-steps = 0: must be >= 1" in capsys.readouterr().err


def test_max_steps_stops_a_runaway_run(tmp_path, capsys):
    """The budget given on the command line is the one the run stops at (a
    runaway initial velocity: not in the linearization at e = 0)."""
    path = tmp_path / "runaway.yaml"
    path.write_text(
        find_scenario("paper")
        .read_text()
        .replace("v: [0.0, 0.0]", "v: [1e6, 0]")
        .replace("duration: 20.0", "duration: 1.0")
    )
    assert main(["run", str(path), "--max-steps", "1500"]) in (0, 1)
    assert "simulator.max_steps = 1500 is spent" in capsys.readouterr().out
