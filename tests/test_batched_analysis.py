"""The analysis computed after a run equals the controller's ports on the run.

A run through ``simulate_design`` logs no analysis port and computes e, r,
Ke, V and V̇ afterwards, batched (:mod:`blf_drake.analysis.batched`); the same
loop built with its ports logged (``simulate_design(log_ports=True)``) gives
the ports' values. Both are compared sample by sample.
"""

from __future__ import annotations

from importlib.resources import files

import numpy as np
import pytest

from blf_drake.analysis.batched import betas, chi_ratios
from blf_drake.analysis.chi_bound import chi_ratio
from blf_drake.analysis.metrics import lyapunov_rate_bound, true_chi_ratio
from blf_drake.law.barriers import TanBarrier
from blf_drake.law.control_law import beta
from blf_drake.model.batched_dynamics import BatchedInverseDynamics
from blf_drake.model.desired_regressor import sample_trajectory
from blf_drake.scenario import prepare, simulate_design
from blf_drake.scenario.loading import parse_scenario

ANALYSIS = ("e", "r", "Ke", "V", "Vdot")
#: Measured: at most 1e-15 relative to max(1, max |x|).
RTOL = 1e-10


def scenario(name: str, extra: str = "", duration: float = 1.0):
    text = (files("blf_drake.scenarios") / f"{name}.yaml").read_text() + extra
    prepared = prepare(parse_scenario(text))
    return prepared, duration


def with_ports(prepared, design, duration):
    """The run with the analysis ports logged at every sample."""
    loop, result = simulate_design(prepared, design, duration, log_ports=True)
    assert {"lyapunov_value", "lyapunov_rate"} <= set(loop.loggers)
    return result


def assert_same_analysis(batched, ports):
    np.testing.assert_array_equal(batched.t, ports.t)
    # τ replayed through the law's own calls, or logged: the same to the bit.
    np.testing.assert_array_equal(batched.tau, ports.tau)
    for name in ANALYSIS:
        a, b = getattr(batched, name), getattr(ports, name)
        assert a.shape == b.shape, name
        scale = max(1.0, float(np.max(np.abs(b))))
        np.testing.assert_allclose(a, b, rtol=0, atol=RTOL * scale, err_msg=name)


CASES = {
    "paper": ("paper", "", 1.0),
    "paper_online": ("paper", "simulator: {desired_regressor: online}\n", 0.5),
    "paper_true_arm": (
        "paper",
        "faults: {true_theta_scale: [1.2], payload: {mass: 0.5, time: 0.5, "
        "position: [0.5, 0.02, 0.0]}}\n",
        1.0,
    ),
    "iiwa14": ("iiwa14", "", 0.3),
}


@pytest.mark.parametrize("case", CASES)
def test_batched_analysis_equals_the_ports(case):
    name, extra, duration = CASES[case]
    prepared, duration = scenario(name, extra, duration)
    for design in ("tan", "const") if name == "paper" else ("tan",):
        loop, batched = simulate_design(prepared, design, duration)
        # Nothing but what the analysis cannot recompute was logged (τ only
        # where Yd is computed online).
        online = prepared.scenario.simulator.desired_regressor == "online"
        assert set(loop.loggers) == {
            "state",
            "desired_state",
            "estimated_parameters",
        } | ({"generalized_force"} if online else set())
        assert_same_analysis(batched, with_ports(prepared, design, duration))
        # The ports stay, for users who wire them.
        assert loop.controller.HasOutputPort("lyapunov_rate")


def test_the_barrier_designs_lyapunov_function_decreases_along_the_run():
    """What the batched values are for: V̇ ≤ −β‖x‖² and V non-increasing."""
    prepared, duration = scenario("paper", "", 1.0)
    _, result = simulate_design(prepared, "tan", duration)
    bound = lyapunov_rate_bound(prepared.gains, result.r, result.e, result.Ke)
    assert np.all(result.Vdot <= bound + 1e-9 * np.max(np.abs(result.Vdot)))
    assert np.all(np.diff(result.V) <= 1e-9 * result.V[0])


def test_batched_chi_and_beta_equal_the_per_sample_ones():
    prepared, duration = scenario("iiwa14", "", 0.3)
    _, result = simulate_design(prepared, "tan", duration)
    gains = prepared.gains
    qd_ddot = sample_trajectory(prepared.trajectory, result.t)[2]
    batched = chi_ratios(
        BatchedInverseDynamics(prepared.plant),
        gains,
        result.q,
        result.v,
        result.qd,
        result.qd_dot,
        qd_ddot,
    )
    per_sample = chi_ratio(
        prepared.plant, prepared.trajectory, gains, result.t, result.q, result.v
    )
    assert np.max(per_sample) > 0.01
    np.testing.assert_allclose(batched, per_sample, rtol=RTOL, atol=0)
    np.testing.assert_allclose(
        betas(gains, result.Ke),
        [beta(gains, Ke_t) for Ke_t in result.Ke],
        rtol=0,
        atol=1e-12,
    )


def test_the_theorem_checks_chi_uses_the_true_arm_in_force_at_each_sample():
    """χ of the theorem check (batched, a segment at a time) against Drake's
    inverse dynamics per sample with the context in force at that sample:
    a payload fixed at t = 0.5 s changes χ from there on."""
    prepared, duration = scenario(*CASES["paper_true_arm"])
    _, result = simulate_design(prepared, "tan", duration)
    segments = prepared.true_segments(duration)
    assert len(segments) == 2 and segments[1][0] == 0.5
    batched = true_chi_ratio(
        prepared.plant, segments, prepared.trajectory, prepared.gains, result
    )
    # A sample at exactly t = 0.5 s was logged before the payload.
    contexts = [segments[0 if t <= 0.5 else 1][1] for t in result.t]
    per_sample = chi_ratio(
        prepared.plant,
        prepared.trajectory,
        prepared.gains,
        result.t,
        result.q,
        result.v,
        contexts,
    )
    np.testing.assert_allclose(batched, per_sample, rtol=RTOL, atol=0)
    # Without the change (the first segment's arm throughout), χ is the same
    # up to t = 0.5 s and another after it.
    unchanged = true_chi_ratio(
        prepared.plant, segments[:1], prepared.trajectory, prepared.gains, result
    )
    after = result.t > 0.5
    np.testing.assert_allclose(unchanged[~after], per_sample[~after], rtol=RTOL)
    assert np.max(np.abs(unchanged[after] - per_sample[after])) > 1e-3


def test_a_design_whose_potential_sums_every_axis_gets_one_term_per_sample():
    """A gain design of the user's whose barrier term is one float for any
    input (summed over every axis, as designs were written before rows were
    taken): the analysis then evaluates it sample by sample, and V is the
    shipped design's."""

    class SummingTan(TanBarrier):
        def potential(self, e):
            return float(np.sum(TanBarrier.potential(self, np.atleast_2d(e))))

    prepared, duration = scenario("paper", "", 0.3)
    _, shipped = simulate_design(prepared, "tan", duration)
    tan = prepared.designs["tan"]
    prepared.designs["tan"] = SummingTan(k=tan.k, Delta=tan.Delta)
    _, summing = simulate_design(prepared, "tan", duration)
    np.testing.assert_allclose(summing.V, shipped.V, rtol=1e-13)
