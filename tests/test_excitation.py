"""The ``excitation`` trajectory kind: a Fourier series designed for a small
condition number of the base regressor, starting at rest, inside the limits.

Each property is checked against a computation of its own: derivatives
against differences of Eval, the series against its formula written out
here, the limits against the model's numbers read from the plant, cond
from ``JointTorqueRegressor.calc`` one state at a time (not the batched
regressor the design uses).
"""

import copy
import dataclasses

import numpy as np
import pytest

from blf_drake.model import excitation_design, excitation_search
from blf_drake.model.arms import ArmSource
from blf_drake.model.batched_regressor import BatchedJointTorqueRegressor
from blf_drake.model.excitation import FourierExcitation
from blf_drake.model.excitation_design import ExcitationSettings, design_excitation
from blf_drake.model.limits import check_trajectory_limits
from blf_drake.model.regressor import JointTorqueRegressor
from blf_drake.scenario import (
    ScenarioError,
    TrajectoryConfig,
    find_scenario,
    load_scenario,
    parse_scenario,
    prepare,
)
from blf_drake.scenario.physical import make_plant

PAPER = find_scenario("paper").read_text()
PAPER_TRAJECTORY = PAPER.splitlines()[3]
TWO_LINK_START = np.array([0.05, -0.05])  # the paper scenario's initial_state.q
#: The shipped scenario of each shipped arm.
ARM_SCENARIOS = {"two_link_direct_drive": "paper", "iiwa14": "iiwa14", "panda": "panda"}


def paper_with(trajectory: str) -> str:
    assert PAPER_TRAJECTORY.startswith("trajectory:")
    return PAPER.replace(PAPER_TRAJECTORY, f"trajectory: {trajectory}")


def excitation_scenario(arm: str, **keys):
    """The arm's shipped scenario with ``trajectory: {kind: excitation, ...}``."""
    scenario = load_scenario(ARM_SCENARIOS[arm])
    scenario.trajectory = TrajectoryConfig(kind="excitation", **keys)
    return scenario


def series(coefficients, period, start, t):
    """q, q', q'' at one t from the formula (Swevers et al. 1997), term by term."""
    w = 2 * np.pi / period
    L = coefficients.shape[1] // 2
    q = np.array(start, dtype=float)
    v, a = np.zeros_like(q), np.zeros_like(q)
    for i, row in enumerate(coefficients):
        for k in range(1, L + 1):
            a_il, b_il = row[k - 1], row[L + k - 1]
            q[i] += b_il / (w * k)  # q0_i: q(0) = start
            q[i] += a_il / (w * k) * np.sin(w * k * t) - b_il / (w * k) * np.cos(
                w * k * t
            )
            v[i] += a_il * np.cos(w * k * t) + b_il * np.sin(w * k * t)
            a[i] += w * k * (-a_il * np.sin(w * k * t) + b_il * np.cos(w * k * t))
    return q, v, a


def at_rest(coefficients):
    """Coefficients projected onto Σ_l a_il = 0 and Σ_l l b_il = 0."""
    L = coefficients.shape[1] // 2
    a, b = coefficients[:, :L].copy(), coefficients[:, L:].copy()
    a -= a.mean(axis=1, keepdims=True)
    order = np.arange(1, L + 1)
    b -= np.outer(b @ order / (order @ order), order)
    return np.hstack([a, b])


def model_bounds(plant, start, fraction=0.5, margin=0.1):
    """The bounds an excitation must keep, read from the plant; the
    documented stand-ins (start ± π rad, 2 rad/s) where it has none."""
    low, high = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    low = np.where(np.isinf(low), start - np.pi, low) + margin
    high = np.where(np.isinf(high), start + np.pi, high) - margin
    speed = plant.GetVelocityUpperLimits()
    speed = fraction * np.where(np.isinf(speed), 2.0, speed)
    return low, high, speed


