"""Arms as Drake loads them: model directives, package maps, the model's limits.

Drake's own arm models cannot be downloaded here, so the package
``drake_models`` is served from ``tests/models/fake_drake_models`` (an SDF
iiwa 14 written the way Drake's is: drives in the joints, no world joint, a
mesh by ``package://``) through the scenario's ``package_map``.
"""

import os
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pydrake.common.yaml import yaml_load_typed
from pydrake.multibody.parsing import ModelDirectives
from pydrake.systems.framework import DiagramBuilder

from blf_drake.cli.main import main
from blf_drake.model.arms import ArmSource
from blf_drake.scenario import (
    ScenarioError,
    find_scenario,
    load_scenario,
    parse_scenario,
    prepare,
)
from blf_drake.sweep.records import scenario_identity
from blf_drake.systems.diagram import MakeArmPlant

MODELS = Path(__file__).parent / "models"
IIWA_SDF = "package://drake_models/iiwa_description/sdf/iiwa14_no_collision.sdf"
# The reference's effort limits of the iiwa 14 (N·m), joints 1 to 7.
IIWA_EFFORT = np.array([320, 320, 176, 176, 110, 40, 40], dtype=float)

SEVEN = "[0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1]"
ZEROS = "[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]"
# Joint 2 about 2.0 rad: 0.1 rad of sine ramp takes it past its 2.0944 limit.
OFFSET_TO_LIMIT = "[0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0]"
NEAR_LIMIT = f"{{kind: sine_ramp, amplitude: {SEVEN}, offset: {OFFSET_TO_LIMIT}}}"
FAST_JOINT_1 = "[30.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]"
ONES = "[1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]"


def arm_scenario(
    arm_lines: str,
    *,
    trajectory: str = "",
    faults: str = "",
    duration: float = 0.05,
    q0: str = ZEROS,
) -> str:
    """A short 7-dof scenario with the given arm keys (explicit ρ: fast)."""
    trajectory = (
        trajectory or f"{{kind: sine_ramp, amplitude: {SEVEN}, frequency: 1.0}}"
    )
    return f"""{arm_lines}
regressor: automatic
duration: {duration}
trajectory: {trajectory}
initial_state: {{q: {q0}, v: {ZEROS}}}
controller:
  alpha: {ONES}
  Kr: {ONES}
  Delta: {SEVEN}
  Gamma: [1.0]
  kn: 1.0
  rho1: [1.0, 0.0]
  rho2: [1.0, 0.0]
  designs:
    tan: {{k: {ONES}}}
{faults}"""


def drake_models_lines(folder: Path, scenario_folder: Path) -> str:
    mapped = os.path.relpath(folder, scenario_folder)
    return f"""directives:
- add_model: {{name: iiwa, file: {IIWA_SDF}}}
- add_weld: {{parent: world, child: iiwa::iiwa_link_0}}
package_map: {{drake_models: {mapped}}}"""


def write(folder: Path, text: str, name: str = "scenario.yaml") -> Path:
    path = folder / name
    path.write_text(text)
    return path


def directives(text: str) -> list:
    return yaml_load_typed(schema=ModelDirectives, data=text).directives


def mass_matrix(plant, q) -> np.ndarray:
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    return plant.CalcMassMatrix(context)


def test_directives_load_the_same_arm_as_its_file():
    by_file = MakeArmPlant(DiagramBuilder(), "iiwa14")
    by_directives = MakeArmPlant(
        DiagramBuilder(),
        ArmSource(
            directives=directives(
                "directives:\n- add_model: {name: iiwa, file: "
                "package://blf_drake/iiwa14.urdf}\n"
            )
        ),
    )
    q = np.random.default_rng(3).uniform(-1, 1, 7)
    np.testing.assert_allclose(
        mass_matrix(by_directives, q), mass_matrix(by_file, q), rtol=1e-14
    )


