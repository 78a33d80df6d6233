<?xml version="1.0"?>
<!-- Teach a new charging station (docs/teach_station.md): with the robot localised and the new
     station in view, nodes/teach_station collects the markers' detections for window s, prints
     the measured pose, its scatter and the marker layout, appends the station's entry to output
     and exits, which ends this launch (exit code 1 and nothing written on a refusal):
       roslaunch leela_docking leela_teach_station.launch name:=kitchen marker_ids:=6,7,8 \
           output:=/path/stations_taught.yaml
     Joins a running bring-up (camera, detector, localisation); sets no use_sim_time. -->
<launch>
  <arg name="robot" default=""/>                <!-- the robot's namespace (several robots); empty: none -->
  <arg name="name" default=""/>                 <!-- the new station's name -->
  <arg name="output" default=""/>               <!-- YAML file the entry is appended to -->
  <arg name="marker_ids" default="6,7,8"/>      <!-- its marker ids, as printed on its face -->
  <arg name="centre_marker_id" default="-1"/>   <!-- -1: the middle one of marker_ids -->
  <arg name="marker_size" default="0.05"/>      <!-- m, side of the black square -->
  <arg name="dictionary" default="DICT_APRILTAG_36h11"/>
  <arg name="approach_distance" default="0.80"/> <!-- m, approach point from the face -->
  <arg name="target_distance" default="0.45"/>  <!-- m, guidance target point from the face -->
  <arg name="connector_offset" default="0.0"/>  <!-- m, contact plates ahead of the face -->
  <arg name="face_width" default="0.40"/>       <!-- m, the body across the face -->
  <arg name="depth" default="0.20"/>            <!-- m, face to the rear of the body -->
  <arg name="height" default="0.30"/>           <!-- m, top of the body above the floor -->
  <arg name="wall_gap" default="0.0"/>          <!-- m, face to the wall behind; 0: free-standing -->
  <!-- The stations the new one must not clash with (names, marker ids, bodies). -->
  <arg name="stations_file" default="$(find leela_docking)/config/stations.yaml"/>
  <arg name="window" default="3.0"/>            <!-- s of camera frames averaged -->
  <arg name="params" default="$(find leela_docking)/config/teach_station.yaml"/>
  <group ns="$(eval robot or '/')">
    <param name="tf_prefix" value="$(arg robot)" if="$(eval robot != '')"/>
    <node pkg="leela_docking" type="teach_station" name="teach_station" output="screen" required="true">
      <rosparam command="load" file="$(arg params)"/>
      <param name="window" type="double" value="$(arg window)"/>
      <param name="name" type="str" value="$(arg name)"/>
      <param name="output" type="str" value="$(arg output)"/>
      <param name="stations_file" type="str" value="$(arg stations_file)"/>
      <param name="marker_ids" type="str" value="$(arg marker_ids)"/>
      <param name="centre_marker_id" type="int" value="$(arg centre_marker_id)"/>
      <param name="marker_size" type="double" value="$(arg marker_size)"/>
      <param name="dictionary" type="str" value="$(arg dictionary)"/>
      <param name="approach_distance" type="double" value="$(arg approach_distance)"/>
      <param name="target_distance" type="double" value="$(arg target_distance)"/>
      <param name="connector_offset" type="double" value="$(arg connector_offset)"/>
      <param name="face_width" type="double" value="$(arg face_width)"/>
      <param name="depth" type="double" value="$(arg depth)"/>
      <param name="height" type="double" value="$(arg height)"/>
      <param name="wall_gap" type="double" value="$(arg wall_gap)"/>
    </node>
  </group>
</launch>
