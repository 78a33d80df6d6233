# Parameters of nodes/preflight (private namespace; launch/leela_preflight.launch), the check of a
# running bring-up before docking (docs/preflight.md). Units: s, Hz, A; rates on ROS time (the
# simulated clock in simulation). Every name is checked at start-up: a misspelt or out-of-range
# one stops the node with its name (exit code 1). The expected rates are the robot's where this
# package configures its drivers, else the simulator's: set the ones of your drivers here.
#
# Generated from the parameter dataclasses by `python3 -m leela_docking.params.config_files --write`:
# change a default there, not here (leela_docking/params/config_files.py names the classes).

window: 3.0                    # s of wall time listening to the graph: 3 periods of the
                               #   slowest input (dock_connector's 1 Hz) and 2 diagnostics
rate_fraction: 0.5             # 1, a topic passes at this fraction of its expected rate or
                               #   more: a short window jitters, and the RPLidar A1 runs at
                               #   5.5-10 Hz; half the rate is a driver in trouble
max_age_periods: 3.0           # 1, a topic whose last message is older than this many
                               #   expected periods at the window's end is stale (the core's
                               #   endstop_max_age: 3 polls of the connector at 1 Hz)
max_stamp_age: 1.0             # s, header stamps all this far from
                               #   ROS time at their arrival are on another clock (the core's
                               #   camera_frame_max_age: an older frame counts as none)
max_tf_age: 0.5                # s, an older map -> base_link: not
                               #   localised (the core's localisation_max_age)
ping_timeout: 1.0              # s for a node's XML-RPC answer (a hung node gives none)
# Expected rates (Hz, on ROS time: the simulated clock in simulation), from the package's
# configs: the robot's where this package configures the driver, else the simulator's.
odom_rate: 10.0                # Hz, the docking core's step rate: it
                               #   reads the latest odometry each step (the simulator
                               #   sends 50 Hz; Leela's odometry node is the driver's)
scan_rate: 10.0                # Hz, the RPLidar A1's nominal (the simulator's); the real one
                               #   runs at 5.5-10 Hz
image_rate: 14.0               # Hz, cv_camera's in leela_docking_301.launch (the thesis'
                               #   webcam) and the simulated camera's
camera_info_rate: 14.0         # Hz, cv_camera sends one with each image
detections_rate: 14.0          # Hz, one ArMarkers per camera frame
endstop_rate: 1.0              # Hz, dock_connector's slow polling
                               #   (20 Hz while docking; the simulator's 20 Hz)
battery_rate: 1.0              # Hz, one battery_state per connector
                               #   frame (the simulator's 5 Hz)
# Topics (relative: under the robot's namespace with robot:=NAME).
odom_topic: odom
scan_topic: scan
image_topic: cv_camera/image_raw
camera_info_topic: cv_camera/camera_info
detections_topic: ar_pose_marker
endstop_topic: dock_endstop
battery_topic: battery_state
cmd_vel_topic: cmd_vel         # the motor driver's input
# false: no camera images to check (the simulation's camera:=fake: fake_marker stands in for
# the camera and the detector)
camera: true
# false: no dock_connector (the simulator publishes dock_endstop and battery_state): its
# check is skipped
connector: true
# Ask an idle marker_detector (detect: while_docking, no docking goal) to search during the
# window through its ~enable_detections service, and hand it back to automatic after: else an
# idle detector leaves the detections and the markers unchecked (a warning)
enable_detections: true
# Nodes (relative names).
core_node: leela_docking_core
lidar_node: lidarSafety
mux_node: mux_cmdvel
watchdog_node: cmd_vel_watchdog
standby_node: cmd_vel_standby
connector_node: dock_connector
# Frames (base_frame, camera_frame, laser_frame under the robot's tf_prefix). The camera's and
# the laser's are taken from the camera_info and scan messages when they arrive.
base_frame: base_link
map_frame: map
camera_frame: camera_optical_frame
laser_frame: laser
stations_file: ""              # "" = the core's ~stations_file, else this package's
charging_current_threshold: 0.1 # A into
                                #   the battery when docked (the core's threshold)
