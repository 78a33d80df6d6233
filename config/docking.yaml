# Parameters of leela_docking_core (private namespace). Units: m, s, rad, m/s, rad/s.
# Every name is checked at start-up: a misspelt or out-of-range one stops the node with its name.
#
# Generated from the parameter dataclasses by `python3 -m leela_docking.params.config_files --write`:
# change a default there, not here (leela_docking/params/config_files.py names the classes).

station: room301               # which station of config/stations.yaml to dock to
base_frame: base_link
map_frame: map                 # amcl's frame: map -> base_link tells the search where the
                               #   station should be (STATION_OCCLUDED); "" = not used
use_mux: true                  # take the mux_cmdvel input while driving, hand it back after
mux_service: mux_cmdvel/select
mux_timeout: 5.0               # s to wait for the mux service at a goal's start -> MUX_UNAVAILABLE;
                               #   also the longest wait for any call of it (wall clock)
mux_fallback_input: cmd_vel_nav # handed back if the mux's previous input was already ours
camera_tf_timeout: 1.0         # s to wait for the camera mount transform (base_link <- camera)
clock_stall_timeout: 1.0       # s of wall time without ROS time advancing mid-goal -> zero and
                               #   TIME_STOPPED (use_sim_time true with no /clock, a hung simulator)
diagnostic_period: 1.0         # s between diagnostics (state, input ages, drops, mux owner)
session_log: ""                # file for every docking-session input and output, as JSON lines,
                               #   to replay them into the pure core (leela_docking.core.session_log);
                               #   "" = off
# The station manager's lease (nodes/station_manager): from a DOCK goal for a station until the
# UNDOCK that leaves it, the core renews the robot's reservation (docs/several_robots.md).
robot_name: ""                 # the robot's name at the station manager; "" = its tf_prefix,
                               #   else "leela"
station_manager: /station_manager # the manager's namespace; "" = keep no reservation
lease_renew_period: 2.0        # s between renewals (well inside the manager's lease_timeout)

control_rate: 10.0             # Hz, state machine and command rate (thesis 7.3.4: 10 Hz)
tracker_smoothing: 0.4         # weight of a new detection in the filtered station pose (0..1]
tracker_reset_distance: 0.25   # m, a detection this far off restarts the station estimate
tracker_reset_angle: 0.35      # rad, likewise for its heading
# Contradicting detections (a reflection, a second sheet with the same ids): once this many
# agreed, one farther from the estimate than the gate is dropped (dropped: contradicts_estimate)
# unless such detections go on, none agreeing, for tracker_contradiction_persist.
tracker_confident_after: 5     # detections
tracker_gate_distance: 0.08    # m at the camera ...
tracker_gate_distance_per_m2: 0.02 # m per m^2 of range: ... plus this x range^2
tracker_gate_angle: 0.17       # rad (10 deg), for fits of two or more markers
tracker_contradiction_persist: 3.0 # s: then the station moved, and is re-estimated
tracker_single_marker_yaw_weight: 0.1 # 1, x tracker_smoothing for the heading of a
                                      #   detection of one marker: its face normal alone, a few
                                      #   deg of noise, where two markers' centres fit it to
                                      #   tenths (near the face the camera sees one)
estimate_max_age: 30.0         # s without a detection after which the station estimate
                               #   is dropped

# Inputs are fresh or unsafe (ages on the ROS clock, from the message's arrival).
odometry_history: 3.0          # s of odometry kept to place camera frames in time
marker_stamp_tolerance: 0.5    # s a detection's stamp may lie outside the odometry history
                               #   (else dropped)
marker_range_per_size: 80.0    # detections farther than this x marker side are dropped
                               #   (50 mm: 4.0 m; Alvar in thesis Table 6.3: 2.5 m)
obstacle_max_age: 0.5          # s, older obstacle_detected -> every zone, unknown (15)
                               #   (5 scans at 10 Hz)
endstop_max_age: 3.0           # s, older dock_endstop -> unknown
                               #   (3 slow polls of dock_connector at 1 Hz)
