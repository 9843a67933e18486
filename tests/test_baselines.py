"""Baselines: computed torque, Slotine–Li and the CBF-QP filter.

Each is checked against a quantity computed another way: the Slotine–Li
regressor against Drake's dynamics, the exact computed-torque loop against
the analytic error of ë + Kd ė + Kp e = 0, the Slotine–Li V̇ against
−sᵀ(K + Fd)s and against the change of V, the QP against its constraints
and random feasible points.
"""

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import DiagramBuilder

from blf_drake.model.arms import add_arm, scaled_model_context
from blf_drake.model.dynamics import coriolis_bilinear, inverse_dynamics, mass_matrix
from blf_drake.model.trajectories import SineRamp
from blf_drake.scenario import (
    ScenarioError,
    find_scenario,
    load_scenario,
    parse_scenario,
    prepare,
    report_design,
    run_design,
)
from blf_drake.systems.barrier_filter import BarrierFilterGains, ControlBarrierFilter
from blf_drake.systems.baselines import ComputedTorqueController, ComputedTorqueGains
from blf_drake.systems.diagram import ConnectClosedLoop, MakeArmPlant, MakeRegressor
from blf_drake.systems.simulation import Simulate
from blf_drake.systems.slotine_li import (
    SlotineLiController,
    SlotineLiGains,
    slotine_li_regressor,
)

COMPARE = find_scenario("compare").read_text()


def make_plant(arm: str) -> MultibodyPlant:
    plant = MultibodyPlant(0.0)
    add_arm(plant, arm)
    plant.Finalize()
    return plant


def damping(plant, context) -> np.ndarray:
    return np.concatenate(
        [
            plant.get_joint(j).GetDampingVector(context)
            for j in plant.GetJointIndices()
            if plant.get_joint(j).num_velocities() > 0
        ]
    )


def fix_inputs(system, context, x, xd, qdd):
    system.GetInputPort("estimated_state").FixValue(context, x)
    system.GetInputPort("desired_state").FixValue(context, xd)
    system.GetInputPort("desired_acceleration").FixValue(context, qdd)


@pytest.mark.parametrize(
    "arm, kind",
    [
        ("two_link_direct_drive", "paper"),
        ("two_link_direct_drive", "automatic"),
        ("iiwa14", "automatic_base"),
    ],
)
def test_slotine_li_regressor_against_drake_dynamics(arm, kind, rng):
    """Y(q, q̇, q̇r, q̈r) θ = M q̈r + C(q, q̇) q̇r + G + Fd q̇r to 1e-10."""
    plant = make_plant(arm)
    regressor = MakeRegressor(plant, kind)
    context = plant.CreateDefaultContext()
    theta = regressor.parameters(context)
    Fd = damping(plant, context)
    n = plant.num_velocities()
    for _ in range(5):
        q, v, qr_dot, qr_ddot = (rng.standard_normal(n) for _ in range(4))
        expected = (
            inverse_dynamics(plant, context, q, np.zeros(n), qr_ddot)  # M q̈r + G
            + coriolis_bilinear(plant, context, q, v, qr_dot)
            + Fd * qr_dot
        )
        Y = slotine_li_regressor(regressor, q, v, qr_dot, qr_ddot)
        np.testing.assert_allclose(Y @ theta, expected, rtol=0, atol=1e-10)
        # The desired-compensation regressor Y(q, q̇r, q̈r) has C(q, q̇r) q̇r.
        naive = regressor.calc(q, qr_dot, qr_ddot) @ theta
        assert np.max(np.abs(naive - expected)) > 1e-3


def test_scaled_model_scales_every_parameter(two_link_plant):
    plant = two_link_plant
    regressor = MakeRegressor(plant, "paper")
    exact = plant.CreateDefaultContext()
    model = scaled_model_context(plant, 0.3)
    np.testing.assert_allclose(
        regressor.parameters(model), 0.3 * regressor.parameters(exact), rtol=1e-12
    )
    q = np.array([0.3, -1.1])
    np.testing.assert_allclose(
        mass_matrix(plant, model, q), 0.3 * mass_matrix(plant, exact, q), rtol=1e-12
    )
    with pytest.raises(ValueError, match=r"model scale = 0.0: must be > 0"):
        scaled_model_context(plant, 0.0)


