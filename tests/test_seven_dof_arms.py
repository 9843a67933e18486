"""The 7-dof scenarios (iiwa14, panda): real drives, the automatic base
regressor, rho: auto, the closed loop on the arm's own limits.

A shortened horizon: by 2 s the trajectory has ramped up enough for the
gravity load to push `const` out of its bound (iiwa14: joint 2, at about
1.6 s; panda: joint 4, from the bent home pose, at about 0.07 s).
"""

import numpy as np
import pytest
from certified import assert_premises

from blf_drake.scenario import load_scenario, prepare, report_design, run_design
from blf_drake.testing import assert_lyapunov_decreasing, assert_within_bounds

HORIZON = 2.0
#: The joint (0-based) whose gravity load takes `const` out of its bound.
CONST_LEAVES_ON = {"iiwa14": 1, "panda": 3}
#: Effort limits of the reference tables (N·m), joints 1 to 7.
EFFORT = {
    "iiwa14": [320, 320, 176, 176, 110, 40, 40],
    "panda": [87, 87, 87, 87, 12, 12, 12],
}


@pytest.fixture(scope="module", params=["iiwa14", "panda"])
def arm(request):
    prepared = prepare(load_scenario(request.param))
    results = {name: run_design(prepared, name, HORIZON) for name in prepared.designs}
    reports = {name: report_design(prepared, r) for name, r in results.items()}
    return request.param, prepared, results, reports


def test_scenario_uses_the_base_regressor_and_estimated_rho(arm):
    _, prepared, _, _ = arm
    # 94 full parameters (10 per moving body with the flange, 7 damping, 7
    # reflected inertias); their rank is checked in test_regressor.
    assert prepared.gains.Gamma.shape == (55,)
    rho = prepared.rho_estimate
    assert rho is not None and rho.margin == 1.5 and rho.r_max == 1.0
    assert prepared.gains.rho1 == (rho.rho1, 0.0)
    assert prepared.gains.rho2 == (rho.rho2, 0.0)
    # With the margin applied, fresh samples stay under the bound.
    assert rho.worst_ratio < 1.0


def test_the_arm_has_its_drives(arm):
    _, prepared, _, _ = arm
    plant = prepared.plant
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, prepared.q0)
    # With the reflected rotor inertia (0.2 kg·m² and more on every joint)
    # M(q) is far from singular; without it its least eigenvalue is ~1e-3.
    assert np.linalg.eigvalsh(plant.CalcMassMatrix(context)).min() > 0.2


@pytest.mark.parametrize("design", ["log", "tan"])
def test_barrier_designs_keep_every_joint_inside(arm, design):
    _, prepared, results, reports = arm
    result = results[design]
    assert result.status == "ok", result.message
    assert_within_bounds(result)
    e = result.qd - result.q
    bound = prepared.designs[design].certified_bound(result.V_initial)
    assert np.all(np.max(np.abs(e), axis=0) <= bound)
    assert_premises(reports[design], prepared, design)


@pytest.mark.parametrize("design", ["log", "tan", "const"])
def test_lyapunov_rate_is_negative_with_rho_auto(arm, design):
    _, _, results, reports = arm
    assert np.max(results[design].Vdot) < 0.0
    assert_lyapunov_decreasing(results[design])
    report = reports[design]
    assert report["chi_bound_holds"], report["worst_chi_ratio"]
    assert report["vdot_bound_holds"]


@pytest.mark.parametrize("design", ["log", "tan", "const"])
def test_peak_torques_stay_within_the_effort_limits(arm, design):
    name, _, results, reports = arm
    peak = np.max(np.abs(results[design].tau), axis=0)
    np.testing.assert_allclose(
        reports[design]["peak_tau_over_effort_limit"], peak / EFFORT[name], rtol=1e-12
    )
    assert np.all(peak < EFFORT[name])


def test_const_leaves_the_bound_under_the_gravity_load(arm):
    name, _, results, _ = arm
    result = results["const"]
    ratio = np.max(np.abs(result.qd - result.q) / result.Delta, axis=0)
    assert result.status == "constraint_violated"
    assert np.argmax(ratio) == CONST_LEAVES_ON[name]
    assert ratio[CONST_LEAVES_ON[name]] > 1.0