endstop_max_age_mating: 0.5    # s, the same while MATING (10 fast polls at 20 Hz)
battery_max_age: 3.0           # s, older battery_state -> no charging current known
mux_lost_timeout: 0.5          # s the mux may be unreachable while the core drives
                               #   (holds it) -> MUX_UNAVAILABLE
rate_window: 5.0               # s over which diagnostics count detections per second
# The station as the markers place it in the map (through the localisation) against its pose
# in the stations file: further off than this, the core says so (diagnostics, the result's
# message, docking_station_observed), and lidarSafety's mask follows the markers.
station_moved_distance: 0.1    # m; the localisation's error counts in (amcl: a few cm and
                               #   1-2 deg, i.e. 2-4 cm more at 1 m), so a smaller limit
                               #   would cry wolf on every other dock
station_moved_angle: 0.087     # rad (5 deg)
station_observed_max_age: 1.0  # s, the markers' view of the station is used for this long
                               #   after a detection of two or more of them
localisation_max_age: 0.5      # s, an older map -> base_link (amcl through odometry) is not
                               #   used: the map's view of the station (where the search
                               #   looks, STATION_OCCLUDED) is then unknown

# Thesis 7.3.3 variant: "1" straight at the centre marker; "2a" straight to the target point T
# on the normal, then "1" (the thesis' choice); "2b" as 2a with T as far out as keeps the centre
# marker in view; "3a" an arc to T tangent to the normal; "3b" as 3a with T as far out as possible;
# "graceful" (not the thesis'; the default, chosen by docs/guidance_comparison.md): the smooth
# control law below, arriving along the normal. The thesis' variants keep their thesis behaviour
# with blind_time, blind_distance, reacquire_timeout and max_retries at 0.
guidance: graceful             # guidance variant, one of guidance.VARIANTS
target_tolerance: 0.05         # m, 2a-3b: this near the target point T starts the final leg
guidance_view_angle: 0.4       # rad, 2b/3b: max angle between driving direction and centre marker
# guidance graceful: the smooth control law of Park and Kuipers (ICRA 2011), as Nav2's graceful
# controller and opennav_docking use it, with their default gains.
graceful_k_phi: 3.0            # 1, weight of the target's orientation in the reference heading
graceful_k_delta: 2.0          # 1, gain of the heading toward the reference heading
graceful_beta: 0.2             # 1, how fast the speed falls with the path's curvature ...
                               #   (opennav: 0.4 at 0.10-0.25 m/s; 0.2 keeps 0.12 m/s on a
                               #   0.5 m radius at the 0.25 m/s cruise)
graceful_lambda: 2.0           # 1, ... and how sharply: v = cruise / (1 + beta |k|^lambda)
graceful_final_distance: 0.2   # m before the mating point: the staging point on the normal,
                               #   where the final leg starts ...
graceful_handover_distance: 0.16 # m, ... this near which the final leg starts: a
                                 #   final leg of about 0.2-0.35 m converges onto the
                                 #   normal before contact (bench/verify --suite wide:
                                 #   yaw p99 1.01 deg at 0.10 / 0.12, 0.83 at 0.20 / 0.16)
graceful_final_lookahead: 0.15 # m, the final leg aims at the point of the normal this far
                               #   ahead of the robot, so it arrives along the normal
                               #   (0: straight at the centre marker, which arrives
                               #   turned by lateral / 0.18 m: 1 deg per 3 mm)
# No turn in place at the face: a search that starts with the station (its estimate, or the
# last one before the goal, or the last contact) less than this beyond the turning circle ahead
# of the robot first moves straight away from it (gated by the zone of that direction).
face_clearance: 0.05           # m between the turning circle and the station's face
search_angular_speed: 0.15     # rad/s, rotation while searching
                               #   (<= 0.15: detection degrades above, SPEC 3)
search_turns: 2.0              # full turns before STATION_NOT_FOUND
search_timeout: 120.0          # s of searching before STATION_NOT_FOUND
                               #   (2 turns with their pauses: ~100 s)
# With the robot localised (map -> base_link), the map says where the station should be: the
# search turns toward it by the shorter way, and looks while it should be in view.
map_view_angle: 0.35           # rad off the camera axis (half the 60 deg field of view,
                               #   less amcl's few degrees and the markers' width) ...
