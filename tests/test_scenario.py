"""Scenario files: the shipped paper scenario, and every kind of bad input.

Each bad input must be refused before any simulation with a ScenarioError
naming the field and the value.
"""

import copy
import math
from pathlib import Path

import numpy as np
import pytest

from blf_drake.scenario import (
    Scenario,
    ScenarioError,
    find_scenario,
    load_scenario,
    parse_scenario,
    prepare,
)

PAPER = find_scenario("paper").read_text()


def test_paper_scenario_is_the_contract():
    s = load_scenario("paper")
    assert isinstance(s, Scenario)
    assert (s.name, s.arm, s.regressor, s.duration) == (
        "paper",
        "two_link_direct_drive",
        "paper",
        20.0,
    )
    assert s.trajectory.kind == "sine_ramp"
    assert s.trajectory.amplitude == [0.7, 1.2]
    assert s.trajectory.frequency == [1.0]
    assert s.trajectory.ramp == 0.3
    assert (s.initial_state.q, s.initial_state.v) == ([0.05, -0.05], [0.0, 0.0])
    assert s.theta_hat0_scale == 0.0
    c = s.controller
    assert (c.alpha, c.Kr, c.Delta) == ([2.0, 2.0], [1.0, 1.0], [0.1, 0.1])
    assert c.Gamma == [5.0, 1.0, 1.0, 5.0, 1.0]
    assert (c.kn, c.rho1, c.rho2) == (0.25, [6.0, 0.0], [6.0, 0.0])
    assert list(c.designs) == ["log", "tan", "const"]
    assert [c.designs[d].k for d in c.designs] == [[0.01, 0.01], [1.0, 1.0], [1.0, 1.0]]


def test_prepared_paper_scenario():
    prepared = prepare(load_scenario("paper"))
    np.testing.assert_allclose(prepared.gains.Gamma, [5, 1, 1, 5, 1])
    # All three designs have Ke = I at e = 0 here.
    for design in prepared.designs.values():
        np.testing.assert_allclose(design.gain_at_zero(), [1.0, 1.0])
    q, qd, qdd = prepared.trajectory.Eval(0.0)
    np.testing.assert_allclose(np.r_[q, qd, qdd], 0.0, atol=1e-15)


def test_one_frequency_per_joint_is_accepted():
    text = PAPER.replace("frequency: 1.0", "frequency: [1.0, 2.0]")
    prepared = prepare(parse_scenario(text))
    np.testing.assert_allclose(prepared.trajectory.frequency, [1.0, 2.0])


def test_piecewise_polynomial_trajectory():
    text = piecewise_scenario(
        "trajectory: {kind: piecewise_polynomial, times: [0, 1, 2],"
        " knots: [[0, 0], [0.5, -0.3], [0.2, 0.1]]}"
    )
    trajectory = prepare(parse_scenario(text)).trajectory
    np.testing.assert_allclose(trajectory.Eval(1.0)[0], [0.5, -0.3], atol=1e-12)
    np.testing.assert_allclose(trajectory.Eval(0.0)[1], 0.0, atol=1e-12)
    np.testing.assert_allclose(trajectory.Eval(2.0)[1], 0.0, atol=1e-12)
    # qd'' continuous at the interior knot.
    before, after = trajectory.Eval(1.0 - 1e-9)[2], trajectory.Eval(1.0 + 1e-9)[2]
    np.testing.assert_allclose(before, after, atol=1e-6)


def edited(old: str, new: str) -> str:
    assert old in PAPER, old
    return PAPER.replace(old, new)


URDF_HEAD = '<?xml version="1.0"?>\n<robot name="bad">\n'
LINK = (
    '<link name="{0}"><inertial><mass value="1"/>'
    '<inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>'
    "</inertial></link>\n"
)
JOINT = (
    '<joint name="{0}" type="{1}"><parent link="{2}"/><child link="{3}"/>'
    '<axis xyz="0 0 1"/>{4}</joint>\n'
)
TRANSMISSION = (
    '<transmission name="t_{0}"><type>transmission_interface/SimpleTransmission'
    '</type><joint name="{0}"/><actuator name="m_{0}"/></transmission>\n'
)


