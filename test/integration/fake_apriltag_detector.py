#!/usr/bin/env python3
"""Test node: what apriltag_ros would publish for the markers fake_marker sees, so the docking
core docks in the simulation through apriltag_relay (docking_apriltag.test).

Subscribes: fake_marker/markers (leela_docking/ArMarkers: fake_marker's ar_pose_marker, remapped).
Publishes: tag_detections (apriltag_ros/AprilTagDetectionArray): one array per camera frame,
each marker a standalone tag of its station's marker_size, its pose in apriltag_ros's convention
for tags printed from OpenCV's pictures (the marker sheet's): turned by 180 deg about the normal.
"""
import rospy
from apriltag_ros.msg import AprilTagDetection, AprilTagDetectionArray

from leela_docking.camera.relay_conventions import APRILTAG_ROS_OFFICIAL_IMAGES, RelayRules
from leela_docking.msg import ArMarkers
from leela_docking.ros.detector_relays import apriltag_array_from_markers
from leela_docking.ros.params import load_stations


def main() -> None:
    rospy.init_node("fake_apriltag_detector")
    stations = load_stations("~stations_file")
    rules = RelayRules(APRILTAG_ROS_OFFICIAL_IMAGES, printed_official_images=False)
    pub = rospy.Publisher("tag_detections", AprilTagDetectionArray, queue_size=10)

    def on_markers(msg: ArMarkers) -> None:
        pub.publish(apriltag_array_from_markers(msg, stations, rules, AprilTagDetectionArray,
                                                AprilTagDetection))
    rospy.Subscriber("fake_marker/markers", ArMarkers, on_markers, queue_size=10)
    rospy.spin()


if __name__ == "__main__":
    main()
