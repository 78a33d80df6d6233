# The robot's stations file of teach_station.test: config/stations.yaml without room301_middle,
# which the test teaches (its world: stations_teach_world.yaml).
# Charging stations, one entry each (SPEC 3, 4). Loaded by leela_docking_core, fake_marker, the
# simulator and the clients. Units: metres and radians. Marker ids must be unique across stations.
#
# Station frame: origin on the floor under the centre marker, in the marker face; x = face normal
# pointing into the room, z up, y to the left of the normal (a viewer facing the station sees +y
# on their right).
stations:
  - name: room301
    # Station frame in the map. With approach_distance 0.80 the approach point is the thesis'
    # tested leela_dock default x=0.66, y=-0.69, a=3.14.
    pose: {x: -0.14, y: -0.69, yaw: 0.0}
    # Three 50 mm markers side by side (SPEC 3); the centre one guides the final approach.
    markers:
      - {id: 0, y: 0.10, z: 0.17}
      - {id: 1, y: 0.00, z: 0.17}
      - {id: 2, y: -0.10, z: 0.17}
    centre_marker_id: 1
    marker_size: 0.05            # m, side of the black square
    # The markers' family (cv2.aruco name), read by the detector, the simulator's camera and the
    # marker sheet. AprilTag 36h11: longer range and far fewer misread ids than ArUco 4x4
    # (measured: config/marker_detector.yaml).
    dictionary: DICT_APRILTAG_36h11
    approach_distance: 0.80      # m, approach point (where move_base brings the robot) from the face
    target_distance: 0.45        # m, guidance 2a target point T from the face
    connector_offset: 0.0        # m, station contact plates ahead of the marker face
    contact_lateral_tolerance: 0.025  # m, lateral offset that still closes the endstop
    contact_yaw_tolerance: 0.14       # rad (8 deg), heading error that still closes the endstop
    # The station's body, a box from its face back to its rear, the one place its size is given:
    # the simulator's face blocks the robot across face_width, the simulated lidar and camera
    # draw this box, and lidarSafety leaves the lidar returns of it (inflated by its
    # station_mask_margin) out of its safety zones, so the face right in front of the docked
    # robot is no obstacle. Measure the real station; too small and its edges stop
    # docking/undocking, too large and obstacles next to it go unseen.
    face_width: 0.40             # m, across the face (station y), centred on the centre marker
    depth: 0.20                  # m, from the face back to the rear of the station (station -x)
    height: 0.30                 # m, top of the body above the floor
    # What stands behind it: the wall, this far behind the face (>= depth; here the body touches
    # it); null or absent for a free-standing station (nothing behind it).
    wall_gap: 0.20               # m, face to the wall behind (station -x)
