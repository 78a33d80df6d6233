# bench/verify suite "moved": docking goals to a station that stands off its stations file pose
# (bumped or moved since the file was written; the robot reads the file and does not know). The
# markers guide the robot; the core says how far off the station was (diagnostics, the result's
# message) and lidarSafety's station mask follows the markers' pose during the goal, so the moved
# body does not block its own approach. Starts as move_base leaves the robot near the file's
# approach point. Every figure below is in the unit its comment gives; the noise sections restate
# config/simulation.yaml's figures.
name: moved
description: "dock goals from 0.5-1.3 m, +-30 deg, to a station moved up to 10 cm and 5 deg from its file pose"
mode: dock                 # one docking goal from the start pose; no move_base, no undock
runs: 300                  # default number of runs (bash bench/verify --runs N overrides)
seed: 20261223             # suite seed: run i draws from SeedSequence([seed, i])
time_limits:
  dock: 240.0              # s (simulated): a goal without a result by then is cancelled (PREEMPTED)
groups:
  - name: wall_station
    share: 0.5             # 1, fraction of the runs
    station: room301       # config/stations.yaml: against the wall
    station_moved:         # where the world's station stands, in its own frame (x out of the face)
      dx: {uniform: [-0.05, 0.05]}      # m: pushed back or pulled out
      dy: {uniform: [-0.10, 0.10]}      # m: slid along the wall
      dyaw_deg: {uniform: [-5, 5]}      # deg: turned
    start: &start          # in the station frame of the stations file (x out of the face, y to its left)
      distance: {uniform: [0.5, 1.3]}   # m, base_link from the file's station origin
      bearing_deg: {uniform: [-30, 30]} # deg, direction of the start off the file's face normal
      heading_deg: {uniform: [-20, 20]} # deg, the robot's heading off facing the file's station origin
  - name: middle_station
    share: 0.5
    station: room301_middle # free-standing in the room: moved either way
    station_moved:
      dx: {uniform: [-0.10, 0.10]}
      dy: {uniform: [-0.10, 0.10]}
      dyaw_deg: {uniform: [-5, 5]}
    start: *start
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
    # Weak motors (simulation.yaml's figures): friction per wheel, gain errors per run, the board's step
    deadband: 0.012                 # m/s per wheel: a turning wheel commanded slower stops
    breakaway_ratio: 1.3            # 1: a standing wheel starts at 1.3 x deadband (0.0156 m/s)
    gain_asymmetry: 0.02            # 1, sigma of each wheel's gain error (drawn per run)
    command_resolution: 0.002       # m/s per wheel, quantisation of the wheel commands
