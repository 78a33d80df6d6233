<?xml version="1.0"?>
<!-- Drive to the station's approach point and dock (thesis 7.3.2). For a new station change
     x, y (m, map) and a (rad, heading from the approach point toward the station). -->
<launch>
  <!-- The robot's namespace and tf prefix (several robots on one ROS master): every node below
       runs in /<robot>/ and the robot's frames are <robot>/base_link, ...; map and the stations
       stay shared. Empty: the root namespace and unprefixed frames, as on a single robot. -->
  <arg name="robot" default=""/>
  <arg name="x" default="0.66"/>
  <arg name="y" default="-0.69"/>
  <arg name="a" default="3.14"/>
  <arg name="attempts" default="5"/>
  <group ns="$(eval robot or '/')">
    <param name="tf_prefix" value="$(arg robot)" if="$(eval robot != '')"/>
    <node pkg="leela_docking" type="leela_dock" name="leela_dock" output="screen" required="true">
      <param name="x" type="double" value="$(arg x)"/>
      <param name="y" type="double" value="$(arg y)"/>
      <param name="a" type="double" value="$(arg a)"/>
      <param name="attempts" type="int" value="$(arg attempts)"/>
    </node>
  </group>
</launch>
