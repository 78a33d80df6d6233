# bench/verify suite "robot": the robot as it is. Weak motors (config/simulation.yaml's default
# motor model), wide starts, starts beside the station with the room's wall near, both stations
# (the free-standing one from 1.5-2.5 m, the room's wall behind the robot), and starts where the
# free-standing station hides the wall station from view, handled as leela_dock does (its first
# docking goal from where the robot stands, then move_base to the approach point and again).
# Every figure below is in the unit its comment gives; the noise restates config/simulation.yaml
# (the simulation's defaults) so that this file alone says what was simulated.
name: robot
description: "weak motors; wide, beside-the-station, near-wall, both stations, 1.5-2.5 m, out-of-sight starts"
mode: dock                 # one docking goal from the start pose (groups may say dock_retry)
attempts: 5                # dock_retry groups: docking goals at most (leela_dock's attempts)
runs: 2000                 # default number of runs (bash bench/verify --runs N overrides)
seed: 20261223             # suite seed: run i draws from SeedSequence([seed, i])
time_limits:
  dock: 240.0              # s (simulated): a goal without a result by then is cancelled (PREEMPTED)
  navigation: 120.0        # s (simulated), a move_base goal of a dock_retry group
groups:
  - name: wide             # the wide suite's funnel in front of the wall station
    share: 0.30            # 1, fraction of the runs
    station: room301       # config/stations.yaml
    start:                 # in the station frame (x out of the face, y to its left)
      distance: {uniform: [0.4, 1.5]}     # m, base_link from the station origin
      bearing_deg: {uniform: [-60, 60]}   # deg, direction of the start off the face normal
      heading_deg: {uniform: [-30, 30]}   # deg, the robot's heading off facing the station origin
      facing_away: 0.10                   # 1, fraction of the starts turned by 180 deg
  - name: beside           # beside the wall station, 60-80 deg off its normal: the room's wall
    share: 0.20            #   (0.20 m behind the face) 0.3-0.45 m from base_link
    station: room301
    start:
      distance: {uniform: [0.45, 0.75]}   # m
      bearing_deg: {uniform: [60, 80]}    # deg (mirrored: either side)
      heading_deg: {uniform: [-30, 30]}   # deg
      facing_away: 0.10                   # 1
      mirrored: 0.5                       # 1, fraction of the starts on the other side of the normal
      clear_of_station: true              # the robot's turning circle clear of the station's body
  - name: middle_far       # the free-standing station from 1.5-2.5 m; near the room's far wall
    share: 0.20
    station: room301_middle
    start:
      distance: {uniform: [1.5, 2.5]}     # m (starts the room's walls would cut are drawn again)
      bearing_deg: {uniform: [-45, 45]}   # deg
      heading_deg: {uniform: [-20, 20]}   # deg
      facing_away: 0.0                    # 1
      clearance: 0.30                     # m from base_link to the nearest wall at least (the
                                          #   body's back 12 cm from it; nearer, in a corner, the
                                          #   robot has no room to move: APPROACH_BLOCKED)
  - name: middle_wide      # the wide funnel in front of the free-standing station
    share: 0.15
    station: room301_middle
    start:
      distance: {uniform: [0.4, 1.5]}     # m
      bearing_deg: {uniform: [-60, 60]}   # deg
      heading_deg: {uniform: [-30, 30]}   # deg
      facing_away: 0.10                   # 1
  - name: out_of_sight     # 1.8-2.5 m in front of the wall station with the free-standing one
    share: 0.15            #   between (its body from x 1.46 to 1.66 m): leela_dock's attempts
    station: room301
    mode: dock_retry
    start:
      distance: {uniform: [1.8, 2.5]}     # m (starts overlapping the other station are drawn again)
      bearing_deg: {uniform: [-5, 5]}     # deg
      heading_deg: {uniform: [-15, 15]}   # deg
      facing_away: 0.0                    # 1
noise:
  camera:                  # fake_marker's detection model (leela_docking/sim/fake_marker.py)
    position_noise_along: 0.004     # 1/m: sigma along the view ray = k d^2 (4 mm at 1 m)
    position_noise_lateral: 0.0015  # 1/m: sigma across the view ray = k d^2 (1.5 mm at 1 m)
    position_noise_floor: 0.001     # m, sigma added in quadrature at every distance
    rotation_noise_deg: 1.0         # deg, sigma about each marker axis at 0 m ...
    rotation_noise_deg_per_m: 3.0   # deg/m, ... plus this per metre
    dropout: 0.03                   # 1, probability that a visible marker is missed in a frame
    mount_yaw_error_deg: 0.5        # deg, sigma of the camera's yaw off its URDF mount (per run)
    mount_lateral_error: 0.002      # m, sigma of its sideways offset (per run)
  motor:                   # wheel slip on the executed velocity (odometry does not see it)
    linear_noise: 0.02              # 1, sigma of v as a fraction of |v|
    angular_noise: 0.02             # 1, sigma of w as a fraction of |w|
    angular_noise_per_speed: 0.02   # rad/s per m/s, extra sigma of w while driving
    deadband: 0.012                 # m/s per wheel: a turning wheel commanded slower stops
    breakaway_ratio: 1.3            # 1: a standing wheel starts at 1.3 x deadband (0.0156 m/s)
    gain_asymmetry: 0.02            # 1, sigma of each wheel's gain error (drawn per run)
    command_resolution: 0.002       # m/s per wheel, quantisation of the wheel commands
