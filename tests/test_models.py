"""The shipped 7-dof arm models against the reference tables, and the fixtures.

The reference figures (the project's notes iiwa14-dynamics.md and
panda-dynamics.md) are typed in below, not read back from the model files:
each model is parsed by Drake and what the plant holds is compared with them.

The fixtures under tests/models are Drake models loaded through a package
map, offline: ``fake_drake_models`` stands in for Drake's remote
``drake_models`` package (the default PackageMap's remote entry is removed
first, so nothing is downloaded) and ``my_arm_package`` is a user's package.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

import numpy as np
import pytest
from pydrake.geometry import Mesh, Role
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.systems.framework import DiagramBuilder

FIXTURES = Path(__file__).parent / "models"
PI = np.pi
HALF_PI = np.pi / 2

# --- Reference: KUKA LBR iiwa 14 ------------------------------------------
# Joints: origin xyz, origin rpy, position limit (±), effort, velocity.
IIWA_JOINTS = [
    ((0, 0, 0.1575), (0, 0, 0), 2.96706, 320, 1.48353),
    ((0, 0, 0.2025), (HALF_PI, 0, PI), 2.09440, 320, 1.48353),
    ((0, 0.2045, 0), (HALF_PI, 0, PI), 2.96706, 176, 1.74533),
    ((0, 0, 0.2155), (HALF_PI, 0, 0), 2.09440, 176, 1.30900),
    ((0, 0.1845, 0), (-HALF_PI, PI, 0), 2.96706, 110, 2.26893),
    ((0, 0, 0.2155), (HALF_PI, 0, 0), 2.09440, 40, 2.35619),
    ((0, 0.081, 0), (-HALF_PI, PI, 0), 3.05433, 40, 2.35619),
]
IIWA_DAMPING = 0.5
# Links: mass, centre of mass, (ixx, iyy, izz) about it (no products).
IIWA_LINKS = [
    (5.0, (-0.1, 0, 0.07), (0.05, 0.06, 0.03)),
    (5.76, (0, -0.03, 0.12), (0.033, 0.0333, 0.0123)),
    (6.35, (0.0003, 0.059, 0.042), (0.0305, 0.011, 0.0304)),
    (3.5, (0, 0.03, 0.13), (0.025, 0.0238, 0.0076)),
    (3.5, (0, 0.067, 0.034), (0.017, 0.006, 0.0164)),
    (3.5, (0.0001, 0.021, 0.076), (0.01, 0.0087, 0.00449)),
    (1.8, (0, 0.0006, 0.0004), (0.0049, 0.0047, 0.0036)),
    (1.2, (0, 0, 0.02), (0.001, 0.001, 0.001)),
]
IIWA_GEAR = [160, 160, 160, 160, 100, 160, 160]
IIWA_ROTOR = [1.321e-4] * 5 + [4.54e-5] * 2

# --- Reference: Franka Emika Panda (arm, no hand) --------------------------
# Joints: origin xyz, origin rpy, lower, upper, effort, velocity.
PANDA_JOINTS = [
    ((0, 0, 0.333), (0, 0, 0), -2.8973, 2.8973, 87, 2.175),
    ((0, 0, 0), (-HALF_PI, 0, 0), -1.7628, 1.7628, 87, 2.175),
    ((0, -0.316, 0), (HALF_PI, 0, 0), -2.8973, 2.8973, 87, 2.175),
    ((0.0825, 0, 0), (HALF_PI, 0, 0), -3.0718, -0.0698, 87, 2.175),
    ((-0.0825, 0.384, 0), (-HALF_PI, 0, 0), -2.8973, 2.8973, 12, 2.61),
    ((0, 0, 0), (HALF_PI, 0, 0), -0.0175, 3.7525, 12, 2.61),
    ((0.088, 0, 0), (HALF_PI, 0, 0), -2.8973, 2.8973, 12, 2.61),
]
# Links: mass, centre of mass, (ixx, ixy, ixz, iyy, iyz, izz) about it.
PANDA_LINKS = [
    (2.92, (-0.025566, -2.88e-05, 0.057332),
     (0.00782229, -1.56192e-05, -0.00126006, 0.0109028, 1.08234e-05, 0.0102356)),
    (2.74, (0, -0.0324958, -0.0675818),
     (0.0180417, 0, 0, 0.0159136, 0.00467584, 0.00620691)),
    (2.74, (0, -0.06861, 0.0322285),
     (0.0182856, 0, 0, 0.00621358, -0.00472844, 0.0161514)),
    (2.38, (0.0469893, 0.0316374, -0.031704),
     (0.00771377, -0.00248491, -0.00332148, 0.00989108, -0.00217796, 0.00811724)),
    (2.38, (-0.0360446, 0.0336853, 0.031882),
     (0.00799664, 0.00347096, -0.00241223, 0.00825391, 0.00235774, 0.0102515)),
    (2.74, (0, 0.0610427, -0.104176),
     (0.0303714, 6.50284e-07, -1.05129e-05, 0.0288753, -0.00775653, 0.00444134)),
    (1.55, (0.0510509, 0.009108, 0.0106343),
     (0.00303336, -0.000437277, 0.000629257, 0.0040448, 0.000130472, 0.00558234)),
    (0.54, (0.0109695, 0.0107965, 0.0650411),
     (0.000888869, -0.000122391, 3.987e-05, 0.000888001, -9.33825e-05, 0.000717683)),
]  # fmt: skip
PANDA_GEAR = [100] * 7
PANDA_ROTOR = [6.05721456e-5] * 2 + [4.62474144e-5] * 2 + [2.05544064e-5] * 3
PANDA_HOME = np.array([0, -PI / 4, 0, -3 * PI / 4, 0, PI / 2, PI / 4])


def _iiwa() -> dict:
    return {
        "file": "iiwa14.urdf",
        "links": [f"link_{i}" for i in range(8)],
        "joints": [f"joint_{i}" for i in range(1, 8)],
        "origins": [(xyz, rpy) for xyz, rpy, *_ in IIWA_JOINTS],
        "lower": [-limit for _, _, limit, _, _ in IIWA_JOINTS],
        "upper": [limit for _, _, limit, _, _ in IIWA_JOINTS],
        "effort": [effort for *_, effort, _ in IIWA_JOINTS],
        "velocity": [velocity for *_, velocity in IIWA_JOINTS],
        "damping": IIWA_DAMPING,
        "masses": [m for m, _, _ in IIWA_LINKS],
        "coms": [com for _, com, _ in IIWA_LINKS],
        "inertias": [np.diag(moments) for *_, moments in IIWA_LINKS],
        "reflected": np.array(IIWA_ROTOR) * np.array(IIWA_GEAR) ** 2.0,
        "gear": IIWA_GEAR,
        "rotor": IIWA_ROTOR,
        "flange": ("link_ee", 0.045),
        "q0": np.zeros(7),
    }


def _panda() -> dict:
    def tensor(ixx, ixy, ixz, iyy, iyz, izz):
        return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])

    return {
        "file": "panda.urdf",
        "links": [f"link{i}" for i in range(8)],
        "joints": [f"joint{i}" for i in range(1, 8)],
        "origins": [(xyz, rpy) for xyz, rpy, *_ in PANDA_JOINTS],
        "lower": [lower for _, _, lower, *_ in PANDA_JOINTS],
        "upper": [upper for _, _, _, upper, _, _ in PANDA_JOINTS],
        "effort": [effort for *_, effort, _ in PANDA_JOINTS],
        "velocity": [velocity for *_, velocity in PANDA_JOINTS],
        "damping": 0.0,
        "masses": [m for m, _, _ in PANDA_LINKS],
        "coms": [com for _, com, _ in PANDA_LINKS],
        "inertias": [tensor(*products) for *_, products in PANDA_LINKS],
        "reflected": np.array(PANDA_ROTOR) * np.array(PANDA_GEAR) ** 2.0,
        "gear": PANDA_GEAR,
        "rotor": PANDA_ROTOR,
        "flange": ("link8", 0.107),
        "q0": PANDA_HOME,
    }


REFERENCES = {"iiwa14": _iiwa(), "panda": _panda()}
ARMS = list(REFERENCES)


def load(arm: str) -> MultibodyPlant:
    plant = MultibodyPlant(0.0)
    Parser(plant).AddModels(str(files("blf_drake.models") / REFERENCES[arm]["file"]))
    plant.Finalize()
    return plant


@pytest.fixture(scope="module", params=ARMS)
def arm(request):
    """(reference, finalized plant) of each shipped 7-dof arm."""
    return REFERENCES[request.param], load(request.param)


def without_drives(plant: MultibodyPlant):
    """A context of ``plant`` whose actuators' rotor inertias are zero."""
    context = plant.CreateDefaultContext()
    for index in plant.GetJointActuatorIndices():
        plant.get_joint_actuator(index).SetRotorInertia(context, 0.0)
    return context


