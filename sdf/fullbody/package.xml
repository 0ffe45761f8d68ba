<?xml version="1.0"?>
<package format="2">
  <name>knee_drake_fullbody</name>
  <version>0.1.0</version>
  <description>Full-body model derived from OpenSim gait2354 (tools/make_full_body.py)</description>
  <maintainer email="none@example.com">knee_drake</maintainer>
  <license>Apache-2.0</license>
</package>
