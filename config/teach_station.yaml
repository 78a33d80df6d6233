# Parameters of nodes/teach_station (private namespace; launch/leela_teach_station.launch), which
# measures a new station's map pose and marker layout (docs/teach_station.md). Units: s, m, rad.
# The station's own description (name, marker ids, sizes, files) is given by the launch file's
# args, not here. Every name is checked at start-up: a misspelt or out-of-range one stops the node
# with its name (exit code 1).
#
# Generated from the parameter dataclasses by `python3 -m leela_docking.params.config_files --write`:
# change a default there, not here (leela_docking/params/config_files.py names the classes).

window: 3.0                    # s (ROS time) of camera frames collected: 42 frames at
                               #   the camera's 14 Hz, enough to average the noise
min_frames: 20                 # 1, fewer frames with every marker seen: refused (the
                               #   station is not in view, or badly lit)
max_scatter_xy: 0.01           # m, std of the per-frame x or y above this: refused (the
                               #   robot moved, or the markers are read too far away)
max_scatter_yaw: 0.035         # rad (2 deg), likewise for the per-frame yaw
max_marker_range: 1.5          # m, detections farther than this are left out: the
                               #   detector's noise grows as d^2 (1 m: < 1 cm)
tf_timeout: 0.5                # s (wall) to wait for map -> base_link at an image stamp
start_timeout: 10.0            # s (wall) to wait for the first camera frame
map_frame: map
base_frame: base_link
detections_topic: ar_pose_marker
