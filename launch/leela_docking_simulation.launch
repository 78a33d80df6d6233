<?xml version="1.0"?>
<!-- The whole system in simulation (thesis 7.3.2 leela_docking_simulation.launch), without Stage,
     amcl or move_base (SPEC 6): the simulated world, the docking nodes, the dock/charge/undock
     test loop and, unless headless, rviz. The simulator owns /clock and runs faster than real
     time (real_time_factor). With cycles > 0 the launch ends when the test loop has run them. -->
<launch>
  <arg name="headless" default="false"/>
  <arg name="rviz" default="$(eval not headless)"/>
  <!-- The test loop (leela_docking_testing). testing:=false leaves the robot to you: e.g.
       roslaunch leela_docking leela_Dock.launch, leela_Undock.launch, or rviz's 2D Nav Goal. -->
  <arg name="testing" default="true"/>
  <arg name="cycles" default="3"/>
  <!-- cycle, dock: one docking goal from the start, or dock_retry: then leela_dock's attempts -->
  <arg name="mode" default="cycle"/>
  <!-- dock_retry mode's docking goals at most, the goals' time limits (s); empty: config/testing.yaml's -->
  <arg name="attempts" default=""/>
  <arg name="move_base_timeout" default=""/>
  <arg name="docking_timeout" default=""/>
  <!-- The robot's start (map, m and rad); empty: the station's approach point. -->
  <arg name="x" default=""/>
  <arg name="y" default=""/>
  <arg name="yaw" default=""/>
  <!-- The simulation's and the docking core's parameter files (bench/verify's ROS runs write their own). -->
  <arg name="params_file" default="$(find leela_docking)/config/simulation.yaml"/>
  <arg name="docking_params" default="$(find leela_docking)/config/docking.yaml"/>
  <arg name="triple" default="false"/>          <!-- the station's three far points, one at random per cycle -->
  <arg name="far_points" default=""/>           <!-- [[x, y, yaw], ...] (map) instead -->
  <arg name="charge_time" default="5.0"/>       <!-- s (sim) standing in the station -->
  <!-- time: stand charge_time; full: until battery_state says full (config/testing.yaml) -->
  <arg name="charge_until" default="time"/>
  <arg name="initial_soc" default=""/>          <!-- battery at start, 0..1; empty: simulation.yaml's -->
  <arg name="guidance" default="graceful"/>
  <!-- true: the thesis' behaviour (config/docking_thesis.yaml: no blind legs, re-acquire turn or
       retries); with guidance:=2a the system the thesis measured. -->
  <arg name="thesis_behaviour" default="false"/>
  <arg name="camera" default="fake"/>           <!-- fake: fake_marker; rendered: images + marker_detector -->
  <!-- Rendering 1280x720 images at 14 Hz takes most of a core: the rendered camera runs slower. -->
  <arg name="real_time_factor" default="$(eval 4.0 if camera == 'fake' else 1.0)"/>
  <arg name="seed" default="0"/>
  <arg name="results_file" default=""/>         <!-- JSON: every cycle and the summary -->
  <arg name="results_jsonl" default=""/>        <!-- JSON lines: each cycle as a bench/verify record -->
  <arg name="stations_file" default="$(find leela_docking)/config/stations.yaml"/>
  <arg name="station" default="room301"/>
  <!-- The robot's namespace and tf prefix: the simulated robot and its nodes run in /<robot>/,
       its frames are <robot>/base_link, ... (as on a robot started with robot:=<robot>). -->
  <arg name="robot" default=""/>
  <!-- 1, or 2: two robots (leela1 at room301, leela2 at room301_middle) in one room, one simulator,
       one station manager (include/simulation_fleet.launch); robot, x, y, yaw, station, triple,
       far_points, mode and results_jsonl are then the fleet file's own. -->
  <arg name="robots" default="1"/>

  <param name="use_sim_time" value="true"/>

  <group if="$(eval int(robots) == 1)">
    <!-- The site's station manager (leela_Dock.launch without x, y, a asks it), on room 301's map. -->
    <include file="$(find leela_docking)/launch/station_manager.launch">
      <arg name="robots" value="$(eval '[' + (robot or 'leela') + ']')"/>
      <arg name="stations_file" value="$(arg stations_file)"/>
      <arg name="map_file" value="$(find leela_docking)/config/map/room301.yaml"/>
      <arg name="save_state" value="false"/>      <!-- a simulation starts afresh -->
    </include>

    <group ns="$(eval robot or '/')">
      <param name="tf_prefix" value="$(arg robot)" if="$(eval robot != '')"/>
      <include file="$(find leela_docking)/launch/include/simulation_world.launch">
        <arg name="real_time_factor" value="$(arg real_time_factor)"/>
        <arg name="seed" value="$(arg seed)"/>
        <arg name="x" value="$(arg x)"/>
        <arg name="y" value="$(arg y)"/>
        <arg name="yaw" value="$(arg yaw)"/>
        <arg name="params_file" value="$(arg params_file)"/>
        <arg name="initial_soc" value="$(arg initial_soc)"/>
        <arg name="stations_file" value="$(arg stations_file)"/>
        <arg name="initial_station" value="$(arg station)"/>
        <arg name="camera" value="$(arg camera)"/>
      </include>

      <include file="$(find leela_docking)/launch/include/leela_docking_nodes.launch">
        <arg name="stations_file" value="$(arg stations_file)"/>
        <arg name="station" value="$(arg station)"/>
        <arg name="guidance" value="$(arg guidance)"/>
        <arg name="thesis_behaviour" value="$(arg thesis_behaviour)"/>
        <arg name="docking_params" value="$(arg docking_params)"/>
        <!-- lidarSafety reads the simulated lidar; the simulator publishes dock_endstop itself. -->
        <arg name="lidar" value="true"/>
        <arg name="connector" value="false"/>
      </include>

      <!-- The test loop, as on the robot (leela_Docking_testing.launch); its records say "ros". -->
      <include file="$(find leela_docking)/launch/include/leela_docking_testing.launch" if="$(arg testing)">
        <arg name="triple" value="$(arg triple)"/>
        <arg name="far_points" value="$(arg far_points)"/>
        <arg name="cycles" value="$(arg cycles)"/>
        <arg name="mode" value="$(arg mode)"/>
        <arg name="attempts" value="$(arg attempts)"/>
        <arg name="move_base_timeout" value="$(arg move_base_timeout)"/>
        <arg name="docking_timeout" value="$(arg docking_timeout)"/>
        <arg name="charge_time" value="$(arg charge_time)"/>
        <arg name="charge_until" value="$(arg charge_until)"/>
        <arg name="seed" value="$(arg seed)"/>
        <arg name="results_file" value="$(arg results_file)"/>
        <arg name="results_jsonl" value="$(arg results_jsonl)"/>
        <arg name="record_source" value="ros"/>
        <arg name="stations_file" value="$(arg stations_file)"/>
        <arg name="station" value="$(arg station)"/>
      </include>
    </group>
  </group>

  <!-- Two robots, leela1 and leela2, each reserving its station through the station manager. -->
  <include file="$(find leela_docking)/launch/include/simulation_fleet.launch" if="$(eval int(robots) == 2)">
    <arg name="cycles" value="$(arg cycles)"/>
    <arg name="results_file" value="$(arg results_file)"/>
    <arg name="real_time_factor" value="$(arg real_time_factor)"/>
    <arg name="seed" value="$(arg seed)"/>
    <arg name="camera" value="$(arg camera)"/>
    <arg name="guidance" value="$(arg guidance)"/>
    <arg name="thesis_behaviour" value="$(arg thesis_behaviour)"/>
    <arg name="charge_time" value="$(arg charge_time)"/>
    <arg name="params_file" value="$(arg params_file)"/>
    <arg name="docking_params" value="$(arg docking_params)"/>
    <arg name="stations_file" value="$(arg stations_file)"/>
  </include>

  <node pkg="rviz" type="rviz" name="rviz" if="$(eval rviz and int(robots) == 1)"
        args="-d $(find leela_docking)/config/leela_docking.rviz"/>
  <node pkg="rviz" type="rviz" name="rviz" if="$(eval rviz and int(robots) == 2)"
        args="-d $(find leela_docking)/config/leela_docking_fleet.rviz"/>
</launch>
