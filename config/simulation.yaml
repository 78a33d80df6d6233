# Parameters of the simulation stand-ins (SPEC 6): leela_simulator, fake_marker, fake_move_base.
# Loaded by launch/include/simulation_world.launch into each node's private namespace. Every
# parameter is checked at start-up; a wrong or misspelt one stops the node with its name.
# Units are given on each line; "sim s" is simulated time (the /clock the simulator publishes).
#
# Generated from the parameter dataclasses by `python3 -m leela_docking.params.config_files --write`:
# change a default there, not here (leela_docking/params/config_files.py names the classes).

leela_simulator:
  # stations_file: set by the launch file (default: this package's config/stations.yaml)
  # initial_station: name of the station whose approach point is the initial pose (default: the
  #   first one in stations_file). initial_x, initial_y (m, map) and initial_yaw (rad, map)
  #   override it when given (the launch file passes its x, y, yaw args when they are not empty).
  # rooms_file, room: the room the robot and the stations are in (default: this package's
  #   config/rooms.yaml, its first room), checked against the stations at start.
  sim_step: 0.02                 # sim s, physics step
  real_time_factor: 4.0          # 1, sim seconds per wall second (at most: a busy machine slows it)
  odom_rate: 50.0                # Hz (sim), /odom, /base_pose_ground_truth and tf
  endstop_rate: 20.0             # Hz (sim), /dock_endstop
  seed: 0                        # 1, random seed of the motor noise
  map_frame: map
  odom_frame: odom
  base_frame: base_link
  scan_rate: 10.0                # Hz (sim), /scan of the simulated RPLidar A1 (0 = no lidar)
  laser_frame: laser             # frame_id of /scan; its mounting in base_frame is read once from
                                 #   /robot_description (config/leela.urdf: laser_joint)
  battery_rate: 5.0              # Hz (sim), /battery_state (sensor_msgs/BatteryState; 0 = none)
  battery_frame: base_link       # frame_id of /battery_state (as dock_connector's battery_frame)
  charger_enabled: true          # the station's charger delivers at contact (at start; the topic
                                 #   simulator/charger_enabled, std_msgs/Bool, changes it at run time)
  motor:
    time_constant: 0.15            # s, first-order lag of the executed v and w (0 = none)
    max_linear_speed: 0.6          # m/s, |v| limit
    max_angular_speed: 2.0         # rad/s, |w| limit
    max_linear_acceleration: 1.0   # m/s^2, |dv/dt| limit
    max_angular_acceleration: 4.0  # rad/s^2, |dw/dt| limit
    # Slip noise on the executed velocity (the ground truth); odometry does not see it, and
    # map->odom absorbs the drift (perfect localization). A robot standing still does not drift.
    linear_noise: 0.02             # 1, sigma of the executed v as a fraction of |v|
    angular_noise: 0.02            # 1, sigma of the executed w as a fraction of |w|
    angular_noise_per_speed: 0.02  # rad/s per m/s, extra sigma of w while driving
    # Weak motors, imprecise at very low speed (thesis): the default is a weak robot, not a
    # perfect one. deadband, gain_asymmetry and command_resolution all 0 give motors that execute
    # any command exactly, however small.
    wheel_separation: 0.24         # m between the two drive wheels: not measured; Leela's
                                   #   body is 0.28 m wide, so 0.24 is a fair estimate
    deadband: 0.012                # m/s per wheel, kinetic friction: a turning wheel
                                   #   commanded slower than this stops (0 = none). The
                                   #   thesis' search turn in place at 0.15 rad/s works on
                                   #   Leela; it asks each wheel for 0.15 x 0.12 = 0.018
                                   #   m/s, so Leela's breakaway is below that: 0.012 x
                                   #   breakaway_ratio 1.3 = 0.0156 m/s, which a slower
                                   #   search (0.10 rad/s: 0.012 m/s) does not start
    breakaway_ratio: 1.3           # 1 (>= 1), static friction: a STANDING wheel starts only
                                   #   when commanded at least breakaway_ratio x deadband;
                                   #   an estimate: static friction 30 % above kinetic
    gain_asymmetry: 0.02           # 1, sigma of each wheel's gain error e, drawn once per
                                   #   run from its seed: the wheel turns at (1 + e) x its
                                   #   command, so a straight command drives an arc. An
                                   #   estimate: two motors and wheels of one type differ
                                   #   by a few %
    command_resolution: 0.002      # m/s per wheel, the motor board quantises each wheel's
                                   #   command to the nearest multiple of this (0 = exact).
                                   #   An estimate (the board's step is not documented),
                                   #   small against the deadband
    odometry_turn_error: 0.0       # 1, odometry counts each turn (1 + this) times what the
                                   #   body turned: a wheel separation measured that
                                   #   fraction off (0 = exact; amcl corrects the drift on
                                   #   the robot, the camera mount calibration estimates it)
  battery:
    # The 12 V 7.2 Ah lead-acid battery (thesis 5.1) and the station's CC-CV charger
    # (leela_docking/sim/battery.py): open-circuit voltage linear in the state of charge (soc),
    # V = E(soc) + I * R while discharging, + I * polarization / (1 - soc + 0.01) more while
    # charging; the charger feeds the robot's load and the battery, at most charge_current, until
    # the voltage reaches charge_voltage, then tapers; at end_current it floats at float_voltage.
    # It charges only while the endstop is closed (and the charger is enabled). Current + = into
    # the battery. The same model answers for the connector emulator (nodes/dock_connector_emulator).
    capacity: 7.2                  # Ah, rated capacity (thesis 5.1: 12 V 7.2 Ah lead battery)
    initial_soc: 0.8               # 1, state of charge at start, 0..1 (12.6 V at rest)
    empty_voltage: 11.8            # V, open-circuit voltage at 0 % (12 V SLA rest-voltage tables)
    full_voltage: 12.8             # V, open-circuit voltage at 100 %
    internal_resistance: 0.025     # ohm, ohmic resistance (7 Ah SLA blocks: ~20-30 mOhm)
    polarization: 0.5              # ohm, charge overpotential scale: V += I * this / (1 - soc + 0.01)
    load_current: 0.5              # A, the robot's electronics at rest (Jetson TK1, lidar, router: ~6 W)
    charge_current: 2.0            # A, charger output limit (7.2 Ah SLA: initial current at most
                                   #   0.3 C = 2.16 A)
    charge_voltage: 14.4           # V, constant-voltage limit (SLA cycle use: 14.4-15.0 V)
    end_current: 0.15              # A, battery current that completes the charge, ending CV (~0.02 C)
    float_voltage: 13.6            # V, held after completion (SLA standby use: 13.5-13.8 V)
    max_step: 1.0                  # s, longest integration step of the state of charge
  world:
    # The robot's plates ahead of base_link and its footprint come from /robot_description
    # (config/leela.urdf: connector_joint, base_link's box), as for the docking core; each
    # station's face blocks the plates across its face_width, its body (config/stations.yaml)
    # and the room's walls (config/rooms.yaml) the footprint. None is a parameter here.
    contact_distance: 0.005        # m, plates within this of the station face touch
    face_compliance: 0.05          # m, the footprint may press this far into a station's
                                   #   face (the plates' springs, the face's give): with the
                                   #   plates at the face 20 deg off its normal, the front
                                   #   corners of the 0.28 m wide body are 4.8 cm behind it
  lidar:
    # The simulated RPLidar A1 on /scan (sensor_msgs/LaserScan, REP-117 readings): angle_min -pi,
    # angle_max pi, 355..362 beams a scan, each cast a little off its nominal angle. It sees the
    # room's walls (config/rooms.yaml), one box per station (its body in config/stations.yaml,
    # face_width x depth; the front side = the marker face) and the obstacles below or on
    # /simulator/obstacles (visualization_msgs/Marker, at run time). The robot's body is below the
    # scan plane and not in the world. The obstacles are sensed only: they do not stop the robot
    # (the walls and the stations' bodies do: world).
    beams_min: 355                 # 1, fewest beams of a scan (the A1: about 360 a turn)
    beams_max: 362                 # 1, most beams of a scan (drawn uniformly per scan)
    angle_jitter_deg: 0.1          # deg, sigma of each beam's true angle off its nominal one
    range_min: 0.15                # m, nearer surfaces read -inf (REP-117: too close)
    range_max: 12.0                # m, nothing hit within it reads +inf
    range_noise: 0.001             # m, sigma of the range noise at 0 m ...
    range_noise_fraction: 0.005    # 1, ... plus this fraction of the range (A1: ~1 % accuracy)
    dropout: 0.01                  # 1, probability of a missing reading (+inf) per beam
    grazing_angle_deg: 80.0        # deg, incidence from the surface normal beyond which ...
    grazing_dropout: 0.5           # 1, ... a reading drops out with this probability
    # Extra fixed boxes in the map: [[x, y, yaw, length, width], ...] (m, m, rad, m, m).
    obstacles: []

