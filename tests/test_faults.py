"""A true arm other than the nominal one: scaled parameters, a payload, sweeps.

The controller starts from the nominal model (θ̂(0) = theta_hat0_scale × the
nominal θ); its analysis (V, V̇, θ̃, χ) must follow the arm simulated. The
integral identity ∫ V̇ dt = V(T) − V(0) fails if it does not: V̇ is computed
from the analysis model, while the logged q, v come from the true arm.
Short horizons (≤ 3 s) keep the file to seconds.
"""

import json
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest
from arms import DRIVEN_ARM_URDF, driven_arm
from pydrake.multibody.tree import JacobianWrtVariable

from blf_drake.model.arms import moving_bodies, scale_parameters
from blf_drake.model.regressor import JointTorqueRegressor
from blf_drake.model.true_arm import (
    damped_joints,
    scale_true_parameters,
    true_theta_parts,
)
from blf_drake.scenario import (
    ScenarioError,
    find_scenario,
    parse_scenario,
    prepare,
    report_design,
    simulate_design,
)
from blf_drake.sweep.monte_carlo import draw_run, run_sweep
from blf_drake.systems.diagram import MakeRegressor

PAPER = find_scenario("paper").read_text()


def simpson(y, t):
    """Composite Simpson's rule on uniform samples (an odd count)."""
    h = t[1] - t[0]
    np.testing.assert_allclose(np.diff(t), h, rtol=1e-6)
    assert len(y) % 2 == 1
    return h / 3 * (y[0] + y[-1] + 4 * y[1:-1:2].sum() + 2 * y[2:-1:2].sum())


def paper(extra: str, duration: float):
    text = PAPER.replace("duration: 20.0", f"duration: {duration}")
    return prepare(parse_scenario(text + extra))


def run(prepared, design="tan"):
    """(loop, result) of the scenario's run of ``design``."""
    return simulate_design(prepared, design)


def lyapunov_value(prepared, context, design, q, v, t, theta_hat):
    """V = ½ rᵀ M r + barrier + ½ θ̃ᵀ Γ⁻¹ θ̃, computed here from ``context``."""
    plant, gains = prepared.plant, prepared.gains
    qd, qd_dot, _ = prepared.trajectory.Eval(t)
    e, e_dot = qd - q, qd_dot - v
    r = e_dot + gains.alpha * e
    plant.SetPositions(context, q)
    M = plant.CalcMassMatrix(context)
    regressor = MakeRegressor(plant, prepared.scenario.regressor)
    theta_tilde = regressor.parameters(context) - theta_hat
    return (
        0.5 * r @ M @ r
        + prepared.designs[design].potential(e)
        + 0.5 * theta_tilde @ (theta_tilde / gains.Gamma)
    )


@pytest.fixture(scope="module")
def scaled():
    prepared = paper("faults: {true_theta_scale: [1.3]}\n", 3.0)
    return prepared, *run(prepared)


def test_scaled_arm_analysis_uses_the_true_parameters(scaled):
    prepared, loop, result = scaled
    plant = prepared.plant
    # Independently: every mass (whole spatial inertia) and damping × 1.3.
    context = plant.CreateDefaultContext()
    for body in moving_bodies(plant):
        body.SetMass(context, 1.3 * body.get_mass(context))
    for joint in damped_joints(plant):
        joint.SetDampingVector(context, 1.3 * joint.GetDampingVector(context))
    controller = loop.controller
    regressor = MakeRegressor(plant, prepared.scenario.regressor)
    nominal = regressor.parameters(plant.CreateDefaultContext())
    true = regressor.parameters(context)
    np.testing.assert_allclose(true, 1.3 * nominal, rtol=1e-12)
    np.testing.assert_allclose(controller.theta, true, rtol=1e-12)
    # θ̂(0) is still the nominal model's (scale 0 here).
    np.testing.assert_array_equal(result.theta_hat[0], 0.0 * nominal)
    V0 = lyapunov_value(
        prepared, context, "tan", prepared.q0, prepared.v0, 0.0, result.theta_hat[0]
    )
    assert result.V_initial == pytest.approx(V0, rel=1e-12)
    assert result.V[0] == pytest.approx(V0, rel=1e-12)


