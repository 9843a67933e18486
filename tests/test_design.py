"""`python -m blf_drake design`: the loop model against closed forms, the
JSON contract, the written scenario, short runs of the designed gains, and
bad input refused in one line.

One design of the paper scenario (2 s, a coarser scan) is shared by the
module; the rest builds no arm or fails before the scan.
"""

import argparse
import json
import math
from pathlib import Path

import numpy as np
import pytest
from certified import assert_premises

from blf_drake.cli.arguments import add_design_arguments
from blf_drake.cli.design_command import design_command
from blf_drake.design import gains as design
from blf_drake.design import linearization
from blf_drake.design.gains import design_gains
from blf_drake.design.load import Load, holding_gain, peak_error
from blf_drake.design.report import CONTRACT_KEYS
from blf_drake.law.barriers import make_gain_design
from blf_drake.law.control_law import gain_condition_margin
from blf_drake.model.arms import find_model
from blf_drake.scenario import (
    ScenarioError,
    find_scenario,
    load_scenario,
    prepare,
    report_design,
    run_design,
)
from blf_drake.scenario.schema import ControllerConfig
from blf_drake.scenario.shape import yaml_fields

#: A coarser scan than the default (41 points) keeps the shared design short.
TEST_GRID = np.logspace(-1.0, 4.0, 16)
PAPER = find_scenario("paper").read_text()


