<?xml version="1.0"?>
<!-- This package's own robot-side nodes, shared by the robot bring-up (leela_docking_301.launch)
     and the simulation: the cmd_vel mux, the command watchdog, the docking core, the lidar
     safety zones (lidarSafety) and the dock connector (dock_connector). The mux forwards one
     input to cmd_vel_mux: cmd_vel_nav (move_base, teleop; selected at start) or cmd_vel_docking
     (the core selects it while it drives and hands the previous input back afterwards). The
     watchdog forwards cmd_vel_mux to cmd_vel, the motor driver's input, and commands zero there
     0.3 s after the last command (repeated at 20 Hz): the motor board repeats its last command
     forever, so a docking core, mux or client that dies or hangs must not leave it driving. The
     standby commands zero there while the watchdog itself is dead or hung. -->
<launch>
  <arg name="stations_file" default="$(find leela_docking)/config/stations.yaml"/>
  <arg name="station" default="room301"/>
  <arg name="guidance" default="graceful"/>
  <!-- true: the thesis' behaviour (config/docking_thesis.yaml: no blind legs, re-acquire turn or
       retries); with guidance:=2a the system the thesis measured. -->
  <arg name="thesis_behaviour" default="false"/>
  <arg name="docking_params" default="$(find leela_docking)/config/docking.yaml"/>
  <!-- A file for the docking session's every input and output (the core's ~session_log): what
       calibrate_camera_mount reads; empty: docking_params' value. -->
  <arg name="session_log" default=""/>
  <arg name="watchdog_params" default="$(find leela_docking)/config/cmd_vel_watchdog.yaml"/>
  <arg name="standby_params" default="$(find leela_docking)/config/cmd_vel_standby.yaml"/>
  <!-- lidarSafety reads `scan`; without a lidar it reports an obstacle (fail safe), so a setup
       without one (or a test that publishes obstacle_detected itself) sets lidar:=false. -->
  <arg name="lidar" default="true"/>
  <arg name="lidar_params" default="$(find leela_docking)/config/lidar_safety.yaml"/>
  <!-- dock_connector publishes dock_endstop and the battery from the connector's serial port;
       the simulator publishes dock_endstop itself (connector:=false). -->
  <arg name="connector" default="true"/>
  <arg name="connector_port" default="/dev/usbDock"/>
  <arg name="connector_params" default="$(find leela_docking)/config/dock_connector.yaml"/>

  <node pkg="topic_tools" type="mux" name="mux_cmdvel" respawn="true"
        args="cmd_vel_mux cmd_vel_nav cmd_vel_docking mux:=mux_cmdvel"/>

  <!-- cmd_vel_mux -> cmd_vel; the only publisher on cmd_vel while it lives. -->
  <node pkg="leela_docking" type="cmd_vel_watchdog" name="cmd_vel_watchdog" respawn="true" output="screen">
    <rosparam command="load" file="$(arg watchdog_params)"/>
  </node>

  <!-- Zero on cmd_vel 0.25 s (wall time) after the watchdog's last message or heartbeat, until
       it is heard again: kill -9 (until the respawn) or SIGSTOP of the watchdog. -->
  <node pkg="leela_docking" type="cmd_vel_standby" name="cmd_vel_standby" respawn="true" output="screen">
    <rosparam command="load" file="$(arg standby_params)"/>
  </node>

  <node pkg="leela_docking" type="leela_docking_core" name="leela_docking_core" output="screen">
    <rosparam command="load" file="$(arg docking_params)"/>
    <rosparam command="load" file="$(find leela_docking)/config/docking_thesis.yaml" if="$(arg thesis_behaviour)"/>
    <param name="stations_file" value="$(arg stations_file)"/>
    <param name="station" value="$(arg station)"/>
    <param name="guidance" value="$(arg guidance)"/>
    <param name="session_log" value="$(arg session_log)" if="$(eval arg('session_log') != '')"/>
  </node>

  <node pkg="leela_docking" type="lidarSubscriber" name="lidarSafety" output="screen" if="$(arg lidar)">
    <rosparam command="load" file="$(arg lidar_params)"/>
    <!-- The stations are masked out of the scans (they stand in the zones at contact). -->
    <param name="stations_file" value="$(arg stations_file)"/>
  </node>

  <node pkg="leela_docking" type="dock_connector" name="dock_connector" output="screen" if="$(arg connector)">
    <rosparam command="load" file="$(arg connector_params)"/>
    <param name="port" value="$(arg connector_port)"/>
  </node>
</launch>
