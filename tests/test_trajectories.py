"""Desired trajectories: the sine ramp's derivatives, and the Drake source."""

import numpy as np
import pytest
from pydrake.symbolic import Expression, Variable, exp, sin

from blf_drake.model.trajectories import SineRamp
from blf_drake.systems.trajectory_source import DesiredTrajectorySource

AMPLITUDE = np.array([0.7, 1.2, -0.4])
FREQUENCY = np.array([1.0, 2.5, 0.3])
RAMP = 0.3
OFFSET = np.array([0.2, -1.5, 0.0])


def symbolic_sine_ramp(t_value: float, offset=(0.0, 0.0, 0.0)):
    """qd, qd', qd'' by Drake's symbolic differentiation of the formula."""
    t = Variable("t")
    env = {t: t_value}
    rows = []
    for a, w, o in zip(AMPLITUDE, FREQUENCY, offset, strict=True):
        q = o + Expression(a) * sin(w * t) * (1 - exp(-RAMP * t**3))
        qd = q.Differentiate(t)
        qdd = qd.Differentiate(t)
        rows.append([q.Evaluate(env), qd.Evaluate(env), qdd.Evaluate(env)])
    return np.array(rows).T


@pytest.mark.parametrize("t", [0.0, 0.37, 1.0, 2.9, 7.5, 20.0])
def test_sine_ramp_and_its_derivatives_are_exact(t):
    trajectory = SineRamp(AMPLITUDE, FREQUENCY, RAMP)
    expected = symbolic_sine_ramp(t)
    for got, want in zip(trajectory.Eval(t), expected, strict=True):
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("t", [0.0, 0.37, 2.9])
def test_sine_ramp_about_an_offset_is_exact(t):
    trajectory = SineRamp(AMPLITUDE, FREQUENCY, RAMP, OFFSET)
    expected = symbolic_sine_ramp(t, OFFSET)
    for got, want in zip(trajectory.Eval(t), expected, strict=True):
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-14)
    np.testing.assert_array_equal(trajectory.Eval(0.0)[0], OFFSET)


def test_one_offset_for_all_joints():
    one = SineRamp(AMPLITUDE, FREQUENCY, RAMP, -0.5)
    each = SineRamp(AMPLITUDE, FREQUENCY, RAMP, [-0.5, -0.5, -0.5])
    for got, want in zip(one.Eval(1.3), each.Eval(1.3), strict=True):
        np.testing.assert_array_equal(got, want)


def test_one_frequency_for_all_joints():
    one = SineRamp(AMPLITUDE, 2.0, RAMP)
    each = SineRamp(AMPLITUDE, [2.0, 2.0, 2.0], RAMP)
    for got, want in zip(one.Eval(1.3), each.Eval(1.3), strict=True):
        np.testing.assert_array_equal(got, want)


def test_source_ports_carry_the_trajectory():
    trajectory = SineRamp(AMPLITUDE, FREQUENCY, RAMP)
    source = DesiredTrajectorySource(trajectory)
    context = source.CreateDefaultContext()
    context.SetTime(1.7)
    q, qd, qdd = trajectory.Eval(1.7)
    np.testing.assert_array_equal(
        source.GetOutputPort("desired_state").Eval(context), np.r_[q, qd]
    )
    np.testing.assert_array_equal(
        source.GetOutputPort("desired_acceleration").Eval(context), qdd
    )
    context.SetTime(2.0)  # the cached sample follows the time
    np.testing.assert_array_equal(
        source.GetOutputPort("desired_acceleration").Eval(context),
        trajectory.Eval(2.0)[2],
    )


def test_a_column_of_times_broadcasts():
    trajectory = SineRamp(AMPLITUDE, FREQUENCY, RAMP, OFFSET)
    times = np.array([0.0, 0.5, 3.0])
    batch = trajectory.Eval(times[:, None])
    for k, t in enumerate(times):
        for got, want in zip(batch, trajectory.Eval(t), strict=True):
            np.testing.assert_allclose(got[k], want, rtol=1e-15, atol=1e-16)


def test_the_source_evaluates_each_time_once_and_serves_any_context():
    """The source keeps the last time's sample: two contexts taking turns
    at different times each read their own time's trajectory, and a time
    read again (a new step from the last stage's time) costs no evaluation."""
    trajectory = SineRamp(AMPLITUDE, FREQUENCY, RAMP, OFFSET)
    calls = []

    class Counted:
        num_joints = trajectory.num_joints

        def Eval(self, t):
            calls.append(t)
            return trajectory.Eval(t)

    source = DesiredTrajectorySource(Counted())
    contexts = [source.CreateDefaultContext() for _ in range(2)]
    state, acceleration = source.get_output_port(0), source.get_output_port(1)
    for t in (0.5, 0.5, 1.25, 3.0):
        for k, context in enumerate(contexts):
            context.SetTime(t + k)
            q, qd, qdd = trajectory.Eval(t + k)
            np.testing.assert_array_equal(state.Eval(context), np.concatenate([q, qd]))
            np.testing.assert_array_equal(acceleration.Eval(context), qdd)
    # It keeps one time: contexts taking turns at different times each cost
    # a call, the 0.5 and 1.5 read again among them too.
    assert calls == [0.5, 1.5, 0.5, 1.5, 1.25, 2.25, 3.0, 4.0]
    context = contexts[0]
    for _ in range(3):  # the last time, read again: no new call
        context.SetTime(4.0)
        state.Eval(context)
    assert calls[-1] == 4.0 and len(calls) == 8