fake_marker:
  # stations_file: set by the launch file (default: this package's config/stations.yaml)
  rate: 14.0                     # Hz (sim), camera frame rate (thesis: 14 Hz webcam)
  seed: 0                        # 1, random seed of the detection noise and dropouts
  map_frame: map
  base_frame: base_link
  camera_frame: camera_optical_frame
  camera:
    horizontal_fov_deg: 60.0       # deg, full horizontal field of view (720p webcam)
    vertical_fov_deg: 36.0         # deg, full vertical field of view
    max_view_angle_deg: 80.0       # deg, max angle marker normal vs ray to the camera (thesis 6)
    require_all_corners: true      # true: all four corners in the image; false: the centre only
    range_scale: 1.0               # 1, multiplies Table 6.3's d_max (d_min stays; worse light < 1)
    # Position noise sigma = k * d^2 (m, d = camera-marker distance in m): 4 mm along and
    # 1.5 mm across the view ray at 1 m (thesis: distance error < 1 cm under 1 m).
    position_noise_along: 0.004    # 1/m, k along the view ray
    position_noise_lateral: 0.0015 # 1/m, k across the view ray
    position_noise_floor: 0.001    # m, sigma added in quadrature at every distance (pixel noise)
    # Rotation noise sigma about each marker axis = a + b * d (deg): 2.5 deg at 0.5 m, 7 deg at
    # 2 m (thesis: ~5 deg near, > 10 deg far for one 50 mm marker; kept milder so the
    # three-marker fusion can still dock).
    rotation_noise_deg: 1.0        # deg, a: the sigma at 0 m ...
    rotation_noise_deg_per_m: 3.0  # deg/m, b: ... plus this much per metre of distance
    dropout: 0.03                  # 1, probability that a visible marker is missed in a frame
    blur_angular_speed: 0.15       # rad/s, camera turn rate above which detection degrades
    blur_dropout_per_rad_s: 2.0    # 1/(rad/s), extra dropout per rad/s above that rate
    # The real camera sits a little off its calibrated mount (URDF): one error per run drawn
    # from these sigmas (seeded); no filter removes it: it is the main source of lateral error
    # at contact.
    mount_yaw_error_deg: 0.5       # deg, sigma of the camera's yaw off its nominal mount
    mount_lateral_error: 0.002     # m, sigma of its sideways offset

