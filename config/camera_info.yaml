# Calibration of the 720p USB webcam (SPEC 3: thesis camera_info.yaml), in the format that
# camera_calibration writes and camera_info_manager reads. Pixels; the distortion model is OpenCV's
# plumb_bob (k1, k2, p1, p2, k3). Horizontal field of view 2 atan(640 / fx) = 60.1 deg, vertical
# 2 atan(360 / fy) = 36.1 deg. Shared by the marker detector (through cv_camera's camera_info) and
# the simulator's camera_renderer, which renders images with exactly this K and D.
image_width: 1280
image_height: 720
camera_name: leela_webcam
camera_matrix:
  rows: 3
  cols: 3
  data: [1105.21, 0.0, 638.74, 0.0, 1104.12, 361.93, 0.0, 0.0, 1.0]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [0.0712, -0.1835, 0.00061, -0.00042, 0.0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
projection_matrix:
  rows: 3
  cols: 4
  data: [1098.37, 0.0, 638.12, 0.0, 0.0, 1099.84, 361.40, 0.0, 0.0, 0.0, 1.0, 0.0]
