"""Random fixed-base serial arms for the regressor tests.

Each arm has a base body welded to the world at a random pose (it must not
enter the regressor), one random link per letter of ``joint_types`` ("R" for
revolute, "P" for prismatic) on a random joint frame and axis with random
damping, and a tool body welded to the last link (it moves, so it does).
Gravity acts. With ``drives=True`` every actuator gets a random rotor inertia
and gear ratio. :func:`driven_arm` is a small URDF arm with drives
(``<drake:rotor_inertia>``, ``<drake:gear_ratio>`` in its transmissions).
"""

from __future__ import annotations

from collections.abc import Container

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import (
    FixedOffsetFrame,
    PrismaticJoint,
    RevoluteJoint,
    RotationalInertia,
    SpatialInertia,
    UnitInertia,
    WeldJoint,
)


def random_pose(rng: np.random.Generator, max_offset: float) -> RigidTransform:
    """A uniformly random rotation and an offset in a cube of half-side max_offset."""
    quaternion = rng.standard_normal(4)
    rotation = RotationMatrix(Quaternion(quaternion / np.linalg.norm(quaternion)))
    return RigidTransform(rotation, rng.uniform(-max_offset, max_offset, 3))


def random_spatial_inertia(rng: np.random.Generator) -> SpatialInertia:
    """A physically valid body: a box of random size and mass, rotated and offset."""
    mass = rng.uniform(0.5, 5.0)
    R_BA = random_pose(rng, 0.0).rotation().matrix()
    G_Bcm_A = UnitInertia.SolidBox(*rng.uniform(0.05, 0.4, 3)).CopyToFullMatrix3()
    I_B = mass * R_BA @ G_Bcm_A @ R_BA.T
    I_Bcm_B = RotationalInertia(*np.diag(I_B), I_B[0, 1], I_B[0, 2], I_B[1, 2])
    p_BoBcm_B = rng.uniform(-0.2, 0.2, 3)
    return SpatialInertia.MakeFromCentralInertia(mass, p_BoBcm_B, I_Bcm_B)


def random_serial_arm(
    joint_types: str,
    seed: int,
    *,
    time_step: float = 0.0,
    unactuated: Container[int] = (),
    finalize: bool = True,
    drives: bool = False,
) -> MultibodyPlant:
    """Returns a random arm with one joint per letter of ``joint_types``.

    Joints are named ``joint_1``, … and links ``link_1``, …; joint i gets no
    actuator if i is in ``unactuated``. With ``drives``, actuator i has a
    rotor inertia in [1e-5, 1e-4] kg m² and a gear ratio in [20, 150] (a
    reflected inertia of 4e-3 to 2.3 kg m²), drawn after the arm.
    """
    rng = np.random.default_rng(seed)
    plant = MultibodyPlant(time_step)
    base = plant.AddRigidBody("base", random_spatial_inertia(rng))
    X_WB = random_pose(rng, 0.3)
    plant.AddJoint(WeldJoint("base_weld", plant.world_frame(), base.body_frame(), X_WB))
    parent = base
    for i, joint_type in enumerate(joint_types, start=1):
        link = plant.AddRigidBody(f"link_{i}", random_spatial_inertia(rng))
        X_PJ = random_pose(rng, 0.5)
        frame_on_parent = plant.AddFrame(
            FixedOffsetFrame(f"joint_{i}_parent", parent.body_frame(), X_PJ)
        )
        axis = rng.standard_normal(3)
        axis /= np.linalg.norm(axis)
        damping = rng.uniform(0.1, 2.0)
        if joint_type == "R":
            joint = RevoluteJoint(
                f"joint_{i}", frame_on_parent, link.body_frame(), axis, damping=damping
            )
        elif joint_type == "P":
            joint = PrismaticJoint(
                f"joint_{i}",
                frame_on_parent,
                link.body_frame(),
                axis,
                pos_lower_limit=-0.5,
                pos_upper_limit=0.5,
                damping=damping,
            )
        else:
            raise ValueError(f"joint type '{joint_type}': use 'R' or 'P'")
        joint = plant.AddJoint(joint)
        if i not in unactuated:
            plant.AddJointActuator(f"motor_{i}", joint)
        parent = link
    tool = plant.AddRigidBody("tool", random_spatial_inertia(rng))
    X_LT = random_pose(rng, 0.2)
    plant.AddJoint(WeldJoint("tool_weld", parent.body_frame(), tool.body_frame(), X_LT))
    if drives:  # drawn last: the arm itself is the same as without drives
        for index in plant.GetJointActuatorIndices():
            actuator = plant.get_mutable_joint_actuator(index)
            actuator.set_default_rotor_inertia(rng.uniform(1e-5, 1e-4))
            actuator.set_default_gear_ratio(rng.uniform(20.0, 150.0))
    if finalize:
        plant.Finalize()
    return plant


