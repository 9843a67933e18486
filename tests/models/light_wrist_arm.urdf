<?xml version="1.0"?>
<!--
  blf_drake test fixture: a light-wristed 7-dof serial arm WITHOUT drives,
  standing in for Drake's Kinova Jaco (j2s7s300_arm.urdf), whose loop is
  unrunnably stiff under an explicit integrator. Drake's remote models are
  not downloaded here; this copy reproduces the property that matters:

  - seven revolute joints, axes alternating z, y (as the Jaco's), position,
    velocity (2 rad/s) and effort limits (30 N·m, the wrist 10 and 5);
  - links as solid cylinders, getting lighter towards the tool: link_7 is a
    0.1 kg cylinder of radius 15 mm, Izz = 1.125e-5 kg m^2 about its own axis
    (the joint_7 axis), so M(q)'s smallest eigenvalue is about 1.1e-5;
  - a <transmission> on every joint with NO <drake:rotor_inertia> or
    <drake:gear_ratio>: no reflected rotor inertia adds to M(q) (a real
    arm's gearbox would add 0.1-3 kg m^2 per joint).

  Under the iiwa 14 scenario's gains (alpha 2, Kr 5, Ke(0) 200, kn 0.003,
  rho auto) the loop linearized along the trajectory is as fast as 6e5 1/s:
  RK3's stable step is 4 us, about 1.2 million steps for 5 s.
-->
<robot name="light_wrist_arm">
  <link name="base">
    <inertial>
      <origin xyz="0 0 0.05"/>
      <mass value="1.5"/>
      <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.003"/>
    </inertial>
  </link>
  <link name="link_1">
    <inertial>
      <origin xyz="0 0 0.06"/>
      <mass value="1"/>
      <inertia ixx="0.0016" ixy="0" ixz="0" iyy="0.0016" iyz="0" izz="0.0008"/>
    </inertial>
  </link>
  <link name="link_2">
    <inertial>
      <origin xyz="0 0 0.1"/>
      <mass value="1"/>
      <inertia ixx="0.003733" ixy="0" ixz="0" iyy="0.003733" iyz="0" izz="0.0008"/>
    </inertial>
  </link>
  <link name="link_3">
    <inertial>
      <origin xyz="0 0 0.1"/>
      <mass value="0.9"/>
      <inertia ixx="0.003276" ixy="0" ixz="0" iyy="0.003276" iyz="0" izz="0.0005513"/>
    </inertial>
  </link>
  <link name="link_4">
    <inertial>
      <origin xyz="0 0 0.075"/>
      <mass value="0.7"/>
      <inertia ixx="0.001527" ixy="0" ixz="0" iyy="0.001527" iyz="0" izz="0.0004288"/>
    </inertial>
  </link>
  <link name="link_5">
    <inertial>
      <origin xyz="0 0 0.05"/>
      <mass value="0.4"/>
      <inertia ixx="0.0004233" ixy="0" ixz="0" iyy="0.0004233" iyz="0" izz="0.00018"/>
    </inertial>
  </link>
  <link name="link_6">
    <inertial>
      <origin xyz="0 0 0.04"/>
      <mass value="0.3"/>
      <inertia ixx="0.0002069" ixy="0" ixz="0" iyy="0.0002069" iyz="0" izz="9.375e-05"/>
    </inertial>
  </link>
  <link name="link_7">
    <inertial>
      <origin xyz="0 0 0.015"/>
      <mass value="0.1"/>
      <inertia ixx="1.313e-05" ixy="0" ixz="0" iyy="1.313e-05" iyz="0" izz="1.125e-05"/>
    </inertial>
  </link>
  <joint name="base_weld" type="fixed">
    <parent link="world"/>
    <child link="base"/>
  </joint>
  <joint name="joint_1" type="revolute">
    <parent link="base"/>
    <child link="link_1"/>
    <origin xyz="0 0 0.1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="30" velocity="2.0"/>
  </joint>
  <joint name="joint_2" type="revolute">
    <parent link="link_1"/>
    <child link="link_2"/>
    <origin xyz="0 0 0.12"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.4" upper="2.4" effort="30" velocity="2.0"/>
  </joint>
  <joint name="joint_3" type="revolute">
    <parent link="link_2"/>
    <child link="link_3"/>
    <origin xyz="0 0 0.2"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="30" velocity="2.0"/>
  </joint>
  <joint name="joint_4" type="revolute">
    <parent link="link_3"/>
    <child link="link_4"/>
    <origin xyz="0 0 0.2"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.4" upper="2.4" effort="30" velocity="2.0"/>
  </joint>
  <joint name="joint_5" type="revolute">
    <parent link="link_4"/>
    <child link="link_5"/>
    <origin xyz="0 0 0.15"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="2.0"/>
  </joint>
  <joint name="joint_6" type="revolute">
    <parent link="link_5"/>
    <child link="link_6"/>
    <origin xyz="0 0 0.1"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.4" upper="2.4" effort="10" velocity="2.0"/>
  </joint>
  <joint name="joint_7" type="revolute">
    <parent link="link_6"/>
    <child link="link_7"/>
    <origin xyz="0 0 0.08"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="5" velocity="2.0"/>
  </joint>
  <transmission name="transmission_1">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_1">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="motor_1">
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <transmission name="transmission_2">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_2">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="motor_2">
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <transmission name="transmission_3">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_3">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="motor_3">
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <transmission name="transmission_4">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_4">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="motor_4">
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <transmission name="transmission_5">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_5">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="motor_5">
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <transmission name="transmission_6">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_6">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="motor_6">
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <transmission name="transmission_7">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_7">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="motor_7">
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
</robot>
