# Parameters of lidarSafety (nodes/lidarSubscriber, private namespace), thesis 7.3.1 Fig 7.4.
# Units: m, s, Hz, rad. Every name is checked at start-up: a misspelt or out-of-range one stops
# the node with its name.
#
# Two rectangles around the lidar, sides along base_link's axes (x forward, y left), whatever
# way the lidar is turned on its mount: a = front side ahead of the lidar, b = left and right
# sides, c = back side behind it. An obstacle inside sets /obstacle_detected: 1 dock zone,
# 2 undock zone, 3 both (thesis table 7.1). leela_docking_core stops for the dock zone while it
# searches, approaches and mates, for the undock zone while it backs out.
#
# Leela (config/leela.urdf): body 36 x 28 cm (0.18 m ahead of/behind the lidar, 0.14 m to each
# side), lidar at its centre on top (z 0.21 m, above the 0.19 m body: the body itself is out of
# the scan plane; any mast or cable nearer than the lidar's range_min, 0.15 m, reads as invalid
# and is ignored).
#
# Station mask: the charging station is a known obstacle right in front of the docked robot (at
# contact its face touches the plates at 0.18 m, the URDF's connector_joint). Before the zone
# test, every return within station_mask_margin of a station's body (config/stations.yaml:
# face_width x depth behind the face) is taken as no return, placed by tf map -> lidar and the
# station's pose. This is what lets the front be watched while docking, and the face's edges
# stay out of the sides when the robot docks turned (up to contact_yaw_tolerance, 8 deg).
# Without localisation (no map -> lidar transform) nothing is masked: the station counts as an
# obstacle (fail safe), so docking stops when the face comes within aD, undocking when it is
# within aU or bU.
#
# Stopping distance at 0.10 m/s (cruise_speed, undock_speed; config/docking.yaml): ~0.3 s from
# the reading to the stop (a scan at 5.5-10 Hz, the core's 10 Hz loop) = 3 cm, plus braking
# v^2 / 2 / 0.4 m/s^2 (max_linear_accel) = 1.3 cm: ~4.5 cm beyond the body in the direction of
# travel.
#
# Generated from the parameter dataclasses by `python3 -m leela_docking.params.config_files --write`:
# change a default there, not here (leela_docking/params/config_files.py names the classes).

aD: 0.35                       # m, dock zone front (ahead of the lidar): the robot drives forward
                               #    while approaching and mating; 17 cm ahead of the body's front =
                               #    the ~10 cm stopping distance at the 0.25 m/s cruise (a scan and a
                               #    control period of latency, the motors' lag; 4.5 cm at 0.10 m/s,
                               #    where the approach slows down near the station) plus ~7 cm for
                               #    something moving towards the robot. Needs the mask (the face is
                               #    nearer at contact). Anything beside the station within 17 cm
                               #    ahead of its face and 20 cm (bD) of the lidar also stops the
                               #    mating: a wall behind a 0.20 m deep station is 0.38 m away,
                               #    outside.
bD: 0.2                        # m, dock zone sides (left and right): 6 cm beside the body, for the
                               #    approach's curves (turns in place are judged by the turning
                               #    circle, turn_clearance, not by these rectangles)
cD: 0.17                       # m, dock zone back (behind the lidar), 1 cm short of the body's back
                               #    (0.18 m): driving forward, what is behind does not matter (the
                               #    back-off after a failed mating uses the undock zone); only
                               #    something over the body is flagged. A wall 0.3 m behind a robot
                               #    that starts its approach there does not stop it
aU: 0.17                       # m, undock zone front, 1 cm short of the body's front (0.18 m): the
                               #    robot backs away from what is in front (the station); only
                               #    something over the body (a hand) is flagged. It also lets an
                               #    aligned robot undock without the mask.
bU: 0.2                        # m, undock zone sides: 6 cm beside the body, the robot backs out
                               #    straight
cU: 0.45                       # m, undock zone back: 27 cm behind the body while backing out at
                               #    0.10 m/s, the 4.5 cm stopping distance plus room for someone
                               #    walking up behind

scan_timeout: 0.5              # s without a usable scan (none, or only rejected ones) -> 3, both
                               #   zones (fail safe); the RPLidar A1 scans at 5.5-10 Hz, so ~3 scans
                               #   missed
silence_rate: 10.0             # Hz, rate of the 3s published while the lidar is silent (the core's
                               #   10 Hz)
base_frame: base_link          # the robot frame whose axes (x forward, y left) the zones' sides
                               #   follow
max_tilt: 0.1                  # rad, a lidar tilted more than this from level is warned about (the
                               #   zones use its beams' directions projected onto the floor)
max_unknown_gap: 0.05          # rad (~3 deg; 0.05 holds 2 bins), a run of 1-degree bins without a
                               #   usable reading (NaN or below range_min: no measurement, REP-117;
                               #   or no beam) at most this wide takes the nearer range of the two
                               #   bins beside it: the A1's 355-362 beams a turn at irregular angles
                               #   leave single bins empty in every scan. A wider run is unknown:
                               #   both zones, 3 (fail safe: a NaN sector behind a robot backing out
                               #   must not read as clear)
turn_clearance: 0.03           # m beyond the circle the body's corners sweep turning in place about
                               #    base_link (its radius from the URDF's base_link box: 0.228 m):
                               #    a return inside sets bit 4 (TURN_ZONE) of obstacle_detected, which
                               #    gates the core's turns in place (the rectangles gate driving)
publish_zones: true            # visualization_msgs/Marker (LINE_LIST) of both rectangles on ~zones,
                               #   for rviz

mask_stations: true            # mask the known stations' returns out of both zones
stations_file: ""              # stations to mask; "" = this package's config/stations.yaml (give it
                               #   the file leela_docking_core reads, if another)
station_mask_margin: 0.06      # m, each station body inflated by this much: amcl's few-cm
                               #   localisation error (3-4 cm near the station), the A1's range
                               #   noise (~1 %: 4 mm at 0.4 m) and the mask's tf lag (<= 2 cm,
                               #   mask_tf_max_age); obstacles within it of a station are not
                               #   seen
map_frame: map                 # frame of the stations' poses (amcl's global frame)
mask_tf_max_age: 0.2           # s, without map -> lidar at the scan's stamp the latest transform is
                               #   used if at most this far from it (odometry at >= 5 Hz): <= 2 cm
                               #   at 0.10 m/s; older (localisation stalled) -> no mask, fail safe
# During a goal the core publishes where the markers put its station (docking_station_observed):
# the mask follows that pose when it lies within these of the stations file's, and keeps the
# file's otherwise: markers alone (a reflection, a second sheet) must not carry the mask far
# over what may be a real obstacle.
station_follow_distance: 0.3   # m
station_follow_angle: 0.35     # rad (20 deg)
