"""The /obstacle_detected code: the bits lidarSafety sets and the docking core reads (thesis
table 7.1). Defined here, in the core, so that the core depends on the code and not on the zones
that compute it (safety/zones.py)."""

NO_OBSTACLE = 0
DOCK_ZONE = 1
UNDOCK_ZONE = 2
BOTH_ZONES = DOCK_ZONE | UNDOCK_ZONE
# The project's addition: the circle the body sweeps turning in place about base_link (plus
# turn_clearance). The thesis' codes 0..3 keep their meaning in the low bits.
TURN_ZONE = 4
ALL_ZONES = DOCK_ZONE | UNDOCK_ZONE | TURN_ZONE
# Set with every zone when the lidar cannot tell (silent, an unknown sector, a stale code): the
# core then waits for it, where a body seen in the way ends the goal sooner (APPROACH_BLOCKED).
UNKNOWN = 8
UNKNOWN_CODE = ALL_ZONES | UNKNOWN                 # 15: what a stale, silent or blind lidar means
