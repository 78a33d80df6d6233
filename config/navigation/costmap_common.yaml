# Costmap settings shared by move_base's global and local costmaps (loaded into both).
footprint: [[0.18, 0.14], [0.18, -0.14], [-0.18, -0.14], [-0.18, 0.14]]   # m, the 36 x 28 cm body
inflation_radius: 0.25         # m
obstacle_range: 2.5            # m, lidar returns closer than this mark obstacles
raytrace_range: 3.0            # m
observation_sources: scan
scan: {sensor_frame: laser, data_type: LaserScan, topic: scan, marking: true, clearing: true}
