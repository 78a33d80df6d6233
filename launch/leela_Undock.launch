<?xml version="1.0"?>
<!-- Leave the station (thesis 7.3.2): one undock goal, no retry. -->
<launch>
  <node pkg="leela_docking" type="leela_undock" name="leela_undock" output="screen" required="true"/>
</launch>
