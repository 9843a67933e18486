"""The a-priori certificate over an ``uncertainty:`` set, against V(0)
computed here arm by arm with Drake's mass matrix and the regressor's θ of
arms built independently (scaled spatial inertias, damping, a point mass
added by ``add_payload``): V̄(0) is never below any of them."""

import dataclasses
import itertools
import json
import subprocess
import sys

import numpy as np
import pytest
from pydrake.multibody.tree import SpatialInertia

from blf_drake import load_scenario, parse_scenario, prepare, run_design
from blf_drake.analysis.certificate import quadratic_box_bound
from blf_drake.model.arms import moving_bodies
from blf_drake.model.true_arm import add_payload, damped_joints
from blf_drake.scenario import ScenarioError, find_scenario, report_design
from blf_drake.scenario.uncertainty import certify_scenario, uncertainty_box
from blf_drake.systems.diagram import MakeRegressor


def with_uncertainty(name: str, section: str, **edits):
    """A shipped scenario with an ``uncertainty:`` section appended."""
    base = load_scenario(name)
    text = find_scenario(name).read_text()
    for old, new in edits.items():
        text = text.replace(old, new)
    s = parse_scenario(text + "\nuncertainty: " + section + "\n")
    s.name, s.folder = base.name, base.folder
    return s


def arm_context(plant, body_scales, damping=None, rotor_scales=None, payload=None):
    """A context of the arm: the massive moving bodies' inertias × scale,
    joint dampings set, rotor inertias × scale, then a point mass (mass, p)
    on the last moving body."""
    context = plant.CreateDefaultContext()
    massive = [b for b in moving_bodies(plant) if b.default_mass() > 0]
    for body, s in zip(massive, body_scales, strict=True):
        M = body.CalcSpatialInertiaInBodyFrame(context)
        body.SetSpatialInertiaInBodyFrame(
            context, SpatialInertia(s * M.get_mass(), M.get_com(), M.get_unit_inertia())
        )
    if damping is not None:
        for joint, d in zip(damped_joints(plant), damping, strict=True):
            joint.SetDampingVector(context, [d])
    if rotor_scales is not None:
        actuators = [
            plant.get_joint_actuator(i) for i in plant.GetJointActuatorIndices()
        ]
        for actuator, s in zip(actuators, rotor_scales, strict=True):
            actuator.SetRotorInertia(context, s * actuator.default_rotor_inertia())
    if payload is not None:
        mass, p = payload
        add_payload(plant, context, moving_bodies(plant)[-1], mass, p)
    return context


def lyapunov_at_start(prepared, design, context, e0, v0):
    """V(0) of eq. (25) for the arm in ``context``, from e(0) and v(0)."""
    plant = prepared.plant
    s = prepared.scenario
    Y = MakeRegressor(plant, s.regressor)
    qd0, qd_dot0, _ = prepared.trajectory.Eval(0.0)
    q0 = qd0 - e0
    plant.SetPositions(context, q0)
    M = plant.CalcMassMatrix(context)
    r0 = qd_dot0 - v0 + prepared.gains.alpha * e0
    theta_hat0 = s.theta_hat0_scale * Y.parameters(plant.CreateDefaultContext())
    tilde = Y.parameters(context) - theta_hat0
    return (
        0.5 * r0 @ M @ r0
        + prepared.designs[design].potential(e0)
        + 0.5 * tilde @ (tilde / prepared.gains.Gamma)
    )


def test_bound_covers_every_vertex_of_the_two_link_set():
    s = with_uncertainty(
        "paper",
        "{bodies: 0.3, damping: [4.0, 6.0], initial_error: 0.3, "
        "initial_velocity_error: 0.05}",
    )
    s.theta_hat0_scale = 1.0
    prepared = prepare(s)
    certificates = certify_scenario(prepared)
    Delta = prepared.Delta
    for design in ("log", "tan"):
        bound = certificates[design].V0_bound
        largest = 0.0
        for scales in itertools.product((0.7, 1.3), repeat=2):
            for damping in itertools.product((4.0, 6.0), repeat=2):
                context = arm_context(prepared.plant, scales, damping)
                for signs in itertools.product((-1.0, 1.0), repeat=2):
                    e0 = 0.3 * Delta * np.array(signs)
                    for dv in itertools.product((-0.05, 0.05), repeat=2):
                        V0 = lyapunov_at_start(
                            prepared, design, context, e0, prepared.v0 + dv
                        )
                        largest = max(largest, V0)
        assert largest <= bound
        # Every vertex enumerated: the bound is tight here.
        assert bound <= 1.01 * largest
        np.testing.assert_allclose(
            certificates[design].e_bound,
            prepared.designs[design].certified_bound(bound),
        )


