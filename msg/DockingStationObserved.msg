# Where the docking core's markers (two or more, fresh) put its goal's station, placed in the map
# through the localisation (map -> base_link), and how far that is from the station's pose in the
# stations file. Published by leela_docking_core during a goal; lidarSafety's station mask follows
# it (within its station_follow_distance / station_follow_angle of the file's pose).
Header header              # frame_id: the map frame; stamp: the control period's time
string station             # the station's name in the stations file
geometry_msgs/Pose2D pose  # map_T_station: x, y (m), theta (rad) in header.frame_id
float64 offset_distance    # m, from the stations file pose (the localisation's error is in it)
float64 offset_angle       # rad, signed, from the file's heading
bool moved                 # beyond the core's station_moved_distance or station_moved_angle