map_view_distance: 2.3         # m, ... and this near (50 mm markers: 2.5 m, less amcl's
                               #   error and the camera ahead of base_link) with the face
                               #   toward the robot (map_face_angle), the station counts as in
                               #   view: the search stands and looks ...
map_face_angle: 1.0            # rad, the robot at most this far off the face normal ...
occluded_timeout: 2.0          # s, ... and no marker of it in this long of camera frames
                               #   -> STATION_OCCLUDED (a body between, or the station moved)
search_step: 0.5               # rad turned between two pauses of the search ...
search_pause: 0.6              # s standing still: the real detector misses far, oblique markers
                               #   in the motion blur of the turn (0: a steady turn, the thesis);
                               #   the search looks first, then turns
camera_frame_max_age: 1.0      # s: the search turns only while camera frames (with or without
                               #   markers) arrive; a camera not started yet or dead: stand still
                               #   (a turn would sweep past the station unseen)
centre_marker_max_age: 0.5     # s, the centre marker counts as seen for this long
markers_lost_timeout: 1.5      # s without any station marker mid-approach -> MARKERS_LOST ...
blind_time: 8.0                # s, ... unless the approach may go on blind (on the
                               #   odometry-carried estimate) this long ...
blind_distance: 1.0            # m, ... and this far; 0: the thesis' rule
reacquire_timeout: 10.0        # s of turning toward the estimated station before
                               #   MARKERS_LOST (0: none, the thesis)
docking_timeout: 90.0          # s for the approach to the mating start -> DOCKING_TIMEOUT
mating_start_distance: 0.06    # m before contact where the approach turns into MATING
mating_speed: 0.06             # m/s, forward speed while mating (the plates' springs take
                               #   it; the motor model's lag stops the robot in 1 cm)
mating_timeout: 15.0           # s of mating without contact -> back off, MATING_TIMEOUT
max_retries: 2                 # re-approaches after a bad alignment at the mating start or
                               #   a mating timeout, before a failure is reported
                               #   (0: none, the thesis)
precontact_margin: 0.8         # 1: mating starts only if the plates are predicted within
                               #   this share of the station's contact tolerances
                               #   (else a retry, if any is left) ...
precontact_yaw: 0.03           # rad, ... and the heading within this (0: precontact_margin x
                               #   the station's contact_yaw_tolerance). On the final leg
                               #   the estimate's heading is off the true one by the
                               #   camera's mount yaw, which a retry cannot mend: 0.02
                               #   retried a camera 1.5 deg off on most approaches
retry_distance: 0.4            # m from the mating point the robot backs off to before it retries
                               #   (room for the approach to line up again at its speed)
undock_distance: 0.5           # m to drive back when undocking
undock_speed: 0.1              # m/s, backward speed
undock_timeout: 20.0           # s for the undock distance -> UNDOCK_TIMEOUT
undock_max_angular_speed: 0.1  # rad/s, heading correction while backing out: the undock
                               #   zone (6 cm beside the body) does not hold the corners'
                               #   sweep of a faster turn
undock_estimate_tolerance: 0.2 # m: an undock succeeds only with the endstop open (or
                               #   unknown) and, where the markers are seen at the end, the
                               #   plates at least undock_distance minus this from the
                               #   station's (wheels slipping against the connector, or
                               #   odometry restarting, drive no distance) -> else STILL_DOCKED
# Each command is gated by the lidar zone of its motion: forward by the dock zone, backward by
# the undock zone, a turn in place by the turning circle (obstacle_detected bit 4).
lidar_turn_zone: true          # false: turns in place are gated by the dock zone (a
                               #   lidarSafety that publishes only the thesis' 0..3)
turn_backoff_distance: 0.3     # m a robot too near something to turn backs away (straight,
                               #   undock zone clear) per goal, then turns ...
turn_blocked_timeout: 5.0      # s, ... and with no room to turn nor to back away, waits this
                               #   long -> APPROACH_BLOCKED
approach_blocked_timeout: 5.0  # s a body in the way stops the approach (DOCKING_STATION:
                               #   the dock zone, or the undock zone backing off for a retry)
                               #   -> APPROACH_BLOCKED: leela_dock then has move_base plan
                               #   round it (0: wait obstacle_timeout instead)