def test_scaled_arm_integral_of_lyapunov_rate(scaled):
    _, _, result = scaled
    assert result.status == "ok", result.message
    assert result.t[-1] == pytest.approx(3.0)
    np.testing.assert_allclose(
        simpson(result.Vdot, result.t), result.V[-1] - result.V[0], rtol=1e-6
    )


def test_scaled_arm_report_says_so(scaled):
    prepared, _, result = scaled
    report = report_design(prepared, result)
    assert "true arm: parameters x [1.3]" in report["message"]
    assert report["V_initial"] == result.V_initial


def test_per_part_scales(two_link_plant):
    plant = two_link_plant
    context = plant.CreateDefaultContext()
    scale_true_parameters(plant, context, [1.1, 1.2, 0.9, 0.8])
    default = plant.CreateDefaultContext()
    for body, s in zip(moving_bodies(plant), [1.1, 1.2], strict=True):
        assert body.get_mass(context) == pytest.approx(s * body.get_mass(default))
        np.testing.assert_allclose(
            body.CalcCenterOfMassInBodyFrame(context),
            body.CalcCenterOfMassInBodyFrame(default),
        )
    for joint, s in zip(damped_joints(plant), [0.9, 0.8], strict=True):
        np.testing.assert_allclose(
            joint.GetDampingVector(context), s * joint.GetDampingVector(default)
        )
    with pytest.raises(ValueError, match=r"true_theta_scale has 3 values: give 1"):
        scale_true_parameters(plant, context, [1.0, 1.0, 1.0])


# ------------------------------------------------- an arm with drives


def drive_values(plant, context):
    """(rotor inertia, gear ratio) of every actuator in ``context``."""
    return np.array(
        [
            (a.rotor_inertia(context), a.gear_ratio(context))
            for a in map(plant.get_joint_actuator, plant.GetJointActuatorIndices())
        ]
    )


def test_true_theta_parts(two_link_plant):
    parts = true_theta_parts(two_link_plant)
    assert (len(parts.bodies), len(parts.joints), parts.actuators) == (2, 2, [])
    assert parts.total == 4
    assert parts.describe() == "2 moving bodies, then 2 joints"
    # motor_3 of the driven arm is a direct drive (no rotor inertia).
    parts = true_theta_parts(driven_arm())
    assert [a.name() for a in parts.actuators] == ["motor_1", "motor_2", "motor_4"]
    assert parts.total == 4 + 4 + 3
    assert parts.describe() == (
        "4 moving bodies, then 4 joints, then 3 actuators with a rotor inertia"
    )


@pytest.mark.parametrize("base", [False, True], ids=["full", "base"])
def test_scale_parameters_scales_theta_with_drives(base):
    """θ → s θ with reflected inertias: the rotor inertias × s, gears kept."""
    plant = driven_arm()
    regressor = JointTorqueRegressor(plant, base=base)
    nominal = plant.CreateDefaultContext()
    scaled = plant.CreateDefaultContext()
    scale_parameters(plant, scaled, 1.7)
    np.testing.assert_allclose(
        regressor.parameters(scaled), 1.7 * regressor.parameters(nominal), rtol=1e-13
    )
    before, after = drive_values(plant, nominal), drive_values(plant, scaled)
    np.testing.assert_allclose(after[:, 0], 1.7 * before[:, 0], rtol=1e-15)
    np.testing.assert_array_equal(after[:, 1], before[:, 1])
    # Independently of θ: M(q), reflected inertia on its diagonal, × s.
    q = np.array([0.3, -0.7, 0.1, 1.2])
    for context in (nominal, scaled):
        plant.SetPositions(context, q)
    M = plant.CalcMassMatrix(nominal)
    np.testing.assert_allclose(
        plant.CalcMassMatrix(scaled), 1.7 * M, rtol=1e-13, atol=1e-13 * np.abs(M).max()
    )


DRIVEN_SCALES = [1.1, 1.2, 0.9, 0.8, 1.3, 0.7, 1.4, 0.6, 1.25, 0.75, 1.5]