def test_package_map_serves_drake_models_offline(tmp_path):
    """The CLI in a process of its own: nothing is downloaded.

    (``DRAKE_ALLOW_NETWORK=none`` cannot prove it: with it Drake 1.51.1
    refuses to make any Parser, its default package map being remote.)
    """
    path = write(
        tmp_path,
        arm_scenario(drake_models_lines(MODELS / "fake_drake_models", tmp_path)),
    )
    done = subprocess.run(
        [sys.executable, "-m", "blf_drake", "run", str(path), "--duration", "0.02"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    assert "directives: iiwa" in done.stdout
    # Drake logs every fetch of a remote package (none is reachable here).
    assert "Downloading" not in done.stderr


def test_drives_of_drake_sdf_reach_the_mass_matrix(tmp_path):
    path = write(
        tmp_path,
        arm_scenario(drake_models_lines(MODELS / "fake_drake_models", tmp_path)),
    )
    prepared = prepare(load_scenario(str(path)))
    plant = prepared.plant
    assert plant.num_velocities() == 7
    context = plant.CreateDefaultContext()
    M = mass_matrix(plant, np.zeros(7))
    for index in plant.GetJointActuatorIndices():
        plant.get_joint_actuator(index).SetRotorInertia(context, 0.0)
    M_no_rotor = plant.CalcMassMatrix(context)
    # rotor inertia x gear ratio² of the reference (kg·m²), joints 1 to 7.
    reflected = [160**2 * 1.321e-4] * 4 + [100**2 * 1.321e-4] + [160**2 * 4.54e-5] * 2
    np.testing.assert_allclose(np.diag(M - M_no_rotor), reflected, rtol=1e-12)


def test_a_gripper_welded_to_the_flange_is_part_of_the_dynamics():
    arm = (
        "directives:\n"
        "- add_model: {name: iiwa, file: package://blf_drake/iiwa14.urdf}\n"
    )
    gripper = (
        "- add_model: {name: gripper, file: package://my_arm/urdf/gripper.urdf}\n"
        "- add_weld: {parent: iiwa::link_7, child: gripper::gripper}\n"
    )
    package_map = {"my_arm": str(MODELS / "my_arm_package")}
    bare = MakeArmPlant(DiagramBuilder(), ArmSource(directives=directives(arm)))
    source = ArmSource(directives=directives(arm + gripper), package_map=package_map)
    held = MakeArmPlant(DiagramBuilder(), source)
    assert held.num_velocities() == 7
    q = np.array([0.3, 0.8, -0.2, -1.1, 0.4, 0.9, 0.1])
    contexts = []
    for plant in (bare, held):
        context = plant.CreateDefaultContext()
        plant.SetPositions(context, q)
        contexts.append(context)
    # The gripper's weight, through the Jacobian of its centre of mass.
    body = held.GetBodyByName("gripper")
    J = _com_jacobian(held, contexts[1], body)
    weight = body.default_mass() * held.gravity_field().gravity_vector()
    np.testing.assert_allclose(
        held.CalcGravityGeneralizedForces(contexts[1])
        - bare.CalcGravityGeneralizedForces(contexts[0]),
        J.T @ weight,
        rtol=1e-10,
        atol=1e-12,
    )


def _com_jacobian(plant, context, body) -> np.ndarray:
    from pydrake.multibody.tree import JacobianWrtVariable

    return plant.CalcJacobianTranslationalVelocity(
        context,
        JacobianWrtVariable.kV,
        body.body_frame(),
        body.default_com(),
        plant.world_frame(),
        plant.world_frame(),
    )


def test_a_scenario_with_directives_survives_pickling(tmp_path):
    # The package map is relative to the scenario's file, in tmp_path.
    scenario = load_scenario(
        write(
            tmp_path,
            arm_scenario(drake_models_lines(MODELS / "fake_drake_models", tmp_path)),
        )
    )
    copy = pickle.loads(pickle.dumps(scenario))
    assert copy.directives[0].add_model.file == IIWA_SDF
    assert copy.directives[1].add_weld.child == "iiwa::iiwa_link_0"
    assert copy.package_map == scenario.package_map
    # A sweep's worker knows its scenario by its values, and prepares the
    # copies it is sent like the one it prepared first: the same model.
    assert scenario_identity(copy) == scenario_identity(scenario)
    prepared = prepare(scenario)
    assert prepared.same_model(copy)
    assert prepare(copy, like=prepared).plant is prepared.plant


def test_arm_path_starts_at_the_scenario_file(tmp_path):
    folder = tmp_path / "scenarios"
    folder.mkdir()
    model = (MODELS.parent.parent / "models" / "iiwa14.urdf").read_text()
    (tmp_path / "my_iiwa.urdf").write_text(model)
    path = write(folder, arm_scenario("arm: ../my_iiwa.urdf"))
    assert prepare(load_scenario(str(path))).plant.num_velocities() == 7


WELD_TO_NOTHING = (
    "directives:\n- add_model: {name: iiwa, file: package://blf_drake/iiwa14.urdf}"
    "\n- add_weld: {parent: iiwa::link_7, child: iiwa::no_such_frame}"
)
FREE_SDF = (
    f"directives:\n- add_model: {{name: iiwa, file: {IIWA_SDF}}}\n"
    f"package_map: {{drake_models: {MODELS / 'fake_drake_models'}}}"
)


@pytest.mark.parametrize(
    "arm_lines, trajectory, expected",
    [
        (
            "arm: iiwa14\ndirectives:\n- add_model: {name: a, file: "
            "package://blf_drake/iiwa14.urdf}",
            "",
            "give exactly one of arm (a model file) and directives",
        ),
        ("", "", "give exactly one of arm (a model file) and directives"),
        (
            "directives:\n- add_model: {name: a, file: package://nosuch/a.urdf}",
            "",
            "directives[0].add_model.file = 'package://nosuch/a.urdf': URI "
            "'package://nosuch/a.urdf' refers to unknown package 'nosuch'",
        ),
        (
            f"directives:\n- add_model: {{name: iiwa, file: {IIWA_SDF}}}",
            "",
            "Drake could not download the remote package 'drake_models'",
        ),
        (
            "arm: iiwa14\npackage_map: {drake_models: no/such/folder}",
            "",
            "package_map.drake_models = 'no/such/folder': folder",
        ),
        (
            WELD_TO_NOTHING,
            "",
            "directives[1]: GetFrameByName(): There is no Frame named 'no_such_frame'",
        ),
        (
            "directives:\n- add_model: {name: iiwa, file: package://blf_drake/iiwa14.urdf}"
            "\n- add_weld: {parent: iiwa::link_7, child: gripper::base}",
            "",
            "directives[1].add_weld.child = 'gripper::base': must be a frame of a "
            "model added before it",
        ),
        ("directives:\n- add_modle: {name: iiwa}", "", "unknown directive 'add_modle'"),
        (FREE_SDF, "", "floating base: body 'iiwa_link_0' is free"),
        (FREE_SDF, "", "add_weld: {parent: world, child: iiwa::iiwa_link_0}"),
        (
            "arm: iiwa14",
            f"{{kind: sine_ramp, amplitude: {SEVEN}, offset: {OFFSET_TO_LIMIT}}}",
            "outside the position limits [-2.0944, 2.0944] rad of joint 'joint_2'",
        ),
        (
            "arm: iiwa14",
            f"{{kind: sine_ramp, amplitude: {SEVEN}, frequency: {FAST_JOINT_1}}}",
            "outside the velocity limits [-1.48353, 1.48353] rad/s of joint 'joint_1'",
        ),
        (
            "arm: iiwa14",
            f"{{kind: sine_ramp, amplitude: {SEVEN}, offset: [0.1, 0.2]}}",
            "trajectory.offset = [0.1, 0.2]",
        ),
    ],
)
def test_bad_arm_input_is_one_line_and_status_2(
    tmp_path, capsys, arm_lines, trajectory, expected
):
    # Long enough for the sine ramp to reach its amplitude (it is refused
    # before anything runs).
    text = arm_scenario(arm_lines, trajectory=trajectory, duration=8)
    assert main(["run", str(write(tmp_path, text))]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert expected in lines[0], lines[0]


def first_crossing(f, t_end: float) -> float:
    """The first t in [0, t_end] where f(t) > 0: a 10 µs scan, then bisection."""
    times = np.arange(0.0, t_end, 1e-5)
    k = int(np.argmax(f(times) > 0))
    low, high = times[k - 1], times[k]
    for _ in range(60):
        middle = 0.5 * (low + high)
        low, high = (middle, high) if f(middle) <= 0 else (low, middle)
    return high


def test_the_trajectory_check_names_the_time_and_the_limit():
    """qd_2 = 1.9 + 0.1 sin(t)(1 − exp(−0.3 t³)) passes 2.0944 rad once."""
    text = arm_scenario(
        "arm: iiwa14",
        trajectory=NEAR_LIMIT,
        duration=8,
    )
    with pytest.raises(ScenarioError) as error:
        prepare(parse_scenario(text))
    crossing = first_crossing(
        lambda t: 2.0 + 0.1 * np.sin(t) * (1 - np.exp(-0.3 * t**3)) - 2.0944, 8.0
    )
    reported = float(str(error.value).split("at t = ")[1].split(" s")[0])
    # The first 1 ms sample at or after the crossing.
    assert crossing <= reported <= crossing + 1e-3
    assert "qd_2 = 2.094" in str(error.value)


def test_a_run_that_ends_before_the_limit_is_accepted():
    text = arm_scenario(
        "arm: iiwa14",
        trajectory=NEAR_LIMIT,
        duration=0.5,
        q0=OFFSET_TO_LIMIT,
    )
    assert prepare(parse_scenario(text)).plant.num_velocities() == 7


def test_torque_limit_model_is_the_model_effort_limits():
    text = arm_scenario("arm: iiwa14", faults="faults: {torque_limit: model}")
    prepared = prepare(parse_scenario(text))
    np.testing.assert_array_equal(prepared.faults.torque_limit, IIWA_EFFORT)


def test_torque_limit_model_needs_the_model_to_give_them(tmp_path):
    text = find_scenario("paper").read_text() + "faults: {torque_limit: model}\n"
    with pytest.raises(ScenarioError, match="the model gives no effort limit for "):
        prepare(parse_scenario(text))
    text = find_scenario("paper").read_text() + "faults: {torque_limit: modle}\n"
    with pytest.raises(ScenarioError, match=r"faults\.torque_limit = 'modle'"):
        prepare(parse_scenario(text))


def _inverse_dynamics(plant, context, q, v, vd) -> np.ndarray:
    from pydrake.multibody.tree import MultibodyForces

    plant.SetPositions(context, q)
    plant.SetVelocities(context, v)
    forces = MultibodyForces(plant)
    plant.CalcForceElementsContribution(context, forces)
    return plant.CalcInverseDynamics(context, vd, forces)


THREE_LINK = "directives:\n- add_model: {name: arm, file: package://my_arm/urdf/three_link.urdf}\n"
GRIPPED_IIWA = (
    "directives:\n"
    "- add_model: {name: iiwa, file: package://blf_drake/iiwa14.urdf}\n"
    "- add_model: {name: gripper, file: package://my_arm/urdf/gripper.urdf}\n"
    "- add_weld: {parent: iiwa::link_ee, child: gripper::gripper}\n"
)


@pytest.mark.parametrize("text", [THREE_LINK, GRIPPED_IIWA], ids=["3-link", "gripper"])
@pytest.mark.parametrize("base", [False, True], ids=["full", "base"])
def test_exact_regressor_on_arms_loaded_by_directives(text, base):
    """Continuous, prismatic joints, a massless link, a fixed tool frame with a
    mesh, drives; a second model welded on: Y θ is Drake's inverse dynamics."""
    from blf_drake.model.regressor import JointTorqueRegressor

    source = ArmSource(
        directives=directives(text),
        package_map={"my_arm": str(MODELS / "my_arm_package")},
    )
    plant = MakeArmPlant(DiagramBuilder(), source)
    Y = JointTorqueRegressor(plant, base=base)
    context = plant.CreateDefaultContext()
    theta = Y.parameters(context)
    rng = np.random.default_rng(7)
    n = plant.num_velocities()
    for _ in range(20):
        q, v, vd = rng.uniform(-0.2, 0.2, n), rng.normal(size=n), rng.normal(size=n)
        expected = _inverse_dynamics(plant, context, q, v, vd)
        np.testing.assert_allclose(
            Y.calc(q, v, vd) @ theta,
            expected,
            rtol=1e-9,
            atol=1e-9 * np.abs(expected).max(),
        )


def test_parser_warnings_are_printed_once_per_model(tmp_path):
    """The model is parsed for the checks and again for each design."""
    model = (MODELS.parent.parent / "models" / "two_link_direct_drive.urdf").read_text()
    reduction = "<mechanicalReduction>1</mechanicalReduction>"
    assert model.count(reduction) == 2
    (tmp_path / "arm.urdf").write_text(
        model.replace(reduction, "<mechanicalReduction>2</mechanicalReduction>")
    )
    text = find_scenario("paper").read_text()
    path = write(tmp_path, text.replace("arm: two_link_direct_drive", "arm: arm.urdf"))
    done = subprocess.run(
        [sys.executable, "-m", "blf_drake", "run", str(path), "--duration", "0.05"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode in (0, 1), done.stderr
    warnings = [
        line for line in done.stderr.splitlines() if "mechanicalReduction" in line
    ]
    # One per actuator, once, although three designs each parse the model.
    assert len(warnings) == 2, done.stderr
