"""χ of eq. (chi), the estimate of ρ1, ρ2, and the theorem check on a run."""

import numpy as np
import pytest

from blf_drake.analysis.chi_bound import estimate_rho
from blf_drake.model.dynamics import uncertain_dynamics
from blf_drake.model.trajectories import SineRamp
from blf_drake.scenario import (
    find_scenario,
    load_scenario,
    parse_scenario,
    prepare,
    report_design,
    run_design,
)

P1, P2, P3 = 3.473, 0.196, 0.242
FD = np.diag([5.3, 1.1])
ALPHA = np.array([2.0, 2.0])


def paper_M(q):
    c2 = np.cos(q[1])
    return np.array([[P1 + 2 * P3 * c2, P2 + P3 * c2], [P2 + P3 * c2, P2]])


def paper_C(q, v):
    """The two-link arm's Christoffel Coriolis matrix (no gravity in the plane)."""
    s2 = np.sin(q[1])
    return P3 * s2 * np.array([[-v[1], -(v[0] + v[1])], [v[0], 0.0]])


def test_chi_is_the_papers_equation(two_link_plant, rng):
    """χ = M(q)(qd'' + α ė) + C(q, q̇)(qd' + α e) + Fd q̇ − Yd θ, from the
    paper's closed-form M and C, against the Drake-based implementation."""
    context = two_link_plant.CreateDefaultContext()
    for _ in range(30):
        q, v, qd, qd_dot, qd_ddot = (rng.uniform(-2, 2, 2) for _ in range(5))
        e, e_dot = qd - q, qd_dot - v
        Yd_theta = paper_M(qd) @ qd_ddot + paper_C(qd, qd_dot) @ qd_dot + FD @ qd_dot
        expected = (
            paper_M(q) @ (qd_ddot + ALPHA * e_dot)
            + paper_C(q, v) @ (qd_dot + ALPHA * e)
            + FD @ v
            - Yd_theta
        )
        chi = uncertain_dynamics(
            two_link_plant, context, q, v, qd, qd_dot, qd_ddot, ALPHA
        )
        np.testing.assert_allclose(chi, expected, rtol=1e-10, atol=1e-12)


def test_chi_vanishes_on_the_desired_trajectory(two_link_plant, rng):
    context = two_link_plant.CreateDefaultContext()
    qd, qd_dot, qd_ddot = (rng.uniform(-2, 2, 2) for _ in range(3))
    chi = uncertain_dynamics(
        two_link_plant, context, qd, qd_dot, qd, qd_dot, qd_ddot, ALPHA
    )
    np.testing.assert_allclose(chi, 0.0, atol=1e-12)


def test_estimated_rho_covers_fresh_samples(two_link_plant):
    trajectory = SineRamp([0.7, 1.2], 1.0, 0.3)
    Delta = np.array([0.1, 0.1])
    estimate = estimate_rho(
        two_link_plant, trajectory, Delta, ALPHA, 0.25, 20.0, num_samples=500
    )
    assert estimate.worst_ratio <= 1.0
    # Without the margin the fit is tight: some fresh sample comes close.
    assert estimate.worst_ratio > 0.5 / estimate.margin
    tight = estimate_rho(
        two_link_plant,
        trajectory,
        Delta,
        ALPHA,
        0.25,
        20.0,
        num_samples=500,
        margin=1.0,
    )
    np.testing.assert_allclose(tight.rho1 * 1.5, estimate.rho1, rtol=1e-12)
    assert tight.worst_ratio > 0.8


def test_rho_auto_in_a_scenario():
    text = (
        find_scenario("paper")
        .read_text()
        .replace("kn: 0.25", "kn: 0.25\n  rho: auto\n  rho_margin: 2.0")
    )
    prepared = prepare(parse_scenario(text))
    rho = prepared.rho_estimate
    assert rho.margin == 2.0
    assert prepared.gains.rho1 == (rho.rho1, 0.0)
    with pytest.raises(ValueError, match=r"controller.rho = 'manual'"):
        prepare(parse_scenario(text.replace("rho: auto", "rho: manual")))
    with pytest.raises(ValueError, match=r"controller.rho_margin = 0.5: must be >= 1"):
        prepare(parse_scenario(text.replace("rho_margin: 2.0", "rho_margin: 0.5")))


def test_paper_run_meets_the_theorem():
    prepared = prepare(load_scenario("paper"))
    report = report_design(prepared, run_design(prepared, "tan", duration=3.0))
    assert report["chi_bound_holds"] and report["worst_chi_ratio"] < 1.0
    assert report["vdot_bound_holds"]
    assert report["beta_min"] == pytest.approx(1.0)  # min{λmin(Kr), 2·1 − 1}
    assert report["theorem_conditions_hold"]
    assert "not met" not in report["message"]


def test_too_small_rho_is_reported_plainly():
    text = (
        find_scenario("paper")
        .read_text()
        .replace("rho1: [6.0, 0.0]", "rho1: [0.05, 0.0]")
        .replace("rho2: [6.0, 0.0]", "rho2: [0.05, 0.0]")
    )
    prepared = prepare(parse_scenario(text))
    report = report_design(prepared, run_design(prepared, "tan", duration=3.0))
    assert report["chi_bound_holds"] is False
    assert report["worst_chi_ratio"] > 1.0
    assert not report["theorem_conditions_hold"]
    assert "theorem conditions not met on this run" in report["message"]
    assert "not guaranteed" in report["message"]