def test_per_part_scales_with_drives():
    plant = driven_arm()
    context = plant.CreateDefaultContext()
    default = plant.CreateDefaultContext()
    scale_true_parameters(plant, context, DRIVEN_SCALES)
    for body, s in zip(moving_bodies(plant), DRIVEN_SCALES[:4], strict=True):
        assert body.get_mass(context) == pytest.approx(s * body.get_mass(default))
    for joint, s in zip(damped_joints(plant), DRIVEN_SCALES[4:8], strict=True):
        np.testing.assert_allclose(
            joint.GetDampingVector(context), s * joint.GetDampingVector(default)
        )
    # motor_1, motor_2, motor_4 take the last three scales; motor_3 has no rotor.
    rotor = drive_values(plant, context)
    np.testing.assert_allclose(
        rotor[:, 0],
        np.array([1.25, 0.75, 1.0, 1.5]) * drive_values(plant, default)[:, 0],
        rtol=1e-15,
    )
    np.testing.assert_array_equal(rotor[:, 1], drive_values(plant, default)[:, 1])
    theta = JointTorqueRegressor(plant).parameters(context)
    np.testing.assert_allclose(
        theta[-4:], np.array([1.25 * 0.6, 0.75 * 1.024, 0.0, 1.5 * 0.025]), rtol=1e-12
    )
    with pytest.raises(
        ValueError,
        match=r"true_theta_scale has 8 values: give 1, or 11 \(4 moving bodies, "
        r"then 4 joints, then 3 actuators with a rotor inertia\)",
    ):
        scale_true_parameters(plant, context, DRIVEN_SCALES[:8])


@pytest.fixture(scope="module")
def driven_scenario(tmp_path_factory) -> str:
    """A scenario of the driven arm (its URDF in a file), tan design only."""
    model = tmp_path_factory.mktemp("models") / "driven_arm.urdf"
    model.write_text(DRIVEN_ARM_URDF)
    return f"""arm: {model}
regressor: automatic_base
duration: 1.0
trajectory: {{kind: sine_ramp, amplitude: [0.5, 0.4, 0.1, 0.6], frequency: 1.0}}
initial_state: {{q: [0.0, 0.0, 0.0, 0.0], v: [0.0, 0.0, 0.0, 0.0]}}
theta_hat0_scale: 1.0
controller:
  alpha: [1.0, 1.0, 1.0, 1.0]
  Kr: [1.0, 1.0, 1.0, 1.0]
  Delta: [0.1, 0.1, 0.1, 0.1]
  Gamma: [1.0]
  kn: 0.25
  rho1: [1.0, 0.0]
  rho2: [1.0, 0.0]
  designs:
    tan: {{k: [1.0, 1.0, 1.0, 1.0]}}
"""


def test_driven_arm_analysis_follows_scaled_rotors(driven_scenario):
    """Per-part scales, the rotor inertias' among them: the controller's θ is
    the true arm's (reflected inertias scaled), and ∫ V̇ dt = V(T) − V(0)
    holds along the run (measured to 9e-7 of the change)."""
    scales = ", ".join(map(str, DRIVEN_SCALES))
    prepared = prepare(
        parse_scenario(driven_scenario + f"faults: {{true_theta_scale: [{scales}]}}\n")
    )
    loop, result = run(prepared)
    assert result.status == "ok", result.message
    plant = prepared.plant
    true = plant.CreateDefaultContext()
    scale_true_parameters(plant, true, DRIVEN_SCALES)
    regressor = MakeRegressor(plant, prepared.scenario.regressor)
    np.testing.assert_allclose(
        loop.controller.theta, regressor.parameters(true), rtol=1e-12
    )
    np.testing.assert_allclose(
        simpson(result.Vdot, result.t), result.V[-1] - result.V[0], rtol=1e-5
    )


def test_sweep_draws_a_scale_per_rotor(driven_scenario):
    scenario = parse_scenario(driven_scenario + "sweep: {true_theta_spread: 0.2}\n")
    drawn, draws = draw_run(scenario, 5, 0)
    scales = draws["true_theta_scale"]
    assert len(scales) == 11  # 4 bodies, 4 joints, 3 actuators with a rotor
    assert all(0.8 <= s <= 1.2 for s in scales)
    prepared = prepare(drawn)
    plant = prepared.plant
    (_, true), *_ = prepared.true_segments()
    rotors = [0, 1, 3]  # motor_1, motor_2, motor_4
    nominal = drive_values(plant, plant.CreateDefaultContext())[rotors, 0]
    np.testing.assert_allclose(
        drive_values(plant, true)[rotors, 0], np.array(scales[8:]) * nominal, rtol=1e-15
    )