def test_bound_covers_random_arms_of_a_seven_dof_set():
    s = with_uncertainty(
        "iiwa14",
        "{bodies: 0.3, rotor_inertia: 0.2, payload: {mass: [0.0, 2.0], position: "
        "[[-0.05, -0.05, 0.0], [0.05, 0.05, 0.1]]}, initial_error: 0.3}",
    )
    s.theta_hat0_scale = 1.0
    prepared = prepare(s)
    certificate = certify_scenario(prepared)["tan"]
    plant = prepared.plant
    rng = np.random.default_rng(7)
    n_bodies = len([b for b in moving_bodies(plant) if b.default_mass() > 0])
    n_rotors = len(list(plant.GetJointActuatorIndices()))
    largest = 0.0
    for _ in range(60):
        body_scales = rng.uniform(0.7, 1.3, n_bodies)
        rotor_scales = rng.uniform(0.8, 1.2, n_rotors)
        p = rng.uniform([-0.05, -0.05, 0.0], [0.05, 0.05, 0.1])
        context = arm_context(
            plant, body_scales, None, rotor_scales, (rng.uniform(0, 2), p)
        )
        e0 = rng.uniform(-0.3, 0.3, 7) * prepared.Delta
        largest = max(
            largest, lyapunov_at_start(prepared, "tan", context, e0, prepared.v0)
        )
    assert largest <= certificate.V0_bound
    assert certificate.parts["parameter"] >= certificate.parameter_sampled


def test_shor_bound_is_above_every_vertex_and_exact_when_separable():
    rng = np.random.default_rng(3)
    for K in (1, 3, 6):
        A = rng.normal(size=(K, K))
        Q = A @ A.T  # convex, as the parameter term is
        b = rng.normal(size=K)
        bound = quadratic_box_bound(0.7, b, Q).value
        z = np.array(list(itertools.product((-1.0, 1.0), repeat=K)))
        exact = np.max(0.7 + z @ b + np.einsum("ij,jk,ik->i", z, Q, z))
        assert bound >= exact
        assert bound <= 1.5 * exact
    d, b = np.array([1.0, 2.0, 0.5]), np.array([0.3, -1.0, 0.0])
    exact = 0.7 + np.sum(np.abs(b)) + np.sum(d)  # separable: each coordinate alone
    bound = quadratic_box_bound(0.7, b, np.diag(d)).value
    assert exact <= bound <= exact * (1 + 1e-6)


def test_run_reports_the_a_priori_bound_and_the_run_keeps_it():
    s = with_uncertainty("paper", "{bodies: 0.2, initial_error: 0.3}")
    s.duration = 2.0
    s.theta_hat0_scale = 1.0
    s.faults.true_theta_scale = [1.2, 0.8, 1.0, 1.0]
    prepared = prepare(s)
    report = report_design(prepared, run_design(prepared, "tan"))
    bound = np.asarray(report["a_priori_e_bound"])
    np.testing.assert_array_equal(bound, certify_scenario(prepared)["tan"].e_bound)
    peak = np.asarray(report["max_abs_e_over_delta"]) * prepared.Delta
    assert np.all(peak <= bound)
    const = report_design(prepared, run_design(prepared, "const"))
    assert const["a_priori_e_bound"] is None


def test_certificate_margin_fails_where_the_bound_reaches_the_cap():
    s = load_scenario("paper")
    s.duration = 1.0
    prepared = prepare(s)
    for design in ("log", "tan"):
        report = report_design(prepared, run_design(prepared, design))
        V0 = report["V_initial"]
        k, Delta = prepared.designs[design].k, prepared.Delta
        if design == "log":  # Δ √(1 − exp(−2 V(0)/k)), computed here
            ratio = np.sqrt(-np.expm1(-2.0 * V0 / k))
        else:
            ratio = np.sqrt(2 / np.pi * np.arctan(np.pi * V0 / (k * Delta**2)))
        at_cap = bool(np.any(ratio >= 1.0 - 1e-6))
        premise = report["premises"]["certificate_margin"]
        assert premise["holds"] is (not at_cap)
        if at_cap:
            assert report["theorem_conditions_hold"] is False
            assert "a larger k, θ̂(0) nearer θ or a larger Γ" in premise["detail"]
    assert at_cap is False  # tan leaves a margin on the paper scenario


