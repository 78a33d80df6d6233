# bench/calibrate_mount's cycles: what an operator runs to calibrate the camera's mount (docs/
# calibration.md). Each run docks from a start off the station's normal, stands charging and
# undocks, the session logged (leela_docking_core's ~session_log); the calibration reads the logs.
# Starts off the normal on both sides make the robot turn in front of the markers (which the
# sideways shift needs) and drive towards them (which the yaw needs). The camera's mount error is
# the bench's (--mount-yaw, --mount-lateral), the same for every cycle of a trial, as on one robot.
# Every figure is in the unit its comment gives; the noise restates config/simulation.yaml.
name: calibration
description: "dock, charge, undock from 0.8-1.4 m, 20-50 deg off the normal on either side"
mode: dock
runs: 10                   # cycles of one calibration (bench/calibrate_mount --cycles overrides)
seed: 20261224             # suite seed: run i draws from SeedSequence([seed, i])
charge_time: 2.0           # s standing in the station between dock and undock
time_limits:
  dock: 240.0              # s (simulated): a goal without a result by then is cancelled (PREEMPTED)
  undock: 60.0             # s (simulated)
groups:
  - name: off_normal
    share: 1.0             # 1, fraction of the runs
    station: room301       # config/stations.yaml
    mode: dock_undock      # dock from the start, charge, undock
    start:                 # in the station frame (x out of the face, y to its left)
      distance: {uniform: [0.8, 1.4]}     # m, base_link from the station origin
      bearing_deg: {uniform: [20, 50]}    # deg, direction of the start off the face normal
      heading_deg: {uniform: [-15, 15]}   # deg, the robot's heading off facing the station origin
      facing_away: 0.0                    # 1
      mirrored: 0.5                       # 1, fraction of the starts on the other side of the normal
noise:
  camera:                  # fake_marker's detection model (leela_docking/sim/fake_marker.py)
    position_noise_along: 0.004     # 1/m: sigma along the view ray = k d^2 (4 mm at 1 m)
    position_noise_lateral: 0.0015  # 1/m: sigma across the view ray = k d^2 (1.5 mm at 1 m)
    position_noise_floor: 0.001     # m, sigma added in quadrature at every distance
    rotation_noise_deg: 1.0         # deg, sigma about each marker axis at 0 m ...
    rotation_noise_deg_per_m: 3.0   # deg/m, ... plus this per metre
    dropout: 0.03                   # 1, probability that a visible marker is missed in a frame
  motor:                   # wheel slip on the executed velocity (odometry does not see it)
    linear_noise: 0.02              # 1, sigma of v as a fraction of |v|
    angular_noise: 0.02             # 1, sigma of w as a fraction of |w|
    angular_noise_per_speed: 0.02   # rad/s per m/s, extra sigma of w while driving
    deadband: 0.012                 # m/s per wheel: a turning wheel commanded slower stops
    breakaway_ratio: 1.3            # 1: a standing wheel starts at 1.3 x deadband (0.0156 m/s)
    gain_asymmetry: 0.02            # 1, sigma of each wheel's gain error (drawn per run)
    command_resolution: 0.002       # m/s per wheel, quantisation of the wheel commands
    odometry_turn_error: 0.015      # 1: odometry counts 1.5 % more turn than the body made (a
                                    #   wheel separation measured 1.5 % short): the estimate must
                                    #   not take it for a mount error