def dense(trajectory, samples=20001):
    """(t, q, q') on a dense grid over one period (Eval of a column of times,
    which the test below compares with Eval one time at a time)."""
    t = np.linspace(0.0, trajectory.period, samples)
    q, v, _ = trajectory.Eval(t[:, None])
    return t, q, v


def stacked_condition(plant, trajectory, samples):
    """cond of the column-scaled W over one period, state by state."""
    regressor = JointTorqueRegressor(plant, base=True)
    times = np.arange(samples) * trajectory.period / samples
    W = np.vstack([regressor.calc(*trajectory.Eval(t)) for t in times])
    return np.linalg.cond(W / np.linalg.norm(W, axis=0))


def random_feasible(plant, start, rng, period=10.0, harmonics=5):
    """A random excitation at rest at t = 0, each joint scaled to reach its
    bounds (``model_bounds``) on a dense grid: the most a random draw moves."""
    n = plant.num_velocities()
    unit = FourierExcitation(
        at_rest(rng.standard_normal((n, 2 * harmonics))), period, start
    )
    _, q, v = dense(unit, 4001)
    low, high, speed = model_bounds(plant, start)
    used = np.max(
        np.vstack(
            [
                (q - start) / (high - start),
                (start - q) / (start - low),
                v / speed,
                -v / speed,
            ]
        ),
        axis=0,
    )
    return FourierExcitation(unit.coefficients / used[:, None], period, start)


@pytest.fixture(scope="module")
def two_link():
    return make_plant(ArmSource("two_link_direct_drive"))


@pytest.fixture(scope="module")
def two_link_design(two_link):
    return design_excitation(two_link, TWO_LINK_START)


def test_derivatives_are_those_of_the_series(rng):
    trajectory = FourierExcitation(
        at_rest(rng.standard_normal((3, 8))), 4.0, [0.1, -0.2, 0.3]
    )
    h = 1e-5
    for t in rng.uniform(0.0, 10.0, 5):
        q, v, a = trajectory.Eval(t)
        for got, want in zip(
            (q, v, a),
            series(trajectory.coefficients, 4.0, trajectory.start, t),
            strict=True,
        ):
            np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(
            (trajectory.Eval(t + h)[0] - trajectory.Eval(t - h)[0]) / (2 * h),
            v,
            rtol=1e-7,
            atol=1e-8,
        )
        np.testing.assert_allclose(
            (trajectory.Eval(t + h)[1] - trajectory.Eval(t - h)[1]) / (2 * h),
            a,
            rtol=1e-7,
            atol=1e-8,
        )


def test_the_search_gradient_is_that_of_log_cond(two_link, rng):
    regressor = BatchedJointTorqueRegressor(JointTorqueRegressor(two_link, base=True))
    bounds = model_bounds(two_link, TWO_LINK_START)
    problem = excitation_search._Problem(regressor, TWO_LINK_START, 10.0, 4, bounds)
    z = 0.3 * rng.standard_normal(2 * problem.d)
    h = 1e-6
    differences = [
        (problem.cost(z + h * e) - problem.cost(z - h * e)) / (2 * h)
        for e in np.eye(z.size)
    ]
    np.testing.assert_allclose(problem.gradient(z), differences, rtol=1e-4, atol=1e-6)
    # The cost is log cond of the column-scaled W, state by state.
    coefficients = z.reshape(2, problem.d) @ problem.null.T
    trajectory = FourierExcitation(coefficients, 10.0, TWO_LINK_START)
    np.testing.assert_allclose(
        problem.cost(z), np.log(stacked_condition(two_link, trajectory, 40)), rtol=1e-9
    )


def test_a_column_of_times_gives_one_row_per_time(two_link_design):
    times = np.linspace(0.0, 13.0, 7)
    rows = two_link_design.Eval(times[:, None])
    for k, t in enumerate(times):
        for got, want in zip(rows, two_link_design.Eval(t), strict=True):
            np.testing.assert_allclose(got[k], want, rtol=0, atol=1e-13)