def test_computed_torque_is_drake_inverse_dynamics_of_the_model(two_link_plant, rng):
    """τ = ID_model(q, q̇, q̈d + Kp e + Kd ė) with ID_model = 0.5 × the arm's."""
    plant = two_link_plant
    kp, kd = np.array([25.0, 16.0]), np.array([10.0, 8.0])
    model = scaled_model_context(plant, 0.5)
    controller = ComputedTorqueController(
        plant, model, ComputedTorqueGains(kp, kd, np.zeros(2), 0.5), np.arange(5.0)
    )
    context = controller.CreateDefaultContext()
    x, xd, qdd = rng.standard_normal(4), rng.standard_normal(4), rng.standard_normal(2)
    fix_inputs(controller, context, x, xd, qdd)
    a = qdd + kp * (xd[:2] - x[:2]) + kd * (xd[2:] - x[2:])
    exact = plant.CreateDefaultContext()
    np.testing.assert_allclose(
        controller.GetOutputPort("generalized_force").Eval(context),
        0.5 * inverse_dynamics(plant, exact, x[:2], x[2:], a),
        rtol=1e-12,
    )
    np.testing.assert_allclose(
        controller.GetOutputPort("estimated_parameters").Eval(context), np.arange(5.0)
    )


def test_exact_computed_torque_gives_the_analytic_error():
    """With the exact model e obeys ë + 2ω ė + ω² e = 0: e0 (1 + ω t) e^(−ω t)."""
    prepared = prepare(load_scenario("compare"))
    omega = 5.0  # compare.yaml: kp = 25, kd = 10
    np.testing.assert_allclose(prepared.baselines["idc_exact"].kp, omega**2)
    np.testing.assert_allclose(prepared.baselines["idc_exact"].kd, 2 * omega)
    result = run_design(prepared, "idc_exact", duration=1.0)
    assert result.status == "ok"
    e0 = prepared.trajectory.Eval(0.0)[0] - prepared.q0  # ė(0) = 0
    t = result.t[:, None]
    expected = e0 * (1 + omega * t) * np.exp(-omega * t)
    np.testing.assert_allclose(result.qd - result.q, expected, rtol=0, atol=1e-5)


def test_slotine_li_lyapunov_rate_is_minus_s_K_plus_Fd_s(two_link_plant, rng):
    plant = two_link_plant
    regressor = MakeRegressor(plant, "paper")
    gains = SlotineLiGains(np.array([2.0, 3.0]), np.array([16.0, 9.0]), np.ones(5))
    controller = SlotineLiController(plant, regressor, gains, 0.4 * np.ones(5))
    context = controller.CreateDefaultContext()
    Fd = damping(plant, plant.CreateDefaultContext())
    for _ in range(3):
        x, xd, qdd = (
            rng.standard_normal(4),
            rng.standard_normal(4),
            rng.standard_normal(2),
        )
        fix_inputs(controller, context, x, xd, qdd)
        s = controller.GetOutputPort("filtered_error").Eval(context)
        e = xd[:2] - x[:2]
        np.testing.assert_allclose(s, xd[2:] - x[2:] + gains.Lambda * e)
        Vdot = controller.GetOutputPort("lyapunov_rate").Eval(context)[0]
        np.testing.assert_allclose(Vdot, -s @ ((gains.K + Fd) * s), rtol=1e-10)


def test_slotine_li_closed_loop_V_decreases_as_its_rate_says():
    """V̇ ≤ 0 on a run, and V(T) − V(0) = ∫ V̇ dt (the rate is V's derivative)."""
    prepared = prepare(load_scenario("compare"))
    result = run_design(prepared, "slotine_li", duration=2.0)
    report = report_design(prepared, result)
    assert result.status == "ok"
    assert report["max_Vdot"] <= 0.0
    assert np.all(np.diff(result.V) <= 1e-12)
    integral = np.sum(0.5 * (result.Vdot[1:] + result.Vdot[:-1]) * np.diff(result.t))
    np.testing.assert_allclose(result.V[-1] - result.V[0], integral, rtol=1e-3)
    assert report["V_initial"] == pytest.approx(result.V[0], rel=1e-12)


