<?xml version="1.0"?>
<!-- The preflight check of a running bring-up (docs/preflight.md): nodes/preflight listens
     window s, prints one table (each check, pass/warn/skip/FAIL, the measured value, the fix) and
     exits, which ends this launch. Its exit code (non-zero on a failure) is rosrun's:
       rosrun leela_docking preflight            (ROS_NAMESPACE=leela2 for robot:=leela2)
       roslaunch leela_docking leela_preflight.launch
     In the simulation: connector:=false (the simulator publishes dock_endstop and battery_state),
     and camera:=false with the fake camera (fake_marker sends no images). -->
<launch>
  <!-- No use_sim_time here: this file joins a graph already running and must not change it. -->
  <arg name="robot" default=""/>                <!-- the robot's namespace (several robots); empty: none -->
  <arg name="window" default="3.0"/>            <!-- s of wall time listening -->
  <arg name="camera" default="true"/>           <!-- false: no camera images (fake_marker) -->
  <arg name="connector" default="true"/>        <!-- false: no dock_connector (the simulation) -->
  <arg name="stations_file" default=""/>        <!-- empty: the docking core's -->
  <arg name="params" default="$(find leela_docking)/config/preflight.yaml"/>
  <group ns="$(eval robot or '/')">
    <param name="tf_prefix" value="$(arg robot)" if="$(eval robot != '')"/>
    <node pkg="leela_docking" type="preflight" name="preflight" output="screen" required="true">
      <rosparam command="load" file="$(arg params)"/>
      <param name="window" type="double" value="$(arg window)"/>
      <param name="camera" value="$(arg camera)"/>
      <param name="connector" value="$(arg connector)"/>
      <param name="stations_file" value="$(arg stations_file)"/>
    </node>
  </group>
</launch>