@pytest.mark.parametrize(
    ("section", "message"),
    [
        ("{bodies: 1.2}", r"uncertainty.bodies = 1.2: must be a fraction in \[0, 1\)"),
        ("{bodies: {link_9: 0.1}}", "no moving body 'link_9'"),
        ("{damping: [0.5, 0.1]}", r"uncertainty.damping = \[0.5, 0.1\]: low is above"),
        ("{damping: [0.5]}", r"uncertainty.damping = \[0.5\]: must be \[low, high\]"),
        ("{rotor_inertia: -0.1}", "uncertainty.rotor_inertia = -0.1"),
        ("{payload: {mass: [1.0, 0.5]}}", "uncertainty.payload.mass"),
        (
            "{payload: {mass: [0, 1], position: [[0, 0, 0], [0.1, -0.1, 0]]}}",
            "uncertainty.payload.position",
        ),
        ("{payload: {body: nowhere, mass: [0, 1]}}", "no moving body 'nowhere'"),
        ("{payload: {position: [[0, 0, 0], [0, 0, 0]]}}", "give its mass"),
        ("{initial_error: 1.0}", "uncertainty.initial_error = 1.0"),
        ("{initial_velocity_error: -1}", "uncertainty.initial_velocity_error = -1"),
        # The paper's closed form has no term for a mass off the link's axis.
        (
            "{payload: {mass: [0.5, 1.0], position: [[0, 0.1, 0], [0, 0.2, 0]]}}",
            "the regressor 'paper' cannot represent every arm of the set",
        ),
    ],
)
def test_bad_sets_are_refused_before_anything_runs(section, message):
    with pytest.raises(ScenarioError, match=message):
        prepare(with_uncertainty("paper", section))


