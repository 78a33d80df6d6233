<?xml version="1.0"?>
<!-- Leave the station (thesis 7.3.2): one undock goal, no retry. -->
<launch>
  <!-- No use_sim_time here: this file joins a graph already running (the robot's bring-up sets it
       false, the simulation true) and must not change it under that graph's nodes. -->
  <!-- The robot's namespace and tf prefix (several robots on one ROS master): every node below
       runs in /<robot>/ and the robot's frames are <robot>/base_link, ...; map and the stations
       stay shared. Empty: the root namespace and unprefixed frames, as on a single robot. -->
  <arg name="robot" default=""/>
  <group ns="$(eval robot or '/')">
    <param name="tf_prefix" value="$(arg robot)" if="$(eval robot != '')"/>
    <node pkg="leela_docking" type="leela_undock" name="leela_undock" output="screen" required="true"/>
  </group>
</launch>