def write_urdf(
    folder: Path,
    name: str,
    *,
    weld=True,
    types=("revolute",) * 2,
    actuated=(True, True),
) -> Path:
    limits = '<limit lower="-3" upper="3" effort="10" velocity="10"/>'
    body = URDF_HEAD + LINK.format("base") + LINK.format("l1") + LINK.format("l2")
    if weld:
        body += '<joint name="weld" type="fixed"><parent link="world"/>'
        body += '<child link="base"/></joint>\n'
    for i, (kind, parent, child) in enumerate(
        zip(types, ("base", "l1"), ("l1", "l2"), strict=True)
    ):
        body += JOINT.format(f"j{i + 1}", kind, parent, child, limits)
        if actuated[i]:
            body += TRANSMISSION.format(f"j{i + 1}")
    path = folder / f"{name}.urdf"
    path.write_text(body + "</robot>\n")
    return path


def assert_refused(text: str, match: str):
    with pytest.raises(ScenarioError, match=match):
        prepare(parse_scenario(text))


@pytest.mark.parametrize(
    "old, new, match",
    [
        (
            "q: [0.05, -0.05]",
            "q: [0.1, -0.05]",
            r"initial_state.q\[0\] = 0.1: .*\|e_1\(0\)\| = 0.1 must be"
            r" < controller.Delta\[0\]",
        ),
        (
            "Delta: [0.1, 0.1]",
            "Delta: [0.1, -0.1]",
            r"controller.Delta = \[0.1, -0.1\]: every entry must be > 0",
        ),
        ("Delta: [0.1, 0.1]", "Delta: [0.1, 0.0]", r"controller.Delta = .*must be > 0"),
        ("Kr: [1.0, 1.0]", "Kr: [1.0, 0.0]", r"controller.Kr = \[1.0, 0.0\]: .*> 0"),
        ("alpha: [2.0, 2.0]", "alpha: [-2.0, 2.0]", r"controller.alpha = .*> 0"),
        (
            "Gamma: [5.0, 1.0, 1.0, 5.0, 1.0]",
            "Gamma: [5.0, 1.0, 1.0, 5.0, -1.0]",
            r"controller.Gamma = .*> 0",
        ),
        ("kn: 0.25", "kn: 0.0", r"controller.kn = \[0.0\]: .*> 0"),
        (
            "tan: {k: [1.0, 1.0]}",
            "tan: {k: [1.0, -1.0]}",
            r"controller.designs.tan.k = \[1.0, -1.0\]: .*> 0",
        ),
        ("rho1: [6.0, 0.0]", "rho1: [-6.0, 0.0]", r"controller.rho1 = .*>= 0"),
        (
            "alpha: [2.0, 2.0]",
            "alpha: [2.0, 2.0, 2.0]",
            r"controller.alpha = \[2.0, 2.0, 2.0\]: must have 2 entries, not 3",
        ),
        (
            "Gamma: [5.0, 1.0, 1.0, 5.0, 1.0]",
            "Gamma: [5.0, 1.0, 1.0]",
            r"controller.Gamma = \[5.0, 1.0, 1.0\]: must have 5 entries, not 3",
        ),
        (
            "amplitude: [0.7, 1.2]",
            "amplitude: [0.7]",
            r"trajectory.amplitude = \[0.7\]: must have 2 entries",
        ),
        ("q: [0.05, -0.05]", "q: [0.05]", r"initial_state.q = \[0.05\]: must have 2"),
        ("rho2: [6.0, 0.0]", "rho2: [6.0]", r"controller.rho2 = \[6.0\]: must have 2"),
        (
            "tan: {k: [1.0, 1.0]}",
            "square: {k: [1.0, 1.0]}",
            r"controller.designs.square: unknown design 'square'",
        ),
        (
            "regressor: paper",
            "regressor: magic",
            r"regressor = 'magic': choose one of paper, automatic, automatic_base",
        ),
        ("kind: sine_ramp", "kind: zigzag", r"trajectory.kind = 'zigzag': choose one"),
        ("duration: 20.0", "duration: -1.0", r"duration = -1.0: must be > 0"),
        ("duration: 20.0", "duration: .nan", r"duration = nan: must be finite"),
        ("duration: 20.0", "duration: .inf", r"duration = inf: must be finite"),
        (
            "Kr: [1.0, 1.0]",
            "Kr: [1.0, .nan]",
            r"controller.Kr = \[1.0, nan\]: .*finite",
        ),
        (
            "v: [0.0, 0.0]",
            "v: [.inf, 0.0]",
            r"initial_state.v = \[inf, 0.0\]: .*finite",
        ),
        ("ramp: 0.3", "ramp: .nan", r"trajectory.ramp = nan: must be finite"),
        (
            "theta_hat0_scale: 0.0",
            "theta_hat0_scale: .inf",
            r"theta_hat0_scale = inf: must be finite",
        ),
        ("kn: 0.25", "kn: -.inf", r"controller.kn = \[-inf\]: must be finite"),
        (
            "log: {k: [0.01, 0.01]}",
            "log: {k: [0.01, .nan]}",
            r"controller.designs.log.k = \[0.01, nan\]: must be finite",
        ),
        ("Delta: [0.1, 0.1]", "Delta: [0.1, .inf]", r"controller.Delta = .*finite"),
        ("ramp: 0.3", "ramp: 0.3, wiggle: 2", r"unknown key 'trajectory.wiggle'"),
        ("kn: 0.25", "kn: 0.25\n  kp: 3.0", r"unknown key 'controller.kp'"),
        ("duration: 20.0", "duration: 20.0\ncolour: red", r"unknown key 'colour'"),
        (
            "log: {k: [0.01, 0.01]}",
            "log: {k: [0.01, 0.01], c: 2}",
            r"unknown key 'controller.designs.log.c'",
        ),
        ("Kr: [1.0, 1.0]", "Kr: 1.0", r"controller.Kr = 1.0: must be a list"),
        ("duration: 20.0", "duration: soon", r"duration = 'soon': must be a number"),
        (
            "arm: two_link_direct_drive ",
            "arm: no_such_arm ",
            r"arm = 'no_such_arm': not a shipped model",
        ),
        (
            "arm: two_link_direct_drive ",
            "arm: /nonexistent/arm.urdf ",
            r"arm = '/nonexistent/arm.urdf': model file not found",
        ),
    ],
)
def test_bad_value_is_refused_naming_field_and_value(old, new, match):
    assert_refused(edited(old, new), match)


