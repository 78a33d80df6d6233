<?xml version="1.0"?>
<!-- Drive to the station's approach point and dock (thesis 7.3.2). For a new station change
     x, y (m, map) and a (rad, heading from the approach point toward the station). -->
<launch>
  <arg name="x" default="0.66"/>
  <arg name="y" default="-0.69"/>
  <arg name="a" default="3.14"/>
  <arg name="attempts" default="5"/>
  <node pkg="leela_docking" type="leela_dock" name="leela_dock" output="screen" required="true">
    <param name="x" type="double" value="$(arg x)"/>
    <param name="y" type="double" value="$(arg y)"/>
    <param name="a" type="double" value="$(arg a)"/>
    <param name="attempts" type="int" value="$(arg attempts)"/>
  </node>
</launch>
