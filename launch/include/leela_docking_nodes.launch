<?xml version="1.0"?>
<!-- This package's own robot-side nodes, shared by the robot bring-up (leela_docking_301.launch)
     and the simulation: the cmd_vel mux and the docking core. The mux forwards one input to
     /cmd_vel: cmd_vel_nav (move_base, teleop; selected at start) or cmd_vel_docking (the core
     selects it while it drives and hands the previous input back afterwards). -->
<launch>
  <arg name="stations_file" default="$(find leela_docking)/config/stations.yaml"/>
  <arg name="station" default="room301"/>
  <arg name="guidance" default="2a"/>
  <arg name="docking_params" default="$(find leela_docking)/config/docking.yaml"/>

  <node pkg="topic_tools" type="mux" name="mux_cmdvel" respawn="true"
        args="cmd_vel cmd_vel_nav cmd_vel_docking mux:=mux_cmdvel"/>

  <node pkg="leela_docking" type="leela_docking_core" name="leela_docking_core" output="screen">
    <rosparam command="load" file="$(arg docking_params)"/>
    <param name="stations_file" value="$(arg stations_file)"/>
    <param name="station" value="$(arg station)"/>
    <param name="guidance" value="$(arg guidance)"/>
  </node>
</launch>