def make_filter(plant, scale=0.5, margin=0.5):
    gains = BarrierFilterGains(
        np.array([25.0, 25.0]), np.array([10.0, 10.0]), (15.0, 15.0), margin, scale
    )
    model = scaled_model_context(plant, scale)
    Delta = np.array([0.1, 0.1])
    return ControlBarrierFilter(plant, model, gains, Delta, np.zeros(5)), model


def test_cbf_filter_leaves_a_safe_nominal_torque_alone(two_link_plant):
    plant = two_link_plant
    cbf, _ = make_filter(plant)
    context = cbf.CreateDefaultContext()
    # Small e and ė: a_nom is well inside the box, nothing to filter.
    fix_inputs(cbf, context, np.array([0.01, 0.0, 0.0, 0.0]), np.zeros(4), np.zeros(2))
    np.testing.assert_allclose(
        cbf.GetOutputPort("generalized_force").Eval(context),
        cbf.GetOutputPort("nominal_generalized_force").Eval(context),
        rtol=1e-6,
    )


def test_cbf_filter_solves_its_qp(two_link_plant, rng):
    """a = M̂⁻¹(τ − b̂) is in the CBF box, and no feasible point costs less."""
    plant = two_link_plant
    cbf, model = make_filter(plant)
    context = cbf.CreateDefaultContext()
    x = np.array([0.3, -0.2, 0.5, -2.0])
    xd = np.array([0.3 + 0.045, -0.2 - 0.04, 1.5, -1.0])  # e near Δc, ė pushing out
    qdd = np.array([3.0, -2.0])
    fix_inputs(cbf, context, x, xd, qdd)
    tau = cbf.GetOutputPort("generalized_force").Eval(context)
    tau_nom = cbf.GetOutputPort("nominal_generalized_force").Eval(context)
    M = mass_matrix(plant, model, x[:2])
    bias = inverse_dynamics(plant, model, x[:2], x[2:], np.zeros(2))
    a = np.linalg.solve(M, tau - bias)
    lower, upper = cbf.acceleration_box(xd[:2] - x[:2], xd[2:] - x[2:], qdd)
    assert np.all(lower - 1e-7 <= a) and np.all(a <= upper + 1e-7)
    a_nom = np.linalg.solve(M, tau_nom - bias)
    assert not np.all((lower <= a_nom) & (a_nom <= upper))  # the filter acted
    cost = np.sum((tau - tau_nom) ** 2)
    for a_other in rng.uniform(lower, upper, size=(2000, 2)):
        assert cost <= np.sum((M @ a_other + bias - tau_nom) ** 2) + 1e-7


@pytest.mark.slow
def test_cbf_filter_keeps_the_bound_where_its_nominal_law_does_not():
    """The paper scenario, 4 s (idc_nominal leaves the bound at about 1 s)."""
    prepared = prepare(load_scenario("compare"))
    nominal = report_design(prepared, run_design(prepared, "idc_nominal", 4.0))
    filtered = report_design(prepared, run_design(prepared, "cbf_qp", 4.0))
    assert nominal["violated"] and max(nominal["max_abs_e_over_delta"]) > 1.0
    assert filtered["status"] == "ok" and not filtered["violated"]
    assert max(filtered["max_abs_e_over_delta"]) < 1.0
    # Same nominal law, same model: they share the wrong model's note.
    assert "0.5 x the true inertial parameters" in filtered["message"]


