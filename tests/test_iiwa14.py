"""The 7-dof iiwa14 scenario: automatic base regressor, rho: auto, closed loop.

A shortened horizon: the trajectory has ramped up enough by 2 s for the
gravity load on joint 2 to push `const` out of its bound (at about 1.6 s).
"""

import numpy as np
import pytest

from blf_drake.scenario import load_scenario, prepare, report_design, run_design

HORIZON = 2.0


@pytest.fixture(scope="module")
def iiwa():
    prepared = prepare(load_scenario("iiwa14"))
    results = {name: run_design(prepared, name, HORIZON) for name in prepared.designs}
    return prepared, results


def test_scenario_uses_the_base_regressor_and_estimated_rho(iiwa):
    prepared, _ = iiwa
    assert prepared.gains.Gamma.shape == (50,)
    rho = prepared.rho_estimate
    assert rho is not None and rho.margin == 1.5 and rho.r_max == 1.0
    assert prepared.gains.rho1 == (rho.rho1, 0.0)
    assert prepared.gains.rho2 == (rho.rho2, 0.0)
    # With the margin applied, fresh samples stay under the bound.
    assert rho.worst_ratio < 1.0


@pytest.mark.parametrize("design", ["log", "tan"])
def test_barrier_designs_keep_every_joint_inside(iiwa, design):
    prepared, results = iiwa
    result = results[design]
    assert result.status == "ok", result.message
    e = result.qd - result.q
    assert np.all(np.abs(e) < result.Delta)
    bound = prepared.designs[design].certified_bound(result.V_initial)
    assert np.all(np.max(np.abs(e), axis=0) <= bound)


@pytest.mark.parametrize("design", ["log", "tan", "const"])
def test_lyapunov_rate_is_negative_with_rho_auto(iiwa, design):
    prepared, results = iiwa
    result = results[design]
    assert np.max(result.Vdot) < 0.0
    report = report_design(prepared, result)
    assert report["chi_bound_holds"], report["worst_chi_ratio"]
    assert report["vdot_bound_holds"]


def test_const_leaves_the_bound_on_joint_2(iiwa):
    result = iiwa[1]["const"]
    ratio = np.max(np.abs(result.qd - result.q) / result.Delta, axis=0)
    assert result.status == "constraint_violated"
    assert ratio[1] > 1.0
    assert np.argmax(ratio) == 1
