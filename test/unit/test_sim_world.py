"""Station face blocking and the dock endstop (leela_docking.sim.world)."""
import dataclasses
import math

import pytest

from leela_docking.core.geometry import Pose2D
from leela_docking.sim.diff_drive import MotorParams
from leela_docking.sim.simulator import Simulator
from leela_docking.sim.world import WorldParams, block_at_face, connector_alignment, endstop_closed
from leela_docking.core.station import Station, StationMarker

# A station turned and moved in the map, with plates 2 cm ahead of its face, so that frame
# mistakes show.
STATION = Station(name="s", pose=Pose2D(1.0, 2.0, 0.7),
                  markers=(StationMarker(0, 0.1, 0.17), StationMarker(1, 0.0, 0.17)),
                  centre_marker_id=1, marker_size=0.05, approach_distance=0.8,
                  target_distance=0.45, connector_offset=0.02,
                  contact_lateral_tolerance=0.025, contact_yaw_tolerance=0.14)
RCX = 0.18
IDEAL = MotorParams(time_constant=0.0, max_linear_acceleration=1e6, max_angular_acceleration=1e6,
                    linear_noise=0.0, angular_noise=0.0, angular_noise_per_speed=0.0,
                    deadband=0.0, gain_asymmetry=0.0, command_resolution=0.0)


def robot_at(distance, lateral=0.0, yaw_error=0.0):
    """map_T_base whose plates are ``distance`` in front of the face, ``lateral`` off the
    normal (station frame, computed by hand from the plates' position)."""
    yaw = math.pi + yaw_error
    px, py = STATION.connector_offset + distance, lateral
    station_T_base = Pose2D(px - RCX * math.cos(yaw), py - RCX * math.sin(yaw), yaw)
    return STATION.pose.compose(station_T_base)


def test_connector_alignment_of_a_hand_placed_pose():
    a = connector_alignment(STATION, robot_at(0.3, -0.04, 0.1), RCX)
    assert a.distance_m == pytest.approx(0.3)
    assert a.lateral_m == pytest.approx(-0.04)
    assert a.yaw_error_rad == pytest.approx(0.1)


def test_connector_alignment_at_the_mating_pose_is_zero():
    a = connector_alignment(STATION, STATION.pose.compose(STATION.mating_pose(RCX)), RCX)
    assert a.distance_m == pytest.approx(0.0, abs=1e-12)
    assert a.lateral_m == pytest.approx(0.0, abs=1e-12)
    assert a.yaw_error_rad == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("distance, lateral, yaw_error, closed", [
    (0.0, 0.0, 0.0, True),
    (0.004, 0.0, 0.0, True), (0.006, 0.0, 0.0, False),
    (0.0, 0.024, 0.0, True), (0.0, 0.026, 0.0, False),
    (0.0, -0.024, 0.0, True), (0.0, -0.026, 0.0, False),
    (0.0, 0.0, 0.13, True), (0.0, 0.0, 0.15, False),
    (0.0, 0.0, -0.13, True), (0.0, 0.0, -0.15, False),
])
def test_endstop_closes_only_within_every_tolerance(distance, lateral, yaw_error, closed):
    assert endstop_closed(STATION, robot_at(distance, lateral, yaw_error), RCX, 0.005) is closed


def test_a_robot_driving_into_the_face_stops_at_it_and_closes_the_endstop():
    sim = Simulator([STATION], robot_at(0.5), IDEAL, WorldParams(robot_connector_x=RCX))
    sim.set_command(0.3, 0.0)
    for _ in range(300):   # 6 s at 0.3 m/s would go 1.8 m: far through the face
        sim.step(0.02)
    a = connector_alignment(STATION, sim.truth, RCX)
    assert a.distance_m == pytest.approx(0.0, abs=1e-9)
    assert a.lateral_m == pytest.approx(0.0, abs=1e-9)
    assert sim.blocked and sim.endstop
    assert sim.odom == pytest.approx(sim.truth)    # stalled wheels: no odometry past the face
    sim.set_command(-0.2, 0.0)                      # backing out is not blocked
    for _ in range(50):
        sim.step(0.02)
    assert connector_alignment(STATION, sim.truth, RCX).distance_m == pytest.approx(0.2, abs=0.01)
    assert not sim.endstop


def test_misaligned_robot_is_blocked_but_the_endstop_stays_open():
    sim = Simulator([STATION], robot_at(0.3, 0.05, 0.0), IDEAL, WorldParams(robot_connector_x=RCX))
    sim.set_command(0.2, 0.0)
    for _ in range(200):
        sim.step(0.02)
    a = connector_alignment(STATION, sim.truth, RCX)
    assert a.distance_m == pytest.approx(0.0, abs=1e-9)
    assert not sim.endstop


