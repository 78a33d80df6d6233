# Parameters of the relays from other marker detectors to ar_pose_marker (docs/detectors.md):
# nodes/apriltag_relay (apriltag_ros) and nodes/fiducial_relay (aruco_detect). Load at the
# namespace of the robot (the top-level key is the node's private namespace), like
# config/simulation.yaml. Marker ids and sizes come from stations_file (default: this package's
# config/stations.yaml). Every parameter is checked at start-up; a wrong or misspelt one stops the
# node with its name.
#
# Generated from the parameter dataclasses by `python3 -m leela_docking.params.config_files --write`:
# change a default there, not here (leela_docking/params/config_files.py names the classes).

apriltag_relay:
  # stations_file: set by the launch file (default: this package's config/stations.yaml)
  # Topics are relative: under a robot's namespace (robot:=leela2) they are /leela2/...
  input_topic: tag_detections    # apriltag_ros/AprilTagDetectionArray
                                 #   (apriltag_ros_continuous_node)
  output_topic: ar_pose_marker   # leela_docking/ArMarkers, what leela_docking_core reads
  camera_frame: ""               # frame_id of the output; "" = the detection's own (the
                                 #   image's; else put under the robot's tf_prefix)
  # The marker sheet (leela_docking.tools.marker_sheet) prints OpenCV's images, which are the official
  # AprilTag images turned by 180 deg: apriltag_ros then reports every tag turned by 180 deg
  # about its normal, undone here. True for tags printed from the AprilTag library's images.
  official_apriltag_images: false # markers printed from the AprilTag library's images
  # apriltag_ros scales each pose by the size its standalone_tags give the id; a size other
  # than the station's (config/stations.yaml: marker_size) scales the distance as wrongly.
  size_tolerance: 0.001          # m, a tag size further from its station's is dropped
  max_view_angle_deg: 85.0       # deg, a marker face turned further from the camera
                                 #   (normal vs line of sight) is dropped: no detector
                                 #   reads one, a wrong frame convention gives ~180
  warn_period: 5.0               # s, a repeated warning (dropped detections) at most this often

fiducial_relay:
  # stations_file: set by the launch file (default: this package's config/stations.yaml)
  # Topics are relative: under a robot's namespace (robot:=leela2) they are /leela2/...
  input_topic: fiducial_transforms # fiducial_msgs/FiducialTransformArray (aruco_detect)
  output_topic: ar_pose_marker   # leela_docking/ArMarkers, what leela_docking_core reads
  camera_frame: ""               # frame_id of the output; "" = the message's (aruco_detect:
                                 #   the camera_info's; else put under the robot's tf_prefix)
  # aruco_detect detects with OpenCV, whose AprilTag images the marker sheet prints. True for
  # AprilTag-family markers printed from the AprilTag library's images (turned by 180 deg).
  official_apriltag_images: false # markers printed from the AprilTag library's images
  # The message carries no size: aruco_detect's own parameter is checked at start against every
  # station's marker_size (a different size scales every distance); "" = not checked.
  fiducial_len_param: aruco_detect/fiducial_len # m, aruco_detect's marker side
  size_tolerance: 0.001          # m, a fiducial_len further from a station's stops the node
  max_reprojection_error: 2.0    # px RMS, confidence 0 here, 100 at 0 (aruco_detect's
                                 #   image_error is its square)
  max_view_angle_deg: 85.0       # deg, a marker face turned further from the camera
                                 #   (normal vs line of sight) is dropped: no detector
                                 #   reads one, a wrong frame convention gives ~180
  warn_period: 5.0               # s, a repeated warning (dropped detections) at most this often
