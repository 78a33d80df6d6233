# amcl (ROS navigation) for Leela: differential drive, RPLidar A1 (range 0.15-12 m).
# initial_pose_x/y/a are set by leela_docking_301.launch (the robot starts in the station).
odom_model_type: diff-corrected
odom_frame_id: odom
base_frame_id: base_link
global_frame_id: map
min_particles: 300
max_particles: 2000
update_min_d: 0.05            # m travelled before a filter update
update_min_a: 0.1             # rad turned before a filter update
laser_model_type: likelihood_field
laser_max_beams: 120
laser_min_range: 0.15         # m
laser_max_range: 8.0          # m
odom_alpha1: 0.1
odom_alpha2: 0.1
odom_alpha3: 0.1
odom_alpha4: 0.1
initial_cov_xx: 0.0025        # m^2: the station position is known to ~5 cm
initial_cov_yy: 0.0025        # m^2
initial_cov_aa: 0.01          # rad^2
transform_tolerance: 0.3      # s
