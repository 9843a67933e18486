"""Identification from logs, checked against arms the code under test does
not see: each test draws its own true arm (bodies scaled, a payload added),
makes its log with Drake's own inverse dynamics, and compares the estimate
with that arm."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from arms import random_serial_arm
from identification_logs import (
    NOISE_TAU,
    held_out_relative_error,
    make_log,
    make_plant,
    true_arm,
)

from blf_drake.identification.filtering import FilterSettings, sample_interval
from blf_drake.identification.identify import identify
from blf_drake.identification.least_squares import PoorlyExcitedError
from blf_drake.model.full_parameters import (
    pseudo_inertia,
    write_full_parameters,
)
from blf_drake.model.regressor import JointTorqueRegressor


@pytest.fixture(scope="module")
def iiwa():
    plant = make_plant("iiwa14")
    return plant, JointTorqueRegressor(plant, base=True)


def test_pseudo_inertia_is_the_second_moment_of_point_masses():
    """J = Σ m_k [p_k; 1][p_k; 1]ᵀ for a body of point masses, its θ_B
    summed independently (m, Σ m p, I about the origin)."""
    rng = np.random.default_rng(3)
    masses, points = rng.uniform(0.1, 2.0, 5), rng.normal(size=(5, 3))
    inertia = sum(
        m * (p @ p * np.eye(3) - np.outer(p, p))
        for m, p in zip(masses, points, strict=True)
    )
    theta_B = np.r_[
        masses.sum(),
        masses @ points,
        np.diag(inertia),
        inertia[0, 1],
        inertia[0, 2],
        inertia[1, 2],
    ]
    expected = sum(
        m * np.outer(np.r_[p, 1.0], np.r_[p, 1.0])
        for m, p in zip(masses, points, strict=True)
    )
    np.testing.assert_allclose(pseudo_inertia(theta_B), expected, atol=1e-12)


def test_full_parameters_written_into_a_context_read_back(iiwa):
    plant, _ = iiwa
    context = true_arm(plant, np.random.default_rng(4))
    full = JointTorqueRegressor(plant)
    theta = full.parameters(context)
    theta[-7:] *= 1.7  # reflected inertias changed too
    theta[-14:-7] = 0.3  # and dampings
    written = plant.CreateDefaultContext()
    write_full_parameters(plant, written, theta)
    np.testing.assert_allclose(full.parameters(written), theta, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("arm", ["iiwa14", "panda", "two_link_direct_drive"])
def test_noise_free_estimate_reproduces_the_true_arms_inverse_dynamics(arm):
    rng = np.random.default_rng({"iiwa14": 10, "panda": 11}.get(arm, 12))
    plant = make_plant(arm)
    context = true_arm(plant, rng)
    log = make_log(plant, context, rng)
    result = identify([log], plant)
    error = held_out_relative_error(plant, context, result.base, result.theta_base, rng)
    assert error < 1e-4
    assert all(b["physically_valid"] for b in result.bodies().values())
    for rms in result.torque_rms().values():
        assert rms["relative"] < 1e-4


def test_a_random_arm_with_drives_damping_and_a_prismatic_joint():
    """Damping and reflected inertia identified with the bodies, on an arm
    the library does not ship."""
    plant = random_serial_arm("RPRR", seed=7, drives=True)
    rng = np.random.default_rng(13)
    context = true_arm(plant, rng, payload=0.3)
    for index in plant.GetJointIndices():
        joint = plant.get_joint(index)
        if joint.num_velocities():
            joint.SetDampingVector(context, rng.uniform(0.1, 0.5, 1))
    for index in plant.GetJointActuatorIndices():
        actuator = plant.get_joint_actuator(index)
        actuator.SetRotorInertia(
            context, actuator.rotor_inertia(context) * rng.uniform(0.7, 1.3)
        )
    result = identify([make_log(plant, context, rng)], plant)
    error = held_out_relative_error(plant, context, result.base, result.theta_base, rng)
    assert error < 1e-4
    full = JointTorqueRegressor(plant)
    truth = full.parameters(context)
    damping = slice(len(truth) - 8, len(truth) - 4)  # identifiable on their own
    np.testing.assert_allclose(result.theta_full[damping], truth[damping], rtol=1e-3)


def test_with_noise_the_consistent_estimate_is_valid_where_least_squares_is_not(iiwa):
    plant, base = iiwa
    rng = np.random.default_rng(20)
    context = true_arm(plant, rng)
    log = make_log(plant, context, rng, noise=True)
    result = identify([log], plant, base=base)
    report = result.json()
    assert all(b["physically_valid"] for b in report["bodies"].values())
    assert all(
        b["min_pseudo_inertia_eigenvalue"] >= 0 for b in report["bodies"].values()
    )
    # Plain least squares (its full parameters nearest the nominal model):
    # the payload's body, massless in the nominal model, is not a body.
    ls_bodies = report["least_squares"]["bodies"]
    assert not all(b["physically_valid"] for b in ls_bodies.values())
    for rms in report["torque_rms"].values():
        assert rms["unfiltered"] < 2 * NOISE_TAU  # against the noisy τ itself
        assert rms["absolute"] < 2 * NOISE_TAU
    error = held_out_relative_error(plant, context, base, result.theta_base, rng)
    assert error < 1e-2


def test_the_ellipsoid_and_covariance_are_those_of_the_base_parameters(iiwa):
    plant, base = iiwa
    rng = np.random.default_rng(21)
    context = true_arm(plant, rng)
    result = identify([make_log(plant, context, rng, noise=True)], plant, base=base)
    ellipsoid = result.least_squares.ellipsoid(0.95)
    r = len(base.parameter_names)
    shape = np.array(ellipsoid["shape"])
    assert shape.shape == (r, r)
    np.testing.assert_allclose(shape, shape.T, rtol=1e-10, atol=0)
    assert np.linalg.eigvalsh(shape)[0] > 0
    # χ²(r) at 0.95 exceeds r (its mean) and stays below r + 3√(2r).
    assert r < ellipsoid["chi2"] < r + 3 * np.sqrt(2 * r)


def test_a_sensor_log_is_fitted_with_the_nominal_reflected_inertia(iiwa):
    """τ from a link-side sensor lacks I_r v̇; with the true I_r nominal
    (only the bodies scaled), the fit is as exact as an applied log's."""
    plant, base = iiwa
    rng = np.random.default_rng(22)
    context = true_arm(plant, rng, payload=0.0)
    log = make_log(plant, context, rng, torque="sensor")
    result = identify([log], plant, base=base)
    error = held_out_relative_error(plant, context, base, result.theta_base, rng)
    assert error < 1e-4


