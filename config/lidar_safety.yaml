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
# Leela: body 36 x 28 cm (0.18 m ahead of/behind the lidar, 0.14 m to each side), lidar at its
# centre on top (z 0.21 m, above the 0.19 m body: the body itself is out of the scan plane; any
# mast or cable nearer than the lidar's range_min, 0.15 m, reads as invalid and is ignored).
#
# Front (aD = aU = 0.17 m, 1 cm short of the body's front at 0.18 m): while docking, the station
# face comes straight at the robot and at contact touches the contact plates at 0.18 m
# (robot_connector_x). A rectangle cannot leave the station out, so any a beyond the face would
# stop the robot in the last centimetres (and end the goal in OBSTACLE_TIMEOUT) - the thesis'
# own reason for two zones. The 1 cm keeps the face out with the A1's ~1 % range noise and the
# quantisation over-reach (<= range * 1 deg, 3 mm here). The front is watched by the camera,
# which has the station in view all the way in. If your station's face stays below the scan
# plane (lower than 0.21 m), raise aD (e.g. 0.35) to watch ahead too.
aD: 0.17          # m, dock zone front
bD: 0.25          # m, dock zone sides: turning in place (search, guidance 2a), the body's corners
                  #    sweep a 0.228 m circle; 0.25 holds it beside and behind
cD: 0.25          # m, dock zone back: the turning circle again; the robot never backs up while
                  #    docking (the back-off after a failed mating uses the undock zone)
aU: 0.17          # m, undock zone front: the station face is in front at contact when undocking
bU: 0.20          # m, undock zone sides: 6 cm beside the body, the robot backs out straight
cU: 0.45          # m, undock zone back: 27 cm behind the body while backing out at 0.10 m/s
                  #    (~5 cm reaction and braking: 0.3 s at 0.10 m/s + v^2 / 2 / 0.4 m/s^2)

scan_timeout: 0.5   # s without a usable scan (none, or only rejected ones) -> 3, both zones
                    #   (fail safe); the RPLidar A1 scans at 5.5-10 Hz, so ~3 scans missed
silence_rate: 10.0  # Hz, rate of the 3s published while the lidar is silent (the core's 10 Hz)
base_frame: base_link
max_tilt: 0.1       # rad, a lidar tilted more than this from level is warned about (the zones use
                    #   its beams' directions projected onto the floor)
publish_zones: true # visualization_msgs/Marker (LINE_LIST) of both rectangles on ~zones, for rviz