def test_designs_must_not_be_empty():
    start = PAPER.index("  designs:")
    assert_refused(PAPER[:start] + "  designs: {}\n", r"controller.designs is empty")


def test_not_yaml():
    with pytest.raises(ScenarioError, match="not valid YAML"):
        parse_scenario("arm: [unclosed\n")


def test_missing_scenario_file():
    with pytest.raises(ScenarioError, match=r"scenario 'nowhere.yaml': no such file"):
        load_scenario("nowhere.yaml")


def arm_scenario(path: Path, regressor: str = "paper") -> str:
    return edited("arm: two_link_direct_drive ", f"arm: {path} ").replace(
        "regressor: paper ", f"regressor: {regressor} "
    )


def test_unreadable_model_file(tmp_path):
    path = tmp_path / "garbage.urdf"
    path.write_bytes(b"\x00\x01 this is not a robot")
    assert_refused(arm_scenario(path), rf"arm = '{path}': cannot parse the model")


def test_floating_base_model(tmp_path):
    path = write_urdf(tmp_path, "floating", weld=False)
    assert_refused(arm_scenario(path), r"floating base")


def test_unactuated_joint(tmp_path):
    path = write_urdf(tmp_path, "lazy", actuated=(True, False))
    assert_refused(arm_scenario(path), r"joint 'j2' has no actuator")


def test_prismatic_joint_with_the_revolute_only_paper_regressor(tmp_path):
    path = write_urdf(tmp_path, "slider", types=("revolute", "prismatic"))
    assert_refused(
        arm_scenario(path),
        r"joint 'j2' of type 'prismatic' is not supported: only revolute",
    )


def test_a_valid_user_arm_file_is_accepted(tmp_path):
    """The same generator with a weld and two actuated revolute joints is fine."""
    path = write_urdf(tmp_path, "fine")
    prepared = prepare(parse_scenario(arm_scenario(path)))
    assert prepared.scenario.arm == str(path)
    assert math.isfinite(prepared.gains.kn)


