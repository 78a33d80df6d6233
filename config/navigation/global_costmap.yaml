global_costmap:
  global_frame: map
  robot_base_frame: base_link
  update_frequency: 2.0        # Hz
  publish_frequency: 1.0       # Hz
  static_map: true
  transform_tolerance: 0.5     # s