def poses(plant: MultibodyPlant, q0: np.ndarray, count: int = 4, seed: int = 7):
    """q0 and ``count`` random configurations inside the joint limits."""
    rng = np.random.default_rng(seed)
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    return [q0, *(rng.uniform(lower, upper) for _ in range(count))]


def smallest_eigenvalue(plant: MultibodyPlant, context, q: np.ndarray) -> float:
    plant.SetPositions(context, q)
    return float(np.linalg.eigvalsh(plant.CalcMassMatrix(context))[0])


def test_seven_actuated_revolute_joints(arm):
    reference, plant = arm
    assert plant.num_positions() == plant.num_velocities() == 7
    assert plant.num_actuators() == 7
    assert not plant.GetFloatingBaseBodies()
    for index, name in enumerate(reference["joints"]):
        joint = plant.GetJointByName(name)
        assert joint.type_name() == "revolute"
        np.testing.assert_array_equal(joint.revolute_axis(), [0, 0, 1])
        assert joint.position_start() == index
    actuated = [
        plant.get_joint_actuator(i).joint().name()
        for i in plant.GetJointActuatorIndices()
    ]
    assert actuated == reference["joints"]


def test_joint_origins(arm):
    reference, plant = arm
    for name, (xyz, rpy) in zip(reference["joints"], reference["origins"], strict=True):
        joint = plant.GetJointByName(name)
        X_PJ = joint.frame_on_parent().GetFixedPoseInBodyFrame()
        expected = RigidTransform(RollPitchYaw(rpy), np.array(xyz, dtype=float))
        np.testing.assert_allclose(
            X_PJ.GetAsMatrix4(), expected.GetAsMatrix4(), atol=1e-12, err_msg=name
        )
        assert joint.frame_on_child().GetFixedPoseInBodyFrame().IsExactlyIdentity()