def test_wrong_count_for_a_driven_arm_is_refused(driven_scenario):
    with pytest.raises(
        ScenarioError,
        match=r"faults.true_theta_scale = \[1.0, 2.0\]: give 1 value or 11 "
        r"\(4 moving bodies, then 4 joints, then 3 actuators with a rotor inertia\)",
    ):
        prepare(
            parse_scenario(driven_scenario + "faults: {true_theta_scale: [1.0, 2.0]}\n")
        )


PAYLOAD = "faults: {payload: {mass: 0.5, time: 1.0, position: [0.5, 0.02, 0.0]}}\n"


@pytest.fixture(scope="module")
def payload():
    prepared = paper(PAYLOAD, 2.0)
    return prepared, *run(prepared)


def test_payload_run_goes_on_past_it(payload):
    _, _, result = payload
    assert result.status == "ok", result.message
    assert result.t[-1] == pytest.approx(2.0)
    assert [c["time"] for c in result.plant_changes] == [1.0]


def test_payload_mass_matrix_and_theta(payload):
    prepared, loop, result = payload
    plant = prepared.plant
    before, after = (c for _, c in prepared.true_segments())
    q = result.q[1500]
    p_BoP_B = np.array([0.5, 0.02, 0.0])
    for context in (before, after):
        plant.SetPositions(context, q)
    J_P = plant.CalcJacobianTranslationalVelocity(
        before,
        JacobianWrtVariable.kV,
        plant.GetBodyByName("link_2").body_frame(),
        p_BoP_B,
        plant.world_frame(),
        plant.world_frame(),
    )
    np.testing.assert_allclose(
        plant.CalcMassMatrix(after),
        plant.CalcMassMatrix(before) + 0.5 * J_P.T @ J_P,
        rtol=1e-12,
    )
    # After the run the controller's analysis model is the arm with payload.
    regressor = MakeRegressor(plant, prepared.scenario.regressor)
    np.testing.assert_allclose(loop.controller.theta, regressor.parameters(after))


def test_payload_lyapunov_integral_on_each_segment_and_the_jump(payload):
    prepared, _, result = payload
    k = int(np.flatnonzero(result.t == 1.0)[0])  # the sample before the change
    first, second = slice(0, k + 1), slice(k + 1, len(result.t) - 1)
    for part in (first, second):
        t, V, Vdot = result.t[part], result.V[part], result.Vdot[part]
        np.testing.assert_allclose(simpson(Vdot, t), V[-1] - V[0], rtol=1e-6)
    # The jump at t = 1 s: ½ rᵀ ΔM r + the change of ½ θ̃ᵀ Γ⁻¹ θ̃ (θ changed).
    change = result.plant_changes[0]
    assert change["V_before"] == pytest.approx(result.V[k], rel=1e-12)
    before, after = (c for _, c in prepared.true_segments())
    args = ("tan", result.q[k], result.v[k], 1.0, result.theta_hat[k])
    V_minus = lyapunov_value(prepared, before, *args)
    V_plus = lyapunov_value(prepared, after, *args)
    assert change["V_before"] == pytest.approx(V_minus, rel=1e-12)
    assert change["V_after"] - change["V_before"] == pytest.approx(
        V_plus - V_minus, rel=1e-9
    )
    assert V_plus - V_minus > 0.01  # a real jump, not rounding
    report = report_design(prepared, result)
    assert "V jumps from" in report["message"]


def test_sweep_draws_true_parameters_whichever_executor():
    scenario = parse_scenario(PAPER + "sweep: {true_theta_spread: 0.5}\n")

    def sweep(executor=None):
        records = run_sweep(
            scenario, 3, seed=3, duration=0.2, designs=["tan"], executor=executor
        )
        for record in records:
            record.get("report", {}).pop("wall_time_s", None)
        return json.loads(json.dumps(records))

    serial = sweep()
    with ProcessPoolExecutor(2) as pool:
        pooled = sweep(pool)
    assert pooled == serial
    scales = [r["draws"]["true_theta_scale"] for r in serial]
    assert all(len(s) == 4 for s in scales)  # 2 bodies, then 2 joints
    assert np.all((np.array(scales) >= 0.5) & (np.array(scales) <= 1.5))
    assert len({tuple(s) for s in scales}) == 3
    # V(0) = ½ θᵀ Γ⁻¹ θ + … of each run's own true arm.
    assert len({r["report"]["V_initial"] for r in serial}) == 3