def test_a_robot_beside_the_face_is_not_blocked():
    params = WorldParams(robot_connector_x=RCX)
    assert STATION.face_width == 0.4
    previous, proposed = robot_at(0.01, 0.21), robot_at(-0.05, 0.21)
    allowed, blocked = block_at_face(STATION, previous, proposed, params)
    assert not blocked and allowed == proposed
    # The face is the station's own: a wider one blocks there.
    wide = dataclasses.replace(STATION, face_width=0.5)
    assert block_at_face(wide, previous, proposed, params)[1]
    previous, proposed = robot_at(0.01, 0.19), robot_at(-0.05, 0.19)
    allowed, blocked = block_at_face(STATION, previous, proposed, params)
    assert blocked
    assert connector_alignment(STATION, allowed, RCX).distance_m == pytest.approx(0.0, abs=1e-12)


def test_blocking_keeps_the_motion_along_the_face():
    params = WorldParams(robot_connector_x=RCX)
    allowed, blocked = block_at_face(STATION, robot_at(0.01, 0.0, 0.05),
                                     robot_at(-0.02, 0.01, 0.06), params)
    a = connector_alignment(STATION, allowed, RCX)
    assert blocked
    assert a.distance_m == pytest.approx(0.0, abs=1e-12)
    assert a.yaw_error_rad == pytest.approx(0.06)


def test_a_robot_already_behind_the_face_is_left_alone():
    params = WorldParams(robot_connector_x=RCX)
    proposed = robot_at(-0.3)
    assert block_at_face(STATION, robot_at(-0.25), proposed, params) == (proposed, False)


# -- the walls and the stations' bodies stop the footprint ------------------------------------
from leela_docking.core.config import package_file  # noqa: E402
from leela_docking.core.robot_model import load_robot_geometry  # noqa: E402
from leela_docking.core.room import load_room  # noqa: E402
from leela_docking.sim.world import (COLLISION_TOLERANCE, CONTACT_RELEASE, Bodies,  # noqa: E402
                                     box_at, penetration)
from leela_docking.core.station import StationDatabase  # noqa: E402

STATIONS = StationDatabase.from_yaml_file(package_file("config", "stations.yaml"))
ROOM = load_room()
FOOTPRINT = load_robot_geometry().footprint          # x -0.18..0.18, y -0.14..0.14
EXACT = dataclasses.replace(IDEAL, max_linear_speed=0.6)


def room_sim(pose, motor=EXACT):
    return Simulator(STATIONS, pose, motor, room=ROOM)


def drive(sim, v, w, seconds):
    sim.set_command(v, w)
    for _ in range(int(round(seconds / 0.02))):
        sim.step(0.02)


def gap(station, pose):
    """Least gap (m) between the footprint at ``pose`` and the station's whole body (< 0: overlap)."""
    return -penetration(box_at(pose, FOOTPRINT), box_at(station.pose, station.body()))


def test_a_robot_driving_into_a_wall_stops_at_it_and_counts_one_collision():
    sim = room_sim(Pose2D(3.0, 0.0, 0.0))
    drive(sim, 0.3, 0.0, 6.0)          # 1.8 m: far through the wall at x = 3.66
    front = sim.truth.x + FOOTPRINT[1]
    assert ROOM.max_x - 0.3 * 0.02 - 1e-9 <= front <= ROOM.max_x + COLLISION_TOLERANCE
    assert sim.collided and sim.blocked and not sim.endstop
    assert sim.velocity == (0.0, 0.0)            # the wheels stall at the bumper stop
    assert sim.odom == pytest.approx(sim.truth)   # odometry counts nothing past the wall
    # Pushing on for seconds is one contact, one collision.
    assert sim.collisions == 1 and sim.collision_steps > 100
    assert sim.collision_log == [(pytest.approx(sim.collision_log[0][0]), "the wall x = 3.66")]
    drive(sim, -0.2, 0.0, 1.0)                   # backing off is not blocked
    assert not sim.collided and sim.truth.x + FOOTPRINT[1] == pytest.approx(ROOM.max_x - 0.2, abs=0.01)
    drive(sim, 0.3, 0.0, 2.0)                    # and a second push is a second collision
    assert sim.collisions == 2