def test_default_reflected_inertia(arm):
    reference, plant = arm
    actuators = [plant.get_joint_actuator(i) for i in plant.GetJointActuatorIndices()]
    np.testing.assert_allclose(
        [a.default_gear_ratio() for a in actuators], reference["gear"], rtol=1e-12
    )
    np.testing.assert_allclose(
        [a.default_rotor_inertia() for a in actuators], reference["rotor"], rtol=1e-12
    )
    np.testing.assert_allclose(
        [a.default_reflected_inertia() for a in actuators],
        reference["reflected"],
        rtol=1e-9,
    )


def test_iiwa_reflected_inertia_rounded_figures():
    # The reference's rounded column: 3.382 on joints 1-4, 1.321 on 5, 1.162.
    np.testing.assert_allclose(
        REFERENCES["iiwa14"]["reflected"],
        [3.382] * 4 + [1.321] + [1.162] * 2,
        atol=5e-4,
    )


def test_mass_matrix_adds_reflected_inertia(arm):
    reference, plant = arm
    with_drives, bare = plant.CreateDefaultContext(), without_drives(plant)
    for q in poses(plant, reference["q0"], count=2):
        plant.SetPositions(with_drives, q)
        plant.SetPositions(bare, q)
        difference = plant.CalcMassMatrix(with_drives) - plant.CalcMassMatrix(bare)
        np.testing.assert_allclose(
            np.diag(difference), reference["reflected"], rtol=1e-9
        )
        np.testing.assert_allclose(
            difference - np.diag(np.diag(difference)), 0.0, atol=1e-12
        )


