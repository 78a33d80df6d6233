<?xml version="1.0"?>
<!-- A site with two Leelas on one ROS master, each robot's nodes on its own computer (roslaunch's
     <machine> tags: the distributed engine of ROS 1). Run on the site computer, which runs the
     master, map_server (/map, shared) and the station manager:
       roslaunch leela_docking leela_docking_site.launch robot1_address:=leela1.local robot2_address:=leela2.local
     Each robot computer needs this package installed, ssh access from the site computer for
     robot_user (key-based; roslaunch starts the nodes through ssh), ROS_MASTER_URI pointing at the
     site computer and ROS_HOSTNAME/ROS_IP set to an address the others reach, and an env-loader
     script (robot_env_loader: its workspace's devel/env.sh, or /opt/ros/noetic/env.sh) - see
     docs/several_robots.md. Each robot runs leela_docking_301.launch in its namespace (robot:=NAME,
     frames NAME/base_link, ...), started docked in its own station. The simulation runs the same
     layout with every machine at localhost (include/simulation_fleet.launch, rostest
     fleet_simulation). -->
<launch>
  <arg name="site_address" default="localhost"/>
  <arg name="site_env_loader" default="/opt/ros/noetic/env.sh"/>  <!-- used only if the site is remote -->
  <arg name="robot_user" default="leela"/>
  <arg name="robot_env_loader" default="/opt/ros/noetic/env.sh"/>
  <arg name="robot1" default="leela1"/>
  <arg name="robot1_address" default="leela1.local"/>
  <arg name="robot1_station" default="room301"/>
  <arg name="robot2" default="leela2"/>
  <arg name="robot2_address" default="leela2.local"/>
  <arg name="robot2_station" default="room301_middle"/>
  <arg name="map_file" default="$(find leela_docking)/config/map/room301.yaml"/>
  <arg name="stations_file" default="$(find leela_docking)/config/stations.yaml"/>
  <arg name="guidance" default="graceful"/>
  <!-- Each robot's marker detector: marker_detector | apriltag_ros | aruco_detect (docs/detectors.md). -->
  <arg name="detector" default="marker_detector"/>

  <!-- Wall-clock time on the whole site: the master may have run a simulation before. -->
  <param name="/use_sim_time" value="false"/>

  <machine name="site" address="$(arg site_address)" env-loader="$(arg site_env_loader)" default="true"/>
  <node pkg="map_server" type="map_server" name="map_server" args="$(arg map_file)"/>
  <include file="$(find leela_docking)/launch/station_manager.launch">
    <arg name="robots" value="[$(arg robot1), $(arg robot2)]"/>
    <arg name="stations_file" value="$(arg stations_file)"/>
  </include>

  <group>
    <machine name="$(arg robot1)" address="$(arg robot1_address)" user="$(arg robot_user)"
             env-loader="$(arg robot_env_loader)" default="true"/>
    <include file="$(find leela_docking)/launch/leela_docking_301.launch">
      <arg name="robot" value="$(arg robot1)"/>
      <arg name="station" value="$(arg robot1_station)"/>
      <arg name="stations_file" value="$(arg stations_file)"/>
      <arg name="guidance" value="$(arg guidance)"/>
      <arg name="detector" value="$(arg detector)"/>
      <arg name="map" value="false"/>
      <arg name="station_manager" value="false"/>
    </include>
  </group>
  <group>
    <machine name="$(arg robot2)" address="$(arg robot2_address)" user="$(arg robot_user)"
             env-loader="$(arg robot_env_loader)" default="true"/>
    <include file="$(find leela_docking)/launch/leela_docking_301.launch">
      <arg name="robot" value="$(arg robot2)"/>
      <arg name="station" value="$(arg robot2_station)"/>
      <arg name="stations_file" value="$(arg stations_file)"/>
      <arg name="guidance" value="$(arg guidance)"/>
      <arg name="detector" value="$(arg detector)"/>
      <arg name="map" value="false"/>
      <arg name="station_manager" value="false"/>
      <!-- Docked in Station 2 (room301_middle): base_link 0.18 m in front of its face, facing it. -->
      <arg name="initial_x" value="1.84"/>
      <arg name="initial_y" value="-0.5"/>
      <arg name="initial_a" value="3.14159"/>
    </include>
  </group>
</launch>
