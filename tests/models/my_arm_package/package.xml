<?xml version="1.0"?>
<!--
  A user's own arm package (tests only): package://my_arm/... URLs resolve
  here once the folder is added to the parser's PackageMap
  (parser.package_map().AddPackageXml(".../my_arm_package/package.xml")).
-->
<package format="2">
  <name>my_arm</name>
  <version>0.0.0</version>
  <description>
    blf_drake test fixture: a 3-dof arm and a gripper to weld on its flange.
  </description>
  <maintainer email="blf_drake@example.com">blf_drake</maintainer>
  <license>BSD-3-Clause</license>
</package>