def test_smallest_eigenvalue_of_mass_matrix(arm):
    reference, plant = arm
    with_drives, bare = plant.CreateDefaultContext(), without_drives(plant)
    smallest_drive = reference["reflected"].min()
    for q in poses(plant, reference["q0"]):
        with_ = smallest_eigenvalue(plant, with_drives, q)
        without = smallest_eigenvalue(plant, bare, q)
        # M = M_links + diag(reflected) with M_links > 0: Weyl's inequality.
        assert with_ >= smallest_drive
        # The wrist links alone are light: about 1e-3 kg m² without the drives.
        assert 1e-4 < without < 1e-2
        assert with_ < smallest_drive + 1e-2
    if reference["file"] == "iiwa14.urdf":
        # The reference: about 1.16 with the drives.
        assert smallest_eigenvalue(plant, with_drives, reference["q0"]) > 1.0
        assert smallest_eigenvalue(plant, with_drives, reference["q0"]) == (
            pytest.approx(1.16, abs=0.01)
        )


def test_joint_limits_and_damping(arm):
    reference, plant = arm
    joints = [plant.GetJointByName(name) for name in reference["joints"]]
    np.testing.assert_allclose(
        [j.position_lower_limit() for j in joints], reference["lower"], rtol=1e-12
    )
    np.testing.assert_allclose(
        [j.position_upper_limit() for j in joints], reference["upper"], rtol=1e-12
    )
    np.testing.assert_allclose(
        [j.velocity_upper_limit() for j in joints], reference["velocity"], rtol=1e-12
    )
    np.testing.assert_allclose(
        [j.velocity_lower_limit() for j in joints],
        -np.array(reference["velocity"]),
        rtol=1e-12,
    )
    np.testing.assert_allclose(
        [j.default_damping() for j in joints], reference["damping"], atol=0.0
    )
    efforts = [
        plant.get_joint_actuator(i).effort_limit()
        for i in plant.GetJointActuatorIndices()
    ]
    np.testing.assert_allclose(efforts, reference["effort"], rtol=1e-12)


def test_panda_home_pose_inside_limits_and_zero_outside():
    plant = load("panda")
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    assert np.all((lower < PANDA_HOME) & (PANDA_HOME < upper))
    assert not lower[3] <= 0.0 <= upper[3]


def test_link_masses_and_inertias(arm):
    reference, plant = arm
    for name, m, com, I_cm in zip(
        reference["links"],
        reference["masses"],
        reference["coms"],
        reference["inertias"],
        strict=True,
    ):
        body = plant.GetBodyByName(name)
        assert body.default_mass() == pytest.approx(m, rel=1e-12), name
        np.testing.assert_allclose(body.default_com(), com, atol=1e-15, err_msg=name)
        # Drake holds the inertia about the body origin: parallel-axis theorem.
        c = np.asarray(com, dtype=float)
        I_origin = I_cm + m * (c @ c * np.eye(3) - np.outer(c, c))
        np.testing.assert_allclose(
            body.default_rotational_inertia().CopyToFullMatrix3(),
            I_origin,
            rtol=1e-12,
            atol=1e-15,
            err_msg=name,
        )


@pytest.mark.parametrize(
    ("link", "iyy", "izz"), [("link_2", 0.011, 0.0304), ("link_4", 0.006, 0.0164)]
)
def test_iiwa_links_2_and_4_as_in_current_sdf(link, iyy, izz):
    body = load("iiwa14").GetBodyByName(link)
    I_cm = (
        body.default_spatial_inertia()
        .Shift(body.default_com())
        .CalcRotationalInertia()
        .CopyToFullMatrix3()
    )
    np.testing.assert_allclose([I_cm[1, 1], I_cm[2, 2]], [iyy, izz], rtol=1e-12)


