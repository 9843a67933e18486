"""The theorem's premises, each stated per run: one run built to fail each.

Every report of a paper design lists the premises (``premises``), whether
all held (``theorem_conditions_hold``) and whether the run kept the promise
(``guarantee_observed``). Each test below breaks one premise with a fault
and checks that exactly that premise is reported false, against a quantity
computed here independently where there is one. Short horizons (≤ 1.3 s of
the paper scenario) keep the file to seconds.
"""

import json
import re

import numpy as np
import pytest
from certified import assert_premises

from blf_drake.analysis.metrics import PREMISES, THEOREM_KEYS
from blf_drake.formatting import seconds
from blf_drake.scenario import (
    build_loop,
    find_scenario,
    parse_scenario,
    prepare,
    report_design,
    run_design,
)
from blf_drake.systems.faults import noise_sample

PAPER = find_scenario("paper").read_text()
RK2 = (
    "simulator: {integrator: runge_kutta2, max_step_size: 0.001, "
    "error_control: false}\n"
)


def paper(extra: str = "", duration: float = 1.0, edits=()):
    """The paper scenario for ``duration`` s, its text edited, ``extra`` added."""
    text = PAPER.replace("duration: 20.0", f"duration: {duration}")
    for old, new in edits:
        assert old in text
        text = text.replace(old, new)
    return prepare(parse_scenario(text + extra))


def run(prepared, design="tan"):
    result = run_design(prepared, design)
    return result, report_design(prepared, result)


def failed(report) -> set[str]:
    return {name for name, p in report["premises"].items() if p["holds"] is False}


def simpson(y, t):
    """Composite Simpson's rule on uniform samples (odd count), trapezoid tail."""
    h = t[1] - t[0]
    m = len(y) if len(y) % 2 else len(y) - 1
    body = (
        h
        / 3
        * (y[0] + y[m - 1] + 4 * y[1 : m - 1 : 2].sum() + 2 * y[2 : m - 1 : 2].sum())
    )
    return body + (0.5 * h * (y[-2] + y[-1]) if m < len(y) else 0.0)


@pytest.mark.parametrize("design", ["log", "tan", "const"])
def test_clean_paper_run_meets_every_premise(design):
    prepared = paper(duration=2.0)
    result, report = run(prepared, design)
    assert list(report["premises"]) == list(PREMISES)
    assert set(THEOREM_KEYS) <= set(report)
    for premise in report["premises"].values():
        assert isinstance(premise["detail"], str) and premise["detail"]
    # log's k = 0.01 certifies no bound short of the cap from this V(0).
    assert_premises(report, prepared, design)
    assert report["premises"]["certificate_margin"]["holds"] is (design != "log")
    assert report["guarantee_observed"] is True, report["guarantee_detail"]
    assert report["barrier_domain_samples"] == 0
    assert report["barrier_domain_first_time"] is None
    assert "not met" not in report["message"]
    json.dumps(report, allow_nan=False)  # plain JSON: bools, numbers, strings
    # What accurate_solution and the guarantee rest on, computed here: V
    # never rises, and Simpson's ∫V̇ dt is V(T) − V(0).
    assert np.all(np.diff(result.V) <= 0.0)
    np.testing.assert_allclose(
        simpson(result.Vdot, result.t), result.V[-1] - result.V[0], rtol=1e-6
    )
    # The paper's closed form is exact: Y θ_true equals Drake's inverse
    # dynamics to rounding (its last digits vary with the machine's SIMD).
    detail = report["premises"]["model_class"]["detail"]
    match = re.search(r"to (\S+) \(relative\) at 9 logged states", detail)
    assert match, detail
    assert float(match.group(1)) < 1e-14


def test_chi_bound_fails_with_too_small_rho():
    prepared = paper(
        edits=[
            ("rho1: [6.0, 0.0]", "rho1: [0.05, 0.0]"),
            ("rho2: [6.0, 0.0]", "rho2: [0.05, 0.0]"),
        ]
    )
    _, report = run(prepared)
    assert failed(report) == {"chi_bound"}
    assert report["chi_bound_holds"] is False
    assert not report["theorem_conditions_hold"]
    assert "chi_bound: ‖χ‖ > ρ1‖e‖ + ρ2‖r‖ at " in report["message"]


