# Parameters of apriltag_ros_continuous_node (AprilRobotics/apriltag_ros 3.2) for this package's
# stations, loaded by launch/include/marker_detection.launch (detector:=apriltag_ros) into its
# private namespace; apriltag_relay turns its tag_detections into ar_pose_marker
# (docs/detectors.md). Not generated: apriltag_ros's own parameters. standalone_tags must list
# every marker of config/stations.yaml with its station's marker_size (m, the black square's
# side: apriltag_ros's tag size is the same edge), checked by test/unit/test_ros_launch_files.py;
# a station of your own needs its ids here too (or a file of your own: detector_params:=...).
tag_family: tag36h11    # the stations' dictionary DICT_APRILTAG_36h11
tag_threads: 1          # one core for detection, the other for the rest of the robot
tag_decimate: 1.0       # 1, no decimation: the 50 mm markers are small at 2 m
tag_blur: 0.0           # px, no Gaussian blur
tag_refine_edges: 1
tag_debug: 0
max_hamming_dist: 2     # bits, apriltag_ros's default
remove_duplicates: true # an id seen twice in one image is dropped (apriltag_relay drops it too)
publish_tf: false       # the docking core reads ar_pose_marker, not tf
publish_tag_detections_image: false
standalone_tags:
  [
    {id: 0, size: 0.05, name: room301_marker_0},
    {id: 1, size: 0.05, name: room301_marker_1},
    {id: 2, size: 0.05, name: room301_marker_2},
    {id: 3, size: 0.05, name: room301_middle_marker_3},
    {id: 4, size: 0.05, name: room301_middle_marker_4},
    {id: 5, size: 0.05, name: room301_middle_marker_5},
  ]
# No bundles: apriltag_relay relays single tags only (the docking core fuses a station's markers).
tag_bundles: []
