<?xml version="1.0"?>
<!-- Two robots in one simulated room (leela_docking_simulation.launch robots:=2):
     leela1 docks at room301 (Station 1), leela2 at room301_middle (Station 2), each reserving its
     station through the site's station manager at the start of every cycle. One simulator owns
     /clock and both robots (their bodies block each other, each lidar sees the other); each robot
     has its own namespace, tf prefix, camera, move_base stand-in, docking nodes and test loop.
     leela_docking_fleet_report ends the launch when both loops have run their cycles. The far
     points are chosen so that each robot's nearest free station is its own and their
     move_base legs (straight lines in the simulation) do not cross. -->
<launch>
  <arg name="cycles" default="3"/>
  <arg name="results_file" default=""/>         <!-- the combined JSON; each robot's beside it -->
  <arg name="real_time_factor" default="4.0"/>
  <arg name="seed" default="0"/>
  <arg name="camera" default="fake"/>
  <arg name="guidance" default="graceful"/>
  <arg name="thesis_behaviour" default="false"/>
  <arg name="charge_time" default="5.0"/>
  <arg name="params_file" default="$(find leela_docking)/config/simulation.yaml"/>
  <arg name="docking_params" default="$(find leela_docking)/config/docking.yaml"/>
  <arg name="stations_file" default="$(find leela_docking)/config/stations.yaml"/>
  <arg name="robot1_far_points" default="[[0.9, 0.9, 1.57]]"/>   <!-- the station's left -->
  <arg name="robot2_far_points" default="[[3.06, -0.5, 0.0]]"/>  <!-- E, in front of Station 2 -->
  <!-- Where each robot's nodes run (roslaunch <machine>, one ROS master): the simulation runs all
       of them here (a machine at localhost is started locally, with no ssh and no env-loader); on
       a site each robot's computer (leela_docking_site.launch). -->
  <machine name="site" address="localhost" default="true"/>
  <arg name="results_base" value="$(eval arg('results_file')[:-5] if arg('results_file').endswith('.json') else arg('results_file'))"/>

  <include file="$(find leela_docking)/launch/station_manager.launch">
    <arg name="robots" value="[leela1, leela2]"/>
    <arg name="stations_file" value="$(arg stations_file)"/>
    <arg name="map_file" value="$(find leela_docking)/config/map/room301.yaml"/>
    <arg name="save_state" value="false"/>
  </include>

  <!-- The simulator of both robots (its parameters: params_file's leela_simulator section). -->
  <rosparam command="load" file="$(arg params_file)"/>
  <node pkg="leela_docking" type="leela_simulator" name="leela_simulator" output="screen" required="true">
    <param name="stations_file" value="$(arg stations_file)"/>
    <param name="real_time_factor" value="$(arg real_time_factor)"/>
    <param name="seed" value="$(arg seed)"/>
    <rosparam param="robots">[{name: leela1, station: room301}, {name: leela2, station: room301_middle}]</rosparam>
  </node>

  <group ns="leela1">
    <machine name="leela1" address="localhost" default="true"/>
    <include file="$(find leela_docking)/launch/include/simulated_robot.launch">
      <arg name="robot" value="leela1"/>
      <arg name="station" value="room301"/>
      <arg name="seed" value="$(eval int(arg('seed')) + 10)"/>
      <arg name="far_points" value="$(arg robot1_far_points)"/>
      <arg name="results_file" value="$(arg results_base).leela1.json"/>
      <arg name="cycles" value="$(arg cycles)"/>
      <arg name="camera" value="$(arg camera)"/>
      <arg name="guidance" value="$(arg guidance)"/>
      <arg name="thesis_behaviour" value="$(arg thesis_behaviour)"/>
      <arg name="charge_time" value="$(arg charge_time)"/>
      <arg name="params_file" value="$(arg params_file)"/>
      <arg name="docking_params" value="$(arg docking_params)"/>
      <arg name="stations_file" value="$(arg stations_file)"/>
    </include>
  </group>
  <group ns="leela2">
    <machine name="leela2" address="localhost" default="true"/>
    <include file="$(find leela_docking)/launch/include/simulated_robot.launch">
      <arg name="robot" value="leela2"/>
      <arg name="station" value="room301_middle"/>
      <arg name="seed" value="$(eval int(arg('seed')) + 20)"/>
      <arg name="far_points" value="$(arg robot2_far_points)"/>
      <arg name="results_file" value="$(arg results_base).leela2.json"/>
      <arg name="cycles" value="$(arg cycles)"/>
      <arg name="camera" value="$(arg camera)"/>
      <arg name="guidance" value="$(arg guidance)"/>
      <arg name="thesis_behaviour" value="$(arg thesis_behaviour)"/>
      <arg name="charge_time" value="$(arg charge_time)"/>
      <arg name="params_file" value="$(arg params_file)"/>
      <arg name="docking_params" value="$(arg docking_params)"/>
      <arg name="stations_file" value="$(arg stations_file)"/>
    </include>
  </group>

  <node pkg="leela_docking" type="leela_docking_fleet_report" name="leela_docking_fleet_report" output="screen"
        required="true">
    <rosparam param="robots">[leela1, leela2]</rosparam>
    <rosparam param="results_files" subst_value="true">["$(arg results_base).leela1.json", "$(arg results_base).leela2.json"]</rosparam>
    <param name="results_file" value="$(arg results_file)"/>
  </node>
</launch>