def test_certify_command_line(tmp_path):
    path = tmp_path / "paper_set.yaml"
    text = find_scenario("paper").read_text()
    path.write_text(text + "\nuncertainty: {bodies: 0.2, initial_error: 0.3}\n")
    out = tmp_path / "certificate.json"
    command = [sys.executable, "-m", "blf_drake", "certify"]
    done = subprocess.run(
        [*command, str(path), "--json", str(out)], capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    report = json.loads(out.read_text())
    assert set(report["designs"]) == {"log", "tan"}
    for entry in report["designs"].values():
        keys = {"a_priori_e_bound", "V0_bound", "V0_bound_parts", "proven", "sampled"}
        assert keys <= set(entry)
        parts = entry["V0_bound_parts"]
        assert entry["V0_bound"] == pytest.approx(sum(parts.values()), rel=1e-12)
    refused = subprocess.run([*command, "paper"], capture_output=True, text=True)
    assert refused.returncode == 2
    assert refused.stderr.count("\n") == 1
    assert "no uncertainty: section" in refused.stderr


def test_box_is_affine_in_its_coordinates():
    prepared = prepare(
        with_uncertainty("iiwa14", "{bodies: 0.3, rotor_inertia: 0.2}")
    )
    box = uncertainty_box(prepared, prepared.scenario.uncertainty)
    Y = MakeRegressor(prepared.plant, prepared.scenario.regressor)
    theta_c, D = box.theta_affine(Y)
    rng = np.random.default_rng(0)
    bodies = [c for c in box.coordinates if c.kind == "body"]
    for _ in range(3):
        x = rng.uniform(box.low, box.high)
        context = arm_context(prepared.plant, x[: len(bodies)], None, x[len(bodies) :])
        np.testing.assert_allclose(
            theta_c + D @ (x - box.centre),
            Y.parameters(context),
            rtol=1e-12,
            atol=1e-12,
        )


def test_sweep_draws_from_the_set_and_each_run_starts_below_the_bound():
    from blf_drake.sweep.monte_carlo import draw_run, run_sweep
    from blf_drake.sweep.summary import summarize

    s = with_uncertainty(
        "paper",
        "{bodies: 0.2, damping: [4.0, 6.0], initial_error: 0.3, "
        "initial_velocity_error: 0.02}",
    )
    s.theta_hat0_scale = 1.0
    s.duration = 0.5
    prepared = prepare(s)
    Delta = prepared.Delta
    for run in range(20):
        _, draws = draw_run(s, 3, run, prepared)
        scales = np.asarray(draws["true_theta_scale"])
        assert np.all((scales[:2] >= 0.8) & (scales[:2] <= 1.2))
        np.testing.assert_array_equal(scales[2:], 1.0)  # damping is set, not scaled
        assert all(4.0 <= d <= 6.0 for d in draws["true_damping"])
        assert np.all(np.abs(draws["e0"]) <= 0.3 * Delta)
        assert np.all(np.abs(np.asarray(draws["v0"]) - prepared.v0) <= 0.02)
    s.sweep.vertices = True
    _, draws = draw_run(s, 3, 0, prepared)
    assert set(np.round(draws["true_theta_scale"][:2], 12)) <= {0.8, 1.2}
    assert set(draws["true_damping"]) <= {4.0, 6.0}
    np.testing.assert_allclose(np.abs(draws["e0"]), 0.3 * Delta)
    s.sweep.vertices = False

    certificate = certify_scenario(prepared)["tan"]
    records = run_sweep(s, 4, seed=3, designs=["tan"])
    for record in records:
        report = record["report"]
        # V(0) of the run, computed with the arm drawn, is inside the bound.
        assert report["V_initial"] <= certificate.V0_bound
        np.testing.assert_array_equal(report["a_priori_e_bound"], certificate.e_bound)
    (summary,) = summarize(records, ["tan"], Delta)
    assert summary.a_priori_runs == 4
    assert summary.a_priori_exceeded == 0


def test_true_damping_and_payload_body_reach_the_true_arm():
    s = load_scenario("iiwa14")
    s.faults.true_damping = [0.1 * (i + 1) for i in range(7)]
    s.faults.payload.mass = 1.5
    s.faults.payload.body = "link_5"
    prepared = prepare(s)
    (_, context), = prepared.true_segments()
    plant = prepared.plant
    for joint, d in zip(damped_joints(plant), s.faults.true_damping, strict=True):
        np.testing.assert_allclose(joint.GetDampingVector(context), [d])
    body = plant.GetBodyByName("link_5")
    nominal = body.default_mass()
    assert body.get_mass(context) == pytest.approx(nominal + 1.5)
    s.faults.payload.body = "link_99"
    with pytest.raises(ScenarioError, match=r"faults.payload.body: no moving body"):
        prepare(s)
    s.faults.payload.body = ""
    s.faults.true_damping = [0.1]
    with pytest.raises(ScenarioError, match=r"faults.true_damping = .*one value per"):
        prepare(s)


def test_rho_over_the_set_fails_with_too_small_constants():
    from blf_drake.analysis.chi_bound import check_rho_over

    s = with_uncertainty("paper", "{bodies: 0.2, initial_error: 0.3}")
    s.theta_hat0_scale = 1.0
    prepared = prepare(s)
    box = uncertainty_box(prepared, s.uncertainty)
    arms = box.physical_corners(3)
    certificate = certify_scenario(prepared)["tan"]
    assert certificate.rho is not None
    args = (prepared.trajectory,)
    for rho, holds in (((1e-3, 0.0), False), ((1e4, 0.0), True)):
        gains = dataclasses.replace(prepared.gains, rho1=rho, rho2=rho)
        check = check_rho_over(
            prepared.plant, arms, *args, gains, certificate.e_bound,
            certificate.V0_bound, 1.0, states=100,
        )
        assert check.holds is holds
        # r_max from ½ λmin(M) r² ≤ V̄: the arm's M is ≥ its least eigenvalue.
        assert check.r_max == pytest.approx(
            np.sqrt(2 * certificate.V0_bound / check.least_mass_eigenvalue)
        )


def test_design_keeps_the_set_and_reports_its_bound(tmp_path, monkeypatch):
    from blf_drake.design import gains as design
    from blf_drake.design.report import result_json
    from blf_drake.design.scenario_file import write_scenario

    monkeypatch.setattr(design, "C_GRID", np.logspace(0.0, 3.0, 5))
    source = tmp_path / "paper_set.yaml"
    source.write_text(
        find_scenario("paper").read_text().replace(
            "theta_hat0_scale: 0.0", "theta_hat0_scale: 1.0"
        )
        + "\nuncertainty: {bodies: {link_1: 0.2}, initial_error: 0.3}\n"
    )
    result = design.design_gains(load_scenario(str(source)))
    out = tmp_path / "designed.yaml"
    write_scenario(result, out)
    again = prepare(load_scenario(str(out)))
    assert again.scenario.uncertainty == load_scenario(str(source)).uncertainty
    a_priori = result_json(result)["a_priori"]
    for name in ("log", "tan"):
        expected = certify_scenario(again)[name]
        assert a_priori[name]["V0_bound"] == pytest.approx(expected.V0_bound, rel=1e-9)
        np.testing.assert_allclose(a_priori[name]["a_priori_e_bound"], expected.e_bound)


def test_directives_arm_gets_the_certificate_of_its_file():
    section = (
        "{bodies: {link_2: 0.3, link_4: 0.2}, rotor_inertia: 0.1, payload: "
        "{body: link_7, mass: [0.0, 1.0], position: [[0, 0, 0], [0, 0, 0.1]]}, "
        "initial_error: 0.2}"
    )
    by_file = with_uncertainty("iiwa14", section)
    by_directives = with_uncertainty(
        "iiwa14",
        section,
        **{
            "arm: iiwa14": "directives:\n- add_model: {name: iiwa, file: "
            "package://blf_drake/iiwa14.urdf}"
        },
    )
    assert by_directives.directives and not by_directives.arm
    a = certify_scenario(prepare(by_file))["tan"]
    b = certify_scenario(prepare(by_directives))["tan"]
    assert a.V0_bound == pytest.approx(b.V0_bound, rel=1e-9)
    np.testing.assert_allclose(a.e_bound, b.e_bound, rtol=1e-9)


def test_design_scales_gamma_to_shrink_the_a_priori_bound(tmp_path, monkeypatch):
    """Γ × γ divides the parameter term's bound by γ (homogeneous), and the
    designer takes the largest γ whose loop RK2 still steps at twice the
    run's largest step: the a-priori bound of the written scenario is the
    one predicted, and below the bound at γ = 1."""
    from blf_drake.design import adaptation, linearization
    from blf_drake.design import gains as design
    from blf_drake.design.scenario_file import write_scenario
    from blf_drake.law.control_law import robust_gain

    monkeypatch.setattr(design, "C_GRID", np.logspace(0.0, 3.0, 5))
    source = tmp_path / "paper_set.yaml"
    source.write_text(
        find_scenario("paper").read_text().replace(
            "theta_hat0_scale: 0.0", "theta_hat0_scale: 1.0"
        )
        + "\nuncertainty: {bodies: 0.2, initial_error: 0.3}\n"
    )
    result = design.design_gains(load_scenario(str(source)))
    (note,) = [n for n in result.notes if n.startswith("Gamma × ")]
    scale = float(note.split()[2])
    assert scale > 1.0
    Gamma = load_scenario(str(source)).controller.Gamma
    designed = result.scenario.controller.Gamma
    np.testing.assert_allclose(designed, scale * np.array(Gamma))
    out = tmp_path / "designed.yaml"
    write_scenario(result, out)
    again = prepare(load_scenario(str(out)))
    # The bound of the written scenario, certified afresh, is the one chosen,
    # and the next scale tried would make RK2's stable step too short.
    g = again.gains
    D = linearization.damping(g.Kr, robust_gain(g, np.zeros(2)))
    samples = linearization.loop_samples(again)
    floor = adaptation.STEP_MARGIN * again.scenario.simulator.max_step_size

    def rk2_step(samples):
        return min(
            linearization.rk2_max_step(
                samples, D, again.designs[n].gain_at_zero(), g.alpha
            )
            for n in ("log", "tan")
        )

    assert rk2_step(samples) >= floor * (1 - 1e-9)
    scales = adaptation.GAMMA_SCALES
    if scale < scales[-1]:
        following = scales[scales.index(scale) + 1] / scale
        assert rk2_step(adaptation.scaled_samples(samples, following)) < floor
    worst = max(
        float(np.max(certify_scenario(again)[n].e_bound / again.Delta))
        for n in ("log", "tan")
    )
    at_one = dataclasses.replace(again.gains, Gamma=again.gains.Gamma / scale)
    base = certify_scenario(dataclasses.replace(again, gains=at_one, _certificates={}))
    worst_at_one = max(
        float(np.max(base[n].e_bound / again.Delta)) for n in ("log", "tan")
    )
    assert worst < worst_at_one
