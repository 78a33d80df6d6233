<?xml version="1.0"?>
<!-- One robot of a several-robot simulation (include/simulation_fleet.launch), inside its namespace
     group: tf prefix, model, camera and move_base stand-ins (simulation_world.launch without its
     simulator), the docking nodes and the test loop, which reserves its station through the
     site's station manager each cycle. -->
<launch>
  <arg name="robot" default="leela1"/>          <!-- the namespace it is included in -->
  <arg name="station" default="room301"/>       <!-- the docking core's station at start -->
  <arg name="seed" default="0"/>
  <arg name="far_points" default=""/>           <!-- [[x, y, yaw], ...]; empty: the station's in the room -->
  <arg name="results_file" default=""/>
  <arg name="cycles" default="3"/>
  <arg name="camera" default="fake"/>
  <arg name="guidance" default="graceful"/>
  <arg name="thesis_behaviour" default="false"/>
  <arg name="charge_time" default="5.0"/>
  <arg name="params_file" default="$(find leela_docking)/config/simulation.yaml"/>
  <arg name="docking_params" default="$(find leela_docking)/config/docking.yaml"/>
  <arg name="stations_file" default="$(find leela_docking)/config/stations.yaml"/>

  <param name="tf_prefix" value="$(arg robot)"/>
  <!-- The camera (fake_marker or camera_renderer) sees the other robots and the run-time
       obstacles on the site's simulator's simulator/bodies. -->
  <remap from="simulator/bodies" to="/simulator/bodies"/>
  <include file="$(find leela_docking)/launch/include/simulation_world.launch">
    <arg name="simulator" value="false"/>
    <arg name="seed" value="$(arg seed)"/>
    <arg name="params_file" value="$(arg params_file)"/>
    <arg name="stations_file" value="$(arg stations_file)"/>
    <arg name="camera" value="$(arg camera)"/>
  </include>
  <include file="$(find leela_docking)/launch/include/leela_docking_nodes.launch">
    <arg name="stations_file" value="$(arg stations_file)"/>
    <arg name="station" value="$(arg station)"/>
    <arg name="guidance" value="$(arg guidance)"/>
    <arg name="thesis_behaviour" value="$(arg thesis_behaviour)"/>
    <arg name="docking_params" value="$(arg docking_params)"/>
    <arg name="lidar" value="true"/>
    <arg name="connector" value="false"/>
  </include>
  <include file="$(find leela_docking)/launch/include/leela_docking_testing.launch">
    <arg name="far_points" value="$(arg far_points)"/>
    <arg name="cycles" value="$(arg cycles)"/>
    <arg name="charge_time" value="$(arg charge_time)"/>
    <arg name="seed" value="$(arg seed)"/>
    <arg name="results_file" value="$(arg results_file)"/>
    <arg name="record_source" value="ros"/>
    <arg name="stations_file" value="$(arg stations_file)"/>
    <arg name="station" value="$(arg station)"/>
    <arg name="station_manager" value="/station_manager"/>
    <arg name="required" value="false"/>
  </include>
</launch>