def test_starts_at_rest_at_the_start_and_repeats_every_period(two_link_design):
    q, v, a = two_link_design.Eval(0.0)
    np.testing.assert_allclose(q, TWO_LINK_START, rtol=0, atol=1e-14)
    np.testing.assert_allclose(np.r_[v, a], 0.0, rtol=0, atol=1e-14)
    T = two_link_design.period
    assert T == 10.0
    for t in (0.0, 1.3, 7.7):
        for k in (1, 3):
            for later, now in zip(
                two_link_design.Eval(t + k * T), two_link_design.Eval(t), strict=True
            ):
                np.testing.assert_allclose(later, now, rtol=0, atol=1e-12)
    # It moves: about ±1 rad of the ±π stand-in range.
    _, q, v = dense(two_link_design, 2001)
    assert np.all(np.ptp(q, axis=0) > 0.5)


@pytest.mark.parametrize("arm", list(ARM_SCENARIOS))
def test_each_shipped_arm_prepares_an_excitation_inside_its_limits(arm):
    prepared = prepare(excitation_scenario(arm))
    trajectory = prepared.trajectory
    assert isinstance(trajectory, FourierExcitation)
    np.testing.assert_allclose(trajectory.Eval(0.0)[0], prepared.q0, atol=1e-14)
    check_trajectory_limits(prepared.plant, trajectory, 2.5 * trajectory.period)
    _, q, v = dense(trajectory)
    low, high, speed = model_bounds(prepared.plant, prepared.q0)
    slack = 1e-9
    assert np.all(q >= low - slack) and np.all(q <= high + slack)
    assert np.all(np.abs(v) <= speed + slack)
    # Some joint reaches a bound: the design uses the room it has.
    reach = np.maximum.reduce(
        [np.max(q, 0) - high, low - np.min(q, 0), np.max(np.abs(v), 0) - speed]
    )
    assert np.max(reach) > -1e-2


def test_the_design_is_better_conditioned_than_random_draws(two_link, rng):
    designed = design_excitation(two_link, TWO_LINK_START)
    K = 10 * designed.harmonics  # the design's own grid
    np.testing.assert_allclose(
        designed.condition_number, stacked_condition(two_link, designed, K), rtol=1e-8
    )
    cond = stacked_condition(two_link, designed, 400)
    draws = [
        stacked_condition(two_link, random_feasible(two_link, TWO_LINK_START, rng), 400)
        for _ in range(5)
    ]
    assert 3 * cond < min(draws), (cond, draws)


def test_a_seven_dof_design_is_better_conditioned_than_random_draws(rng):
    prepared = prepare(excitation_scenario("iiwa14"))  # the design cached above
    plant, designed = prepared.plant, prepared.trajectory
    np.testing.assert_allclose(
        designed.condition_number, stacked_condition(plant, designed, 50), rtol=1e-8
    )
    cond = stacked_condition(plant, designed, 200)
    draws = [
        stacked_condition(plant, random_feasible(plant, prepared.q0, rng), 200)
        for _ in range(3)
    ]
    assert 3 * cond < min(draws), (cond, draws)


def test_given_coefficients_reproduce_a_design(two_link_design):
    rows = two_link_design.coefficients.tolist()
    text = paper_with(f"{{kind: excitation, coefficients: {rows}}}")
    given = prepare(parse_scenario(text)).trajectory
    for t in (0.0, 2.1, 9.9, 31.0):
        for got, want in zip(given.Eval(t), two_link_design.Eval(t), strict=True):
            np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(
        given.condition_number, two_link_design.condition_number, rtol=1e-10
    )


def test_given_coefficients_near_rest_are_projected_onto_it():
    # Row 2: a_1 + a_2 = 1e-7 (as if rounded), within 1e-6 of |a_1| + |a_2|.
    text = paper_with(
        "{kind: excitation, harmonics: 2, coefficients: "
        "[[0.3, -0.3, 0.1, -0.05], [0.2000001, -0.2, 0.0, 0.0]]}"
    )
    trajectory = prepare(parse_scenario(text)).trajectory
    q, v, a = trajectory.Eval(0.0)
    np.testing.assert_allclose(q, TWO_LINK_START, atol=1e-15)
    np.testing.assert_allclose(np.r_[v, a], 0.0, atol=1e-15)
    np.testing.assert_allclose(trajectory.coefficients[1, :2], [0.2, -0.2], atol=1e-7)