def test_gain_condition_fails_when_kn_is_too_small():
    """kn = 0.1: 1/(4 kn) = 2.5 > λmin(Ke α) = 2 at e = 0, so β < 0 there."""
    prepared = paper(edits=[("kn: 0.25", "kn: 0.1")])
    result, report = run(prepared)
    assert failed(report) == {"gain_condition"}
    # β of eq. (32) from the logged gains, here.
    Kr, alpha = np.array([1.0, 1.0]), np.array([2.0, 2.0])
    beta = np.minimum(Kr.min(), np.min(result.Ke * alpha, axis=1) - 1 / (4 * 0.1))
    bad = int(np.count_nonzero(beta <= 0))
    assert bad > 0
    detail = report["premises"]["gain_condition"]["detail"]
    assert detail.startswith(f"β ≤ 0 at {bad} of {len(result.t)} samples")
    assert f"least {beta.min():.3g}" in detail
    # The promise can still be kept where its premise fails; here it is.
    assert report["guarantee_observed"], report["guarantee_detail"]


def test_unsaturated_torque_fails_under_torque_limits():
    """Joint 1 needs about 6.5 N·m at the start: 5 N·m clips it."""
    prepared = paper("faults: {torque_limit: [5.0, 1.2]}\n", duration=1.3)
    result, report = run(prepared)
    assert result.status == "barrier_crossed"
    assert failed(report) == {"unsaturated_torque"}
    # The commanded τ, computed here: the law at each logged state.
    controller = build_loop(prepared, "tan").controller.controller
    context = controller.CreateDefaultContext()
    commanded = []
    for k, t in enumerate(result.t):
        context.SetTime(t)
        controller.GetInputPort("estimated_state").FixValue(
            context, np.r_[result.q[k], result.v[k]]
        )
        qd, qd_dot, qdd = prepared.trajectory.Eval(t)
        controller.GetInputPort("desired_state").FixValue(context, np.r_[qd, qd_dot])
        controller.GetInputPort("desired_acceleration").FixValue(context, qdd)
        context.SetContinuousState(result.theta_hat[k])
        commanded.append(controller.GetOutputPort("generalized_force").Eval(context))
    over = np.abs(np.array(commanded)) > [5.0, 1.2]
    clipped = np.any(over, axis=1)
    first = result.t[np.argmax(clipped)]
    detail = report["premises"]["unsaturated_torque"]["detail"]
    assert detail.startswith(
        f"{clipped.sum()} of {len(result.t)} samples (first at t = {seconds(first)} s) "
        "clipped by the torque limits [5.0, 1.2] N·m"
    )
    assert f"joint 1: {over[:, 0].sum()}, joint 2: {over[:, 1].sum()}" in detail
    assert "unsaturated_torque: " in report["message"]
    # Saturated, V rose and the error reached the barrier: not kept.
    assert not report["guarantee_observed"]
    assert "V rose by more than" in report["guarantee_detail"]
    assert "|e_i| reached Δ_i" in report["guarantee_detail"]


def test_exact_measurement_fails_under_noise():
    prepared = paper("faults: {noise_v: 0.01}\n")
    result, report = run(prepared)
    assert failed(report) == {"exact_measurement"}
    # V̇ jumps at every noise sample: the log cannot decide the accuracy.
    assert report["premises"]["accurate_solution"]["holds"] is None
    assert not report["theorem_conditions_hold"]
    # The r the controller read, rebuilt here from the seeded noise stream:
    # the sample logged at t_j (j ≥ 1) carries w_(j-1).
    k = np.maximum(np.arange(len(result.t)) - 1, 0)
    w_v = np.array([noise_sample(2, 0.0, 0.01, 0, j)[2:] for j in k])
    np.testing.assert_allclose(
        result.r,
        result.qd_dot - result.v - w_v + 2.0 * (result.qd - result.q),
        atol=1e-12,
    )
    assert (
        f"the controller read r off by up to {np.max(np.abs(w_v)):.3g}"
        in (report["premises"]["exact_measurement"]["detail"])
    )


def test_continuous_time_control_fails_when_sampled():
    prepared = paper(edits=[("  kn: 0.25\n", "  kn: 0.25\n  sample_period: 0.002\n")])
    _, report = run(prepared)
    assert failed(report) == {"continuous_time_control"}
    assert report["premises"]["accurate_solution"]["holds"] is None
    assert "τ computed every 0.002 s and held" in report["message"]
    # Between samples V rises (the uncancelled rᵀ Yd θ̃): not kept.
    assert not report["guarantee_observed"]


