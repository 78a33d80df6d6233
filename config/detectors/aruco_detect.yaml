# Parameters of aruco_detect (UbiquityRobotics/fiducials 0.12, Noetic) for this package's
# stations, loaded by launch/include/marker_detection.launch (detector:=aruco_detect) into its
# private namespace; fiducial_relay turns its fiducial_transforms into ar_pose_marker
# (docs/detectors.md). Not generated: aruco_detect's own parameters, checked against
# config/stations.yaml by test/unit/test_ros_launch_files.py (and fiducial_len by fiducial_relay
# at start).
fiducial_len: 0.05         # m, the stations' marker_size (the black square's side)
dictionary: 20             # cv::aruco::DICT_APRILTAG_36h11, the stations' dictionary
do_pose_estimation: true
publish_images: false      # no annotated fiducial_images
vis_msgs: false            # fiducial_msgs/FiducialTransformArray, not vision_msgs
image_transport: raw       # cv_camera's raw images (aruco_detect reads the camera_info's distortion)