def test_a_robot_turning_in_a_corner_is_stopped_by_the_walls():
    # 0.2 m from two walls: the turning circle (0.228 m) does not fit.
    sim = room_sim(Pose2D(ROOM.min_x + 0.2, ROOM.max_y - 0.2, 0.0))
    drive(sim, 0.0, 1.0, 3.0)
    assert sim.collisions >= 1
    assert all(ROOM.contains(*sim.truth.transform_point(x, y), -COLLISION_TOLERANCE)
               for x in FOOTPRINT[:2] for y in FOOTPRINT[2:])


@pytest.mark.parametrize("start, v", [
    (Pose2D(1.56, -0.5 - 0.2 - 0.14 - 0.3, math.pi / 2), 0.3),   # beside it (-y), driving at its side
    (Pose2D(1.56, -0.5 + 0.2 + 0.14 + 0.3, math.pi / 2), -0.3),  # beside it (+y), backing into its side
    (Pose2D(1.46 - 0.18 - 0.3, -0.5, 0.0), 0.3),                 # behind it, driving at its back
    (Pose2D(1.46 - 0.18 - 0.3, -0.35, 0.3), 0.3),                # behind it, at an angle
])
def test_a_robot_driving_into_a_station_bodys_side_or_back_stops(start, v):
    middle = STATIONS.get("room301_middle")
    sim = room_sim(start)
    drive(sim, v, 0.0, 4.0)
    assert -COLLISION_TOLERANCE - 1e-9 <= gap(middle, sim.truth) < 0.012
    assert sim.collided and sim.collisions == 1
    assert sim.collision_log[0][1] == "station room301_middle's body"
    assert not sim.endstop


def test_docking_at_the_face_still_closes_the_endstop_without_a_collision():
    station = STATIONS.get("room301")
    rcx = load_robot_geometry().connector_x
    for yaw_error, lateral in ((0.0, 0.0), (0.1, 0.01), (-0.12, -0.015)):
        # Plates 0.5 m from the face, heading for the point ``lateral`` off the centre of the
        # station's plates at ``yaw_error`` off the normal.
        heading = math.pi + yaw_error
        back = rcx + 0.5
        start = station.pose.compose(Pose2D(-back * math.cos(heading), lateral - back * math.sin(heading),
                                            heading))
        sim = room_sim(start)
        drive(sim, 0.1, 0.0, 8.0)
        a = connector_alignment(station, sim.truth, rcx)
        assert a.distance_m == pytest.approx(0.0, abs=1e-9)
        assert sim.blocked and not sim.collided and sim.collisions == 0
        assert sim.endstop
        # Turning in place while docked: the front corners sweep into the face's give, no more.
        drive(sim, 0.0, 0.3, 1.0)
        drive(sim, 0.0, -0.3, 1.0)
        assert sim.collisions == 0


def test_a_robot_put_into_a_body_may_drive_out_of_it():
    middle = STATIONS.get("room301_middle")
    sim = room_sim(Pose2D(1.56, -0.5 - 0.2 - 0.1, math.pi / 2))    # 4 cm into its side
    assert gap(middle, sim.truth) < 0
    drive(sim, -0.2, 0.0, 1.0)
    assert gap(middle, sim.truth) > 0.1 and sim.collisions == 0
    # Once out, it is held off again.
    drive(sim, 0.2, 0.0, 3.0)
    assert sim.collisions == 1 and gap(middle, sim.truth) >= -COLLISION_TOLERANCE - 1e-9


def test_the_body_test_runs_only_near_a_body():
    bodies = Bodies(STATIONS, ROOM, WorldParams())
    assert bodies.hits(Pose2D(2.8, 0.5, 0.3)) == 0
    assert bodies._grid[0] == 15      # the grid's corner cell: only the walls can be reached
    open_cells = sum(1 for m in bodies._grid if m == 0)     # most of the room: no test at all
    assert open_cells * Bodies.CELL ** 2 > 0.6 * (ROOM.max_x - ROOM.min_x) * (ROOM.max_y - ROOM.min_y)
    # Anywhere a footprint overlaps something, the grid names it a candidate.
    for x in [ROOM.min_x + 0.05 * i for i in range(int((ROOM.max_x - ROOM.min_x) / 0.05) + 1)]:
        for y in [ROOM.min_y + 0.05 * j for j in range(int((ROOM.max_y - ROOM.min_y) / 0.05) + 1)]:
            for yaw in (0.0, 0.7, 2.0):
                pose = Pose2D(x, y, yaw)
                exact = Bodies(STATIONS, None, WorldParams()).hits(pose, -CONTACT_RELEASE)
                assert bodies.hits(pose, -CONTACT_RELEASE) >> 4 == exact