@pytest.mark.parametrize(
    "extra, match",
    [
        (
            "faults: {true_theta_scale: [0.0]}\n",
            r"faults.true_theta_scale\[0\] = 0.0: must be > 0",
        ),
        (
            "faults: {true_theta_scale: [.nan]}\n",
            r"faults.true_theta_scale\[0\] = nan: must be finite",
        ),
        (
            "faults: {true_theta_scale: [1.0, 2.0]}\n",
            r"faults.true_theta_scale = \[1.0, 2.0\]: give 1 value or 4",
        ),
        (
            "faults: {payload: {mass: -1.0}}\n",
            r"faults.payload.mass = -1.0: must be >= 0",
        ),
        (
            "faults: {payload: {mass: .inf}}\n",
            r"faults.payload.mass = inf: must be finite",
        ),
        (
            "faults: {payload: {mass: 1.0, time: 30.0}}\n",
            r"faults.payload.time = 30.0: must be in \[0, duration = 20\]",
        ),
        (
            "faults: {payload: {mass: 1.0, time: -1.0}}\n",
            r"faults.payload.time = -1.0: must be in \[0, duration = 20\]",
        ),
        (
            "faults: {payload: {position: [1.0]}}\n",
            r"faults.payload.position = \[1.0\]: must have 3 entries",
        ),
        ("faults: {payload: {color: 1}}\n", r"unknown key 'faults.payload.color'"),
    ],
)
def test_bad_true_arm_is_refused(extra, match):
    with pytest.raises(ScenarioError, match=match):
        prepare(parse_scenario(PAPER + extra))


@pytest.mark.parametrize("spread", ["1.0", "-0.1", ".nan"])
def test_bad_spread_is_refused(spread):
    scenario = parse_scenario(PAPER + f"sweep: {{true_theta_spread: {spread}}}\n")
    with pytest.raises(ScenarioError, match=r"sweep.true_theta_spread = .*: must be"):
        run_sweep(scenario, 1, duration=0.1)


COMPARE = find_scenario("compare").read_text()


@pytest.mark.parametrize(
    "design, extra",
    [
        ("slotine_li", ""),  # V, V̇ replayed from the logs (its own Lyapunov)
        ("tan", "  torque_limit: [200.0, 200.0]\n"),  # replayed (faults active)
    ],
)
def test_replayed_lyapunov_follows_the_true_arm_on_each_segment(design, extra):
    text = COMPARE.replace("duration: 20.0", "duration: 2.0")
    faults = (
        "faults:\n  true_theta_scale: [1.2]\n"
        "  payload: {mass: 0.5, time: 1.0, position: [0.5, 0.0, 0.0]}\n" + extra
    )
    prepared = prepare(parse_scenario(text + faults))
    _, result = run(prepared, design)
    assert result.status in ("ok", "constraint_violated"), result.message
    assert result.V[0] == pytest.approx(result.V_initial, rel=1e-12)
    k = int(np.flatnonzero(result.t == 1.0)[0])
    for part in (slice(0, k + 1), slice(k + 1, len(result.t) - 1)):
        t, V, Vdot = result.t[part], result.V[part], result.Vdot[part]
        np.testing.assert_allclose(simpson(Vdot, t), V[-1] - V[0], rtol=1e-6)
    change = result.plant_changes[0]
    assert change["V_before"] == pytest.approx(result.V[k], rel=1e-9)


