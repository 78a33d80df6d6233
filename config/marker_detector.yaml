# Parameters of nodes/marker_detector (the camera detector that replaces ar_track_alvar; SPEC 3, 6).
# Loaded into the node's private namespace. Marker ids, positions and size come from stations_file
# (default: this package's config/stations.yaml) and are not repeated here. Every parameter is
# checked at start-up; a wrong or misspelt one stops the node with its name.
#
# Generated from the parameter dataclasses by `python3 -m leela_docking.params.config_files --write`:
# change a default there, not here (leela_docking/params/config_files.py names the classes).

# stations_file: set by the launch file (default: this package's config/stations.yaml)
# Topics are relative: under a robot's namespace (robot:=leela2) they are /leela2/cv_camera/...
image_topic: cv_camera/image_raw # sensor_msgs/Image (cv_camera, thesis 7.2)
camera_info_topic: cv_camera/camera_info # sensor_msgs/CameraInfo (calibration, thesis 6.1.2)
output_topic: ar_pose_marker   # leela_docking/ArMarkers, what fake_marker also publishes
camera_frame: ""               # frame_id of the output; "" = the image's header.frame_id (else put
                               #   under the robot's tf_prefix, as the tf frames below)
station_frame_prefix: station_ # tf child frame = prefix + station name + suffix,
station_frame_suffix: _detected #   e.g. station_room301_detected, parent = the camera frame
publish_tf: true
warn_period: 5.0               # s, a repeated warning (dropped frames, markers) at most this often

# while_docking: search frames only while the docking action has a goal that needs them (and
# hold_time after), or while enable_detections is on; idle otherwise (no conversion, no search,
# nothing on ar_pose_marker, /diagnostics says why). The robot's default: the docking core is
# the detector's one consumer, and a robot spends most of its day not docking, while 14 Hz
# of 1280x720 searches take 0.21-0.25 of a core here (bash bench/detector_idle; more on the
# thesis' Jetson TK1, whose cores are slower). always: every frame, as before (rviz or
# recording without a goal; a detector without a docking core).
detect: while_docking          # always | while_docking
docking_action: leela_docking  # the docking action's namespace (relative, as the
                               #   core's server): <it>/status and <it>/goal are watched
hold_time: 5.0                 # s, searching goes on this long after the last status
                               #   listing a goal PENDING, ACTIVE or PREEMPTING (or
                               #   the last goal message): a retry or the next goal
                               #   within it finds the detector searching, its track alive
status_timeout: 2.0            # s, a status topic silent this long (10 of actionlib's
                               #   5 Hz messages: the core dead or hung) disables

# Idle, rospy still reads and deserialises every 2.7 MB frame it is subscribed to: measured
# (bash bench/detector_idle, 14 Hz 1280x720 bgr8, 2 cores) 0.07-0.09 CPU s per s dropping
# each frame at the callback's top, 0.002 s/s without the subscription; always, no marker in
# view: 0.21-0.25 s/s. A goal message subscribes again at once: the first detection came
# 0.06-0.12 s after the goal was sent (0.05-0.09 s subscribed; a frame every 0.07 s).
unsubscribe_idle: true         # drop the image subscription while idle

