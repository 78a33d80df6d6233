# bench/verify suite "wide": docking goals started with no move_base leg, from anywhere
# in front of the station where it can be in view. Every figure below is in the unit its comment
# gives; the noise sections restate config/simulation.yaml's figures (the simulation's defaults)
# so that this file alone says what was simulated.
name: wide
description: "dock goals from 0.4-1.5 m, +-60 deg off the normal, heading +-30 deg, 10 % facing away"
mode: dock                 # one docking goal from the start pose; no move_base, no undock
runs: 500                  # default number of runs (bash bench/verify --runs N overrides)
seed: 20261215             # suite seed: run i draws from SeedSequence([seed, i])
time_limits:
  dock: 240.0              # s (simulated): a goal without a result by then is cancelled (PREEMPTED)
groups:
  - name: wide
    share: 1.0             # 1, fraction of the runs
    station: room301       # config/stations.yaml
    start:                 # in the station frame (x out of the face, y to its left)
      distance: {uniform: [0.4, 1.5]}     # m, base_link from the station origin (the centre
                                          #   marker's foot, in the face)
      bearing_deg: {uniform: [-60, 60]}   # deg, direction of the start off the face normal
      heading_deg: {uniform: [-30, 30]}   # deg, the robot's heading off facing the station origin
      facing_away: 0.10                   # 1, fraction of the starts turned by 180 deg (the
                                          #   robot must search for the station first)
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
