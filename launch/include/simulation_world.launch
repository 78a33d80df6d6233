<?xml version="1.0"?>
<!-- The simulated world (SPEC 6): robot model + static tf, the simulator (owns /clock), the fake
     camera/detector and the move_base stand-in. It does NOT start the cmd_vel mux or the docking
     core, and does not set use_sim_time: the including launch file does (before any node). -->
<launch>
  <!-- Initial pose in map (m, m, rad); empty = the approach point of initial_station. -->
  <arg name="x" default=""/>
  <arg name="y" default=""/>
  <arg name="yaw" default=""/>
  <arg name="initial_station" default=""/>
  <arg name="real_time_factor" default="4.0"/>
  <arg name="seed" default="0"/>
  <!-- State of charge of the battery at start (0..1); empty = config/simulation.yaml's. -->
  <arg name="initial_soc" default=""/>
  <arg name="stations_file" default="$(find leela_docking)/config/stations.yaml"/>
  <arg name="params_file" default="$(find leela_docking)/config/simulation.yaml"/>
  <!-- The camera: "fake" = fake_marker reports what a detector would (thesis 7.3.1); "rendered"
       = camera_renderer draws the images and the real marker_detector reads them. -->
  <arg name="camera" default="fake"/>
  <!-- Where fake_move_base publishes: the mux input by default; /cmd_vel for a mux-less test. -->
  <arg name="nav_cmd_vel" default="cmd_vel_nav"/>
  <!-- false: the robot's part only (model, camera, move_base stand-in): a simulator of several
       robots runs elsewhere (include/simulation_fleet.launch). -->
  <arg name="simulator" default="true"/>

  <!-- One file for the three nodes: its top-level keys are their private namespaces. -->
  <rosparam command="load" file="$(arg params_file)"/>
  <param name="robot_description" textfile="$(find leela_docking)/config/leela.urdf"/>
  <node pkg="robot_state_publisher" type="robot_state_publisher" name="robot_state_publisher"/>

  <node pkg="leela_docking" type="leela_simulator" name="leela_simulator" output="screen" required="true"
        if="$(arg simulator)">
    <param name="stations_file" value="$(arg stations_file)"/>
    <param name="real_time_factor" value="$(arg real_time_factor)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="initial_station" value="$(arg initial_station)" if="$(eval arg('initial_station') != '')"/>
    <param name="initial_x" value="$(arg x)" if="$(eval arg('x') != '')"/>
    <param name="initial_y" value="$(arg y)" if="$(eval arg('y') != '')"/>
    <param name="initial_yaw" value="$(arg yaw)" if="$(eval arg('yaw') != '')"/>
    <param name="battery/initial_soc" value="$(arg initial_soc)" if="$(eval arg('initial_soc') != '')"/>
  </node>

  <node pkg="leela_docking" type="fake_marker" name="fake_marker" output="screen"
        if="$(eval camera == 'fake')">
    <param name="stations_file" value="$(arg stations_file)"/>
    <param name="seed" value="$(eval int(arg('seed')) + 1)"/>
  </node>
  <group if="$(eval camera == 'rendered')">
    <rosparam command="load" file="$(find leela_docking)/config/camera_renderer.yaml"/>
    <node pkg="leela_docking" type="camera_renderer" name="camera_renderer" output="screen">
      <param name="stations_file" value="$(arg stations_file)"/>
      <param name="render/seed" value="$(eval int(arg('seed')) + 3)"/>
      <param name="mount_seed" value="$(eval int(arg('seed')) + 4)"/>
    </node>
    <node pkg="leela_docking" type="marker_detector" name="marker_detector" output="screen">
      <rosparam command="load" file="$(find leela_docking)/config/marker_detector.yaml"/>
      <param name="stations_file" value="$(arg stations_file)"/>
    </node>
  </group>

  <node pkg="leela_docking" type="fake_move_base" name="fake_move_base" output="screen">
    <param name="stations_file" value="$(arg stations_file)"/>
    <param name="seed" value="$(eval int(arg('seed')) + 2)"/>
    <remap from="cmd_vel_nav" to="$(arg nav_cmd_vel)"/>
  </node>
</launch>