def test_a_joint_that_does_not_move_identifies_nothing_of_its_parameters():
    text = paper_with(
        "{kind: excitation, harmonics: 2, coefficients: "
        "[[0.3, -0.3, 0.1, -0.05], [0.0, 0.0, 0.0, 0.0]]}"
    )
    assert prepare(parse_scenario(text)).trajectory.condition_number == np.inf


def test_the_runs_limit_check_applies_to_given_coefficients():
    designed = prepare(excitation_scenario("iiwa14")).trajectory
    scenario = excitation_scenario(
        "iiwa14", coefficients=(3.0 * designed.coefficients).tolist()
    )
    with pytest.raises(ScenarioError, match=r"trajectory: qd'?_\d .* outside the"):
        prepare(scenario)


def test_the_design_is_deterministic_and_cached(two_link, monkeypatch):
    settings = ExcitationSettings(seed=3)
    excitation_design.clear_cache()
    first = design_excitation(two_link, TWO_LINK_START, settings)
    calls = []
    search = excitation_design.search
    monkeypatch.setattr(
        excitation_design, "search", lambda *a: calls.append(a) or search(*a)
    )
    cached = design_excitation(two_link, TWO_LINK_START, settings)
    assert calls == []
    np.testing.assert_array_equal(cached.coefficients, first.coefficients)
    excitation_design.clear_cache()
    again = design_excitation(two_link, TWO_LINK_START, settings)
    assert len(calls) == 1
    np.testing.assert_array_equal(again.coefficients, first.coefficients)
    other = design_excitation(two_link, TWO_LINK_START, ExcitationSettings(seed=4))
    assert not np.allclose(other.coefficients, first.coefficients)


def test_preparing_a_scenario_again_designs_nothing(monkeypatch):
    scenario = excitation_scenario("two_link_direct_drive", excitation_seed=7)
    first = prepare(scenario)
    monkeypatch.setattr(excitation_design, "search", None)  # would fail if called
    again = prepare(copy.deepcopy(scenario))
    np.testing.assert_array_equal(
        again.trajectory.coefficients, first.trajectory.coefficients
    )


def test_a_draw_prepared_like_its_scenario_keeps_the_excitation():
    """A sweep draws the initial error about qd(0): the draw keeps the
    scenario's excitation (and its Yd tables) rather than one starting at
    the drawn state."""
    base = prepare(excitation_scenario("two_link_direct_drive"))
    drawn = copy.deepcopy(base.scenario)
    drawn.initial_state.q = (base.q0 + np.array([0.02, -0.03])).tolist()
    like = prepare(drawn, like=base)
    assert like.trajectory is base.trajectory
    np.testing.assert_allclose(
        like.trajectory.Eval(0.0)[0] - like.q0, [-0.02, 0.03], atol=1e-15
    )


def test_schema_defaults_are_the_designs():
    config, settings = TrajectoryConfig(), ExcitationSettings()
    for key, field in (
        ("period", "period"),
        ("harmonics", "harmonics"),
        ("speed_fraction", "speed_fraction"),
        ("position_margin", "position_margin"),
        ("excitation_seed", "seed"),
    ):
        assert getattr(config, key) == getattr(settings, field), key
    assert [f.name for f in dataclasses.fields(ExcitationSettings)] == [
        "period",
        "harmonics",
        "speed_fraction",
        "position_margin",
        "seed",
    ]