def write_paper_variant(folder: Path, replace: dict[str, str] | None = None) -> Path:
    """The paper scenario, 2 s, with its arm as a model file one folder up."""
    models = folder / "models"
    models.mkdir(parents=True, exist_ok=True)
    urdf = find_model("two_link_direct_drive").read_text()
    (models / "arm.urdf").write_text(urdf)
    text = PAPER.replace("arm: two_link_direct_drive", "arm: ../models/arm.urdf")
    text = text.replace("duration: 20.0", "duration: 2.0")
    for old, new in (replace or {}).items():
        assert old in text
        text = text.replace(old, new)
    path = folder / "scenarios" / "variant.yaml"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def design_args(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    add_design_arguments(parser)
    return parser.parse_args(list(argv))


@pytest.fixture(scope="module")
def designed(tmp_path_factory):
    """The design command on the paper variant: its JSON and written file."""
    folder = tmp_path_factory.mktemp("design")
    source = write_paper_variant(folder)
    out = folder / "out"
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(design, "C_GRID", TEST_GRID)
        status = design_command(
            design_args(
                str(source),
                "--write",
                str(out / "designed.yaml"),
                "--json",
                str(out / "report.json"),
                "--plots",
                str(out / "plots"),
            )
        )
    assert status == 0
    return {
        "json": json.loads((out / "report.json").read_text()),
        "yaml": out / "designed.yaml",
        "plots": out / "plots",
    }


# ----------------------------------------------------------- the loop model


def one_dof(m: float, alpha: float = 0.0, Yd=None) -> linearization.LoopSamples:
    """One frozen sample of a 1-dof arm m q̈ = τ (a double integrator)."""
    Ys = np.zeros((1, 0)) if Yd is None else np.array([[Yd]])
    return linearization.LoopSamples(
        times=np.zeros(1),
        M=np.array([[[m]]]),
        Ys=(Ys,),
        arm=np.array([[[0.0, 1.0], [0.0, 0.0]]]),
        coriolis=np.zeros(1),
        tau=np.zeros((1, 1)),
        Yd0=np.zeros((1, 0)),
        theta=np.zeros(0),
    )


@pytest.mark.parametrize("Ke0", [0.0, 30.0, 5000.0])  # none, overdamped, under
def test_one_dof_rates_are_the_largest_roots_of_their_pencils(Ke0):
    """The law's blocks: m s² + (d + m α) s + (Ke0 + d α) = 0 (the issue's
    pencil). The arm m q̈ = τ linearized: there χ = M(qd'' + α ė) − Yd θ =
    m α ė is not zero and cancels the m α s, so m s² + d s + (Ke0 + d α) = 0."""
    m, d, alpha = 0.5, 20.0, 2.0
    model = np.roots([m, d + m * alpha, Ke0 + d * alpha])
    arm = np.roots([m, d, Ke0 + d * alpha])
    if Ke0 == 0.0:  # the pencil factors: s = −α and s = −d/m
        np.testing.assert_allclose(sorted(-model.real), sorted([alpha, d / m]))
    samples = one_dof(m)
    D, K, a = np.array([[d]]), np.array([Ke0]), np.array([alpha])
    np.testing.assert_allclose(
        linearization.model_rate(samples, D, K, a), np.max(np.abs(model))
    )
    np.testing.assert_allclose(
        linearization.linearized_rates(samples, D, K, a), [np.max(np.abs(arm))]
    )


def test_adaptation_adds_the_oscillator_of_yd_gamma_ydT():
    """With Ke0 = 0, d = 0 the r-loop and θ̃ form m ṙ = Y c, ċ = −Y r:
    s = ±i Y/√m, |s| = Y/√m (and s = −α from e)."""
    m, Y = 2.0, 6.0
    samples = one_dof(m, Yd=Y)
    rate = linearization.model_rate(
        samples, np.zeros((1, 1)), np.zeros(1), np.array([0.1])
    )
    np.testing.assert_allclose(rate, Y / math.sqrt(m))


def test_rk2_stable_step_on_and_off_the_real_axis():
    np.testing.assert_allclose(linearization.rk2_stable_step(np.array([-4.0])), 0.5)

    def growth(z):
        return abs(1.0 + z + z * z / 2.0)

    for angle, shorter in ((0.6, True), (0.8, False)):  # the region is an oval
        lam = 10.0 * np.exp(1j * angle * np.pi)
        h = linearization.rk2_stable_step(np.array([lam, np.conj(lam)]))
        assert (h < 2.0 / abs(lam)) == shorter
        np.testing.assert_allclose(growth(h * lam), 1.0)
        assert growth(0.99 * h * lam) < 1.0 < growth(1.01 * h * lam)
    assert linearization.rk2_stable_step(np.array([5j, -5j])) == 0.0


def test_sample_period_of_a_damped_integrator_is_2m_over_d():
    """Held τ = −d ė on m ë: ė[k+1] = (1 − T d/m) ė[k], stable to T = 2m/d —
    the rule 2 λmin(M)/(Kr + kn ρ1² + ρ2) the paper scenario measured."""
    m, d = 0.3, 12.0
    samples = one_dof(m)
    D = np.array([[d]])
    period = linearization.sample_period(samples, D, np.zeros(1), np.zeros(1))
    np.testing.assert_allclose(period, 2.0 * m / d, rtol=2e-3)
    np.testing.assert_allclose(linearization.sample_period_rule(samples, D), 2 * m / d)


def test_expm_of_a_rotation():
    w, t = 3.0, 0.7
    np.testing.assert_allclose(
        linearization.expm(np.array([[0.0, -w], [w, 0.0]]) * t),
        [[np.cos(w * t), -np.sin(w * t)], [np.sin(w * t), np.cos(w * t)]],
        atol=1e-13,
    )


@pytest.fixture(scope="module")
def paper_samples():
    prepared = prepare(load_scenario("paper"))
    return prepared, linearization.loop_samples(prepared, 11)


def test_arm_jacobian_at_rest_is_minus_m_inverse_damping(paper_samples):
    """At t = 0 the sine ramp is at rest (qd' = 0): ∂v'/∂v = −M⁻¹ Fd, Fd the
    URDF's joint damping (5.3, 1.1), the only term linear in v there."""
    _, samples = paper_samples
    expected = -np.linalg.solve(samples.M[0], np.diag([5.3, 1.1]))
    np.testing.assert_allclose(samples.arm[0][2:, 2:], expected, rtol=1e-6)


@pytest.mark.parametrize("Ke0", [1.0, 60.0, 3000.0])
def test_rate_bound_covers_the_arms_own_linearization(paper_samples, Ke0):
    prepared, samples = paper_samples
    g = prepared.gains
    D = linearization.damping(g.Kr, g.kn * g.rho1[0] ** 2 + g.rho2[0])
    K = np.full(2, Ke0)
    real = np.max(linearization.linearized_rates(samples, D, K, g.alpha))
    bound = linearization.rate_bound(samples, D, K, g.alpha, g.rho1[0], g.rho2[0])
    assert real <= bound


@pytest.mark.parametrize("name", ["log", "tan"])
def test_holding_gain_stops_the_error_at_hold(name):
    """The least Ke(0) of the energy balance, fed back, stops |e| at hold Δ."""
    Delta = np.array([0.03, 0.05])
    load = Load(
        torque=np.array([20.0, 3.0]),
        e0=np.array([[0.027, 0.045], [0.01, 0.01]]),
        speed=np.array([0.0, 0.2]),
        inertia=np.array([1.0, 0.4]),
        hold=0.95,
    )
    D_alpha = np.array([40.0, 40.0])
    unit = make_gain_design(name, np.ones(2), Delta)
    unit = make_gain_design(name, 1.0 / unit.gain_at_zero(), Delta)
    least = holding_gain(unit, D_alpha, load)
    held = make_gain_design(name, least / unit.gain_at_zero() * unit.k, Delta)
    np.testing.assert_allclose(peak_error(held, D_alpha, load), 0.95, rtol=1e-6)


# ------------------------------------------------------- the design itself


def test_json_has_the_contract_keys(designed):
    report = designed["json"]
    controller_keys = set(yaml_fields(ControllerConfig))
    for section in ("designs", "given"):
        assert set(report[section]) == {"log", "tan"}
        for name, entry in report[section].items():
            assert set(CONTRACT_KEYS) <= set(entry)
            assert set(entry["gains"]) <= controller_keys
            assert set(entry["gains"]["designs"]) == {name}
            assert len(entry["certified_e_bound"]) == 2
            assert isinstance(entry["conditions_hold"], bool)
            for key in ("fastest_rate", "rk2_max_step", "predicted_sample_period"):
                assert entry[key] > 0


def test_designed_loop_is_slower_than_the_hand_tuned_one(designed):
    report = designed["json"]
    for name in ("log", "tan"):
        mine, given = report["designs"][name], report["given"][name]
        assert mine["conditions_hold"] and given["conditions_hold"]
        assert mine["fastest_rate"] < given["fastest_rate"]
        assert mine["rk2_max_step"] > given["rk2_max_step"]


def test_written_scenario_loads_unchanged_with_the_margin(designed):
    prepared = prepare(load_scenario(str(designed["yaml"])))
    report = designed["json"]
    margin = report["margin"]
    assert prepared.scenario.controller.rho == "auto"
    for name in ("log", "tan"):
        gains = report["designs"][name]["gains"]
        assert prepared.gains.kn == gains["kn"]
        np.testing.assert_array_equal(
            prepared.designs[name].k, gains["designs"][name]["k"]
        )
        Ke0 = prepared.designs[name].gain_at_zero()
        lam = float(np.min(Ke0 * prepared.gains.alpha))
        assert gain_condition_margin(prepared.gains, Ke0) >= margin * lam * (1 - 1e-12)
    text = designed["yaml"].read_text()
    assert "(eq. 31)" in text and "(eq. 17)" in text  # each value says why


def test_plots_are_written(designed):
    names = sorted(p.name for p in designed["plots"].iterdir())
    assert names == ["variant_design_log.png", "variant_design_tan.png"]


@pytest.mark.parametrize("name", ["log", "tan"])
def test_designed_runs_keep_the_bound_with_the_theorem(designed, name):
    """A physical check of the design: a short run of each barrier design
    keeps |e_i| < Δ_i with the theorem's premises holding and V decreasing."""
    prepared = prepare(load_scenario(str(designed["yaml"])))
    report = report_design(prepared, run_design(prepared, name, 1.0))
    assert report["status"] == "ok" and not report["violated"]
    assert_premises(report, prepared, name)
    assert report["max_Vdot"] < 0.0


def test_design_from_python_with_defaults_for_alpha_and_kr(tmp_path, monkeypatch):
    """design_gains takes a PreparedScenario or a Scenario; α, Kr absent are
    chosen from the trajectory and said so."""
    monkeypatch.setattr(design, "C_GRID", np.logspace(0.0, 3.0, 5))
    source = write_paper_variant(tmp_path)
    scenario = load_scenario(str(source))
    scenario.controller.alpha, scenario.controller.Kr = [], []
    result = design_gains(scenario)
    assert any("not given" in note for note in result.notes)
    assert all(x > 0 for x in result.scenario.controller.Kr)
    assert result.given == {"log": None, "tan": None}
    again = design_gains(prepare(load_scenario(str(source))))
    assert again.given["tan"] is not None


# -------------------------------------------------------------- bad input


TORQUE_LIMITS = '<dynamics damping="{d}"/>\n    <limit effort="{e}" velocity="100"/>'


@pytest.mark.parametrize(
    ("replace", "urdf", "match"),
    [
        (
            {"theta_hat0_scale: 0.0": "sweep: {initial_error: 1.2}"},
            None,
            r"controller.Delta = \[0.1, 0.1\] is not larger than the initial-error",
        ),
        ({"alpha: [2.0, 2.0]": "alpha: [2.0, -1.0]"}, None, r"controller.alpha .* > 0"),
        ({"Kr: [1.0, 1.0]": "Kr: [0.0, 1.0]"}, None, r"controller.Kr .* > 0"),
        # Gravity in the arm's plane, which the paper's regressor has no term for.
        ({}, {'xyz="0 0 1"': 'xyz="0 1 0"'}, r"cannot be bounded"),
        (
            {},
            {
                '<dynamics damping="5.3"/>': TORQUE_LIMITS.format(d=5.3, e=2.0),
                '<dynamics damping="1.1"/>': TORQUE_LIMITS.format(d=1.1, e=2.0),
            },
            r"no feasible gains: the trajectory alone needs \|τ_1\| = 6.\d+ N·m",
        ),
        (
            {},
            {
                '<dynamics damping="5.3"/>': TORQUE_LIMITS.format(d=5.3, e=7.0),
                '<dynamics damping="1.1"/>': TORQUE_LIMITS.format(d=1.1, e=1.6),
            },
            r"no feasible gains: at the largest initial error .* joint 'joint_2'",
        ),
    ],
    ids=["Delta", "alpha", "Kr", "chi", "effort-trajectory", "effort-initial"],
)
def test_bad_input_is_one_line_naming_the_cause(
    tmp_path, monkeypatch, replace, urdf, match
):
    monkeypatch.setattr(design, "C_GRID", np.logspace(-1.0, 4.0, 6))
    source = write_paper_variant(tmp_path, replace)
    if urdf:
        model = tmp_path / "models" / "arm.urdf"
        text = model.read_text()
        for old, new in urdf.items():
            text = text.replace(old, new)
        model.write_text(text)
    with pytest.raises(ScenarioError, match=match) as error:
        design_gains(load_scenario(str(source)))
    assert "\n" not in str(error.value)


def test_unwritable_output_refused_before_anything_runs(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    with pytest.raises(ScenarioError, match=r"--write .* is a file, not a folder"):
        design_command(design_args("paper", "--write", str(blocker / "out.yaml")))
    with pytest.raises(ScenarioError, match=r"--plots .* is a file, not a folder"):
        design_command(design_args("paper", "--plots", str(blocker)))


def test_the_command_line_has_the_design_command(capsys):
    from blf_drake.cli.main import main

    assert main(["design", "no_such_scenario"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no such file nor shipped scenario" in err[0]
    with pytest.raises(SystemExit):
        main(["design", "--help"])
    assert "--write OUT.yaml" in capsys.readouterr().out


def test_a_design_failing_its_own_conditions_is_not_written(
    tmp_path, monkeypatch, capsys
):
    """With the effort limits ignored the designed τ(0) exceeds them: the
    designer's own ``effort`` condition fails, so ``--write`` writes nothing
    (status 1) unless ``--write-failing`` says to."""
    monkeypatch.setattr(design, "C_GRID", np.logspace(-1.0, 4.0, 6))
    source = write_paper_variant(tmp_path)
    model = tmp_path / "models" / "arm.urdf"
    text = model.read_text()
    for d, e in ((5.3, 7.0), (1.1, 1.6)):
        text = text.replace(
            f'<dynamics damping="{d}"/>', TORQUE_LIMITS.format(d=d, e=e)
        )
    model.write_text(text)
    out = tmp_path / "designed.yaml"
    argv = [str(source), "--write", str(out), "--ignore-effort-limits"]
    assert design_command(design_args(*argv)) == 1
    assert not out.exists()
    err = capsys.readouterr().err
    assert "fails the designer's own effort" in err
    assert "not written" in err
    assert design_command(design_args(*argv, "--write-failing")) == 0
    assert load_scenario(str(out)).controller.designs["tan"].k
