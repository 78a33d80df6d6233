<?xml version="1.0"?>
<!-- The thesis' testing launch (7.3.2, verification 8.3) on the ROBOT: the dock -> charge ->
     undock loop leela_docking_testing (1 move_base to a far point, 2 to the station's approach
     point, 3 dock, 4 charge, 5 undock; an error restarts at 1), with every cycle appended as a
     bench/verify record to results_file (~/.ros/leela_docking_testing_runs.jsonl), which bench/verify's
     compare option sets beside the simulated runs of the thesis suite (docs/verification.md).
     Start the robot first, as for leela_Dock.launch (this file starts only the loop, so it can be
     stopped and restarted without losing amcl's localisation or the bring-up):
       roslaunch leela_docking leela_docking_301.launch        # docked in the station
       roslaunch leela_docking leela_Docking_testing.launch    # set 1: 50 cycles from B
       roslaunch leela_docking leela_Docking_testing.launch station:=room301_middle   # set 2: D, E, F
     Defaults as in the thesis' verification: 50 cycles per set (cycles:=0 runs endlessly, as the
     thesis' node did; each record is written when its cycle ends, so stopping keeps them),
     90 s standing in the station. The far points are the station's in config/rooms.yaml (Station
     1: B, or all three with triple:=true; Station 2: D, E, F): give your own with
     far_points:="[[x, y, yaw], ...]" for another room or station. The records' alignment at
     contact is the docking core's station estimate (there is no ground truth on the robot). -->
<launch>
  <!-- No use_sim_time here: this file joins a graph already running (the robot's bring-up sets it
       false, the simulation true) and must not change it under that graph's nodes. -->
  <!-- The robot's namespace and tf prefix (several robots on one ROS master): every node below
       runs in /<robot>/ and the robot's frames are <robot>/base_link, ...; map and the stations
       stay shared. Empty: the root namespace and unprefixed frames, as on a single robot. -->
  <arg name="robot" default=""/>
  <arg name="station" default="room301"/>       <!-- Station 1 (set 1); room301_middle: Station 2 (set 2) -->
  <!-- all the station's far points in config/rooms.yaml, one at random per cycle (set 2: D, E, F),
       or only its first (set 1: B) -->
  <arg name="triple" default="$(eval arg('station') == 'room301_middle')"/>
  <arg name="far_points" default=""/>           <!-- [[x, y, yaw], ...] (m, m, rad, map) instead -->
  <arg name="cycles" default="50"/>             <!-- a set of the thesis' verification; 0: endless -->
  <arg name="charge_time" default="90.0"/>      <!-- s in the station (thesis 8.3) -->
  <arg name="charge_until" default="time"/>     <!-- time, or full: until the battery is full -->
  <arg name="seed" default="0"/>                <!-- the random choice among the far points -->
  <!-- bench/verify records, appended (one JSON line per cycle); a relative path is relative to
       ROS_HOME (~/.ros), where roslaunch starts the node. -->
  <arg name="results_file" default="leela_docking_testing_runs.jsonl"/>
  <arg name="summary_file" default=""/>         <!-- optional: a JSON file of every cycle and the RESULT -->
  <arg name="group" default="$(eval 'station2_DEF' if station == 'room301_middle' else 'station1_B')"/>  <!-- thesis suite's groups -->
  <arg name="stations_file" default="$(find leela_docking)/config/stations.yaml"/>

  <group ns="$(eval robot or '/')">
    <param name="tf_prefix" value="$(arg robot)" if="$(eval robot != '')"/>
    <include file="$(find leela_docking)/launch/include/leela_docking_testing.launch">
      <arg name="triple" value="$(arg triple)"/>
      <arg name="far_points" value="$(arg far_points)"/>
      <arg name="cycles" value="$(arg cycles)"/>
      <arg name="charge_time" value="$(arg charge_time)"/>
      <arg name="charge_until" value="$(arg charge_until)"/>
      <arg name="seed" value="$(arg seed)"/>
      <arg name="results_file" value="$(arg summary_file)"/>
      <arg name="results_jsonl" value="$(arg results_file)"/>
      <arg name="record_source" value="robot"/>
      <arg name="record_group" value="$(arg group)"/>
      <arg name="stations_file" value="$(arg stations_file)"/>
      <arg name="station" value="$(arg station)"/>
    </include>
  </group>
</launch>