def test_massless_flange_frame(arm):
    reference, plant = arm
    name, offset = reference["flange"]
    flange = plant.GetBodyByName(name)
    assert flange.default_mass() == 0.0
    np.testing.assert_array_equal(
        flange.default_rotational_inertia().CopyToFullMatrix3(), np.zeros((3, 3))
    )
    link_7 = plant.GetBodyByName(reference["links"][-1])
    welded = {body.name() for body in plant.GetBodiesWeldedTo(link_7)}
    assert welded == {link_7.name(), name}
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, reference["q0"])
    X_7F = flange.body_frame().CalcPose(context, link_7.body_frame())
    np.testing.assert_allclose(
        X_7F.GetAsMatrix4(),
        RigidTransform([0.0, 0.0, offset]).GetAsMatrix4(),
        atol=1e-15,
    )


# --- Fixtures loaded through package maps, offline -------------------------


def illustration_shapes(scene_graph, plant, body) -> list:
    inspector = scene_graph.model_inspector()
    frame_id = plant.GetBodyFrameIdOrThrow(body.index())
    return [
        inspector.GetShape(g)
        for g in inspector.GetGeometries(frame_id, Role.kIllustration)
    ]


def fake_drake_models_parser(plant: MultibodyPlant) -> Parser:
    """A parser whose ``drake_models`` is the local fixture, not the remote."""
    parser = Parser(plant)
    package_map = parser.package_map()
    with pytest.raises(RuntimeError, match="existing path is remote"):
        package_map.AddPackageXml(str(FIXTURES / "fake_drake_models/package.xml"))
    package_map.Remove("drake_models")
    package_map.AddPackageXml(str(FIXTURES / "fake_drake_models/package.xml"))
    assert (
        Path(package_map.GetPath("drake_models")).resolve()
        == (FIXTURES / "fake_drake_models").resolve()
    )
    return parser


IIWA_SDF_URL = "package://drake_models/iiwa_description/sdf/iiwa14_no_collision.sdf"


def test_iiwa_sdf_fixture_has_no_world_joint():
    plant = MultibodyPlant(0.0)
    fake_drake_models_parser(plant).AddModels(url=IIWA_SDF_URL)
    plant.Finalize()
    floating = [plant.get_body(i).name() for i in plant.GetFloatingBaseBodies()]
    assert floating == ["iiwa_link_0"]


def test_iiwa_sdf_fixture_parses_offline_with_scene_graph():
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    (model,) = fake_drake_models_parser(plant).AddModels(url=IIWA_SDF_URL)
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("iiwa_link_0"))
    plant.Finalize()
    reference = REFERENCES["iiwa14"]

    actuators = [plant.get_joint_actuator(i) for i in plant.GetJointActuatorIndices()]
    # Drake's SDF parser names each actuator after its joint.
    assert [a.name() for a in actuators] == [f"iiwa_joint_{i}" for i in range(1, 8)]
    assert [a.joint().name() for a in actuators] == [a.name() for a in actuators]
    np.testing.assert_allclose(
        [a.default_reflected_inertia() for a in actuators],
        reference["reflected"],
        rtol=1e-9,
    )
    np.testing.assert_allclose(
        [a.effort_limit() for a in actuators], reference["effort"], rtol=1e-12
    )
    for index in range(8):
        body = plant.GetBodyByName(f"iiwa_link_{index}", model)
        assert body.default_mass() == pytest.approx(reference["masses"][index])

    link_0 = illustration_shapes(scene_graph, plant, plant.GetBodyByName("iiwa_link_0"))
    assert len(link_0) == 1 and isinstance(link_0[0], Mesh)
    assert (
        Path(link_0[0].source().path()).resolve()
        == (FIXTURES / "fake_drake_models/iiwa_description/meshes/link_0.obj").resolve()
    )

    # Same dynamics as the shipped URDF (drives and damping included).
    urdf = load("iiwa14")
    sdf_context, urdf_context = (
        plant.CreateDefaultContext(),
        urdf.CreateDefaultContext(),
    )
    for q in poses(urdf, np.zeros(7), count=2):
        plant.SetPositions(sdf_context, q)
        urdf.SetPositions(urdf_context, q)
        np.testing.assert_allclose(
            plant.CalcMassMatrix(sdf_context),
            urdf.CalcMassMatrix(urdf_context),
            atol=1e-12,
        )
        X_ee_sdf = plant.GetFrameByName("iiwa_link_ee").CalcPoseInWorld(sdf_context)
        X_ee_urdf = urdf.GetFrameByName("link_ee").CalcPoseInWorld(urdf_context)
        np.testing.assert_allclose(
            X_ee_sdf.GetAsMatrix4(), X_ee_urdf.GetAsMatrix4(), atol=1e-12
        )


