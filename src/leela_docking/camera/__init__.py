"""The camera pipeline of the robot: camera images -> the stations' markers and poses.

- ``model``:    the camera (calibration, intrinsics, lens distortion, projection), shared with
                the simulator's renderer (sim/render);
- ``images``:   raw sensor_msgs/Image bytes -> the grey image;
- ``pnp``:      planar PnP of markers and stations, and its two-solution ambiguity;
- ``corners``:  sub-pixel corners from the markers' edges;
- ``detector``: ``MarkerDetector`` (search, tracking, poses), its parameters, and what
                nodes/marker_detector publishes of a frame (``published_markers``).
- ``check``:    the intrinsics check of nodes/check_camera (camera_info against images and
                a marker at a measured distance; docs/calibration.md).

These modules import OpenCV (cv2); the docking core does not need them.
"""