detector:
  # Chosen by measurement (synthetic 1280x720 renders, 60 deg HFOV, blur 0.8 px, noise 3 grey
  # levels, bearing +-20 deg, one core): a 50 mm marker is detected >= 90 % of the time up to
  # 3.25 m with DICT_APRILTAG_36h11 and 2.75 m with DICT_4X4_50 (Alvar, Table 6.3: 2.5 m); no
  # false detection of either on 60 noise / clutter / random-grid images; same time per frame.
  # 36h11's minimum Hamming distance of 11 (4x4_50: 4) makes a misread id far less likely.
  # The family itself is the station's (config/stations.yaml: dictionary); a name here overrides
  # it for experiments.
  dictionary: ""                 # cv2.aruco dictionary; "" = the stations' own (stations.yaml)
  # subpix: joint station yaw error 0.38 deg rms at 0.5-1 m (100 views), single marker 0.9 deg;
  # apriltag 0.32 deg joint but 4.1 deg single marker and ~30x slower; contour 1.1; none 0.8 deg.
  # edges (subpix, then lines fitted to the black square's four outer edges on undistorted
  # points, intersected): corner error against the simulator's true corners 0.165 px median
  # (subpix 0.358) on 34 rendered frames at 0.3-1 m; bash bench/detector (300 frames): joint
  # yaw error 0.044 deg median (subpix 0.101, AprilTag 3 library 0.066), position 0.66 mm
  # (0.88, 0.69); 3.98 ms per frame (subpix 3.25), 7.5x faster than AprilTag 3 (decimate 2).
  corner_refinement: edges       # none | subpix | contour | apriltag | edges
  # Print the markers with OpenCV (cv2.aruco.generateImageMarker). OpenCV's 36h11 images are the
  # official AprilTag images turned by 180 deg: for tags printed from the official images set
  # official_apriltag_images: true (else every pose is turned 180 deg about the marker normal).
  official_apriltag_images: false # markers printed from the AprilTag library's images
  border_margin: 3.0             # px, a corner this close to the image border drops the marker
  # 2.5 sides: a neighbour missed by the coarse pass (markers 2 sides apart, centre to centre)
  # still lies wholly inside the ROI.
  roi_margin: 2.5                # marker sides added around the last detection's bounding box
  roi_min_margin: 24.0           # px, the least margin of the ROI
  full_search_period: 15         # frames, a full-frame search at least this often
                                 #   (0.5 s at 30 fps)
  full_search_downscale: 0.5     # 1, a full search first runs on the image scaled by this
  roi_threshold_window: 7        # px (odd), the ROI search's one adaptive-threshold window
  # IPPE's two planar solutions: the best is accepted when err_best / err_second < ambiguity_ratio,
  # or when the two rotations are within ambiguity_max_angle_deg (a frontal view); otherwise the
  # one within consistency_angle_deg of a reference (the station's joint pose, or its pose in the
  # previous frame no older than track_timeout), otherwise the marker is dropped.
  ambiguity_ratio: 0.2           # 1, the gate for one marker (4 corners)
  # The joint solve over >= 8 corners separates its two solutions better: in 103 ambiguous-looking
  # views at 1-3 m (solutions > 3 deg apart) the best one was never the wrong one below a ratio
  # of 0.7 (56 views); 0.5 keeps a margin.
  joint_ambiguity_ratio: 0.5     # 1, the same gate for the joint solve (>= 2 markers,
                                 #   8-12 corners)
  ambiguity_max_angle_deg: 3.0   # deg, ambiguous solutions this close: take the best
  consistency_angle_deg: 25.0    # deg, tie-break by a reference rotation within this
  track_timeout: 0.5             # s, the previous station pose serves as reference this long
  max_reprojection_error: 2.0    # px RMS, a worse single or joint pose is dropped
  # Upright prior (the station stands upright, the camera is mounted nearly level): of two
  # ambiguous solutions the one whose station up axis is within upright_max_tilt_deg of the
  # camera's up (-y optical), when exactly one is; when both are (a far frontal view: the pitch
  # mirror about the line of sight, tilted +-t around the truth) and their headings agree within
  # ambiguity_max_angle_deg, the levelled solution (held upright, their heading, translation
  # fitted). Straight on at 1.5-2.5 m, no previous frame (100 frames, simulator renders): station
  # pose output 86 % -> 100 %, centre marker alone 11 % -> 100 %, |yaw error| median 0.49 ->
  # 0.51 deg, max 4.9 -> 4.3 deg. Set false on a camera that is not level.
  upright_prior: true            # resolve the two planar solutions by the station's up axis
  upright_max_tilt_deg: 15.0     # deg, the station's z axis this close to the camera's up (-y)
