# Parameters of leela_docking_testing (private namespace). Units: m, rad, s, V, A.
#
# Generated from the parameter dataclasses by `python3 -m leela_docking.params.config_files --write`:
# change a default there, not here (leela_docking/params/config_files.py names the classes).

cycles: 3                      # dock -> charge -> undock cycles; 0 runs forever
mode: cycle                    # cycle: far point, approach point, dock, charge, undock; dock: one
                               #   docking goal where the robot stands (bench/verify --ros runs);
                               #   dock_retry: that goal, then while it fails leela_dock's
                               #   attempts (move_base to the approach point, docking goal);
                               #   dock_undock: dock where the robot stands, charge, undock
attempts: 5                    # dock_retry: docking goals at most (leela_dock's attempts)
# The far points: [] takes the station's from the room (config/rooms.yaml: room301's B, and D,
# E, F of room301_middle), the first of them, or all with triple (one at random per cycle); a
# list of [x, y, yaw] (m, m, rad, map) here is used instead.
far_points: []
triple: false                  # all the room's far points of the station, not just its first
rooms_file: ""                 # "" = this package's config/rooms.yaml
room: ""                       # "" = its first room
# The charge step (4): "time" stands charge_time s in the station (the thesis' fixed timer);
# "full" waits for a full battery on battery_state, at most charge_timeout s: status FULL, or the
# charge current tapered to full_current or less at full_voltage or more (a CC-CV charger at the
# end of its constant-voltage phase). An unfinished charge is recorded; the robot undocks anyway.
charge_until: time             # time | full
charge_time: 5.0               # s standing in the station (thesis verification: 90 s)
charge_timeout: 28800.0        # s, longest wait for a full battery (from 20 %: ~6.5 h in simulation)
full_voltage: 13.4             # V, battery voltage at or above which ...
full_current: 0.2              # A, ... a charge current at or below this means full
seed: 0                        # random choice of the far point
station: room301
station_manager: ""            # "" = dock at station every cycle; else the station manager's
                               #   namespace (/station_manager): at the far point each cycle
                               #   reserves the best free station there for robot_name
robot_name: ""                 # the robot's name there; "" = its tf_prefix, else "leela"
# The alignment at contact uses the robot's plates from the URDF (connector_joint, robot_description).
server_timeout: 60.0           # s to wait for move_base and leela_docking
move_base_timeout: 120.0       # s per move_base goal
docking_timeout: 240.0         # s per docking goal
# Each cycle as a bench/verify run record, appended as one JSON line to results_jsonl (empty:
# none; relative paths are relative to the node's working directory, ROS_HOME under roslaunch).
# The record's alignment at contact is the ground truth's where base_pose_ground_truth is
# published (simulation), else the docking core's station estimate (tf odom -> station_estimate).
results_jsonl: ""
record_source: robot           # the records' source: robot | ros (the ROS simulation sets ros)
record_suite: thesis           # the protocol followed: a suite of config/verification/
record_group: ""               # its part (thesis: station1_B, station2_DEF); launch files set it
