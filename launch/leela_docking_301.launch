<?xml version="1.0"?>
<!-- Leela's bring-up in room 301 with docking (thesis 7.3.2 leela_docking_301.launch): run on the
     robot, which starts standing docked in the station (amcl's initial pose). Everything but the
     higher-level control: start leela_Dock.launch / leela_Undock.launch / leela_Docking_testing
     .launch (or any action client) afterwards.
       roslaunch leela_docking leela_docking_301.launch
     The robot's own motor driver and odometry nodes (thesis: leela_USB, odometry) come from the
     robot's driver package: set driver_pkg (and the node types) to yours.
     Several robots on one ROS master (docs/several_robots.md): robot:=leela2 runs every node in
     /leela2/ with the frames leela2/base_link, leela2/odom, ... (tf_prefix), and map:=false leaves
     the one map_server of the site (launch/leela_docking_site.launch) to serve /map. -->
<launch>
  <arg name="station" default="room301"/>
  <arg name="stations_file" default="$(find leela_docking)/config/stations.yaml"/>
  <arg name="guidance" default="graceful"/>
  <!-- true: the thesis' behaviour (config/docking_thesis.yaml: no blind legs, re-acquire turn or
       retries); with guidance:=2a the system the thesis measured. -->
  <arg name="thesis_behaviour" default="false"/>
  <arg name="map_file" default="$(find leela_docking)/config/map/room301.yaml"/>
  <!-- Docked in room301's station: base_link 0.18 m in front of the face, facing it. -->
  <arg name="initial_x" default="0.04"/>
  <arg name="initial_y" default="-0.69"/>
  <arg name="initial_a" default="3.14159"/>
  <arg name="driver_pkg" default="leela_driver"/>
  <arg name="motor_driver_type" default="leela_USB"/>
  <arg name="odometry_type" default="odometry"/>
  <arg name="camera_device" default="0"/>
  <arg name="camera_calibration" default=""/>   <!-- camera mount calibration file; empty: none -->
  <arg name="session_log" default=""/>          <!-- the docking core's session log file; empty: none -->
  <!-- What reads the camera: marker_detector | apriltag_ros | aruco_detect (docs/detectors.md). -->
  <arg name="detector" default="marker_detector"/>
  <arg name="robot" default=""/>                <!-- namespace and tf prefix; empty: none -->
  <arg name="map" default="true"/>              <!-- run map_server (false: the site's /map) -->
  <!-- run the station manager for this robot alone (false: the site's, leela_docking_site.launch) -->
  <arg name="station_manager" default="$(arg map)"/>
  <arg name="frame_prefix" value="$(eval robot + '/' if robot else '')"/>

  <!-- Wall-clock time on the robot: a roscore that ran a simulation before keeps its
       use_sim_time true, and with no /clock every node's ROS time would stand still.
       Absolute: the same for every robot of a site (leela_docking_site.launch includes this file
       once per robot). -->
  <param name="/use_sim_time" value="false"/>

  <include file="$(find leela_docking)/launch/station_manager.launch" if="$(arg station_manager)">
    <arg name="robots" value="$(eval '[' + (robot or 'leela') + ']')"/>
    <arg name="stations_file" value="$(arg stations_file)"/>
    <arg name="map_file" value="$(arg map_file)"/>
  </include>

  <group ns="$(eval robot or '/')">
  <param name="tf_prefix" value="$(arg robot)" if="$(eval robot != '')"/>

  <!-- Robot model: base_link, laser, camera_link, camera_optical_frame, connector_link. -->
  <!-- camera_calibration: a file of calibrate_camera_mount (docs/calibration.md), which puts the
       measured camera_joint into the URDF; empty: the URDF as it is. -->
  <param name="robot_description"
         command="$(find leela_docking)/nodes/robot_description --urdf $(find leela_docking)/config/leela.urdf --calibration '$(arg camera_calibration)'"/>
  <node pkg="joint_state_publisher" type="joint_state_publisher" name="joint_state_publisher"/>
  <node pkg="robot_state_publisher" type="robot_state_publisher" name="robot_state_publisher"/>

  <!-- Motor board (keeps executing the last /cmd_vel, which only cmd_vel_watchdog publishes,
       and cmd_vel_standby's zeros while the watchdog is dead or hung) and odometry: the robot's
       own driver. -->
  <node pkg="$(arg driver_pkg)" type="$(arg motor_driver_type)" name="leela_USB" output="screen">
    <param name="port" value="/dev/usbLeela"/>
  </node>
  <node pkg="$(arg driver_pkg)" type="$(arg odometry_type)" name="odometry" output="screen"/>

  <!-- RPLidar A1 on /dev/usbLidar (config/udev/20-leela_USB.rules), publishes /scan. -->
  <node pkg="rplidar_ros" type="rplidarNode" name="rplidarNode" output="screen">
    <param name="serial_port" value="/dev/usbLidar"/>
    <param name="serial_baudrate" value="115200"/>
    <param name="frame_id" value="$(arg frame_prefix)laser"/>
    <param name="inverted" value="false"/>
    <param name="angle_compensate" value="true"/>
  </node>

  <!-- Map, localization and planning. amcl publishes map -> odom. move_base drives through the
       mux input cmd_vel_nav, so the docking core can take the motors over. -->
  <!-- /map is shared by every robot of the site (absolute), so amcl and move_base read it there. -->
  <node pkg="map_server" type="map_server" name="map_view" args="$(arg map_file)" if="$(arg map)">
    <remap from="map" to="/map"/>
    <remap from="map_metadata" to="/map_metadata"/>
    <remap from="static_map" to="/static_map"/>
  </node>
  <node pkg="amcl" type="amcl" name="amcl" output="screen">
    <remap from="map" to="/map"/>
    <remap from="static_map" to="/static_map"/>
    <rosparam command="load" file="$(find leela_docking)/config/navigation/amcl.yaml"/>
    <param name="odom_frame_id" value="$(arg frame_prefix)odom"/>
    <param name="base_frame_id" value="$(arg frame_prefix)base_link"/>
    <param name="initial_pose_x" value="$(arg initial_x)"/>
    <param name="initial_pose_y" value="$(arg initial_y)"/>
    <param name="initial_pose_a" value="$(arg initial_a)"/>
  </node>
  <node pkg="move_base" type="move_base" name="move_base" output="screen">
    <remap from="cmd_vel" to="cmd_vel_nav"/>
    <remap from="map" to="/map"/>
    <rosparam command="load" file="$(find leela_docking)/config/navigation/move_base.yaml"/>
    <rosparam command="load" ns="global_costmap" file="$(find leela_docking)/config/navigation/costmap_common.yaml"/>
    <rosparam command="load" ns="local_costmap" file="$(find leela_docking)/config/navigation/costmap_common.yaml"/>
    <rosparam command="load" file="$(find leela_docking)/config/navigation/global_costmap.yaml"/>
    <rosparam command="load" file="$(find leela_docking)/config/navigation/local_costmap.yaml"/>
    <param name="global_costmap/robot_base_frame" value="$(arg frame_prefix)base_link"/>
    <param name="local_costmap/robot_base_frame" value="$(arg frame_prefix)base_link"/>
    <param name="local_costmap/global_frame" value="$(arg frame_prefix)odom"/>
    <param name="global_costmap/scan/sensor_frame" value="$(arg frame_prefix)laser"/>
    <param name="local_costmap/scan/sensor_frame" value="$(arg frame_prefix)laser"/>
  </node>

  <!-- USB webcam, 1280x720 at the thesis' 14 Hz, calibration config/camera_info.yaml; the marker
       detector publishes ar_pose_marker: this package's marker_detector (OpenCV; the thesis used
       ar_track_alvar), or detector:=apriltag_ros or aruco_detect with a relay (docs/detectors.md). -->
  <node pkg="cv_camera" type="cv_camera_node" name="cv_camera" output="screen">
    <param name="device_id" value="$(arg camera_device)"/>
    <param name="image_width" value="1280"/>
    <param name="image_height" value="720"/>
    <param name="rate" value="14.0"/>
    <param name="frame_id" value="$(arg frame_prefix)camera_optical_frame"/>
    <param name="camera_info_url" value="file://$(find leela_docking)/config/camera_info.yaml"/>
  </node>
  <include file="$(find leela_docking)/launch/include/marker_detection.launch">
    <arg name="detector" value="$(arg detector)"/>
    <arg name="stations_file" value="$(arg stations_file)"/>
  </include>

  <!-- This package's nodes: mux_cmdvel, cmd_vel_watchdog, cmd_vel_standby, leela_docking_core,
       lidarSafety, dock_connector. -->
  <include file="$(find leela_docking)/launch/include/leela_docking_nodes.launch">
    <arg name="stations_file" value="$(arg stations_file)"/>
    <arg name="station" value="$(arg station)"/>
    <arg name="guidance" value="$(arg guidance)"/>
    <arg name="thesis_behaviour" value="$(arg thesis_behaviour)"/>
    <arg name="connector_port" value="/dev/usbDock"/>
    <arg name="session_log" value="$(arg session_log)"/>
  </include>
  </group>
</launch>
