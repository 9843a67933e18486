<?xml version="1.0"?>
<!--
  Franka Emika Panda arm (7 dof, no hand), the project's own model (blf_drake).

  Kinematic and inertial figures from Drake's model of the Panda
  (franka_description, panda_arm; derived from the ROS model, it differs
  from the real robot), tabulated in the project's reference notes: seven
  revolute joints about their local z axes, link0 welded to the world, no
  joint damping. Inertias are about each link's centre of mass, in the
  link frame, products of inertia included. Gravity acts (Drake's default,
  -9.81 m/s^2 along world z).

  Joint ranges: q4 in [-3.0718, -0.0698] and q6 in [-0.0175, 3.7525], so
  q = 0 is outside the range (q4 = 0 is not allowed); a common home pose is
  q = (0, -pi/4, 0, -3 pi/4, 0, pi/2, pi/4).

  Drives: every joint has a <transmission> whose actuator carries Drake's
  <drake:gear_ratio> and <drake:rotor_inertia> (Franka's published
  reflected inertias of the FR-3):
    joints 1-2: gear 100, rotor 6.05721456e-5 kg m^2 -> reflected 0.605721456
    joints 3-4: gear 100, rotor 4.62474144e-5 kg m^2 -> reflected 0.462474144
    joints 5-7: gear 100, rotor 2.05544064e-5 kg m^2 -> reflected 0.205544064
  Drake adds the reflected inertia rotor_inertia * gear_ratio^2 (kg m^2) to
  the diagonal of M(q) (and to inverse dynamics) as a context parameter
  (JointActuator.SetRotorInertia / SetGearRatio), so the smallest eigenvalue
  of M(q) is at least 0.2055 kg m^2 (0.2064 at the home pose; 8e-4
  without the drives). blf_drake's exact regressor has a column per joint
  for it (joint_i.reflected_inertia). <mechanicalReduction> stays 1:
  Drake takes the gear from <drake:gear_ratio> and warns on any other
  reduction.

  Visuals are plain cylinders and boxes sized from the joint offsets
  (Drake's meshes are not available offline); there is no collision
  geometry.

  End effector: link8, a massless link (no <inertial>) welded to link7
  0.107 m along its z axis, is the flange frame (weld a hand or tool to it).
  Drake makes it a body with zero spatial inertia: it adds nothing to M(q).
-->
<robot name="panda" xmlns:drake="http://drake.mit.edu">
  <material name="white"><color rgba="0.9 0.9 0.9 1"/></material>
  <material name="dark"><color rgba="0.25 0.25 0.25 1"/></material>
  <link name="link0">
    <inertial>
      <origin xyz="-0.025566 -2.88e-05 0.057332"/>
      <mass value="2.92"/>
      <inertia ixx="0.00782229" ixy="-1.56192e-05" ixz="-0.00126006"
               iyy="0.0109028" iyz="1.08234e-05" izz="0.0102356"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.07"/>
      <geometry><cylinder radius="0.07" length="0.14"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <link name="link1">
    <inertial>
      <origin xyz="0 -0.0324958 -0.0675818"/>
      <mass value="2.74"/>
      <inertia ixx="0.0180417" ixy="0" ixz="0"
               iyy="0.0159136" iyz="0.00467584" izz="0.00620691"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.0965"/>
      <geometry><cylinder radius="0.06" length="0.193"/></geometry>
      <material name="white"/>
    </visual>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0 -0.06861 0.0322285"/>
      <mass value="2.74"/>
      <inertia ixx="0.0182856" ixy="0" ixz="0"
               iyy="0.00621358" iyz="-0.00472844" izz="0.0161514"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.158 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.06" length="0.316"/></geometry>
      <material name="white"/>
    </visual>
  </link>
  <link name="link3">
    <inertial>
      <origin xyz="0.0469893 0.0316374 -0.031704"/>
      <mass value="2.38"/>
      <inertia ixx="0.00771377" ixy="-0.00248491" ixz="-0.00332148"
               iyy="0.00989108" iyz="-0.00217796" izz="0.00811724"/>
    </inertial>
    <visual>
      <origin xyz="0.04125 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.055" length="0.0825"/></geometry>
      <material name="white"/>
    </visual>
  </link>
  <link name="link4">
    <inertial>
      <origin xyz="-0.0360446 0.0336853 0.031882"/>
      <mass value="2.38"/>
      <inertia ixx="0.00799664" ixy="0.00347096" ixz="-0.00241223"
               iyy="0.00825391" iyz="0.00235774" izz="0.0102515"/>
    </inertial>
    <visual>
      <origin xyz="-0.04125 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.055" length="0.0825"/></geometry>
      <material name="white"/>
    </visual>
    <visual>
      <origin xyz="-0.0825 0.192 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.05" length="0.384"/></geometry>
      <material name="white"/>
    </visual>
  </link>
  <link name="link5">
    <inertial>
      <origin xyz="0 0.0610427 -0.104176"/>
      <mass value="2.74"/>
      <inertia ixx="0.0303714" ixy="6.50284e-07" ixz="-1.05129e-05"
               iyy="0.0288753" iyz="-0.00775653" izz="0.00444134"/>
    </inertial>
    <visual>
      <origin xyz="0 0.04 -0.11"/>
      <geometry><box size="0.08 0.1 0.22"/></geometry>
      <material name="white"/>
    </visual>
  </link>
  <link name="link6">
    <inertial>
      <origin xyz="0.0510509 0.009108 0.0106343"/>
      <mass value="1.55"/>
      <inertia ixx="0.00303336" ixy="-0.000437277" ixz="0.000629257"
               iyy="0.0040448" iyz="0.000130472" izz="0.00558234"/>
    </inertial>
    <visual>
      <origin xyz="0.044 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.05" length="0.088"/></geometry>
      <material name="white"/>
    </visual>
  </link>
  <link name="link7">
    <inertial>
      <origin xyz="0.0109695 0.0107965 0.0650411"/>
      <mass value="0.54"/>
      <inertia ixx="0.000888869" ixy="-0.000122391" ixz="3.987e-05"
               iyy="0.000888001" iyz="-9.33825e-05" izz="0.000717683"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0535"/>
      <geometry><cylinder radius="0.045" length="0.107"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <link name="link8"/>
  <joint name="panda_base_weld" type="fixed">
    <parent link="world"/>
    <child link="link0"/>
  </joint>
  <joint name="joint1" type="revolute">
    <parent link="link0"/>
    <child link="link1"/>
    <origin xyz="0 0 0.333" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="87" velocity="2.175"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.7628" upper="1.7628" effort="87" velocity="2.175"/>
  </joint>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0 -0.316 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="87" velocity="2.175"/>
  </joint>
  <joint name="joint4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0.0825 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0718" upper="-0.0698" effort="87" velocity="2.175"/>
  </joint>
  <joint name="joint5" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="-0.0825 0.384 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="12" velocity="2.61"/>
  </joint>
  <joint name="joint6" type="revolute">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.0175" upper="3.7525" effort="12" velocity="2.61"/>
  </joint>
  <joint name="joint7" type="revolute">
    <parent link="link6"/>
    <child link="link7"/>
    <origin xyz="0.088 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="12" velocity="2.61"/>
  </joint>
  <joint name="joint8" type="fixed">
    <parent link="link7"/>
    <child link="link8"/>
    <origin xyz="0 0 0.107" rpy="0 0 0"/>
  </joint>
  <transmission name="transmission1">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint1">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="motor1">
      <mechanicalReduction>1</mechanicalReduction>
      <drake:gear_ratio value="100"/>
      <drake:rotor_inertia value="6.05721456e-5"/>
    </actuator>
  </transmission>
  <transmission name="transmission2">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint2">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="motor2">
      <mechanicalReduction>1</mechanicalReduction>
      <drake:gear_ratio value="100"/>
      <drake:rotor_inertia value="6.05721456e-5"/>
    </actuator>
  </transmission>
  <transmission name="transmission3">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint3">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="motor3">
      <mechanicalReduction>1</mechanicalReduction>
      <drake:gear_ratio value="100"/>
      <drake:rotor_inertia value="4.62474144e-5"/>
    </actuator>
  </transmission>
  <transmission name="transmission4">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint4">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="motor4">
      <mechanicalReduction>1</mechanicalReduction>
      <drake:gear_ratio value="100"/>
      <drake:rotor_inertia value="4.62474144e-5"/>
    </actuator>
  </transmission>
  <transmission name="transmission5">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint5">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="motor5">
      <mechanicalReduction>1</mechanicalReduction>
      <drake:gear_ratio value="100"/>
      <drake:rotor_inertia value="2.05544064e-5"/>
    </actuator>
  </transmission>
  <transmission name="transmission6">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint6">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="motor6">
      <mechanicalReduction>1</mechanicalReduction>
      <drake:gear_ratio value="100"/>
      <drake:rotor_inertia value="2.05544064e-5"/>
    </actuator>
  </transmission>
  <transmission name="transmission7">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint7">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="motor7">
      <mechanicalReduction>1</mechanicalReduction>
      <drake:gear_ratio value="100"/>
      <drake:rotor_inertia value="2.05544064e-5"/>
    </actuator>
  </transmission>
</robot>
