<?xml version="1.0"?>
<!--
  Two-link revolute direct-drive arm moving in the horizontal plane (both
  joint axes along world z, so gravity does not act on the joints).

  Link figures are chosen so that the inertia matrix is the one used
  throughout the desired-compensation literature:
    M(q) = [[p1 + 2 p3 cos q2, p2 + p3 cos q2], [p2 + p3 cos q2, p2]]
  with p1 = 3.473, p2 = 0.196, p3 = 0.242 kg m^2:
    link_2: m2 = 2.0 kg, lc2 = 0.25 m, I2 = 0.071  ->  p2 = m2 lc2^2 + I2
    joint_2 sits l1 = 0.484 m along link_1        ->  p3 = m2 l1 lc2
    link_1: m1 = 10 kg, lc1 = 0.2 m, I1 = 2.408488 (rotor included)
                                                   ->  p1 = m1 lc1^2 + I1 + m2 l1^2 + p2
  Viscous friction fd1 = 5.3, fd2 = 1.1 N m s is joint damping.
-->
<robot name="two_link_direct_drive">
  <link name="base">
    <visual>
      <origin xyz="0 0 -0.05"/>
      <geometry><cylinder radius="0.08" length="0.1"/></geometry>
      <material name="grey"><color rgba="0.4 0.4 0.4 1"/></material>
    </visual>
  </link>
  <link name="link_1">
    <inertial>
      <origin xyz="0.2 0 0"/>
      <mass value="10.0"/>
      <inertia ixx="1.3" ixy="0" ixz="0" iyy="1.3" iyz="0" izz="2.408488"/>
    </inertial>
    <visual>
      <origin xyz="0.242 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.03" length="0.484"/></geometry>
      <material name="blue"><color rgba="0.2 0.4 0.8 1"/></material>
    </visual>
  </link>
  <link name="link_2">
    <inertial>
      <origin xyz="0.25 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.04" ixy="0" ixz="0" iyy="0.04" iyz="0" izz="0.071"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.08"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.25 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.025" length="0.5"/></geometry>
      <material name="orange"><color rgba="0.9 0.5 0.1 1"/></material>
    </visual>
  </link>
  <joint name="base_weld" type="fixed">
    <parent link="world"/>
    <child link="base"/>
  </joint>
  <joint name="joint_1" type="continuous">
    <parent link="base"/>
    <child link="link_1"/>
    <axis xyz="0 0 1"/>
    <dynamics damping="5.3"/>
  </joint>
  <joint name="joint_2" type="continuous">
    <parent link="link_1"/>
    <child link="link_2"/>
    <origin xyz="0.484 0 0"/>
    <axis xyz="0 0 1"/>
    <dynamics damping="1.1"/>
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
</robot>
