<?xml version="1.0"?>
<package format="2">
  <name>apriltag_ros</name>
  <version>3.2.1</version>
  <description>
    Test stand-in for AprilRobotics/apriltag_ros: its messages only, field for field as upstream
    defines them (leela_docking's test workspace; install the real package on a robot).
  </description>
  <maintainer email="leela-docking@example.org">leela_docking maintainers</maintainer>
  <license>BSD</license>

  <buildtool_depend>catkin</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <depend>geometry_msgs</depend>
  <depend>std_msgs</depend>
  <build_export_depend>message_runtime</build_export_depend>
  <exec_depend>message_runtime</exec_depend>
</package>