@pytest.mark.parametrize(
    "design, edit",
    [
        ("tan", ("  kn: 0.25\n", "  kn: 0.25\n  sample_period: 0.002\n")),
        (
            "tan",
            (
                "theta_hat0_scale: 0.0",
                "faults: {noise_q: 1.0e-4}\ntheta_hat0_scale: 0.0",
            ),
        ),
        ("slotine_li", ("", "")),
    ],
    ids=["sampled", "noisy", "slotine_li"],
)
def test_every_controller_kind_takes_the_true_parameters(design, edit):
    text = COMPARE.replace("duration: 20.0", "duration: 0.05").replace(*edit)
    if "faults:" in text:
        text = text.replace(
            "faults: {noise_q: 1.0e-4}",
            "faults: {noise_q: 1.0e-4, true_theta_scale: [1.3]}",
        )
    else:
        text += "faults: {true_theta_scale: [1.3]}\n"
    prepared = prepare(parse_scenario(text))
    loop, result = run(prepared, design)
    assert result.status == "ok", result.message
    regressor = MakeRegressor(prepared.plant, prepared.scenario.regressor)
    nominal = regressor.parameters(prepared.plant.CreateDefaultContext())
    np.testing.assert_allclose(loop.controller.theta, 1.3 * nominal, rtol=1e-12)
    # V(0) has θ̃(0) = 1.3 θ − θ̂(0) = 1.3 θ (θ̂(0) = 0 × nominal θ).
    theta_term = 0.5 * (1.3 * nominal) @ (1.3 * nominal / prepared.gains.Gamma)
    assert result.V_initial >= theta_term
    assert result.V_initial - theta_term < 0.01 * theta_term


def test_replayed_lyapunov_rate_under_noise_is_that_of_the_noisy_law():
    """Noise held 5 ms, logged every 1 ms: within each hold V̇ is continuous,
    and Simpson's ∫V̇ over its last 4 ms must be the change of V there.
    That holds only with θ̂' of the law at the state the controller read
    (here off the true one by σ_v = 0.05 rad/s)."""
    prepared = paper("faults: {noise_v: 0.05, noise_period: 0.005}\n", 1.0)
    _, result = run(prepared)
    assert result.status == "ok", result.message
    errors, scale = [], 0.0
    for m in range(len(result.t) // 5 - 1):
        hold = slice(5 * m + 1, 5 * m + 6)  # samples that carry noise sample m
        t, V, Vdot = result.t[hold], result.V[hold], result.Vdot[hold]
        errors.append(simpson(Vdot, t) - (V[-1] - V[0]))
        scale = max(scale, np.max(np.abs(Vdot)) * (t[-1] - t[0]))
    # Measured 1.4e-6 of the largest |∫V̇| over a hold (0.43 with θ̂' of the
    # law at the true state instead).
    assert np.max(np.abs(errors)) < 1e-4 * scale


def test_noise_and_a_payload_replay_every_segment_at_its_samples():
    """Faults and a change of the true arm: the replayed analysis has one row
    per logged sample (each segment sliced whole), and ∫V̇ = ΔV holds within
    each segment, V and V̇ along the true state."""
    noise = "faults: {noise_v: 0.001, payload: {mass: 0.5, time: 1.0}}\n"
    prepared = paper(noise, 2.0)
    _, result = run(prepared)
    samples = len(result.t)
    for name in ("e", "r", "V", "Vdot"):
        assert getattr(result, name).shape[0] == samples, name
    k = int(np.flatnonzero(result.t == 1.0)[0])
    for part in (slice(0, k + 1), slice(k + 1, samples - 1)):  # odd counts
        t, V, Vdot = result.t[part], result.V[part], result.Vdot[part]
        # Noise makes V̇ jump at each noise sample: a looser quadrature bound.
        np.testing.assert_allclose(simpson(Vdot, t), V[-1] - V[0], rtol=1e-2)
    report = report_design(prepared, result)
    assert report["barrier_domain_samples"] is not None


@pytest.mark.parametrize(
    ("drive", "message"),
    [
        (
            '<drake:rotor_inertia value="-6.0e-5"/><drake:gear_ratio value="100"/>',
            "has a negative rotor inertia -6e-05",
        ),
        (
            '<drake:rotor_inertia value="6.0e-5"/><drake:gear_ratio value="0"/>',
            "but gear ratio 0, so no reflected inertia",
        ),
    ],
)
def test_a_drive_written_wrong_is_refused(tmp_path, driven_scenario, drive, message):
    from blf_drake.scenario import ScenarioError, parse_scenario

    good = '<drake:rotor_inertia value="6.0e-5"/><drake:gear_ratio value="100"/>'
    assert good in DRIVEN_ARM_URDF
    model = tmp_path / "driven_arm.urdf"
    model.write_text(DRIVEN_ARM_URDF.replace(good, drive, 1))
    text = driven_scenario.replace(driven_scenario.splitlines()[0], f"arm: {model}")
    with pytest.raises(ScenarioError, match=message):
        prepare(parse_scenario(text))
