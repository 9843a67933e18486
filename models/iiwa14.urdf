<?xml version="1.0"?>
<!--
  KUKA LBR iiwa 14, the project's own model (blf_drake).

  Kinematic and inertial figures from Drake's iiwa 14 model
  (manipulation/models/iiwa_description, no-collision variant), tabulated in
  the project's reference notes: seven revolute joints about their local z
  axes, link_0 welded to the world, viscous joint damping 0.5 N m s.
  Inertias are about each link's centre of mass, in the link frame, with
  zero products of inertia; links 2 and 4 have iyy and izz as in Drake's
  current SDF of the model (an older copy had them the other way round).
  Gravity acts (Drake's default, -9.81 m/s^2 along world z).

  Drives: every joint has a <transmission> whose actuator carries Drake's
  <drake:gear_ratio> and <drake:rotor_inertia> (figures of Drake's iiwa 14
  model, estimated from the DLR LWR III):
    joints 1-4: gear 160, rotor 1.321e-4 kg m^2 -> reflected 3.38176 kg m^2
    joint 5:    gear 100, rotor 1.321e-4 kg m^2 -> reflected 1.321 kg m^2
    joints 6-7: gear 160, rotor 4.54e-5 kg m^2  -> reflected 1.16224 kg m^2
  Drake adds the reflected inertia rotor_inertia * gear_ratio^2 to the
  diagonal of M(q) (and to inverse dynamics) as a context parameter
  (JointActuator.SetRotorInertia / SetGearRatio). It dominates the wrist:
  without it the smallest eigenvalue of M(q) is about 1e-3 kg m^2, with it
  about 1.16 kg m^2. blf_drake's exact regressor has a column per joint
  for it (joint_i.reflected_inertia). <mechanicalReduction> stays 1: Drake takes the
  gear from <drake:gear_ratio> and warns on any other reduction.

  Visuals are plain cylinders from each link origin to the next joint
  (Drake's meshes are not available offline); there is no collision
  geometry.

  End effector: link_ee, a massless link (no <inertial>) welded to link_7
  0.045 m along its z axis, is the tool flange frame (weld a tool to it).
  Drake makes it a body with zero spatial inertia: it adds nothing to M(q).
-->
<robot name="iiwa14" xmlns:drake="http://drake.mit.edu">
  <material name="grey"><color rgba="0.45 0.45 0.45 1"/></material>
  <material name="orange"><color rgba="0.95 0.45 0.1 1"/></material>
  <link name="link_0">
    <inertial>
      <origin xyz="-0.1 0 0.07"/>
      <mass value="5.0"/>
      <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.06" iyz="0" izz="0.03"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.07875"/>
      <geometry><cylinder radius="0.075" length="0.1575"/></geometry>
      <material name="grey"/>
    </visual>
  </link>
  <link name="link_1">
    <inertial>
      <origin xyz="0 -0.03 0.12"/>
      <mass value="5.76"/>
      <inertia ixx="0.033" ixy="0" ixz="0" iyy="0.0333" iyz="0" izz="0.0123"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.10125"/>
      <geometry><cylinder radius="0.07" length="0.2025"/></geometry>
      <material name="orange"/>
    </visual>
  </link>
  <link name="link_2">
    <inertial>
      <origin xyz="0.0003 0.059 0.042"/>
      <mass value="6.35"/>
      <inertia ixx="0.0305" ixy="0" ixz="0" iyy="0.011" iyz="0" izz="0.0304"/>
    </inertial>
    <visual>
      <origin xyz="0 0.10225 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.07" length="0.2045"/></geometry>
      <material name="orange"/>
    </visual>
  </link>
  <link name="link_3">
    <inertial>
      <origin xyz="0 0.03 0.13"/>
      <mass value="3.5"/>
      <inertia ixx="0.025" ixy="0" ixz="0" iyy="0.0238" iyz="0" izz="0.0076"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.10775"/>
      <geometry><cylinder radius="0.065" length="0.2155"/></geometry>
      <material name="orange"/>
    </visual>
  </link>
  <link name="link_4">
    <inertial>
      <origin xyz="0 0.067 0.034"/>
      <mass value="3.5"/>
      <inertia ixx="0.017" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="0.0164"/>
    </inertial>
    <visual>
      <origin xyz="0 0.09225 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.065" length="0.1845"/></geometry>
      <material name="orange"/>
    </visual>
  </link>
  <link name="link_5">
    <inertial>
      <origin xyz="0.0001 0.021 0.076"/>
      <mass value="3.5"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.0087" iyz="0" izz="0.00449"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.10775"/>
      <geometry><cylinder radius="0.06" length="0.2155"/></geometry>
      <material name="orange"/>
    </visual>
  </link>
  <link name="link_6">
    <inertial>
      <origin xyz="0 0.0006 0.0004"/>
      <mass value="1.8"/>
      <inertia ixx="0.0049" ixy="0" ixz="0" iyy="0.0047" iyz="0" izz="0.0036"/>
    </inertial>
    <visual>
      <origin xyz="0 0.0405 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.055" length="0.081"/></geometry>
      <material name="orange"/>
    </visual>
  </link>
  <link name="link_7">
    <inertial>
      <origin xyz="0 0 0.02"/>
      <mass value="1.2"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0225"/>
      <geometry><cylinder radius="0.045" length="0.045"/></geometry>
      <material name="grey"/>
    </visual>
  </link>
  <link name="link_ee"/>
  <joint name="iiwa_base_weld" type="fixed">
    <parent link="world"/>
    <child link="link_0"/>
  </joint>
  <joint name="joint_1" type="revolute">
    <parent link="link_0"/>
    <child link="link_1"/>
    <origin xyz="0 0 0.1575" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96706" upper="2.96706" effort="320" velocity="1.48353"/>
    <dynamics damping="0.5"/>
  </joint>
  <joint name="joint_2" type="revolute">
    <parent link="link_1"/>
    <child link="link_2"/>
    <origin xyz="0 0 0.2025" rpy="1.5707963267948966 0 3.141592653589793"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0944" upper="2.0944" effort="320" velocity="1.48353"/>
    <dynamics damping="0.5"/>
  </joint>
  <joint name="joint_3" type="revolute">
    <parent link="link_2"/>
    <child link="link_3"/>
    <origin xyz="0 0.2045 0" rpy="1.5707963267948966 0 3.141592653589793"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96706" upper="2.96706" effort="176" velocity="1.74533"/>
    <dynamics damping="0.5"/>
  </joint>
  <joint name="joint_4" type="revolute">
    <parent link="link_3"/>
    <child link="link_4"/>
    <origin xyz="0 0 0.2155" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0944" upper="2.0944" effort="176" velocity="1.309"/>
    <dynamics damping="0.5"/>
  </joint>
  <joint name="joint_5" type="revolute">
    <parent link="link_4"/>
    <child link="link_5"/>
    <origin xyz="0 0.1845 0" rpy="-1.5707963267948966 3.141592653589793 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96706" upper="2.96706" effort="110" velocity="2.26893"/>
    <dynamics damping="0.5"/>
  </joint>
  <joint name="joint_6" type="revolute">
    <parent link="link_5"/>
    <child link="link_6"/>
    <origin xyz="0 0 0.2155" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0944" upper="2.0944" effort="40" velocity="2.35619"/>
    <dynamics damping="0.5"/>
  </joint>
  <joint name="joint_7" type="revolute">
    <parent link="link_6"/>
    <child link="link_7"/>
    <origin xyz="0 0.081 0" rpy="-1.5707963267948966 3.141592653589793 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.05433" upper="3.05433" effort="40" velocity="2.35619"/>
    <dynamics damping="0.5"/>
  </joint>
  <joint name="joint_ee" type="fixed">
    <parent link="link_7"/>
    <child link="link_ee"/>
    <origin xyz="0 0 0.045" rpy="0 0 0"/>
  </joint>
  <transmission name="transmission_1">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_1">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="motor_1">
      <mechanicalReduction>1</mechanicalReduction>
      <drake:gear_ratio value="160"/>
      <drake:rotor_inertia value="1.321e-4"/>
    </actuator>
  </transmission>
  <transmission name="transmission_2">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_2">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="motor_2">
      <mechanicalReduction>1</mechanicalReduction>
      <drake:gear_ratio value="160"/>
      <drake:rotor_inertia value="1.321e-4"/>
    </actuator>
  </transmission>
  <transmission name="transmission_3">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_3">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="motor_3">
      <mechanicalReduction>1</mechanicalReduction>
      <drake:gear_ratio value="160"/>
      <drake:rotor_inertia value="1.321e-4"/>
    </actuator>
  </transmission>
  <transmission name="transmission_4">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_4">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="motor_4">
      <mechanicalReduction>1</mechanicalReduction>
      <drake:gear_ratio value="160"/>
      <drake:rotor_inertia value="1.321e-4"/>
    </actuator>
  </transmission>
  <transmission name="transmission_5">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_5">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="motor_5">
      <mechanicalReduction>1</mechanicalReduction>
      <drake:gear_ratio value="100"/>
      <drake:rotor_inertia value="1.321e-4"/>
    </actuator>
  </transmission>
  <transmission name="transmission_6">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_6">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="motor_6">
      <mechanicalReduction>1</mechanicalReduction>
      <drake:gear_ratio value="160"/>
      <drake:rotor_inertia value="4.54e-5"/>
    </actuator>
  </transmission>
  <transmission name="transmission_7">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_7">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="motor_7">
      <mechanicalReduction>1</mechanicalReduction>
      <drake:gear_ratio value="160"/>
      <drake:rotor_inertia value="4.54e-5"/>
    </actuator>
  </transmission>
</robot>