def test_baseline_runs_through_connect_closed_loop_by_hand():
    """A baseline is any system with the ports: build the loop without a file."""
    builder = DiagramBuilder()
    plant = MakeArmPlant(builder, "two_link_direct_drive")
    model = scaled_model_context(plant, 1.0)
    gains = ComputedTorqueGains(np.full(2, 25.0), np.full(2, 10.0), np.zeros(2))
    controller = ComputedTorqueController(plant, model, gains, np.zeros(5))
    loop = ConnectClosedLoop(
        builder,
        plant,
        controller,
        SineRamp([0.7, 1.2], 1.0, 0.3),
        log_analysis=False,
        name="idc_exact",
        Delta=np.array([0.1, 0.1]),
        stop_at_barrier=False,
    )
    result = Simulate(loop, 0.5, np.array([0.05, -0.05]), np.zeros(2))
    assert result.status == "ok" and result.V_initial is None
    assert np.max(np.abs(result.qd - result.q)) <= 0.05 + 1e-9


@pytest.mark.parametrize(
    "old, new, match",
    [
        (
            "log: {k: [0.01, 0.01]}",
            "log: {k: [0.01, 0.01], kp: [1.0, 1.0]}",
            r"controller.designs.log.kp = \[1.0, 1.0\]: not a key of design 'log'"
            r" \(its keys: k\)",
        ),
        (
            "idc_exact: {kp: [25.0, 25.0], kd: [10.0, 10.0]}",
            "idc_exact: {kd: [10.0, 10.0]}",
            r"controller.designs.idc_exact.kp = \[\]: missing: it must have 2 "
            r"entries, not 0",
        ),
        (
            "idc_exact: {kp: [25.0, 25.0], kd: [10.0, 10.0]}",
            "idc_exact: {kp: [25.0, 25.0], kd: [10.0, 10.0], ki: [-1.0, 0.0]}",
            r"controller.designs.idc_exact.ki = \[-1.0, 0.0\]: .*>= 0",
        ),
        (
            "slotine_li: {Lambda: [2.0, 2.0], K: [16.0, 16.0]}",
            "slotine_li: {Lambda: [2.0, 0.0], K: [16.0, 16.0]}",
            r"controller.designs.slotine_li.Lambda = \[2.0, 0.0\]: .*> 0",
        ),
        (
            "cbf_margin: 0.5",
            "cbf_margin: 1.5",
            r"cbf_qp.cbf_margin = 1.5: must be <= 1",
        ),
        ("cbf_margin: 0.5", "cbf_margin: 0.0", r"cbf_qp.cbf_margin = 0.0: must be > 0"),
        (
            "cbf_poles: [15.0, 15.0]",
            "cbf_poles: [15.0]",
            r"controller.designs.cbf_qp.cbf_poles = \[15.0\]: must have 2 entries",
        ),
        (
            "theta_hat0_scale: 0.0",
            "theta_hat0_scale: -1.0",
            r"theta_hat0_scale = -1.0: idc_nominal and cbf_qp need a model scale > 0",
        ),
        (
            "slotine_li:",
            "slotine:",
            r"controller.designs.slotine: unknown design 'slotine' \(choose from"
            r" log, tan, const, idc_exact, idc_nominal, slotine_li, cbf_qp\)",
        ),
    ],
)
def test_bad_baseline_values_are_refused(old, new, match):
    assert old in COMPARE, old
    with pytest.raises(ScenarioError, match=match):
        prepare(parse_scenario(COMPARE.replace(old, new)))


def test_compare_scenario_lists_every_design_in_order():
    prepared = prepare(load_scenario("compare"))
    assert prepared.design_names == [
        "log",
        "tan",
        "const",
        "idc_exact",
        "idc_nominal",
        "slotine_li",
        "cbf_qp",
    ]
    assert list(prepared.designs) == ["log", "tan", "const"]
    assert prepared.baselines["idc_exact"].model_scale == 1.0
    assert prepared.baselines["idc_nominal"].model_scale == 0.5  # the fallback
    assert "idc_exact" not in prepared.notes
    # The paper's trajectory, bounds and initial state.
    paper = prepare(load_scenario("paper"))
    np.testing.assert_allclose(prepared.Delta, paper.Delta)
    np.testing.assert_allclose(prepared.q0, paper.q0)
    np.testing.assert_allclose(
        prepared.trajectory.Eval(1.3)[0], paper.trajectory.Eval(1.3)[0]
    )