@pytest.mark.parametrize(
    "trajectory, match",
    [
        ("{kind: excitation, period: -1.0}", r"trajectory.period = -1.0: must be"),
        (
            "{kind: excitation, period: 0}",
            r"trajectory.period = 0.0: must be a finite number > 0",
        ),
        ("{kind: excitation, harmonics: 0}", r"trajectory.harmonics = 0: must be"),
        ("{kind: excitation, harmonics: 1}", r"trajectory.harmonics = 1: .*\[2, 20\]"),
        ("{kind: excitation, harmonics: 2.5}", r"trajectory.harmonics = 2.5: must be"),
        (
            "{kind: excitation, speed_fraction: 0}",
            r"trajectory.speed_fraction = 0.0: must be in \(0, 1\]",
        ),
        (
            "{kind: excitation, speed_fraction: 1.5}",
            r"trajectory.speed_fraction = 1.5: must be in \(0, 1\]",
        ),
        (
            "{kind: excitation, position_margin: -0.1}",
            r"trajectory.position_margin = -0.1: must be",
        ),
        (
            "{kind: excitation, position_margin: 4.0}",
            r"initial_state.q\[0\] = 0.05 rad: an excitation starts there, .*"
            r"position_margin = 4",
        ),
        (
            "{kind: excitation, excitation_seed: -1}",
            r"trajectory.excitation_seed = -1: must be an integer >= 0",
        ),
        (
            "{kind: excitation, amplitude: [0.1, 0.2]}",
            r"trajectory.amplitude = \[0.1, 0.2\]: a key of kind sine_ramp; an "
            r"excitation has none",
        ),
        ("{kind: excitation, ramp: 0.5}", r"trajectory.ramp = 0.5: a key of kind"),
        (
            "{kind: excitation, knots_file: k.csv}",
            r"trajectory.knots_file = k.csv: a key of kind piecewise_polynomial",
        ),
        (
            "{kind: excitation, offset: [0.3, 0.3]}",
            r"trajectory.offset = \[0.3, 0.3\]: an excitation starts at rest at "
            r"initial_state.q",
        ),
        (
            "{kind: excitation, coefficients: [[0.1, -0.1, 0.0, 0.0]]}",
            r"trajectory.coefficients has 1 rows: give one per joint \(2\)",
        ),
        (
            "{kind: excitation, coefficients: [[0.1, -0.1], [0.0, 0.0]]}",
            r"trajectory.coefficients\[0\] = \[0.1, -0.1\]: give 2 × trajectory."
            r"harmonics = 10 entries",
        ),
        (
            "{kind: excitation, harmonics: 2,"
            " coefficients: [[0.1, 0.1, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]]}",
            r"trajectory.coefficients\[0\]: a_i1 \+ … \+ a_iL = 0.2, must be 0 .*"
            r"q_1'\(0\) = 0",
        ),
        (
            "{kind: excitation, harmonics: 2,"
            " coefficients: [[0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.2, 0.1]]}",
            r"trajectory.coefficients\[1\]: 1 b_i1 \+ … \+ L b_iL = 0.4, must be 0 "
            r".*q_2''\(0\) = 0",
        ),
        (
            "{kind: excitation, harmonics: 2, excitation_seed: 3,"
            " coefficients: [[0.1, -0.1, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]]}",
            r"trajectory.excitation_seed = 3: the coefficients are given",
        ),
        (
            "{kind: sine_ramp, amplitude: [0.7, 1.2], period: 5.0}",
            r"trajectory.period = 5.0: a key of kind excitation; a sine_ramp has none",
        ),
        (
            "{kind: piecewise_polynomial, times: [0, 30], knots: [[0, 0], [0, 0]],"
            " coefficients: [[0.0]]}",
            r"trajectory.coefficients = \[\[0.0\]\]: a key of kind excitation",
        ),
    ],
)
def test_bad_keys_are_refused_naming_the_field(trajectory, match, monkeypatch):
    monkeypatch.setattr(excitation_design, "search", None)  # refused before
    with pytest.raises(ScenarioError, match=match):
        prepare(parse_scenario(paper_with(trajectory)))
