"""The controller LeafSystem at fixed inputs, against hand-computed values."""

import math

import numpy as np
import pytest

from blf_drake.law.barriers import ConstantGain, LogBarrier, TanBarrier
from blf_drake.law.control_law import ControlGains, damping_gain, rho, robust_gain
from blf_drake.model.desired_regressor import DesiredRegressorTable
from blf_drake.model.paper_regressor import TwoLinkPaperRegressor
from blf_drake.model.trajectories import SineRamp
from blf_drake.systems.controller import ConstrainedAdaptiveController

DELTA = np.array([0.1, 0.1])
THETA = np.array([3.473, 0.196, 0.242, 5.3, 1.1])


def make_controller(plant, design, rho1=(6.0, 0.0), theta_hat0=None):
    theta_hat0 = np.ones(5) if theta_hat0 is None else theta_hat0
    gains = ControlGains(
        alpha=[2.0, 2.0],
        Kr=[1.0, 1.0],
        Gamma=[5.0, 1.0, 1.0, 5.0, 1.0],
        kn=0.25,
        rho1=rho1,
        rho2=(6.0, 0.0),
    )
    return ConstrainedAdaptiveController(
        plant, TwoLinkPaperRegressor(plant), design, gains, theta_hat0
    )


def fixed_context(controller, q, v, qd, qd_dot, qd_ddot):
    context = controller.CreateDefaultContext()
    controller.GetInputPort("estimated_state").FixValue(context, np.r_[q, v])
    controller.GetInputPort("desired_state").FixValue(context, np.r_[qd, qd_dot])
    controller.GetInputPort("desired_acceleration").FixValue(context, qd_ddot)
    return context


# qd = (0.1, 0), qd' = 0, qd'' = (1, 0): cos qd2 = 1, sin qd2 = 0, so
# Yd = [[1, 0, 2, 0, 0], [0, 1, 1, 0, 0]] and Yd θ̂ = (3, 2) for θ̂ = 1.
# q = (0.05, 0.05), v = (0.1, 0): e = (0.05, −0.05), ė = (−0.1, 0),
# r = ė + 2e = (0, −0.1). At |e_i| = Δ/2, tan(π/8) = √2 − 1 gives the tan
# gain 4 − 2√2 (k = 1); the log gain is 0.01/(0.01 − 0.0025) = 4/3 (k = 0.01).
INPUTS = dict(
    q=[0.05, 0.05], v=[0.1, 0.0], qd=[0.1, 0.0], qd_dot=[0.0, 0.0], qd_ddot=[1.0, 0.0]
)
E = np.array([0.05, -0.05])
R = np.array([0.0, -0.1])


@pytest.mark.parametrize(
    "design, Ke",
    [
        (TanBarrier(k=[1.0, 1.0], Delta=DELTA), 4 - 2 * np.sqrt(2)),
        (LogBarrier(k=[0.01, 0.01], Delta=DELTA), 4 / 3),
    ],
)
def test_torque_and_adaptation_at_fixed_inputs(two_link_plant, design, Ke):
    controller = make_controller(two_link_plant, design)
    context = fixed_context(controller, **INPUTS)
    tau = controller.GetOutputPort("generalized_force").Eval(context)
    # τ = Yd θ̂ + Kr r + Ke e + (kn ρ1² + ρ2) r, with kn ρ1² + ρ2 = 0.25·36 + 6 = 15.
    expected = np.array([3.0, 2.0]) + R + Ke * E + 15.0 * R
    np.testing.assert_allclose(tau, expected, rtol=1e-14)
    np.testing.assert_allclose(
        controller.GetOutputPort("tracking_error").Eval(context), E, rtol=1e-14
    )
    np.testing.assert_allclose(
        controller.GetOutputPort("filtered_error").Eval(context), R, atol=1e-15
    )
    np.testing.assert_allclose(
        controller.GetOutputPort("barrier_gain").Eval(context), [Ke, Ke], rtol=1e-14
    )
    # θ̂' = Γ Ydᵀ r: Ydᵀ r = (0, −0.1, −0.1, 0, 0).
    derivatives = controller.AllocateTimeDerivatives()
    controller.CalcTimeDerivatives(context, derivatives)
    np.testing.assert_allclose(
        derivatives.CopyToVector(), [0.0, -0.1, -0.1, 0.0, 0.0], atol=1e-15
    )


def test_rho_grows_with_the_error_norm(two_link_plant):
    """ρ1(s) = 1 + 10 s at s = ‖e‖ = 0.05√2: kn ρ1² + ρ2 = 0.25 (1 + 0.5√2)² + 6."""
    design = TanBarrier(k=[1.0, 1.0], Delta=DELTA)
    controller = make_controller(two_link_plant, design, rho1=(1.0, 10.0))
    tau = controller.GetOutputPort("generalized_force").Eval(
        fixed_context(controller, **INPUTS)
    )
    robust = 0.25 * (1 + 0.5 * np.sqrt(2)) ** 2 + 6.0
    expected = np.array([3.0, 2.0]) + R + (4 - 2 * np.sqrt(2)) * E + robust * R
    np.testing.assert_allclose(tau, expected, rtol=1e-14)