def my_arm_plant():
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(FIXTURES / "my_arm_package/package.xml"))
    (arm,) = parser.AddModels(url="package://my_arm/urdf/three_link.urdf")
    (gripper,) = parser.AddModels(url="package://my_arm/urdf/gripper.urdf")
    plant.WeldFrames(
        plant.GetFrameByName("tool", arm), plant.GetFrameByName("gripper", gripper)
    )
    plant.Finalize()
    return builder, plant, scene_graph


def test_my_arm_fixture_joints_and_drives():
    _, plant, _ = my_arm_plant()
    assert not plant.GetFloatingBaseBodies()
    assert plant.num_positions() == plant.num_actuators() == 3
    actuators = [plant.get_joint_actuator(i) for i in plant.GetJointActuatorIndices()]
    joints = [a.joint() for a in actuators]
    assert [j.name() for j in joints] == ["joint_1", "joint_2", "joint_3"]
    # A URDF continuous joint is a revolute joint without position limits.
    assert [j.type_name() for j in joints] == ["revolute", "revolute", "prismatic"]
    assert np.isinf(joints[0].position_lower_limit())
    assert np.isinf(joints[0].position_upper_limit())
    np.testing.assert_allclose(
        [a.default_reflected_inertia() for a in actuators],
        [2e-4 * 50**2, 0.0, 0.05 * 4**2],
        rtol=1e-12,
    )
    # joint_2's actuator has no Drake drive: gear 1, rotor 0.
    assert actuators[1].default_gear_ratio() == 1.0
    assert actuators[1].default_rotor_inertia() == 0.0


def test_my_arm_fixture_massless_links():
    _, plant, _ = my_arm_plant()
    assert plant.GetBodyByName("link_2").default_mass() == 0.0
    assert plant.GetBodyByName("tool").default_mass() == 0.0
    assert plant.GetBodyByName("gripper").default_mass() == 0.5
    context = plant.CreateDefaultContext()
    derivatives = plant.AllocateTimeDerivatives()
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform([-3.0, -2.0, 0.0], [3.0, 2.0, 0.2])
        plant.SetPositions(context, q)
        # The massless link between joint_2 and joint_3 is carried by link_3.
        assert np.linalg.eigvalsh(plant.CalcMassMatrix(context))[0] > 1e-2
        plant.CalcTimeDerivatives(context, derivatives)
        assert np.all(np.isfinite(derivatives.CopyToVector()))


def test_my_arm_fixture_mesh_registered():
    _, plant, scene_graph = my_arm_plant()
    tool = illustration_shapes(scene_graph, plant, plant.GetBodyByName("tool"))
    assert len(tool) == 1 and isinstance(tool[0], Mesh)
    assert (
        Path(tool[0].source().path()).resolve()
        == (FIXTURES / "my_arm_package/meshes/tool.obj").resolve()
    )


def test_gripper_alone_is_a_free_body():
    plant = MultibodyPlant(0.0)
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(FIXTURES / "my_arm_package/package.xml"))
    parser.AddModels(url="package://my_arm/urdf/gripper.urdf")
    assert plant.num_joints() == 0
    plant.Finalize()
    # Finalize gives the lone body a floating joint: 7 positions, 6 velocities.
    assert (plant.num_positions(), plant.num_velocities()) == (7, 6)
    assert [plant.get_body(i).name() for i in plant.GetFloatingBaseBodies()] == [
        "gripper"
    ]
    body = plant.GetBodyByName("gripper")
    assert body.default_mass() == 0.5
    a, b, c = 0.08, 0.04, 0.1
    I_cm = 0.5 / 12 * np.diag([b**2 + c**2, a**2 + c**2, a**2 + b**2])
    np.testing.assert_allclose(
        body.default_spatial_inertia()
        .Shift(body.default_com())
        .CalcRotationalInertia()
        .CopyToFullMatrix3(),
        I_cm,
        rtol=1e-9,
    )