def test_desired_regressor_table_or_online():
    prepared = prepare(parse_scenario(PAPER))
    table = prepared.desired_regressor(2.0)
    assert table is prepared.desired_regressor(1.0)  # one table serves shorter runs
    assert prepared.desired_regressor(3.0) is not table
    online = PAPER + "simulator: {desired_regressor: online}\n"
    assert prepare(parse_scenario(online)).desired_regressor(2.0) is None
    assert_refused(
        PAPER + "simulator: {desired_regressor: cached}\n",
        r"simulator.desired_regressor = 'cached': choose one of table, online",
    )


def piecewise_scenario(trajectory: str, duration: float = 2.0) -> str:
    return edited(PAPER.splitlines()[3], trajectory).replace(
        "duration: 20.0", f"duration: {duration}"
    )


def test_knots_file_relative_to_the_scenario(tmp_path):
    (tmp_path / "knots.csv").write_text(
        "# t, q1, q2\n0.0, 0.0, 0.0\n1.0, 0.5, -0.3\n2.0, 0.2, 0.1\n"
    )
    path = tmp_path / "s.yaml"
    path.write_text(
        piecewise_scenario(
            "trajectory: {kind: piecewise_polynomial, knots_file: knots.csv}"
        )
    )
    trajectory = prepare(load_scenario(str(path))).trajectory
    np.testing.assert_allclose(trajectory.Eval(1.0)[0], [0.5, -0.3], atol=1e-12)
    np.testing.assert_allclose(trajectory.Eval(2.0)[0], [0.2, 0.1], atol=1e-12)


def test_bad_knots_file(tmp_path):
    (tmp_path / "bad.csv").write_text("0.0, 0.0\n1.0, oops\n")
    for name, match in (
        ("missing.csv", r"knots_file = 'missing.csv': cannot read"),
        ("bad.csv", r"knots_file = 'bad.csv': line 1 of .*bad.csv \('0.0, 0.0'\)"),
    ):
        path = tmp_path / "s.yaml"
        path.write_text(
            piecewise_scenario(
                f"trajectory: {{kind: piecewise_polynomial, knots_file: {name}}}"
            )
        )
        with pytest.raises(ScenarioError, match=match):
            prepare(load_scenario(str(path)))


def test_run_must_end_by_the_last_knot():
    assert_refused(
        piecewise_scenario(
            "trajectory: {kind: piecewise_polynomial, times: [0, 1],"
            " knots: [[0, 0], [0.5, -0.3]]}",
            duration=3.0,
        ),
        r"duration = 3.0: the trajectory's last knot is at 1 s",
    )


def test_prepare_like_reuses_what_follows_from_the_model_only():
    """A scenario that differs in its initial state, θ̂(0) and true arm (what a
    sweep draws) is prepared with the plant, ρ estimate and Yd tables of one
    prepared before; its values are those of a fresh ``prepare``. Another
    bound Δ (which ρ depends on) is prepared afresh."""
    base = prepare(load_scenario("iiwa14"))
    drawn = copy.deepcopy(base.scenario)
    drawn.initial_state.q = (np.asarray(base.q0) + 0.01).tolist()
    drawn.theta_hat0_scale = 0.5
    drawn.faults.true_theta_scale = [1.2]
    like = prepare(drawn, like=base)
    fresh = prepare(drawn)
    assert like.plant is base.plant and like.rho_estimate is base.rho_estimate
    assert fresh.plant is not base.plant
    np.testing.assert_array_equal(like.q0, fresh.q0)
    for name in ("rho1", "rho2", "Gamma", "Kr"):
        np.testing.assert_allclose(
            getattr(like.gains, name), getattr(fresh.gains, name), rtol=1e-12
        )
    assert like.desired_regressor(0.5) is base.desired_regressor(0.5)
    other = copy.deepcopy(drawn)
    other.controller.Delta = [d * 0.9 for d in other.controller.Delta]
    apart = prepare(other, like=base)
    assert apart.plant is not base.plant
    assert apart.desired_regressor(0.5) is not base.desired_regressor(0.5)
    with pytest.raises(ValueError, match="another model"):
        apart.share_tables(base)
    with pytest.raises(ScenarioError, match="like = 'paper': must be a scenario"):
        prepare(drawn, like="paper")