def test_accurate_solution_fails_for_an_unstable_fixed_step():
    """RK2 at 1 kHz on a loop made stiff (Kr = 300): V grows by two orders
    of magnitude in 40 ms while every logged V̇ is negative."""
    prepared = paper(
        RK2, duration=0.04, edits=[("Kr: [1.0, 1.0]", "Kr: [300.0, 300.0]")]
    )
    result, report = run(prepared)
    assert result.status == "ok"
    assert failed(report) == {"accurate_solution"}
    assert np.max(result.Vdot) < 0.0
    assert result.V[-1] > 100 * result.V[0]
    detail = report["premises"]["accurate_solution"]["detail"]
    assert "more than the tolerance 4.69e-06 (= 1e-06 × max(1, V(0)))" in detail
    assert "accurate_solution: " in report["message"]
    assert not report["guarantee_observed"]
    # The same loop under the default error-controlled RK3 is solved accurately.
    stiff = paper(duration=0.04, edits=[("Kr: [1.0, 1.0]", "Kr: [300.0, 300.0]")])
    _, report = run(stiff)
    assert report["premises"]["accurate_solution"]["holds"] is True


PAYLOAD = "faults: {payload: {mass: 0.5, time: 0.5, position: [0.5, 0.02, 0.0]}}\n"


def test_model_class_fails_for_a_payload_off_the_link_axis():
    """The paper's closed form has M12 = p2 + p3 cos q2, even in q2; a payload
    off link 2's axis adds a sin q2 term, so no θ of that form holds it."""
    prepared = paper(PAYLOAD)
    _, report = run(prepared)
    assert failed(report) == {"model_class"}
    assert "outside the model class of the regressor 'paper'" in report["message"]
    # The witness, computed here: M12 of the arm with the payload is not even.
    plant = prepared.plant
    (_, before), (_, after) = prepared.true_segments()
    for context, even in ((before, True), (after, False)):
        M12 = []
        for q2 in (0.7, -0.7):
            plant.SetPositions(context, [0.3, q2])
            M12.append(plant.CalcMassMatrix(context)[0, 1])
        assert (abs(M12[0] - M12[1]) < 1e-12) == even
    # The exact regressor of the same arm has the payload in its class.
    automatic = paper(
        PAYLOAD,
        edits=[
            ("regressor: paper", "regressor: automatic"),
            ("Gamma: [5.0, 1.0, 1.0, 5.0, 1.0]", "Gamma: [1.0]"),
        ],
    )
    _, report = run(automatic)
    assert report["premises"]["model_class"]["holds"] is True


def test_noisy_run_counts_its_samples_past_the_barriers_cap():
    """σ_q = 0.05 = Δ/2: the measured error passes Δ often while the true one
    stays inside (the torque limits keep the held gain from throwing the
    arm); the law holds its gain at the cap there."""
    prepared = paper("faults: {noise_q: 0.05, torque_limit: [20.0, 20.0]}\n", 0.3)
    result, report = run(prepared)
    assert result.status == "ok", result.message
    design = prepared.designs["tan"]
    # The measured error rebuilt here from the seeded noise stream.
    k = np.maximum(np.arange(len(result.t)) - 1, 0)
    w_q = np.array([noise_sample(2, 0.05, 0.0, 0, j)[:2] for j in k])
    measured = result.qd - result.q - w_q
    past = np.abs(measured) >= (1 - 1e-6) * design.Delta
    held = np.any(past, axis=1)
    # The barrier monitor saw the same at the log's samples, and counts the
    # integrator's steps between them too.
    at_log = np.isin(result.cap_times, result.t)
    np.testing.assert_array_equal(result.cap_times[at_log], result.t[held])
    between = np.count_nonzero(~at_log)
    assert report["barrier_domain_samples"] == held.sum() + between
    assert held.sum() > 10
    assert report["barrier_domain_first_time"] == min(
        result.t[np.argmax(held)], result.cap_times[0]
    )
    assert np.all(np.abs(result.qd - result.q) < design.Delta)  # truly inside
    # At those samples the logged gain is the one at the cap, finite.
    at_cap = design.gain((1 - 1e-6) * design.Delta)
    np.testing.assert_allclose(
        result.Ke[past], np.broadcast_to(at_cap, past.shape)[past]
    )
    assert "the measured error reached the barrier's cap" in report["message"]