obstacle_timeout: 30.0         # s of waiting for an obstacle to clear -> OBSTACLE_TIMEOUT ...
obstacle_window: 60.0          # s, ... counted as blocked time within this window: an
                               #   obstacle at the edge of the zone that flickers on and off
                               #   times out too
goal_timeout: 600.0            # s from a goal's start to its end, whatever it waits for
                               #   (obstacles, odometry, the endstop) -> DOCKING_TIMEOUT, or
                               #   UNDOCK_TIMEOUT for an UNDOCK goal
odometry_timeout: 1.0          # s without odometry while active -> ODOMETRY_LOST
odometry_wait: 5.0             # s a goal stands still waiting for a first odometry message
                               #   (none since the node started or the clock stepped back)
                               #   -> ODOMETRY_LOST: a goal sent as the graph comes up
cruise_speed: 0.25             # m/s, forward speed of the approach (Leela cruises at 0.5,
                               #   SPEC 1; opennav's graceful docking at 0.10-0.25)
min_speed: 0.05                # m/s, slowest approach speed (weak motors stall below; above
                               #   min_wheel_speed so that a straight crawl needs no floor)
slowdown_distance: 0.4         # m before the mating start where the approach slows down
                               #   (from the cruise speed to min_speed: 1.6 s at 0.25 m/s, and
                               #   the estimate settles at the slow end)
heading_gain: 1.5              # 1/s, P gain on the heading error
max_angular_speed: 0.8         # rad/s (the motor model allows 2.0)
turn_in_place_error: 0.1       # rad, turn without driving above this heading error (the
                               #   final leg: a larger one driven off sweeps the plates
                               #   aside and arrives turned, 0.35 gave yaw p99 1.5 deg)
max_linear_accel: 0.4          # m/s^2
# Weak motors: a standing wheel commanded slower than its breakaway does not start, a turning one
# slower than its deadband stops. No command asks a wheel for a speed between zero and this: a
# slower one is scaled up to it (the same path) or, nearer zero, stopped; turns in place (search,
# re-acquire) turn in bursts at least this fast and pause to look. 0.045 breaks away a wheel with
# a 3 cm/s deadband and 30 % more static friction (0.039 m/s) with 15 % to spare for a wheel's
# gain error; Leela's own breakaway is below the 1.8 cm/s its wheels get from the thesis' 0.15
# rad/s search turn.
min_wheel_speed: 0.045         # m/s per wheel (0: no floor, the thesis)
wheel_separation: 0.24         # m between the drive wheels (the body is 0.28 m wide)
max_angular_accel: 1.5         # rad/s^2

# Contact and charging, no false success: contact must be plausible, charging confirmed.
contact_tolerance: 0.06        # m, plates this near the station's (by the station estimate)
                               #   for a contact to count
contact_heading_tolerance: 0.5 # rad, heading this near facing the station for a contact to count
contact_debounce: 2.0          # s closed without a break for a contact to count with no recent
                               #   station estimate
endstop_wait_timeout: 2.0      # s of an unknown (stale) endstop while mating (robot stopped)
                               #   -> CONNECTOR_UNAVAILABLE
require_charging: true         # docked = contact + charging current (false: contact alone)
charging_current_threshold: 0.1 # A into the battery that counts as charging
                                #   (dock_connector's threshold too)
charging_voltage_threshold: 13.2 # V only a charger gives the 12 V battery (a full one draws
                                 #   little current); 0 = off (charging current only)
charge_timeout: 10.0           # s from contact to charging current -> NOT_CHARGING (robot stays)
charge_confirm_time: 0.5       # s the battery readings must show charging without a break
                               #   (0: one reading): not one sample
discharge_tolerance: 0.05      # A: a charger's voltage counts only while the current is above
                               #   minus this (13.3 V while discharging at -1.5 A is surface
                               #   charge or an ADC reference off, not a charger)
undock_when_not_docked: false  # true: UNDOCK drives back even with no contact, away from a station
undock_docked_distance: 0.15   # m, with the endstop open (no contact): plates this near the
                               #   station's count as docked
