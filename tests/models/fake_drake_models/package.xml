<?xml version="1.0"?>
<!--
  Offline stand-in for Drake's remote `drake_models` package (tests only).
  Drake's default PackageMap holds drake_models as a REMOTE package fetched
  from the internet on first use; a test removes that entry
  (PackageMap.Remove("drake_models")) and adds this folder in its place, so
  that package://drake_models/... URLs in model directives resolve offline.
  Only the path iiwa_description/sdf/iiwa14_no_collision.sdf (and the mesh it
  names) is provided, with the project's own figures (models/iiwa14.urdf).
-->
<package format="2">
  <name>drake_models</name>
  <version>0.0.0</version>
  <description>
    blf_drake test fixture: an offline drake_models with the iiwa 14 SDF.
  </description>
  <maintainer email="blf_drake@example.com">blf_drake</maintainer>
  <license>BSD-3-Clause</license>
</package>