fake_move_base:
  # stations_file: set by the launch file (default: this package's config/stations.yaml)
  # rooms_file, room: the room (default: this package's config/rooms.yaml, its first room), as
  #   leela_simulator's: the planner keeps the robot off the stations' bodies and the walls.
  control_rate: 10.0             # Hz (sim), cmd_vel_nav while a goal is active
  time_limit: 60.0               # sim s, abort a goal not reached by then
  fail_first_goals: 0            # 1, abort this many goals first (tests of retries)
  seed: 0                        # 1, random seed of the aim offsets
  map_frame: map
  base_frame: base_link
  navigation:
    max_linear_speed: 0.4          # m/s, cruise speed
    min_linear_speed: 0.05         # m/s, slowest forward speed while driving
    max_angular_speed: 0.8         # rad/s, turning speed limit
    min_angular_speed: 0.15        # rad/s, slowest turn while turning in place (weak motors: a
                                   #   slower one does not break the wheels away; the thesis'
                                   #   search turn, 0.15 rad/s, does on Leela)
    linear_gain: 1.0               # 1/s, v = gain * distance (before limits)
    angular_gain: 2.0              # 1/s, w = gain * heading error (before limits)
    turn_in_place_angle: 0.5       # rad, heading error above which the robot turns in place
    xy_tolerance: 0.03             # m, position tolerance at the aim point (the perturbed goal)
    yaw_tolerance: 0.035           # rad, heading tolerance at the aim point (the perturbed goal)
    # Aim offset like move_base's imprecision (thesis 7.3.3: 5-10 cm, < 5 deg).
    position_sigma: 0.04           # m, sigma of the aim offset per axis
    yaw_sigma_deg: 2.0             # deg, sigma of the aim offset in yaw
    # amcl's error, held for a run of the lockstep world (verification.runner): the map around the
    # goal's station is off by this much (the ROS simulation localises perfectly and does not use
    # it). Near a station amcl is good to a few cm and a degree or two.
    localisation_sigma: 0.04       # m, sigma per axis
    localisation_yaw_sigma_deg: 2.0 # deg
    clearance: 0.05                # m, kept between the robot's turning circle (the URDF
                                   #   footprint's farthest corner) and the stations' bodies
                                   #   and the walls, planning round them
