# Parameters of leela_docking_testing (private namespace). Units: m, rad, s.
cycles: 3                      # dock -> charge -> undock cycles; 0 runs forever
far_points:                    # [x, y, yaw] in the map; several: one at random per cycle (triple)
  - [1.6, 0.4, 0.0]
charge_time: 5.0               # s standing in the station (thesis verification: 90 s)
seed: 0                        # random choice of the far point
station: room301
robot_connector_x: 0.18        # m, robot contact plates ahead of base_link
server_timeout: 60.0           # s to wait for move_base and leela_docking
move_base_timeout: 120.0       # s per move_base goal
docking_timeout: 240.0         # s per docking goal
