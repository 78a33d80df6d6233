local_costmap:
  global_frame: odom
  robot_base_frame: base_link
  update_frequency: 5.0        # Hz
  publish_frequency: 2.0       # Hz
  static_map: false
  rolling_window: true
  width: 3.0                   # m
  height: 3.0                  # m
  resolution: 0.05             # m
  transform_tolerance: 0.5     # s
