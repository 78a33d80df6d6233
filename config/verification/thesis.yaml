# bench/verify suite "thesis": the thesis' verification protocol (SPEC 5, thesis 8.3):
# 50 runs at Station 1 (room301, against the wall) from its far point B and 50 at Station 2 from
# the far points D, E and F, each the full cycle of leela_docking_testing: move_base to the
# approach point, dock, charge, undock. A run succeeds only if every step does (the thesis counted
# move_base's failures too: 95/100 on the real robot). Units on each line.
name: thesis
description: "full cycles: Station 1 from B, Station 2 from D, E, F (thesis 8.3)"
mode: cycle
runs: 100                  # 1, default number of runs (50 per group)
seed: 2019                 # suite seed: run i draws from SeedSequence([seed, i])
charge_time: 5.0           # s standing in the station (the thesis: 90 s; the charge itself is
                           #   not what is verified, and 5 s shows the charging current)
time_limits:
  navigation: 120.0        # s (simulated) per move_base goal (testing.yaml move_base_timeout)
  dock: 240.0              # s per docking goal (testing.yaml docking_timeout)
  undock: 60.0             # s per undock goal
groups:
  - name: station1_B
    share: 0.5             # 1, fraction of the runs
    station: room301
    far_points: room_first # config/rooms.yaml: room301's first far point, B (set 1)
  - name: station2_DEF
    share: 0.5
    station: room301_middle  # Station 2, free-standing in the middle of the room
    far_points: room       # config/rooms.yaml: its D, E, F, one drawn per run
noise:
  camera:                  # the thesis' measured detection (6.1.5: < 1 cm under 1 m; 6.2.3)
    position_noise_along: 0.004     # 1/m: sigma along the view ray = k d^2 (4 mm at 1 m)
    position_noise_lateral: 0.0015  # 1/m: sigma across the view ray = k d^2 (1.5 mm at 1 m)
    position_noise_floor: 0.001     # m, sigma added in quadrature at every distance
    rotation_noise_deg: 1.0         # deg, sigma about each marker axis at 0 m ...
    rotation_noise_deg_per_m: 3.0   # deg/m, ... plus this per metre
    dropout: 0.03                   # 1, probability that a visible marker is missed in a frame
    mount_yaw_error_deg: 0.5        # deg, sigma of the camera's yaw off its URDF mount (per run)
    mount_lateral_error: 0.002      # m, sigma of its sideways offset (per run)
  motor:
    linear_noise: 0.02              # 1, sigma of v as a fraction of |v| (wheel slip)
    angular_noise: 0.02             # 1, sigma of w as a fraction of |w|
    angular_noise_per_speed: 0.02   # rad/s per m/s, extra sigma of w while driving
    # Weak motors (simulation.yaml's figures): friction per wheel, gain errors per run, the board's step
    deadband: 0.012                 # m/s per wheel: a turning wheel commanded slower stops
    breakaway_ratio: 1.3            # 1: a standing wheel starts at 1.3 x deadband (0.0156 m/s)
    gain_asymmetry: 0.02            # 1, sigma of each wheel's gain error (drawn per run)
    command_resolution: 0.002       # m/s per wheel, quantisation of the wheel commands
  navigation:              # move_base's imprecision at the approach point (thesis 7.3.3: 5-10 cm, < 5 deg)
    position_sigma: 0.04            # m, sigma of the aim offset per axis (radial mean 5 cm)
    yaw_sigma_deg: 2.0              # deg, sigma of the aim offset in yaw