def test_a_joint_that_never_moves_is_not_identifiable(iiwa):
    plant, base = iiwa
    rng = np.random.default_rng(23)
    context = plant.CreateDefaultContext()
    moving = np.ones(7, dtype=bool)
    moving[6] = False
    log = make_log(plant, context, rng, moving=moving)
    with pytest.raises(PoorlyExcitedError, match=r"base parameters are not identif"):
        identify([log], plant, base=base)


def test_too_short_and_unevenly_sampled_logs_are_refused(iiwa):
    plant, base = iiwa
    rng = np.random.default_rng(24)
    log = make_log(plant, plant.CreateDefaultContext(), rng, duration=1.0)
    with pytest.raises(ValueError, match=r"log: 1000 samples .* needs"):
        identify([log], plant, base=base)
    t = np.r_[0.0, 0.001, 0.002, 0.004, 0.005]
    with pytest.raises(ValueError, match=r"not sampled uniformly .* t = 0.002"):
        sample_interval(t)
    with pytest.raises(ValueError, match=r"cutoff = 600 Hz: must be below half"):
        FilterSettings(cutoff=600.0).check(1000.0)


def test_identify_cli_writes_the_contract_and_refuses_another_arms_log(tmp_path):
    rng = np.random.default_rng(25)
    plant = make_plant("two_link_direct_drive")
    path = tmp_path / "two_link.npz"
    make_log(plant, true_arm(plant, rng), rng, duration=20.0).save(path)
    out = tmp_path / "ident.json"
    command = [sys.executable, "-m", "blf_drake", "identify", str(path)]
    done = subprocess.run(
        [*command, "--scenario", "paper", "--write", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    data = json.loads(out.read_text())
    for key in (
        "theta_full",
        "theta_base",
        "base_parameter_names",
        "covariance",
        "ellipsoid",
        "torque_rms",
        "condition_number",
        "bodies",
    ):
        assert key in data
    full = JointTorqueRegressor(plant)
    assert len(data["theta_full"]) == len(full.full_parameter_names)
    refused = subprocess.run(
        [*command, "--scenario", "iiwa14"], capture_output=True, text=True, timeout=300
    )
    assert refused.returncode == 2
    assert refused.stderr.count("\n") == 1
    assert str(path) in refused.stderr
    still = tmp_path / "still.npz"  # joint 2 never moves
    moving = np.array([True, False])
    make_log(plant, true_arm(plant, rng), rng, duration=20.0, moving=moving).save(still)
    refused = subprocess.run(
        [
            sys.executable,
            "-m",
            "blf_drake",
            "identify",
            str(still),
            "--scenario",
            "paper",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert refused.returncode == 2
    assert refused.stderr.count("\n") == 1
    assert "base parameters are not identifiable" in refused.stderr


def test_the_95_percent_ellipsoid_holds_the_truth_about_95_percent_of_the_time():
    """30 noisy logs of one drawn two-link arm (new motion and noise each):
    the true base parameters lie in the ellipsoid in ≥ 85 % of them (at 95 %
    and 30 draws, fewer than 26 inside has probability ~6 %; the seed fixes
    the draws). Without the correlation factor the same ellipsoids hold it
    far less often."""
    plant = make_plant("two_link_direct_drive")
    base, full = JointTorqueRegressor(plant, base=True), JointTorqueRegressor(plant)
    rng = np.random.default_rng(5)
    context = true_arm(plant, rng)
    truth = base.theta_map @ full.parameters(context)
    inside = uninflated = 0
    for _ in range(30):
        log = make_log(plant, context, rng, noise=True, duration=20.0)
        fit = identify([log], plant, base=base).least_squares
        e = fit.ellipsoid(0.95)
        d = truth - np.array(e["centre"])
        d2 = d @ np.linalg.solve(np.array(e["shape"]), d)
        inside += d2 <= 1.0
        uninflated += d2 * fit.covariance_inflation <= 1.0
    assert inside >= 26
    assert uninflated < inside
