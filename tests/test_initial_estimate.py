"""θ̂(0) from an identification file: read into the scenario's regressor and
the controller, refused where it does not fit, and V(0)'s parameter term
reported (checked against the run's own V(0))."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from identification_logs import make_log, make_plant, true_arm

from blf_drake.analysis.certificate import ellipsoid_parameter_term
from blf_drake.identification.identify import identify
from blf_drake.model.full_parameters import write_full_parameters
from blf_drake.model.regressor import JointTorqueRegressor
from blf_drake.scenario import (
    ScenarioError,
    build_loop,
    load_scenario,
    prepare,
    report_design,
    run_design,
)
from blf_drake.systems.diagram import MakeRegressor


@pytest.fixture(scope="module")
def two_link_identification(tmp_path_factory):
    """An identification file of the two-link arm (a drawn true arm)."""
    rng = np.random.default_rng(40)
    plant = make_plant("two_link_direct_drive")
    context = true_arm(plant, rng, payload=0.5)
    result = identify([make_log(plant, context, rng, duration=20.0)], plant)
    path = tmp_path_factory.mktemp("ident") / "ident.json"
    path.write_text(json.dumps(result.json()))
    return path, result


def paper_with(path: Path, **changes):
    s = load_scenario("paper")
    s.folder = str(path.parent)
    s.theta_hat0 = path.name
    s.duration = 0.5
    for key, value in changes.items():
        setattr(s, key, value)
    return s


def test_theta_hat0_is_the_identified_arm_read_by_the_scenarios_regressor(
    two_link_identification,
):
    path, result = two_link_identification
    prepared = prepare(paper_with(path))
    plant = prepared.plant
    context = plant.CreateDefaultContext()
    write_full_parameters(plant, context, result.theta_full)
    expected = MakeRegressor(plant, "paper").parameters(context)
    np.testing.assert_allclose(prepared.theta_hat0, expected, rtol=1e-12)
    # The controller of the loop starts there.
    loop = build_loop(prepared, "tan")
    controller = loop.controller
    state = (
        controller.GetMyContextFromRoot(loop.diagram.CreateDefaultContext())
        .get_continuous_state_vector()
        .CopyToVector()
    )
    np.testing.assert_allclose(state, expected, rtol=1e-12)


def test_the_reported_parameter_term_is_the_runs_own_v0_less_the_rest(
    two_link_identification,
):
    path, _ = two_link_identification
    prepared = prepare(paper_with(path))
    result = run_design(prepared, "tan")
    report = report_design(prepared, result)
    terms = report["V0_parameter_term"]
    assert set(terms) == {"identified", "zero", "nominal"}
    # V(0) of the run = ½ r0ᵀ M(q0) r0 + barrier + ½ θ̃ᵀΓ⁻¹θ̃, independently.
    plant = prepared.plant
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, prepared.q0)
    qd0, qd_dot0, _ = prepared.trajectory.Eval(0.0)
    e0 = qd0 - prepared.q0
    r0 = qd_dot0 - prepared.v0 + prepared.gains.alpha * e0
    kinetic = 0.5 * r0 @ plant.CalcMassMatrix(context) @ r0
    barrier = float(prepared.designs["tan"].potential(e0))
    assert result.V_initial == pytest.approx(
        kinetic + barrier + terms["identified"], rel=1e-9
    )
    # Identifying a drawn arm beats starting from zero by far.
    assert terms["identified"] < 1e-2 * terms["zero"]


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"theta_hat0_scale": 0.5}, r"theta_hat0_scale = 0.5: θ̂\(0\) comes from"),
        ({"theta_hat0": "missing.json"}, r"theta_hat0 = '.*missing.json': no such"),
    ],
)
def test_conflicting_or_missing_identifications_are_refused(
    two_link_identification, changes, message
):
    path, _ = two_link_identification
    with pytest.raises(ScenarioError, match=message):
        prepare(paper_with(path, **changes))


def test_an_identification_of_another_arm_is_refused(two_link_identification):
    path, _ = two_link_identification
    s = load_scenario("iiwa14")
    s.folder, s.theta_hat0 = str(path.parent), path.name
    with pytest.raises(ScenarioError, match=r"theta_hat0 = .*identified on another"):
        prepare(s)


def test_a_sweep_range_of_theta_hat0_scale_is_refused(two_link_identification):
    path, _ = two_link_identification
    s = paper_with(path)
    s.sweep = dataclasses.replace(s.sweep, theta_hat0_scale=[0.0, 1.0])
    with pytest.raises(ScenarioError, match=r"sweep.theta_hat0_scale = \[0.0, 1.0\]"):
        prepare(s)


def test_the_ellipsoid_bound_covers_its_boundary_points():
    rng = np.random.default_rng(41)
    r = 6
    A = rng.normal(size=(r, r))
    shape = A @ A.T
    centre, start = rng.normal(size=r), rng.normal(size=r)
    Gamma = rng.uniform(0.5, 5.0, r)
    bound = ellipsoid_parameter_term(centre, shape, start, Gamma)
    L = np.linalg.cholesky(shape)
    u = rng.normal(size=(20000, r))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    points = centre + u @ L.T
    values = 0.5 * np.sum((points - start) ** 2 / Gamma, axis=1)
    assert values.max() <= bound
    # and is not loose by more than the triangle inequality allows (≤ 2x here).
    assert bound < 2.0 * values.max()


def test_full_regressor_reads_every_full_parameter(two_link_identification):
    path, result = two_link_identification
    s = paper_with(path, regressor="automatic")
    s.controller.Gamma = [1.0]
    prepared = prepare(s)
    np.testing.assert_allclose(prepared.theta_hat0, result.theta_full, rtol=1e-12)
    assert JointTorqueRegressor(prepared.plant).full_parameter_names == (
        result.full.full_parameter_names
    )


def test_the_certificate_uses_the_identifications_ellipsoid(two_link_identification):
    """With ``uncertainty: identified:`` the parameter term is bounded over
    the ellipsoid too; it is far below the box's from θ̂(0) = 0, it is
    said to rest on the ellipsoid, and it bounds the term at the truth."""
    from blf_drake.scenario.schema import UncertaintyConfig
    from blf_drake.scenario.uncertainty import (
        certify_scenario,
        parameter_term_from_zero,
    )

    path, result = two_link_identification
    s = paper_with(path, regressor="automatic_base", theta_hat0="")
    s.controller.Gamma = [1.0]
    s.uncertainty = UncertaintyConfig(bodies=0.3, identified=path.name)
    prepared = prepare(s)
    certificate = certify_scenario(prepared)["tan"]
    term = certificate.parts["parameter"]
    assert term < 1e-2 * parameter_term_from_zero(prepared)
    assert any("ellipsoid" in line for line in certificate.sampled)
    # The drawn true arm of the identification lies in it: its term is below.
    rng = np.random.default_rng(40)  # the fixture's draw, made again
    plant = make_plant("two_link_direct_drive")
    truth = result.base.theta_map @ JointTorqueRegressor(plant).parameters(
        true_arm(plant, rng, payload=0.5)
    )
    start = prepared.theta_hat0
    assert 0.5 * (truth - start) @ (truth - start) <= term
