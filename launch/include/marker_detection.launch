<?xml version="1.0"?>
<!-- The marker detector that publishes ar_pose_marker for leela_docking_core (docs/detectors.md),
     reading the camera's cv_camera/image_raw and cv_camera/camera_info, chosen by detector:=
       marker_detector  this package's OpenCV detector (the default; the thesis used ar_track_alvar)
       apriltag_ros     apriltag_ros_continuous_node on the image rectified by image_proc, and
                        apriltag_relay: tag_detections -> ar_pose_marker
       aruco_detect     aruco_detect on the raw image (it undistorts with the camera_info), and
                        fiducial_relay: fiducial_transforms -> ar_pose_marker
     apriltag_ros, image_proc and aruco_detect are not dependencies of this package: install the
     ones you choose (docs/detectors.md). Every node runs in the including namespace (a robot's). -->
<launch>
  <arg name="detector" default="marker_detector"/>
  <arg name="stations_file" default="$(find leela_docking)/config/stations.yaml"/>
  <!-- The upstream detector's own parameters; "" = config/detectors/<detector>.yaml, made for
       config/stations.yaml (a station of your own: a file of your own with its ids and sizes). -->
  <arg name="detector_params" default=""/>
  <arg name="relay_params" default="$(find leela_docking)/config/detector_relays.yaml"/>
  <!-- Any other detector stops roslaunch here, naming the three. -->
  <arg name="known_detector" value="$(eval detector if detector in ('marker_detector', 'apriltag_ros', 'aruco_detect') else arg('detector_must_be_marker_detector_or_apriltag_ros_or_aruco_detect'))"/>
  <arg name="upstream_params" value="$(eval arg('detector_params') or find('leela_docking') + '/config/detectors/' + detector + '.yaml')"/>

  <node pkg="leela_docking" type="marker_detector" name="marker_detector" output="screen"
        if="$(eval detector == 'marker_detector')">
    <rosparam command="load" file="$(find leela_docking)/config/marker_detector.yaml"/>
    <param name="stations_file" value="$(arg stations_file)"/>
  </node>

  <!-- The relays' parameters, both under their node names (as config/simulation.yaml). -->
  <rosparam command="load" file="$(arg relay_params)" if="$(eval detector != 'marker_detector')"/>

  <!-- The upstream detectors are optional, not exec_depends (docs/detectors.md: Dependencies):
       catkin_lint is told so node by node. -->
  <group if="$(eval detector == 'apriltag_ros')">
    <!-- apriltag_ros's PnP takes the image as undistorted (zero distortion): image_proc rectifies
         cv_camera's image into cv_camera/image_rect. -->
    <!-- catkin_lint: ignore_once launch_depend -->
    <node pkg="image_proc" type="image_proc" name="image_proc" ns="cv_camera"/>
    <!-- catkin_lint: ignore_once launch_depend -->
    <node pkg="apriltag_ros" type="apriltag_ros_continuous_node" name="apriltag_ros_continuous_node"
          clear_params="true" output="screen">
      <rosparam command="load" file="$(arg upstream_params)"/>
      <remap from="image_rect" to="cv_camera/image_rect"/>
      <remap from="camera_info" to="cv_camera/camera_info"/>
    </node>
    <node pkg="leela_docking" type="apriltag_relay" name="apriltag_relay" output="screen">
      <param name="stations_file" value="$(arg stations_file)"/>
    </node>
  </group>

  <group if="$(eval detector == 'aruco_detect')">
    <!-- catkin_lint: ignore_once launch_depend -->
    <node pkg="aruco_detect" type="aruco_detect" name="aruco_detect" output="screen">
      <rosparam command="load" file="$(arg upstream_params)"/>
      <remap from="camera" to="cv_camera/image_raw"/>
      <remap from="camera_info" to="cv_camera/camera_info"/>
    </node>
    <node pkg="leela_docking" type="fiducial_relay" name="fiducial_relay" output="screen">
      <param name="stations_file" value="$(arg stations_file)"/>
    </node>
  </group>
</launch>
