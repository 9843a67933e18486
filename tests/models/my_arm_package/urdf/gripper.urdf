<?xml version="1.0"?>
<!--
  blf_drake test fixture: a one-body gripper in the package my_arm
  (package://my_arm/urdf/gripper.urdf), a box of 0.5 kg, 0.08 x 0.04 x 0.1 m,
  standing on its frame's origin along +z. No joints and no world joint:
  parsed alone it is a free body; weld it onto another model's flange with
  an add_weld directive (parent: e.g. iiwa::iiwa_link_ee, child:
  gripper::gripper) or plant.WeldFrames.
  Inertia about the centre of mass: m/12 (b^2 + c^2), ... for the box; a
  massless finger plate drawn from the glTF mesh meshes/finger.gltf.
-->
<robot name="gripper">
  <link name="gripper">
    <inertial>
      <origin xyz="0 0 0.05"/>
      <mass value="0.5"/>
      <inertia ixx="0.000483333333333" ixy="0" ixz="0"
               iyy="0.000683333333333" iyz="0" izz="0.000333333333333"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.05"/>
      <geometry><box size="0.08 0.04 0.1"/></geometry>
      <material name="dark"><color rgba="0.2 0.2 0.2 1"/></material>
    </visual>
    <visual name="finger">
      <origin xyz="0 0.02 0.1"/>
      <geometry><mesh filename="package://my_arm/meshes/finger.gltf"/></geometry>
    </visual>
  </link>
</robot>
