<?xml version="1.0"?>
<!-- The site's station manager (nodes/station_manager): one per site, in the root namespace, beside
     the site's map_server. It answers leela_dock's "which station?" and keeps the reservations.
       roslaunch leela_docking station_manager.launch robots:="[leela1, leela2]" -->
<launch>
  <!-- No use_sim_time here: the robot bring-up and the site (false) and the simulation (true)
       include this file and set it themselves. -->
  <arg name="robots" default="[leela]"/>        <!-- YAML list of the robots' names -->
  <arg name="stations_file" default="$(find leela_docking)/config/stations.yaml"/>
  <arg name="lease_timeout" default="15.0"/>
  <arg name="disabled" default="[]"/>           <!-- stations out of service at start -->
  <arg name="save_state" default="true"/>       <!-- false: a restart forgets the leases -->
  <arg name="state_file" default="station_reservations.json"/>
  <arg name="map_file" default=""/>             <!-- a map_server YAML; empty: the map topic only -->
  <node pkg="leela_docking" type="station_manager" name="station_manager" output="screen"
        respawn="true" respawn_delay="2">
    <rosparam command="load" file="$(find leela_docking)/config/station_manager.yaml"/>
    <param name="stations_file" value="$(arg stations_file)"/>
    <rosparam param="robots" subst_value="true">$(arg robots)</rosparam>
    <rosparam param="disabled" subst_value="true">$(arg disabled)</rosparam>
    <param name="lease_timeout" value="$(arg lease_timeout)"/>
    <param name="save_state" value="$(arg save_state)"/>
    <param name="state_file" value="$(arg state_file)"/>
    <param name="map_file" value="$(arg map_file)"/>
  </node>
</launch>
