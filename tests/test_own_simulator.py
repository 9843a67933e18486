"""The "simulate it yourself" path: ``MakeSimulator`` hands back Drake's
Simulator set up as ``run_design`` sets it up, and advancing it yourself
gives ``run_design``'s result bit for bit (the true arm, a payload picked up
mid-run and a torque limit included); stops of your own end an integrator
step there, which changes the results in their last digits only."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from blf_drake import MakeSimulator, load_scenario, prepare, run_design

FIELDS = ("t", "q", "v", "qd", "tau", "theta_hat", "e", "r", "Ke", "V", "Vdot")


def faulty_paper(torque_limit=None):
    s = load_scenario("paper")
    s.duration = 2.0
    s.faults.true_theta_scale = [1.5]
    s.faults.payload.mass = 0.3
    s.faults.payload.time = 0.7
    s.faults.payload.position = [0.1, 0.0, 0.0]
    if torque_limit is not None:
        s.faults.torque_limit = torque_limit
    return prepare(s)


def assert_same(a, b):
    assert (a.status, a.message, a.steps) == (b.status, b.message, b.steps)
    assert a.V_initial == b.V_initial
    assert a.plant_changes == b.plant_changes
    for name in FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        if x is None:
            assert y is None, name
        else:
            np.testing.assert_array_equal(x, y, err_msg=name)


def compare_with_payload():
    s = load_scenario("compare")
    s.duration = 2.0
    s.faults.true_theta_scale = [1.5]
    s.faults.payload.mass = 0.3
    s.faults.payload.time = 0.7
    return prepare(s)


@pytest.mark.parametrize("design", ["tan", "slotine_li"])
def test_own_advance_equals_run_design(design):
    prepared = compare_with_payload()
    simulator = MakeSimulator(prepared, design)
    assert isinstance(simulator.simulator, Simulator)
    simulator.AdvanceTo(2.0)
    mine = simulator.result()
    assert [c["time"] for c in mine.plant_changes] == [0.7]
    assert_same(mine, run_design(prepared, design))


def test_stops_of_your_own_cut_a_step_and_change_only_the_last_digits():
    prepared = compare_with_payload()
    simulator = MakeSimulator(prepared, "tan")
    for t in (0.25, 1.3, 2.0):
        simulator.AdvanceTo(t)
        assert simulator.simulator.get_context().get_time() == pytest.approx(t)
    mine, theirs = simulator.result(), run_design(prepared, "tan")
    assert mine.status == theirs.status
    assert abs(mine.steps - theirs.steps) <= 3  # a step ends at each stop
    np.testing.assert_allclose(mine.q, theirs.q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(mine.V, theirs.V, rtol=1e-7)


def test_a_barrier_crossing_stops_your_run_as_it_stops_run_design():
    prepared = faulty_paper(torque_limit=[5.0, 1.2])
    simulator = MakeSimulator(prepared, "tan")
    simulator.AdvanceTo(1.0)
    assert not simulator.stopped
    simulator.AdvanceTo(2.0)
    assert simulator.stopped
    mine = simulator.result()
    assert mine.status == "barrier_crossed"
    assert "reached the barrier" in mine.message
    simulator.AdvanceTo(2.0)  # nothing more once stopped
    assert simulator.result().steps == mine.steps
    assert_same(mine, run_design(prepared, "tan"))


def test_advancing_past_the_duration_it_was_made_for_is_refused():
    prepared = faulty_paper()
    simulator = MakeSimulator(prepared, "tan", 0.5)
    with pytest.raises(ValueError, match=r"t = 0.6: past the duration 0.5 s"):
        simulator.AdvanceTo(0.6)
