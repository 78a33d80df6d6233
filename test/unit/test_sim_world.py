"""Station face blocking and the dock endstop (leela_docking.sim.world)."""
import dataclasses
import math

import pytest

from leela_docking.geometry import Pose2D
from leela_docking.sim.diff_drive import MotorParams
from leela_docking.sim.simulator import Simulator
from leela_docking.sim.world import (WorldParams, block_at_face, connector_alignment,
                                     endstop_closed)
from leela_docking.station import Station, StationMarker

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
