#!/usr/bin/env python3
"""rostest node (camera_renderer.test): frames of the simulator's camera at the approach point."""
import sys
import threading
import unittest

import cv2
import numpy as np
import rospy
import rostest
import yaml
from sensor_msgs.msg import CameraInfo, Image

from leela_docking.ros.params import default_stations_file
from leela_docking.core.station import StationDatabase

WAIT = 30.0  # wall s


class CameraRendererTest(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        cls.images, cls.infos = [], []
        cls.lock = threading.Lock()
        cls.enough = threading.Event()

        def on_image(msg):
            with cls.lock:
                cls.images.append(msg)
                if len(cls.images) >= 5 and cls.infos:
                    cls.enough.set()

        def on_info(msg):
            with cls.lock:
                cls.infos.append(msg)

        cls.subs = [rospy.Subscriber("/cv_camera/image_raw", Image, on_image, queue_size=10),
                    rospy.Subscriber("/cv_camera/camera_info", CameraInfo, on_info, queue_size=10)]
        cls.got = cls.enough.wait(WAIT)

    def test_image_and_camera_info_are_consistent(self):
        self.assertTrue(self.got, "fewer than 5 images on /cv_camera/image_raw within %.0f s" % WAIT)
        with self.lock:
            images, infos = list(self.images), list(self.infos)
        info_stamps = {i.header.stamp for i in infos}
        for img in images:
            self.assertEqual(img.header.frame_id, "camera_optical_frame")
            self.assertEqual((img.width, img.height, img.encoding), (1280, 720, "bgr8"))
            self.assertEqual(img.step, 3 * img.width)
            self.assertEqual(len(img.data), img.step * img.height)
            self.assertGreater(img.header.stamp.to_sec(), 0.0, "stamped with sim time 0")
        stamps = [img.header.stamp for img in images]
        self.assertEqual(stamps, sorted(set(stamps)), "stamps not strictly increasing")
        self.assertTrue(any(s in info_stamps for s in stamps), "no CameraInfo shares an image's stamp")
        info = infos[-1]
        self.assertEqual(info.header.frame_id, "camera_optical_frame")
        self.assertEqual((info.width, info.height), (1280, 720))
        self.assertEqual(info.distortion_model, "plumb_bob")
        with open(rospy.get_param("/camera_renderer/camera_info_file") or self.calibration_file()) as f:
            calibration = yaml.safe_load(f)
        np.testing.assert_allclose(info.K, calibration["camera_matrix"]["data"])
        np.testing.assert_allclose(info.D, calibration["distortion_coefficients"]["data"])
        # Frame period in sim time: 1/14 s when rendering keeps up with real_time_factor;
        # on a loaded machine frames are dropped (rospy.Timer catches up), never sped up.
        period = np.diff([s.to_sec() for s in stamps]).mean()
        self.assertGreater(period, 1.0 / 14.0 - 0.02)
        self.assertLess(period, 0.5, "fewer than 2 frames per sim second")

    @staticmethod
    def calibration_file():
        import os
        import rospkg
        return os.path.join(rospkg.RosPack().get_path("leela_docking"), "config", "camera_info.yaml")

    def test_centre_marker_is_found_in_the_image(self):
        self.assertTrue(self.got, "no images")
        with self.lock:
            img = self.images[-1]
        pixels = np.frombuffer(img.data, np.uint8).reshape(img.height, img.width, 3)
        gray = cv2.cvtColor(pixels, cv2.COLOR_BGR2GRAY)
        self.assertGreater(gray.std(), 10.0, "a blank image")
        station = StationDatabase.from_yaml_file(default_stations_file()).get("room301")
        dictionary = cv2.aruco.getPredefinedDictionary(
            getattr(cv2.aruco, rospy.get_param("/camera_renderer/render/dictionary") or station.dictionary))
        corners, ids, _ = cv2.aruco.ArucoDetector(dictionary, cv2.aruco.DetectorParameters()).detectMarkers(gray)
        found = [] if ids is None else sorted(int(i) for i in np.ravel(ids))
        self.assertIn(station.centre_marker_id, found)
        self.assertEqual(found, sorted(station.marker_ids), "all three markers at the approach point")
        # The centre marker near the image centre (robot on the normal, facing the station).
        index = [int(i) for i in np.ravel(ids)].index(station.centre_marker_id)
        centre = np.asarray(corners[index]).reshape(4, 2).mean(axis=0)
        self.assertLess(abs(centre[0] - img.width / 2.0), 150.0)


if __name__ == "__main__":
    rospy.init_node("test_camera_renderer")
    rostest.rosrun("leela_docking", "camera_renderer_frames", CameraRendererTest, sys.argv)
