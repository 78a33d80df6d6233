# bench/verify suite "faults": the thesis' cycles (thesis.yaml's groups and timing)
# with the faults a real robot meets, each where it arises. Units on each line.
name: faults
description: "thesis cycles with dropped frames, blackouts, mount error, slip, move_base faults, false contacts, people, lidar silence"
mode: cycle
runs: 100
seed: 4242
charge_time: 5.0           # s standing in the station
time_limits:
  navigation: 120.0        # s (simulated) per move_base goal
  dock: 240.0              # s per docking goal
  undock: 60.0             # s per undock goal
groups:
  - name: station1_B
    share: 0.5
    station: room301
    far_points: room_first # config/rooms.yaml: room301's B
  - name: station2_DEF
    share: 0.5
    station: room301_middle  # Station 2, free-standing in the middle of the room
    far_points: room       # config/rooms.yaml: its D, E, F, one drawn per run
noise:
  camera:
    position_noise_along: 0.004     # 1/m, as thesis.yaml
    position_noise_lateral: 0.0015  # 1/m
    position_noise_floor: 0.001     # m
    rotation_noise_deg: 1.0         # deg
    rotation_noise_deg_per_m: 3.0   # deg/m
    dropout: 0.03                   # 1, per marker and frame (beside the frame drops below)
    mount_yaw_error_deg: 1.5        # deg, sigma of the camera's yaw off its mount: 3x thesis.yaml
                                    #   (a camera knocked off its calibration)
    mount_lateral_error: 0.005      # m, sigma of its sideways offset (2.5x)
  motor:                   # odometry slip: 2.5x thesis.yaml's (a smooth or dusty floor)
    linear_noise: 0.05              # 1, sigma of v as a fraction of |v|
    angular_noise: 0.05             # 1, sigma of w as a fraction of |w|
    angular_noise_per_speed: 0.05   # rad/s per m/s
    # Weak motors (simulation.yaml's figures): friction per wheel, gain errors per run, the board's step
    deadband: 0.012                 # m/s per wheel: a turning wheel commanded slower stops
    breakaway_ratio: 1.3            # 1: a standing wheel starts at 1.3 x deadband (0.0156 m/s)
    gain_asymmetry: 0.02            # 1, sigma of each wheel's gain error (drawn per run)
    command_resolution: 0.002       # m/s per wheel, quantisation of the wheel commands
  navigation:              # move_base's arrival errors of 15 cm
    position_sigma: 0.106           # m per axis: 15 cm radial RMS at the approach point
    yaw_sigma_deg: 4.0              # deg
    localisation_sigma: 0.05        # m per axis: amcl a little worse than usual (0.04) ...
    localisation_yaw_sigma_deg: 3.0 # deg ... (2): the map around the station is this far off
faults:
  camera_frame_drop: 0.3            # 1, probability that a camera frame never arrives
  blackout_rate: 0.05               # 1/s, detection blackouts (frames arrive with no markers) ...
  blackout_duration: 0.5            # s, ... each this long
  endstop_pulse_rate: 0.01          # 1/s, false endstop closures (the thesis' one false contact) ...
  endstop_pulse_duration: 1.0       # s, ... each this long
  crossing_probability: 0.3         # 1, a person crosses 0.6 m in front of the robot during a dock
  crossing_speed: 0.5               # m/s, walking across the path
  crossing_distance: 0.6            # m ahead of the robot
  lidar_silence_rate: 0.01          # 1/s, lidar silences (no scans) ...
  lidar_silence_duration: 1.0       # s, ... each this long
  navigation_failure: 0.04          # 1, probability that move_base aborts a goal (the thesis:
                                    #   3 of 100 runs lost to move_base)