#: A four-joint arm with drives, gravity acting: joint_1 about the vertical z
#: of link_1 (its reflected inertia and link_1.Izz then have the same column),
#: joint_2 about y, joint_3 prismatic along x, joint_4 about x. motor_3 has no
#: drive elements (Drake's defaults: rotor inertia 0, gear ratio 1).
DRIVEN_ARM_URDF = """<?xml version="1.0"?>
<robot name="driven_arm">
  <link name="base"/>
  <link name="link_1">
    <inertial>
      <origin xyz="0.02 0.01 0.15"/><mass value="4.0"/>
      <inertia ixx="0.05" iyy="0.06" izz="0.03" ixy="0.001" ixz="0.002" iyz="-0.001"/>
    </inertial>
  </link>
  <link name="link_2">
    <inertial>
      <origin xyz="0.2 0.0 0.02"/><mass value="3.0"/>
      <inertia ixx="0.02" iyy="0.09" izz="0.08" ixy="0.002" ixz="0.0" iyz="0.001"/>
    </inertial>
  </link>
  <link name="link_3">
    <inertial>
      <origin xyz="0.1 0.02 0.0"/><mass value="1.5"/>
      <inertia ixx="0.004" iyy="0.02" izz="0.02" ixy="0.0" ixz="0.001" iyz="0.0"/>
    </inertial>
  </link>
  <link name="link_4">
    <inertial>
      <origin xyz="0.05 0.0 0.03"/><mass value="0.8"/>
      <inertia ixx="0.002" iyy="0.003" izz="0.004" ixy="0.0" ixz="0.0" iyz="0.0005"/>
    </inertial>
  </link>
  <joint name="base_weld" type="fixed">
    <parent link="world"/><child link="base"/><origin xyz="0.1 -0.2 0.3"/>
  </joint>
  <joint name="joint_1" type="revolute">
    <parent link="base"/><child link="link_1"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="100" velocity="2"/>
    <dynamics damping="0.8"/>
  </joint>
  <joint name="joint_2" type="revolute">
    <parent link="link_1"/><child link="link_2"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="100" velocity="2"/>
    <dynamics damping="0.5"/>
  </joint>
  <joint name="joint_3" type="prismatic">
    <parent link="link_2"/><child link="link_3"/>
    <origin xyz="0.4 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.2" upper="0.2" effort="100" velocity="2"/>
    <dynamics damping="2.0"/>
  </joint>
  <joint name="joint_4" type="revolute">
    <parent link="link_3"/><child link="link_4"/>
    <origin xyz="0.2 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-3" upper="3" effort="100" velocity="2"/>
    <dynamics damping="0.1"/>
  </joint>
  <transmission name="transmission_1">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_1">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="motor_1">
      <drake:rotor_inertia value="6.0e-5"/><drake:gear_ratio value="100"/>
    </actuator>
  </transmission>
  <transmission name="transmission_2">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_2">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="motor_2">
      <drake:rotor_inertia value="4.0e-5"/><drake:gear_ratio value="160"/>
    </actuator>
  </transmission>
  <transmission name="transmission_3">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_3">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="motor_3"/>
  </transmission>
  <transmission name="transmission_4">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_4">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="motor_4">
      <drake:rotor_inertia value="1.0e-5"/><drake:gear_ratio value="50"/>
    </actuator>
  </transmission>
</robot>
"""
#: The reflected inertias rotor_inertia · gear_ratio² of motor_1 … motor_4.
DRIVEN_ARM_REFLECTED_INERTIA = (0.6, 1.024, 0.0, 0.025)


def driven_arm(time_step: float = 0.0) -> MultibodyPlant:
    """The arm of :data:`DRIVEN_ARM_URDF` in a finalized plant."""
    plant = MultibodyPlant(time_step)
    Parser(plant).AddModelsFromString(DRIVEN_ARM_URDF, "urdf")
    plant.Finalize()
    return plant
