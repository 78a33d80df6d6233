# Parameters of station_manager (private namespace), one node per site (docs/several_robots.md).
# Units: s, m. Every name is checked at start-up: a misspelt or out-of-range one stops the node.
# stations_file: set by the launch file (default: this package's config/stations.yaml); two
#   stations whose bodies overlap or share a marker id are refused there.
#
# Generated from the parameter dataclasses by `python3 -m leela_docking.params.config_files --write`:
# change a default there, not here (leela_docking/params/config_files.py names the classes).

robots: [leela]                # the site's robots: their names
                               #   (namespaces, e.g. [leela1, leela2]); a single robot in
                               #   the root namespace is "leela"
lease_timeout: 15.0            # s a reservation lasts without a renew (the docking core renews
                               #   every 2 s): after it a silent (dead) robot's station is free
disabled: []                   # stations out of service at start
                               #   (under repair); at run time: the ~set_enabled service
save_state: true               # save the leases in state_file on every change and restore
                               #   them at start (false: a restart forgets them; the holders'
                               #   renewals re-create them)
state_file: station_reservations.json # where (relative: to ROS_HOME, ~/.ros)
map_file: ""                   # a map_server YAML (+ its pgm) loaded at start; "" = only the
                               #   map topic (map_server's /map; either way a map on the
                               #   topic replaces it)
robot_radius: 0.0              # m, the robots' turning circle for the path search (0: from
                               #   /robot_description, else this package's URDF)
planning_resolution: 0.1       # m, cell of the path search on /map (path lengths to the
                               #   approach points)
unknown_is_free: false         # unknown map cells count as free in the path search
update_period: 0.5             # s between checks for expired leases
map_frame: map                 # frame of the stations' poses (the rviz markers)
