<?xml version="1.0"?>
<!-- The dock -> charge -> undock test loop (leela_docking_testing, thesis 7.3.1), shared by the
     robot's leela_Docking_testing.launch and the simulation: its far points (the thesis' B, or
     with triple:=true all of the station's in config/rooms.yaml, one at random per cycle:
     leela_docking_testing_triple; Station 2's are the thesis' D, E, F),
     cycles, charge step, and its results: results_file (a JSON summary of every cycle) and
     results_jsonl (each cycle appended as a bench/verify record, for bench/verify compare).
     The node is required: the launch ends when it has run its cycles (required:=false for one
     robot of several: include/simulation_fleet.launch). station_manager: reserve each cycle's
     station there (several robots) instead of docking at station. -->
<launch>
  <arg name="triple" default="false"/>
  <!-- [[x, y, yaw], ...] in the map (m, rad), replaces the far point(s) of triple -->
  <arg name="far_points" default=""/>
  <arg name="cycles" default="3"/>              <!-- 0: endless -->
  <!-- cycle: far point, approach point, dock, charge, undock; dock: one docking goal where the
       robot stands (how bench/verify's ROS runs replay dock-mode runs); dock_retry: that goal,
       then while it fails leela_dock's attempts (move_base to the approach point, dock) -->
  <arg name="mode" default="cycle"/>
  <!-- dock_retry's docking goals at most, and the goals' time limits (s); empty: config/testing.yaml's -->
  <arg name="attempts" default=""/>
  <arg name="move_base_timeout" default=""/>
  <arg name="docking_timeout" default=""/>
  <arg name="charge_time" default="5.0"/>       <!-- s in the station (charge_until:=time) -->
  <arg name="charge_until" default="time"/>     <!-- time | full (config/testing.yaml) -->
  <arg name="seed" default="0"/>                <!-- the random choice of the far point -->
  <arg name="results_file" default=""/>
  <arg name="results_jsonl" default=""/>
  <arg name="record_source" default="robot"/>   <!-- robot | ros -->
  <arg name="station" default="room301"/>
  <!-- the records' group: the thesis suite's (config/verification/thesis.yaml) -->
  <arg name="record_group" default="$(eval 'station2_DEF' if station == 'room301_middle' else 'station1_B')"/>
  <arg name="stations_file" default="$(find leela_docking)/config/stations.yaml"/>
  <arg name="station_manager" default=""/>
  <arg name="required" default="true"/>

  <node pkg="leela_docking" type="leela_docking_testing" name="leela_docking_testing" output="screen"
        required="$(arg required)">
    <rosparam command="load" file="$(find leela_docking)/config/testing.yaml"/>
    <!-- The station's far points in the room (config/rooms.yaml): its first, or all of them
         with triple; far_points replaces them. -->
    <param name="triple" value="$(arg triple)"/>
    <rosparam param="far_points" subst_value="true" unless="$(eval arg('far_points') == '')">$(arg far_points)</rosparam>
    <param name="cycles" value="$(arg cycles)"/>
    <param name="mode" value="$(arg mode)"/>
    <param name="attempts" value="$(arg attempts)" if="$(eval arg('attempts') != '')"/>
    <param name="move_base_timeout" value="$(arg move_base_timeout)" if="$(eval arg('move_base_timeout') != '')"/>
    <param name="docking_timeout" value="$(arg docking_timeout)" if="$(eval arg('docking_timeout') != '')"/>
    <param name="charge_time" value="$(arg charge_time)"/>
    <param name="charge_until" value="$(arg charge_until)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="results_file" value="$(arg results_file)"/>
    <param name="results_jsonl" value="$(arg results_jsonl)"/>
    <param name="record_source" value="$(arg record_source)"/>
    <param name="record_group" value="$(arg record_group)"/>
    <param name="stations_file" value="$(arg stations_file)"/>
    <param name="station" value="$(arg station)"/>
    <param name="station_manager" value="$(arg station_manager)"/>
  </node>
</launch>
