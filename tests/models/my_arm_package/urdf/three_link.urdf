<?xml version="1.0"?>
<!--
  blf_drake test fixture: a user's own 3-dof arm in the package my_arm,
  loaded through package://my_arm/urdf/three_link.urdf (model directives
  with a package map). It exercises what URDF arm models use:

  - base welded to the world by a fixed joint to the link "world";
  - joint_1 continuous (about z, no position limits), joint_2 revolute
    (about y, limits), joint_3 prismatic (along x, limits);
  - a <transmission> on every joint: joint_1's actuator has Drake drives
    (gear 50, rotor 2e-4 kg m^2: reflected inertia 0.5 kg m^2), joint_2's
    none (gear 1, rotor 0: reflected inertia 0), joint_3's a rotor inertia
    in kg for the prismatic joint (gear 4, rotor 0.05 kg: reflected 0.8 kg);
  - link_2, a massless link (no <inertial>) between joint_2 and joint_3,
    followed by the massive link_3: Drake accepts it, M(q) stays positive
    definite since link_3 moves with every joint;
  - tool, a massless link welded to link_3 (the tool frame), whose visual
    is the mesh package://my_arm/meshes/tool.obj.
-->
<robot name="three_link" xmlns:drake="http://drake.mit.edu">
  <material name="grey"><color rgba="0.45 0.45 0.45 1"/></material>
  <material name="blue"><color rgba="0.2 0.4 0.8 1"/></material>
  <link name="base">
    <inertial>
      <origin xyz="0 0 0.05"/>
      <mass value="3.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.05"/>
      <geometry><cylinder radius="0.08" length="0.1"/></geometry>
      <material name="grey"/>
    </visual>
  </link>
  <link name="link_1">
    <inertial>
      <origin xyz="0 0 0.15"/>
      <mass value="2.0"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.004"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.15"/>
      <geometry><cylinder radius="0.04" length="0.3"/></geometry>
      <material name="blue"/>
    </visual>
  </link>
  <link name="link_2"/>
  <link name="link_3">
    <inertial>
      <origin xyz="0.15 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.008" iyz="0" izz="0.008"/>
    </inertial>
    <visual>
      <origin xyz="0.15 0 0"/>
      <geometry><box size="0.3 0.04 0.04"/></geometry>
      <material name="blue"/>
    </visual>
  </link>
  <link name="tool">
    <visual>
      <geometry>
        <mesh filename="package://my_arm/meshes/tool.obj" scale="1 1 1"/>
      </geometry>
      <material name="grey"/>
    </visual>
  </link>
  <joint name="base_weld" type="fixed">
    <parent link="world"/>
    <child link="base"/>
  </joint>
  <joint name="joint_1" type="continuous">
    <parent link="base"/>
    <child link="link_1"/>
    <origin xyz="0 0 0.1"/>
    <axis xyz="0 0 1"/>
    <limit effort="50" velocity="3.0"/>
    <dynamics damping="0.1"/>
  </joint>
  <joint name="joint_2" type="revolute">
    <parent link="link_1"/>
    <child link="link_2"/>
    <origin xyz="0 0 0.3"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="30" velocity="3.0"/>
    <dynamics damping="0.1"/>
  </joint>
  <joint name="joint_3" type="prismatic">
    <parent link="link_2"/>
    <child link="link_3"/>
    <axis xyz="1 0 0"/>
    <limit lower="0.0" upper="0.2" effort="100" velocity="0.5"/>
    <dynamics damping="1.0"/>
  </joint>
  <joint name="tool_weld" type="fixed">
    <parent link="link_3"/>
    <child link="tool"/>
    <origin xyz="0.3 0 0" rpy="0 1.5707963267948966 0"/>
  </joint>
  <transmission name="transmission_1">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_1">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="motor_1">
      <drake:gear_ratio value="50"/>
      <drake:rotor_inertia value="2e-4"/>
    </actuator>
  </transmission>
  <transmission name="transmission_2">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_2">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="motor_2"/>
  </transmission>
  <transmission name="transmission_3">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_3">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="motor_3">
      <drake:gear_ratio value="4"/>
      <drake:rotor_inertia value="0.05"/>
    </actuator>
  </transmission>
</robot>
