"""Every input refused before it can hurt: one ScenarioError naming the field
and the value, and from the command line one line on stderr and status 2.

The cases are those of an outside fuzz of scenario files (issue 10) that
gave a traceback or were silently accepted.
"""

import dataclasses
import re
import subprocess
import sys
import types
import typing
from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.analysis import GetIntegrationSchemes

from blf_drake.cli.main import main
from blf_drake.scenario import (
    Scenario,
    ScenarioError,
    find_scenario,
    load_scenario,
    parse_scenario,
    prepare,
    run_design,
)
from blf_drake.scenario.schema import SweepConfig

PAPER = find_scenario("paper").read_text()
COMPARE = find_scenario("compare").read_text()


def edited(old: str, new: str, text: str = PAPER) -> str:
    assert old in text, old
    return text.replace(old, new)


def refused_by_cli(tmp_path, capsys, content: str | bytes) -> str:
    """The one line ``run`` prints for a scenario file holding ``content``."""
    path = tmp_path / "bad.yaml"
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content)
    assert main(["run", str(path)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert "Traceback" not in captured.err
    return lines[0]


# ------------------------------------------------------------- the file's text


def test_text_that_is_not_utf8(tmp_path, capsys):
    line = refused_by_cli(tmp_path, capsys, PAPER.encode() + b"# caf\xe9\n")
    assert "not UTF-8 text (byte 0xe9 at line 19, column 6)" in line


def test_utf16_text_is_not_utf8(tmp_path, capsys):
    line = refused_by_cli(tmp_path, capsys, PAPER.encode("utf-16"))
    assert "not UTF-8 text (byte 0xff at line 1, column 1)" in line


def test_bytes_given_to_parse_scenario_are_decoded_or_refused():
    assert parse_scenario(PAPER.encode()).duration == 20.0
    with pytest.raises(ScenarioError, match=r"not UTF-8 text \(byte 0xff"):
        parse_scenario(b"\xff\xfe")


@pytest.mark.parametrize(
    "text, expected",
    [
        (
            PAPER + "duration: 3.0\n",
            "duplicate key 'duration' at line 19, column 1 (first at line 3, column 1)",
        ),
        (
            edited("kn: 0.25", "kn: 0.25\n  kn: 0.5"),
            "duplicate key 'controller.kn' at line 13, column 3 (first at line 12, "
            "column 3)",
        ),
        (
            edited("tan: {k: [1.0, 1.0]}", "tan: {k: [1.0, 1.0], k: [2.0, 2.0]}"),
            "duplicate key 'controller.designs.tan.k' at line 17, column 26 (first "
            "at line 17, column 11)",
        ),
    ],
)
def test_duplicate_keys_are_refused_with_their_line(tmp_path, capsys, text, expected):
    line = refused_by_cli(tmp_path, capsys, text)
    assert expected in line
    assert "YAML would keep only the last" in line


def test_a_key_repeated_in_different_mappings_is_fine():
    text = PAPER + "faults: {payload: {mass: 0.0, time: 0.0}}\n"  # time, mass again
    assert parse_scenario(text).faults.payload.mass == 0.0


@pytest.mark.parametrize(
    "old, new, expected",
    [
        (
            "alpha: [2.0, 2.0]",
            "alpha: [2.0, 2.0",
            "not valid YAML: expected ',' or ']', but got ':' at line 9, column 5 "
            "(while parsing a flow sequence at line 8, column 10)",
        ),
        (
            "  Kr: [1.0, 1.0]",
            "    Kr: [1.0, 1.0]",
            "not valid YAML: expected <block end>, but found '<block mapping start>' "
            "at line 9, column 5 (while parsing a block mapping at line 8, column 3)",
        ),
        ("duration: 20.0", "duration: 20.0\x00", "unacceptable character #x0000"),
    ],
)
def test_yaml_errors_keep_line_and_column(tmp_path, capsys, old, new, expected):
    assert expected in refused_by_cli(tmp_path, capsys, edited(old, new))


# --------------------------------------------------------- values and names


@pytest.mark.parametrize("name", ["RK3", "runge_kutta9"])
def test_integrator_names_are_drakes(tmp_path, capsys, name):
    line = refused_by_cli(
        tmp_path, capsys, PAPER + f"simulator: {{integrator: {name}}}\n"
    )
    assert f"simulator.integrator = '{name}': choose one of " in line
    for scheme in GetIntegrationSchemes():  # the list is Drake's own
        assert scheme in line


def test_every_drake_integrator_is_accepted():
    for scheme in GetIntegrationSchemes():
        text = PAPER + f"simulator: {{integrator: {scheme}, accuracy: 1e-5}}\n"
        assert prepare(parse_scenario(text)).integrator.scheme == scheme


@pytest.mark.parametrize(
    "faults, expected",
    [
        ("{noise_seed: -1}", "faults.noise_seed = -1: must be an integer >= 0"),
        ("{noise_seed: 1.5}", "faults.noise_seed = 1.5: must be an integer"),
        ("{noise_seed: seven}", "faults.noise_seed = 'seven': must be an integer"),
        # Checked without noise too: every field of faults:, used or not.
        ("{noise_period: -1.0}", "faults.noise_period = -1.0: must be > 0"),
        (
            "{payload: {mass: 0.0, position: [0, .nan, 0]}}",
            "faults.payload.position = [0.0, nan, 0.0]: must be finite",
        ),
    ],
)
def test_faults_fields(tmp_path, capsys, faults, expected):
    line = refused_by_cli(tmp_path, capsys, PAPER + f"faults: {faults}\n")
    assert expected in line


@pytest.mark.parametrize(
    "sweep, expected",
    [
        ("{initial_error: 1.0}", "sweep.initial_error = 1.0: must be in [0, 1)"),
        ("{initial_error: -0.1}", "sweep.initial_error = -0.1: must be in [0, 1)"),
        ("{initial_error: .nan}", "sweep.initial_error = nan: must be finite"),
        (
            "{true_theta_spread: -0.5}",
            "sweep.true_theta_spread = -0.5: must be in [0, 1)",
        ),
        ("{true_theta_spread: 1.0}", "sweep.true_theta_spread = 1.0: must be in"),
        (
            "{theta_hat0_scale: [1.0, 0.5]}",
            "sweep.theta_hat0_scale = [1.0, 0.5]: need 0 <= low <= high",
        ),
        (
            "{theta_hat0_scale: [-0.5, 1.0]}",
            "sweep.theta_hat0_scale = [-0.5, 1.0]: need 0 <= low <= high",
        ),
        (
            "{theta_hat0_scale: [0.5]}",
            "sweep.theta_hat0_scale = [0.5]: give [low, high]",
        ),
        ("{theta_hat0_scale: [0.5, .inf]}", "sweep.theta_hat0_scale[1] = inf: must be"),
    ],
)
def test_sweep_fields_are_checked_by_run_too(tmp_path, capsys, sweep, expected):
    """``run`` does not use sweep:, and refuses a bad one all the same."""
    assert expected in refused_by_cli(tmp_path, capsys, PAPER + f"sweep: {sweep}\n")


def test_the_shipped_sweep_section_is_accepted():
    assert prepare(load_scenario("compare")).scenario.sweep.initial_error == 0.6
    assert SweepConfig().initial_error == 0.9  # the defaults are valid too


def test_rho_margin_is_checked_without_rho_auto(tmp_path, capsys):
    line = refused_by_cli(
        tmp_path, capsys, edited("kn: 0.25", "kn: 0.25\n  rho_margin: 0.5")
    )
    assert "controller.rho_margin = 0.5: must be >= 1" in line


# ----------------------------------------------------------- physical models

HEAD = '<?xml version="1.0"?>\n<robot name="arm">\n'
WELD = (
    '<joint name="weld" type="fixed"><parent link="world"/><child link="base"/>'
    "</joint>\n"
)


def link(name: str, mass: str = "1", inertia: str = "0.01") -> str:
    return (
        f'<link name="{name}"><inertial><origin xyz="0.25 0 0"/>'
        f'<mass value="{mass}"/><inertia ixx="{inertia}" ixy="0" ixz="0" '
        f'iyy="{inertia}" iyz="0" izz="{inertia}"/></inertial></link>\n'
    )


def joint(name: str, parent: str, child: str, x: float) -> str:
    return (
        f'<joint name="{name}" type="revolute"><parent link="{parent}"/>'
        f'<child link="{child}"/><origin xyz="{x} 0 0"/><axis xyz="0 0 1"/>'
        '<limit lower="-3" upper="3" effort="50" velocity="10"/></joint>\n'
        f'<transmission name="t_{name}"><type>transmission_interface/'
        f'SimpleTransmission</type><joint name="{name}"/><actuator name="m_{name}"/>'
        "</transmission>\n"
    )


def arm_file(folder: Path, l1: str, l2: str) -> Path:
    """A planar two-link arm (links 0.5 m long) with the links given."""
    body = HEAD + link("base") + l1 + l2 + WELD
    body += joint("j1", "base", "l1", 0.0) + joint("j2", "l1", "l2", 0.5)
    path = folder / "arm.urdf"
    path.write_text(body + "</robot>\n")
    return path


def arm_scenario(path: Path) -> str:
    text = edited("arm: two_link_direct_drive ", f"arm: {path} ")
    return edited("regressor: paper ", "regressor: automatic ", text).replace(
        "Gamma: [5.0, 1.0, 1.0, 5.0, 1.0]", "Gamma: [1.0]"
    )


@pytest.mark.parametrize(
    "l1, l2, expected",
    [
        (
            link("l1"),
            link("l2", mass="-1"),
            "a non-physical mass or inertia in the model, which Drake replaced "
            "without an error",
        ),
        (
            link("l1"),
            link("l2", inertia="-0.01"),
            "a non-physical mass or inertia in the model",
        ),
        (
            link("l1"),
            link("l2", mass="0", inertia="0"),
            "the mass matrix M(q0) at initial_state.q = [0.05, -0.05] is singular"
            " (eigenvalues 0 to",
        ),
    ],
)
def test_non_physical_models(tmp_path, capsys, l1, l2, expected):
    path = arm_file(tmp_path, l1, l2)
    line = refused_by_cli(tmp_path, capsys, arm_scenario(path))
    assert f"arm = '{path}'" in line and expected in line
    if "singular" in expected:
        assert "joint 'j2' moves no mass nor inertia" in line


def test_a_massless_link_carrying_a_massive_one_is_fine(tmp_path):
    """Drake's own models have massless frames; M(q0) is what must be
    positive definite."""
    path = arm_file(tmp_path, link("l1", mass="0", inertia="0"), link("l2"))
    prepared = prepare(parse_scenario(arm_scenario(path)))
    assert prepared.plant.GetBodyByName("l1").default_mass() == 0.0


# ---------------------------------------------------------------- Python API


def leaf_fields(schema, path=""):
    """(path, setter, type) of every field of the schema, through mappings."""
    hints = typing.get_type_hints(schema)
    for field in dataclasses.fields(schema):
        kind, where = hints[field.name], path + field.name
        yield where, (field.name,), kind
        inner = optional_section(kind) or kind
        if dataclasses.is_dataclass(inner):
            for sub, names, sub_kind in leaf_fields(inner, where + "."):
                yield sub, (field.name, *names), sub_kind


def optional_section(kind):
    """T of an optional section ``T | None`` (None: not one)."""
    args = typing.get_args(kind)
    if typing.get_origin(kind) is types.UnionType and type(None) in args:
        (inner,) = [a for a in args if a is not type(None)]
        return inner
    return None


def set_field(scenario, names, value):
    obj = scenario
    for name in names[:-1]:
        if getattr(obj, name) is None:  # an optional section, given empty
            hints = typing.get_type_hints(type(obj))
            setattr(obj, name, optional_section(hints[name])())
        obj = getattr(obj, name)
    setattr(obj, names[-1], value)


WRONG = {float: "abc", int: 1.5, str: 5, bool: "yes"}


def wrong_value(kind):
    """A value of another type than ``kind``."""
    if typing.get_origin(kind) in (list, dict, types.UnionType):
        return 3.0  # a number where a list, a mapping (or a string) belongs
    if dataclasses.is_dataclass(kind):
        return "abc"
    return WRONG[kind]


FIELDS = [
    (where, names, kind)
    for where, names, kind in leaf_fields(Scenario)
    if where not in ("name", "folder")
]


# None is a value of its own for an optional section (no section).
WRONG_FIELDS = [
    (where, names, kind, wrong)
    for wrong in ("of another type", None)
    for where, names, kind in FIELDS
    if not (wrong is None and optional_section(kind))
]


@pytest.mark.parametrize(
    "where, names, kind, wrong",
    WRONG_FIELDS,
    ids=[f"{w}-{where}" for where, _, _, w in WRONG_FIELDS],
)
def test_every_field_of_a_wrong_type_is_named(where, names, kind, wrong):
    """A Scenario changed in Python: never a TypeError or AttributeError."""
    scenario = load_scenario("paper")
    set_field(scenario, names, wrong_value(kind) if wrong else None)
    with pytest.raises(ScenarioError, match=rf"^{re.escape(where)} = "):
        prepare(scenario)


@pytest.mark.parametrize(
    "field, value, expected",
    [
        ("alpha", "abc", "controller.alpha = 'abc': must be a list"),
        ("alpha", None, "controller.alpha = None: must be a list"),
        ("alpha", [2.0, "x"], "controller.alpha[1] = 'x': must be a number"),
        ("kn", [0.25], "controller.kn = [0.25]: must be a number"),
        ("kn", 10**400, "controller.kn = 1000"),
        ("designs", {"tan": {"k": [1.0, 1.0]}}, "controller.designs.tan = {'k'"),
    ],
)
def test_python_api_names_the_field(field, value, expected):
    scenario = load_scenario("paper")
    setattr(scenario.controller, field, value)
    with pytest.raises(ScenarioError) as error:
        prepare(scenario)
    assert str(error.value).startswith(expected)


def test_prepare_needs_a_scenario():
    with pytest.raises(ScenarioError, match=r"scenario = 'paper': must be a"):
        prepare("paper")


def test_run_design_lists_the_designs():
    prepared = prepare(load_scenario("paper"))
    with pytest.raises(
        ScenarioError,
        match=r"design 'nosuch' is not a design of the scenario \(choose from log, "
        r"tan, const\)",
    ):
        run_design(prepared, "nosuch")
    with pytest.raises(ScenarioError, match=r"duration = 'soon': must be a number"):
        run_design(prepared, "tan", "soon")


# --------------------------------------------------------- as a user sees it


@pytest.mark.parametrize(
    "content, expected",
    [
        (PAPER.encode() + b"# \xff\n", "not UTF-8 text (byte 0xff at line 19"),
        (PAPER + "controller: {}\n", "duplicate key 'controller' at line 19"),
    ],
)
def test_refused_as_a_process(tmp_path, content, expected):
    path = tmp_path / "bad.yaml"
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    done = subprocess.run(
        [sys.executable, "-m", "blf_drake", "run", str(path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 2 and done.stdout == ""
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and expected in lines[0], done.stderr


def test_a_bound_in_degrees_or_wider_than_the_joint_is_refused():
    scenario = load_scenario("paper")
    scenario.controller.Delta = [5.73, 5.73]
    with pytest.raises(ScenarioError, match=r"Delta\[0\] = 5.73 rad .* degrees"):
        prepare(scenario)
    # The Panda's joint 4 travels less than π: a Δ between the two is refused.
    scenario = load_scenario("panda")
    plant = prepare(scenario).plant
    travel = plant.GetPositionUpperLimits() - plant.GetPositionLowerLimits()
    assert travel[3] < np.pi
    scenario.controller.Delta[3] = 0.5 * (travel[3] + np.pi)
    with pytest.raises(ScenarioError, match=r"Delta\[3\] = .* wider than the travel"):
        prepare(scenario)


def test_alias_bombs_and_deep_nesting_are_refused_in_seconds(tmp_path):
    levels = ["a: &a [x, x, x, x, x, x, x, x, x, x]"]
    for i, name in enumerate("bcdefghi"):
        prev = "abcdefghi"[i]
        levels.append(f"{name}: &{name} [{', '.join([f'*{prev}'] * 10)}]")
    with pytest.raises(ScenarioError, match=r"aliases expand to more than 1000000"):
        parse_scenario("\n".join(levels))
    with pytest.raises(ScenarioError, match=r"nested deeper than 64 levels"):
        parse_scenario("a: " + "[" * 100 + "]" * 100)
    with pytest.raises(ScenarioError, match=r"nested deeper than it can be read"):
        parse_scenario("a: " + "[" * 5000 + "]" * 5000)
    # Anchors a scenario may use are fine.
    text = find_scenario("paper").read_text().replace(
        "    tan: {k: [1.0, 1.0]}", "    tan: &tan {k: [1.0, 1.0]}\n    const: *tan"
    ).replace("    const: {k: [1.0, 1.0]}\n", "")
    assert parse_scenario(text).controller.designs["const"].k == [1.0, 1.0]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["sweep", "paper", "--runs", "2", "--seed", "-1"], "--seed = -1: must be"),
        (["sweep", "paper", "--runs", "1000000000"], "--runs = 1000000000: must"),
        (["sweep", "paper", "--runs", "2", "--workers", "10000"], "--workers = 10000"),
        (["run", "paper", "--json", "{out}", "--plots", "{out}"], "both name"),
        (["run", "{scenario}", "--json", "{scenario}"], "is the scenario file"),
        (["design", "{scenario}", "--write", "{scenario}"], "is the scenario file"),
    ],
)
def test_outputs_and_sweep_sizes_refused_first(argv, message, tmp_path, capsys):
    scenario = tmp_path / "mine.yaml"
    scenario.write_text(find_scenario("paper").read_text())
    before = scenario.read_text()
    argv = [a.format(out=tmp_path / "out", scenario=scenario) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err
    assert scenario.read_text() == before


def test_run_json_onto_a_sweep_file_is_refused(tmp_path, capsys):
    records = tmp_path / "runs.jsonl"
    assert main(["sweep", "paper", "--runs", "1", "--duration", "0.05",
                 "--designs", "tan", "--json", str(records)]) == 0
    before = records.read_text()
    capsys.readouterr()
    assert main(["run", "paper", "--duration", "0.05", "--json", str(records)]) == 2
    assert "is a sweep's records file" in capsys.readouterr().err
    assert records.read_text() == before


def test_newcomers_mistakes_are_named_as_such(tmp_path):
    """Issue 21's wording items: a missing vector named missing, a folder
    named a folder, a file name of a shipped scenario pointed to it, a name
    given to prepare pointed to load_scenario."""
    from blf_drake.scenario import ScenarioError, load_scenario, prepare

    s = load_scenario("paper")
    s.initial_state.v = []
    with pytest.raises(ScenarioError, match=r"initial_state.v = \[\]: missing: it"):
        prepare(s)
    with pytest.raises(ScenarioError, match=r"is a folder, not a scenario file"):
        load_scenario(str(tmp_path))
    with pytest.raises(ScenarioError, match=r"did you mean the shipped scenario 'iiwa"):
        load_scenario("iiwa14.yaml")
    with pytest.raises(ScenarioError, match=r"prepare\(load_scenario\('paper'\)\)"):
        prepare("paper")
