<?xml version="1.0"?>
<!-- Drive to a station's approach point and dock (thesis 7.3.2). Two ways to say where:
     - x, y (m, map) and a (rad, heading from the approach point toward the station): the thesis'
       way, e.g. x:=0.66 y:=-0.69 a:=3.14 for room301 (a new station: its approach point);
     - none of them: the site's station manager (launch/station_manager.launch; the robot bring-up
       and the simulation start one) reserves the nearest free station, or station:=NAME. -->
<launch>
  <!-- No use_sim_time here: this file joins a graph already running (the robot's bring-up sets it
       false, the simulation true) and must not change it under that graph's nodes. -->
  <arg name="robot" default=""/>                <!-- the robot's namespace (several robots); empty: none -->
  <arg name="x" default=""/>
  <arg name="y" default=""/>
  <arg name="a" default=""/>
  <arg name="station" default=""/>              <!-- with the manager: this station, not the nearest free -->
  <arg name="no_free_station" default="wait"/>  <!-- every station taken: wait (wait_timeout) or fail -->
  <arg name="attempts" default="5"/>
  <group ns="$(eval robot or '/')">
    <param name="tf_prefix" value="$(arg robot)" if="$(eval robot != '')"/>
    <node pkg="leela_docking" type="leela_dock" name="leela_dock" output="screen" required="true">
      <param name="x" type="double" value="$(arg x)" if="$(eval arg('x') != '')"/>
      <param name="y" type="double" value="$(arg y)" if="$(eval arg('y') != '')"/>
      <param name="a" type="double" value="$(arg a)" if="$(eval arg('a') != '')"/>
      <param name="station" value="$(arg station)"/>
      <param name="no_free_station" value="$(arg no_free_station)"/>
      <param name="attempts" type="int" value="$(arg attempts)"/>
    </node>
  </group>
</launch>
