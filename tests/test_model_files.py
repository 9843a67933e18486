"""What Drake's parser drops without a word is refused with the file's line:
a drive element written where Drake does not read it (SDF: inside <axis>, or
as a value= attribute; URDF: outside the transmission's actuator), and a
<mimic> joint (a constraint a continuous-time plant cannot simulate)."""

import shutil
from pathlib import Path

import numpy as np
import pytest
from pydrake.common.yaml import yaml_load_typed
from pydrake.multibody.parsing import ModelDirectives

from blf_drake.model.arms import ArmSource, shipped_models_folder
from blf_drake.model.model_file_elements import drive_elements, mimic_joints
from blf_drake.scenario import ScenarioError
from blf_drake.scenario.physical import make_plant

MODELS = Path(__file__).parent / "models"
FAKE = MODELS / "fake_drake_models"
SDF = FAKE / "iiwa_description" / "sdf" / "iiwa14_no_collision.sdf"
TWO_LINK = shipped_models_folder() / "two_link_direct_drive.urdf"

SDF_DRIVES = """      </axis>
      <drake:rotor_inertia>1.321e-4</drake:rotor_inertia>
      <drake:gear_ratio>160</drake:gear_ratio>"""
FIRST_ACTUATOR = "<mechanicalReduction>1</mechanicalReduction>\n    </actuator>"


def sdf_arm(tmp_path: Path, text: str) -> ArmSource:
    """The fake Drake iiwa with its SDF replaced by ``text``, as directives."""
    folder = tmp_path / "drake_models"
    shutil.copytree(FAKE, folder)
    (folder / SDF.relative_to(FAKE)).write_text(text)
    directives = yaml_load_typed(
        schema=ModelDirectives,
        data="""directives:
- add_model: {name: iiwa, file: package://drake_models/iiwa_description/sdf/iiwa14_no_collision.sdf}
- add_weld: {parent: world, child: iiwa::iiwa_link_0}""",
    ).directives
    return ArmSource(directives=directives, package_map={"drake_models": str(folder)})


def urdf_arm(tmp_path: Path, text: str) -> ArmSource:
    path = tmp_path / "arm.urdf"
    path.write_text(text)
    return ArmSource(arm=str(path))


def test_drake_own_placement_is_read_and_accepted(tmp_path):
    plant = make_plant(sdf_arm(tmp_path, SDF.read_text()))
    actuator = plant.get_joint_actuator(plant.GetJointActuatorIndices()[0])
    assert (actuator.default_rotor_inertia(), actuator.default_gear_ratio()) == (
        1.321e-4,
        160.0,
    )
    urdf = TWO_LINK.read_text().replace(
        FIRST_ACTUATOR,
        FIRST_ACTUATOR.replace(
            "</actuator>",
            '  <drake:rotor_inertia value="0.01"/>\n'
            '      <drake:gear_ratio value="10"/>\n    </actuator>',
        ),
        1,
    )
    assert urdf != TWO_LINK.read_text()
    plant = make_plant(urdf_arm(tmp_path, urdf))
    actuator = plant.get_joint_actuator(plant.GetJointActuatorIndices()[0])
    assert actuator.default_reflected_inertia() == pytest.approx(0.01 * 100)


def test_sdf_drives_inside_axis_are_refused_with_the_line(tmp_path):
    """Drake ignores them: the arm ran with no reflected inertia at all."""
    text = SDF.read_text()
    inside = text.replace(
        SDF_DRIVES,
        "  <drake:rotor_inertia>1.321e-4</drake:rotor_inertia>\n"
        "        <drake:gear_ratio>160</drake:gear_ratio>\n      </axis>",
        1,
    )
    assert inside != text
    line = (
        inside.splitlines().index(
            "  <drake:rotor_inertia>1.321e-4</drake:rotor_inertia>"
        )
        + 1
    )
    with pytest.raises(
        ScenarioError,
        match=rf"directives: <drake:rotor_inertia> at iiwa14_no_collision.sdf:{line} "
        r"\(in <axis>\) of joint 'iiwa_joint_1' = 0.0001321 was dropped by Drake's "
        r"parser without a word \(the arm would run with rotor_inertia 0\): Drake "
        r"reads it only as a child of the <joint>",
    ):
        make_plant(sdf_arm(tmp_path, inside))


def test_sdf_drive_as_a_value_attribute_is_refused(tmp_path):
    text = SDF.read_text()
    attribute = text.replace(
        "<drake:rotor_inertia>1.321e-4</drake:rotor_inertia>",
        '<drake:rotor_inertia value="1.321e-4"/>',
        1,
    )
    with pytest.raises(ScenarioError, match=r"\(in <joint>\) of joint 'iiwa_joint_1'"):
        make_plant(sdf_arm(tmp_path, attribute))


def joint_2_with(line: str) -> str:
    """The two-link URDF with ``line`` added inside joint 2."""
    damping = '<dynamics damping="1.1"/>'
    return TWO_LINK.read_text().replace(damping, f"{damping}\n    {line}", 1)


def test_urdf_drive_outside_the_transmission_is_refused(tmp_path):
    text = joint_2_with('<drake:rotor_inertia value="0.01"/>')
    with pytest.raises(
        ScenarioError,
        match=r"arm = '.*arm.urdf': <drake:rotor_inertia> at arm.urdf:\d+ \(in "
        r"<joint>\) of joint 'joint_2' = 0.01 was dropped .* inside the joint's "
        r"<transmission><actuator>",
    ):
        make_plant(urdf_arm(tmp_path, text))


def test_a_mimic_joint_is_refused_up_front(tmp_path):
    """It was accepted, and every run then failed at t = 0 (exit 1)."""
    text = joint_2_with('<mimic joint="joint_1" multiplier="1"/>')
    with pytest.raises(
        ScenarioError,
        match=r"joint 'joint_2' mimics 'joint_1' \(arm.urdf:\d+\): a coupled joint "
        r"is a constraint",
    ):
        make_plant(urdf_arm(tmp_path, text))


def test_the_scan_finds_each_element_with_its_joint(tmp_path):
    elements = drive_elements(SDF)
    assert len(elements) == 14
    assert [e.joint for e in elements[::2]] == [f"iiwa_joint_{i}" for i in range(1, 8)]
    assert {e.parent for e in elements} == {"joint"}
    values = np.array([e.value for e in elements if e.quantity == "gear_ratio"])
    np.testing.assert_array_equal(values, [160, 160, 160, 160, 100, 160, 160])
    assert drive_elements(TWO_LINK) == [] and mimic_joints(TWO_LINK) == []
    broken = tmp_path / "broken.urdf"
    broken.write_text("<robot><joint")
    assert drive_elements(broken) == []  # Drake's parser names the fault