def test_lyapunov_value_at_fixed_inputs(two_link_plant):
    """V = ½ rᵀ M(q) r + Σ (k Δ²/π) tan(π/8) + ½ θ̃ᵀ Γ⁻¹ θ̃, M from the paper."""
    design = TanBarrier(k=[1.0, 1.0], Delta=DELTA)
    controller = make_controller(two_link_plant, design)
    context = fixed_context(controller, **INPUTS)
    c2 = np.cos(0.05)
    M22 = 0.196
    theta_tilde = THETA - 1.0
    expected = (
        0.5 * 0.01 * M22
        + 2 * 0.01 / np.pi * (np.sqrt(2) - 1)
        + 0.5 * np.sum(theta_tilde**2 / [5.0, 1.0, 1.0, 5.0, 1.0])
    )
    assert c2 > 0  # r1 = 0, so only M22 (independent of q2) enters ½ rᵀ M r
    np.testing.assert_allclose(
        controller.GetOutputPort("lyapunov_value").Eval(context), [expected], rtol=1e-12
    )


def test_initial_estimate_is_the_state(two_link_plant):
    controller = make_controller(
        two_link_plant, TanBarrier(k=[1, 1], Delta=DELTA), theta_hat0=0.5 * THETA
    )
    context = controller.CreateDefaultContext()
    np.testing.assert_allclose(
        controller.GetOutputPort("estimated_parameters").Eval(context), 0.5 * THETA
    )
    np.testing.assert_allclose(controller.theta, THETA, rtol=1e-12)


def test_sizes_are_checked(two_link_plant):
    with pytest.raises(ValueError, match=r"Gamma = .*must have 5 entries"):
        ConstrainedAdaptiveController(
            two_link_plant,
            TwoLinkPaperRegressor(two_link_plant),
            TanBarrier(k=[1, 1], Delta=DELTA),
            ControlGains([2, 2], [1, 1], [1, 1], 0.25, (1, 0), (1, 0)),
            np.zeros(5),
        )
    with pytest.raises(ValueError, match=r"Kr = .*every entry must be > 0"):
        ControlGains([2, 2], [1, -1], [1] * 5, 0.25, (1, 0), (1, 0))


def reference_signals(regressor, design, gains, x, xd, qdd, theta_hat, Yd=None):
    """τ and θ̂' composed from the law's equations the plain way (eqs. (12),
    (13), (18)–(20)), as the controller computed them before its hot path
    was trimmed: what that path must equal, to the bit."""
    n = len(qdd)
    e = xd[:n] - x[:n]
    e_dot = xd[n:] - x[n:]
    r = e_dot + gains.alpha * e
    Ke = design.gain(e)
    Yd = regressor.calc(xd[:n], xd[n:], qdd) if Yd is None else Yd
    s = math.sqrt(float(e @ e))
    robust = gains.kn * rho(gains.rho1, s) ** 2 + rho(gains.rho2, s)
    tau = Yd @ theta_hat + (gains.Kr + robust) * r + Ke * e
    return tau, gains.Gamma * (Yd.T @ r)


@pytest.mark.parametrize("rho1", [(6.0, 0.0), (1.0, 10.0)], ids=["const", "growing"])
@pytest.mark.parametrize("mode", ["online", "table"])
@pytest.mark.parametrize("design", [TanBarrier, LogBarrier, ConstantGain])
def test_torque_and_rate_equal_the_law_written_out(two_link_plant, design, mode, rho1):
    """At random states, to the bit: the hot path reorders no sum."""
    regressor = TwoLinkPaperRegressor(two_link_plant)
    gains = ControlGains(
        [2.0, 3.0], [1.0, 2.0], [5.0, 1.0, 1.0, 5.0, 1.0], 0.25, rho1, (6.0, 0.5)
    )
    gain_design = design(k=[1.0, 0.5], Delta=DELTA)
    trajectory = SineRamp([0.7, 1.2], 1.0, 0.3)
    table = (
        DesiredRegressorTable(regressor, trajectory, 2.0) if mode == "table" else None
    )
    controller = ConstrainedAdaptiveController(
        two_link_plant,
        regressor,
        gain_design,
        gains,
        np.zeros(5),
        desired_regressor=table,
    )
    context = controller.CreateDefaultContext()
    rng = np.random.default_rng(41)
    for t in rng.uniform(0.0, 2.0, 20):
        qd, qd_dot, qdd = trajectory.Eval(t)
        x = np.r_[qd, qd_dot] + rng.uniform(-0.09, 0.09, 4)
        theta_hat = rng.standard_normal(5)
        context.SetTime(t)
        controller.GetInputPort("estimated_state").FixValue(context, x)
        controller.GetInputPort("desired_state").FixValue(context, np.r_[qd, qd_dot])
        controller.GetInputPort("desired_acceleration").FixValue(context, qdd)
        context.SetContinuousState(theta_hat)
        tau, rate = reference_signals(
            regressor,
            gain_design,
            gains,
            x,
            np.r_[qd, qd_dot],
            qdd,
            theta_hat,
            None if table is None else table(t),
        )
        np.testing.assert_array_equal(
            controller.GetOutputPort("generalized_force").Eval(context), tau
        )
        np.testing.assert_array_equal(
            controller.EvalTimeDerivatives(context).CopyToVector(), rate
        )


def test_constant_damping_is_the_robust_gain_of_constant_rho():
    gains = ControlGains([2, 2], [1, 3], [1] * 5, 0.25, (6.0, 0.0), (2.0, 0.0))
    e = np.array([0.03, -0.04])
    np.testing.assert_array_equal(
        gains.constant_damping, gains.Kr + robust_gain(gains, e)
    )
    assert not gains.constant_damping.flags.writeable
    growing = ControlGains([2, 2], [1, 3], [1] * 5, 0.25, (6.0, 1.0), (2.0, 0.0))
    assert growing.constant_damping is None
    np.testing.assert_array_equal(
        damping_gain(growing, e), growing.Kr + robust_gain(growing, e)
    )
