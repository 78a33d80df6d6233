# The simulated rooms (SPEC 6), in the map frame. Units: metres, radians. One description for
# every reader: the simulator's lidar (leela_simulator: its walls), the simulated camera
# (camera_renderer: it paints them), the test loop (leela_docking_testing: its far points),
# config/map/room301.pgm (`python3 -m leela_docking.core.room --write-map` draws it from this file and
# config/stations.yaml) and the verifier (leela_docking.core.room.load_room). The nodes take the room
# named by their ~room parameter ("" = the first) from ~rooms_file ("" = this file).
#
# At start the room is checked against config/stations.yaml (leela_docking.core.room.check_room):
# every station's body inside the walls, a station with a wall_gap backed by one of these walls
# exactly there, a free-standing one clear of every wall, every far point inside the room.
rooms:
  - name: room301
    # Room 301 of the thesis' verification (8.3, Fig 8.4, which gives no sizes): 4 x 4 m. Station 1
    # (room301) stands against the wall x = -0.34 (its face 0.20 m in front of it, approach point A
    # at (0.66, -0.69)); Station 2 (room301_middle) stands free in the middle of the room (its face
    # at (1.66, -0.5), facing +x, approach point C at (2.46, -0.5)). The room was 3 m long (x up to
    # 2.66) before Station 2: lengthened by 1 m so that C and a far point in front of it fit.
    walls: {min_x: -0.34, max_x: 3.66, min_y: -2.5, max_y: 1.5}
    # The test loop's far points per station, [x, y, yaw]: the first is where every cycle starts
    # (a single far point), all of them with leela_docking_testing's triple (one at random per
    # cycle). Each is >= 0.6 m from every wall and from both stations' bodies, with a straight
    # line to the station's approach point that keeps the robot clear of the stations (so the
    # simulation's move_base stand-in drives it straight, as the thesis' legs; it plans round the
    # bodies only where the line is not clear).
    far_points:
      room301:                       # Station 1, approached from B as in the thesis' first set
        - [1.6, 0.4, 0.0]            # B: the far point of the thesis' first set
        - [0.9, 0.9, 1.57]           # the station's left (the project's _triple)
        - [0.9, -1.9, -1.57]         # its right
      room301_middle:                # Station 2, approached from three sides (thesis' second set)
        - [1.86, 0.9, 1.57]          # D: the station's left (+y), level with its face
        - [3.06, -0.5, 0.0]          # E: in front of it, beyond C
        - [1.86, -1.9, -1.57]        # F: its right (-y)
