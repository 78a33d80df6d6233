# move_base for Leela (weak motors: modest speeds and accelerations). It brings the robot to the
# station's approach point with the 5-10 cm / < 5 deg error the docking core is made for.
base_global_planner: navfn/NavfnROS
base_local_planner: base_local_planner/TrajectoryPlannerROS
controller_frequency: 10.0     # Hz
planner_frequency: 1.0         # Hz
recovery_behavior_enabled: true
TrajectoryPlannerROS:
  max_vel_x: 0.35              # m/s
  min_vel_x: 0.05              # m/s
  max_vel_theta: 1.0           # rad/s
  min_in_place_vel_theta: 0.3  # rad/s
  acc_lim_x: 0.5               # m/s^2
  acc_lim_theta: 1.5           # rad/s^2
  holonomic_robot: false
  xy_goal_tolerance: 0.07      # m
  yaw_goal_tolerance: 0.08     # rad
  sim_time: 1.5                # s
  meter_scoring: true
