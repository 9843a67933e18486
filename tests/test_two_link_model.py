"""The shipped two-link arm against the paper's model, and the dynamics helpers."""

import numpy as np

from blf_drake.model.dynamics import coriolis_bilinear, inverse_dynamics, mass_matrix
from blf_drake.model.paper_regressor import TwoLinkPaperRegressor

P1, P2, P3 = 3.473, 0.196, 0.242
FD = np.array([5.3, 1.1])


def paper_mass_matrix(q):
    c2 = np.cos(q[1])
    return np.array([[P1 + 2 * P3 * c2, P2 + P3 * c2], [P2 + P3 * c2, P2]])


def test_mass_matrix_is_the_papers(two_link_plant, rng):
    context = two_link_plant.CreateDefaultContext()
    for _ in range(50):
        q = rng.uniform(-np.pi, np.pi, 2)
        np.testing.assert_allclose(
            mass_matrix(two_link_plant, context, q),
            paper_mass_matrix(q),
            rtol=1e-12,
            atol=1e-14,
        )


def test_no_gravity_on_the_joints_and_damping_is_the_papers(two_link_plant, rng):
    context = two_link_plant.CreateDefaultContext()
    q = rng.uniform(-np.pi, np.pi, 2)
    np.testing.assert_allclose(
        inverse_dynamics(two_link_plant, context, q, np.zeros(2), np.zeros(2)),
        0.0,
        atol=1e-12,
    )
    # At q2 = 0 and v = (0, w), C(q, v) v = −p3 sin(q2)(...) vanishes: only Fd v.
    v = np.array([0.0, 0.7])
    np.testing.assert_allclose(
        inverse_dynamics(two_link_plant, context, np.zeros(2), v, np.zeros(2)),
        FD * v,
        rtol=1e-12,
    )


def test_paper_parameters_read_off_the_plant(two_link_plant):
    regressor = TwoLinkPaperRegressor(two_link_plant)
    np.testing.assert_allclose(
        regressor.parameters(two_link_plant.CreateDefaultContext()),
        [P1, P2, P3, 5.3, 1.1],
        rtol=1e-12,
    )


def test_paper_regressor_equals_drake_inverse_dynamics(two_link_plant, rng):
    regressor = TwoLinkPaperRegressor(two_link_plant)
    context = two_link_plant.CreateDefaultContext()
    theta = regressor.parameters(context)
    for _ in range(100):
        q, v, vd = (rng.uniform(-3, 3, 2) for _ in range(3))
        expected = inverse_dynamics(two_link_plant, context, q, v, vd)
        np.testing.assert_allclose(
            regressor.calc(q, v, vd) @ theta,
            expected,
            rtol=1e-10,
            atol=1e-10 * np.linalg.norm(expected),
        )


def test_coriolis_bilinear_gives_half_mass_matrix_rate(two_link_plant, rng):
    """½ wᵀ Ṁ w = wᵀ C(q, v) w (Property 2), Ṁ by central differences of M."""
    context = two_link_plant.CreateDefaultContext()
    h = 1e-6
    for _ in range(20):
        q, v, w = (rng.uniform(-2, 2, 2) for _ in range(3))
        M_dot = (
            mass_matrix(two_link_plant, context, q + h * v)
            - mass_matrix(two_link_plant, context, q - h * v)
        ) / (2 * h)
        C_w = coriolis_bilinear(two_link_plant, context, q, v, w)
        np.testing.assert_allclose(w @ C_w, 0.5 * w @ M_dot @ w, rtol=1e-6, atol=1e-9)
        # C(q, v) v is Drake's bias term.
        two_link_plant.SetPositions(context, q)
        two_link_plant.SetVelocities(context, v)
        bias = two_link_plant.CalcBiasTerm(context)
        np.testing.assert_allclose(
            coriolis_bilinear(two_link_plant, context, q, v, v),
            bias,
            rtol=1e-12,
            atol=1e-14,
        )
