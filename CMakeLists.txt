cmake_minimum_required(VERSION 3.0.2)
project(leela_docking)

# Python-only package: the build generates the action and message modules and installs the
# Python package, the nodes, the launch files and the configuration.
find_package(catkin REQUIRED COMPONENTS
  actionlib_msgs
  geometry_msgs
  message_generation
  std_msgs
)

catkin_python_setup()

add_message_files(
  FILES
  ArMarker.msg
  ArMarkers.msg
  DockingStationObserved.msg
  StationReservation.msg
  StationReservations.msg
)

add_service_files(
  FILES
  ReserveStation.srv
  SetStationEnabled.srv
  StationLease.srv
)

add_action_files(
  FILES
  leela_docking.action
)

generate_messages(
  DEPENDENCIES
  actionlib_msgs
  geometry_msgs
  std_msgs
)

catkin_package(
  CATKIN_DEPENDS actionlib_msgs geometry_msgs message_runtime std_msgs
)

# One executable per node; listed by name (no glob) so a missing node fails the configure step.
catkin_install_python(
  PROGRAMS
    nodes/leela_docking_core
    nodes/leela_dock
    nodes/leela_undock
    nodes/leela_docking_testing
    nodes/fake_marker
    nodes/marker_detector
    nodes/leela_simulator
    nodes/fake_move_base
    nodes/camera_renderer
    nodes/dock_connector
    nodes/dock_connector_emulator
    nodes/lidarSubscriber
    nodes/cmd_vel_watchdog
    nodes/cmd_vel_standby
    nodes/station_manager
    nodes/leela_docking_fleet_report
    nodes/check_camera
    nodes/teach_station
    nodes/preflight
    nodes/apriltag_relay
    nodes/fiducial_relay
    nodes/calibrate_camera_mount
    nodes/robot_description
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION}
)

install(
  DIRECTORY config launch
  DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION}
)

if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  file(GLOB _rostests RELATIVE ${PROJECT_SOURCE_DIR} test/integration/*.test)
  foreach(_test ${_rostests})
    add_rostest(${_test})
  endforeach()
endif()
