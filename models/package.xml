<?xml version="1.0"?>
<!-- The project's own arm models, served as package://blf_drake/<file> in
     model directives (blf_drake.arms adds this package to every parser). -->
<package format="2">
  <name>blf_drake</name>
  <version>0.1.0</version>
  <description>Arm models shipped with blf_drake.</description>
  <maintainer email="blf_drake@example.org">blf_drake</maintainer>
  <license>BSD-3-Clause</license>
</package>
