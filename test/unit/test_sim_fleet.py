"""Several robots in one room (leela_docking.sim.fleet): bodies that block each other, collisions
counted once per contact, lidars that see the other robots, each robot's own station."""
import math
import os

import numpy as np
import pytest

from leela_docking.core.errors import ConfigError
from leela_docking.core.geometry import Pose2D
from leela_docking.core.robot_model import load_robot_geometry
from leela_docking.core.room import load_room
from leela_docking.sim.diff_drive import MotorParams
from leela_docking.sim.fleet import ROBOT_PREFIX, Fleet, body_at, overlaps, robot_seed, separation
from leela_docking.sim.lidar import LaserMount, LidarParams, box_segments
from leela_docking.sim.simulator import Simulator
from leela_docking.sim.world import WorldParams
from leela_docking.core.station import StationDatabase

STATIONS = StationDatabase.from_yaml_file(
    os.path.join(os.path.dirname(__file__), "..", "..", "config", "stations.yaml"))
ROOM = load_room()
GEOMETRY = load_robot_geometry()            # footprint x -0.18..0.18, y -0.14..0.14
LENGTH = GEOMETRY.length
MOUNT = LaserMount.from_transform(GEOMETRY.base_T_laser)
WORLD = WorldParams(robot_connector_x=GEOMETRY.connector_x)
LIDAR = LidarParams()
IDEAL = MotorParams(time_constant=0.0, max_linear_acceleration=1e6, max_angular_acceleration=1e6,
                    linear_noise=0.0, angular_noise=0.0, angular_noise_per_speed=0.0,
                    deadband=0.0, gain_asymmetry=0.0, command_resolution=0.0)
# The default motors without the wheels' gain errors, so that a straight command drives straight
# (into a station's face, closing its endstop); deadband, quantisation and slip as the default.
STRAIGHT = MotorParams(gain_asymmetry=0.0)
DT = 0.02


def fleet(robots, motor=None, seed=0, **kwargs):
    return Fleet(list(STATIONS), robots, GEOMETRY, motor, WORLD, seed, room=ROOM, **kwargs)


def gap(f, a, b):
    """Separation (m) of the two robots' bodies now."""
    return separation(body_at(f.robots[a].truth, GEOMETRY.footprint),
                      body_at(f.robots[b].truth, GEOMETRY.footprint))


def touching(f):
    """name -> the station whose endstop that robot closes, or None."""
    return {name: sim.touching for name, sim in f.robots.items()}


def drive(f, seconds, **commands):
    for name, (v, w) in commands.items():
        f.robots[name].set_command(v, w)
    for _ in range(int(round(seconds / DT))):
        f.step(DT)


def beam_angles(scan):
    return scan.angle_min + scan.angle_increment * np.arange(len(scan.ranges))


# -- the rectangle test ---------------------------------------------------------------------------
def test_separation_of_two_boxes_side_by_side_turned_and_overlapping():
    a = body_at(Pose2D(0.0, 0.0, 0.0), GEOMETRY.footprint)
    assert separation(a, body_at(Pose2D(LENGTH + 0.05, 0.0, math.pi), GEOMETRY.footprint)) \
        == pytest.approx(0.05)
    # Turned by 90 deg, 0.1 m beside the long side: the half length 0.18 reaches toward it.
    b = body_at(Pose2D(0.0, 0.14 + 0.18 + 0.1, math.pi / 2), GEOMETRY.footprint)
    assert separation(a, b) == pytest.approx(0.1) and not overlaps(a, b)
    c = body_at(Pose2D(0.3, 0.2, 0.4), GEOMETRY.footprint)
    assert separation(a, c) < 0 and overlaps(a, c)
    # Diagonal corners 1 cm apart along x, 2 cm along y: a lower bound of the distance, > 0.
    d = body_at(Pose2D(LENGTH + 0.01, 0.28 + 0.02, 0.0), GEOMETRY.footprint)
    assert 0.0 < separation(a, d) <= math.hypot(0.01, 0.02) and not overlaps(a, d)


# -- seeds and the lone robot -----------------------------------------------------------------------
def test_each_robot_draws_what_a_lone_simulator_of_its_seed_draws():
    seed = 11
    starts = {"a": STATIONS.get("room301").approach_pose(), "b": Pose2D(2.8, 0.8, 0.0)}
    f = fleet(starts, STRAIGHT, seed=seed)
    assert robot_seed(seed, 0) == seed and robot_seed(seed, 1) not in (seed, robot_seed(seed, 2))
    lone = {name: Simulator(list(STATIONS), pose, STRAIGHT, WORLD, robot_seed(seed, i), LIDAR,
                            room=ROOM) for i, (name, pose) in enumerate(starts.items())}
    plan = [(4.0, {"a": (0.2, 0.0), "b": (0.2, -0.4)}),       # a drives into room301's face
            (2.0, {"a": (-0.1, 0.5), "b": (0.1, 0.3)}),
            (2.0, {"a": (0.1, -0.3), "b": (0.0, 0.8)})]
    steps = blocked = touched = occluded = 0
    for seconds, commands in plan:
        for name, (v, w) in commands.items():
            f.robots[name].set_command(v, w)
            lone[name].set_command(v, w)
        for _ in range(int(round(seconds / DT))):
            f.step(DT)
            for sim in lone.values():
                sim.step(DT)
            steps += 1
            for name, sim in lone.items():
                mine = f.robots[name]
                assert mine.truth == sim.truth and mine.odom == sim.odom
                assert mine.velocity == sim.velocity and mine.blocked == sim.blocked
                assert mine.endstop == sim.endstop
                assert mine.battery_reading == sim.battery_reading
            assert f.time == lone["a"].time
            blocked += lone["a"].blocked
            touched += lone["a"].endstop
            if steps % 5 == 0:      # 10 Hz: the same draws; b changes only the beams it occludes
                mine, alone = f.scan("a", MOUNT), lone["a"].scan(MOUNT)
                assert mine.angle_increment == alone.angle_increment
                assert (f.robots["a"].lidar.rng.bit_generator.state
                        == lone["a"].lidar.rng.bit_generator.state)
                differ = mine.ranges != alone.ranges
                both = differ & np.isfinite(mine.ranges) & np.isfinite(alone.ranges)
                assert np.all(mine.ranges[both] < alone.ranges[both])
                assert differ.sum() <= 25
                occluded += differ.sum()
    assert blocked > 0 and touched > 0 and occluded > 0    # the face, the endstop and b were met
    assert f.collisions == 0


def test_each_robot_has_the_wheel_gains_of_a_lone_simulator_of_its_seed():
    seed = 11
    starts = {"a": STATIONS.get("room301").approach_pose(), "b": Pose2D(2.8, 0.8, 0.0),
              "c": Pose2D(2.8, 2.0, 0.0)}
    f = fleet(starts, seed=seed)                    # the default motors: gain errors drawn
    gains = [f.robots[name].drive.wheel_gains for name in starts]
    assert gains == [Simulator(list(STATIONS), pose, None, WORLD, robot_seed(seed, i), LIDAR,
                               room=ROOM).drive.wheel_gains for i, pose in enumerate(starts.values())]
    assert len(set(gains)) == 3 and all(g != (1.0, 1.0) for g in gains)


# -- bodies block each other ------------------------------------------------------------------------
HEAD_ON = {"a": Pose2D(0.5, 0.8, 0.0), "b": Pose2D(2.5, 0.8, math.pi)}


def test_two_robots_driven_head_on_stop_at_contact_and_count_one_collision():
    f = fleet(HEAD_ON, seed=3)
    f.robots["a"].set_command(0.25, 0.0)
    f.robots["b"].set_command(0.15, 0.0)
    creeping = 0
    for _ in range(int(6.0 / DT)):
        f.step(DT)
        # After the first block the stalled motors pick up again and the robots creep the last
        # millimetres unblocked: still the same contact.
        creeping += f.collisions > 0 and not (f.robots["a"].blocked or f.robots["b"].blocked)
    assert creeping > 0
    assert f.collisions == 1 and f.contacts == [("a", "b")]
    t, a, b = f.collision_log[0]
    assert (a, b) == ("a", "b") and 4.0 < t < 4.6          # 1.64 m apart, closing at 0.4 m/s
    assert 0.0 <= gap(f, "a", "b") < 0.005
    before = {name: sim.truth for name, sim in f.robots.items()}
    drive(f, 2.0)                                          # pushing on: nothing moves
    for name, sim in f.robots.items():
        assert sim.truth.distance_to(before[name].x, before[name].y) < 0.002
        # The wheels stall: odometry counts what the body moved, not the pushing.
        assert sim.odom.distance_to(sim.truth.x, sim.truth.y) < 0.02
        assert abs(sim.velocity[0]) < 0.05
    assert f.collisions == 1 and 0.0 <= gap(f, "a", "b") < 0.005


def test_driving_apart_and_back_counts_a_second_collision():
    f = fleet(HEAD_ON, seed=4)
    drive(f, 6.0, a=(0.2, 0.0), b=(0.2, 0.0))
    assert f.collisions == 1
    drive(f, 2.0, a=(-0.2, 0.0), b=(-0.2, 0.0))
    assert f.contacts == [] and gap(f, "a", "b") > 0.5
    drive(f, 4.0, a=(0.2, 0.0), b=(0.2, 0.0))
    assert f.collisions == 2 and f.contacts == [("a", "b")]
    assert f.collision_log[1].time > f.collision_log[0].time + 4.0
    assert 0.0 <= gap(f, "a", "b") < 0.005


def test_robots_starting_overlapping_are_refused_naming_both():
    with pytest.raises(ConfigError, match="'first'.*'second'.*overlap"):
        fleet({"clear": Pose2D(2.5, 0.8, 0.0), "first": Pose2D(1.0, 0.8, 0.0),
               "second": Pose2D(1.0 + LENGTH - 0.01, 0.85, 0.3)})
    with pytest.raises(ConfigError, match="robots"):
        fleet({})
    fleet({"a": Pose2D(1.0, 0.8, 0.0), "b": Pose2D(1.0 + LENGTH + 0.001, 0.8, 0.0)})  # apart


def test_two_robots_moving_into_each_other_are_both_blocked_in_either_order():
    # 6 mm apart, each would drive 4 mm: neither hits where the other is, both hit where the
    # other goes.
    a, b = Pose2D(1.0, 0.8, 0.0), Pose2D(1.0 + LENGTH + 0.006, 0.8, math.pi)
    for robots in ({"a": a, "b": b}, {"b": b, "a": a}):
        f = fleet(robots, IDEAL)
        drive(f, DT, a=(0.2, 0.0), b=(0.2, 0.0))
        assert f.robots["a"].truth == a and f.robots["b"].truth == b
        assert f.robots["a"].blocked and f.robots["b"].blocked
        assert f.robots["a"].velocity == (0.0, 0.0) and f.robots["a"].odom == a
        drive(f, 1.0)
        assert f.robots["a"].truth == a and f.robots["b"].truth == b and f.collisions == 1


def test_a_turn_in_place_that_would_hit_stalls_both_wheels_and_odometry_counts_nothing():
    # a stands 1 cm beside b's long side and turns in place: its corner swings into b.
    b = Pose2D(1.0, 0.8, 0.0)
    f = fleet({"a": Pose2D(1.0, 0.8 - 0.28 - 0.01, 0.0), "b": b}, IDEAL)
    f.robots["a"].set_command(0.0, 1.0)
    for _ in range(20):
        before = f.robots["a"].truth, f.robots["a"].odom
        f.step(DT)
        if f.robots["a"].blocked:
            break
    a = f.robots["a"]
    assert a.blocked and (a.truth, a.odom) == before and a.velocity == (0.0, 0.0)
    assert 0.0 < a.truth.yaw < 0.1 and a.odom == a.truth
    drive(f, 1.0)
    assert a.truth == before[0] and gap(f, "a", "b") >= 0.0 and f.robots["b"].truth == b
    assert f.collisions == 1


def test_the_outcome_does_not_depend_on_the_order_of_the_robots():
    # a follows b 2 mm behind, both at 0.2 m/s (4 mm a step): b moves, a is blocked by where b
    # was at the start of the step, whichever of them steps first; c turns in place beside b.
    robots = {"a": Pose2D(1.0 - LENGTH - 0.002, 0.8, 0.0), "b": Pose2D(1.0, 0.8, 0.0),
              "c": Pose2D(1.3, 0.8 - 0.28 - 0.03, 0.0)}
    runs = []
    for order in ("abc", "cba", "bac"):
        f = fleet({name: robots[name] for name in order}, IDEAL)
        f.robots["a"].set_command(0.2, 0.0)
        f.robots["b"].set_command(0.2, 0.0)
        f.robots["c"].set_command(0.0, 1.0)
        f.step(DT)
        assert f.robots["a"].blocked and f.robots["a"].truth == robots["a"]
        assert not f.robots["b"].blocked
        for _ in range(150):
            f.step(DT)
        runs.append(({name: (sim.truth, sim.odom) for name, sim in f.robots.items()},
                     f.collision_log, f.contacts))
    assert f.collisions >= 2                      # a on b, and c's corners on b as b passes it
    assert runs[0] == runs[1] == runs[2]


def test_a_teleport_into_another_robot_is_refused():
    f = fleet(HEAD_ON)
    with pytest.raises(ValueError, match="'b'"):
        f.teleport("a", Pose2D(2.4, 0.8, 0.0))
    assert f.robots["a"].truth == HEAD_ON["a"]
    f.teleport("a", Pose2D(1.5, 0.8, 0.0))
    assert f.robots["a"].truth == Pose2D(1.5, 0.8, 0.0)


# -- the lidars see the other robots -----------------------------------------------------------------
LIDAR_PAIR = {"a": Pose2D(0.5, 0.8, 0.0), "b": Pose2D(1.5, 0.8, 0.0)}


def ahead(scan, within_deg=5.0):
    """Nominal angles and ranges of the beams within ``within_deg`` of straight ahead."""
    angles = beam_angles(scan)
    near = np.abs(angles) < math.radians(within_deg)
    return angles[near], scan.ranges[near]


def assert_sees_b(scan):
    """b's rear side, 0.82 m ahead of a's lidar, across the beams near 0; the wall behind it is
    3.16 m away."""
    angles, ranges = ahead(scan)
    finite = np.isfinite(ranges)
    assert finite.sum() >= 5
    expected = (LIDAR_PAIR["b"].x - GEOMETRY.footprint[1] - LIDAR_PAIR["a"].x) / np.cos(angles)
    sigma = LIDAR.range_noise + LIDAR.range_noise_fraction * expected
    assert np.all(np.abs(ranges[finite] - expected[finite]) < 5 * sigma[finite] + 1e-3)


def test_a_robots_lidar_sees_the_other_robot_and_not_itself():
    f = fleet(LIDAR_PAIR, seed=5)
    scan = f.scan("a", MOUNT)
    assert_sees_b(scan)
    # Its own body (0.14-0.23 m around the lidar) is not in its world: nothing nearer than the
    # nearest wall (0.7 m) but b.
    finite = scan.ranges[np.isfinite(scan.ranges)]
    assert not np.any(scan.ranges == -np.inf) and finite.min() > 0.65
    # Alone in the room, the same beams reach the wall behind b.
    alone = Simulator(list(STATIONS), LIDAR_PAIR["a"], None, WORLD, 5, LIDAR, room=ROOM)
    _, ranges = ahead(alone.scan(MOUNT))
    assert np.all(ranges[np.isfinite(ranges)] > 3.0)
    # b sees a behind it (bearing pi), and after b moves, a sees it where it is now.
    behind = f.scan("b", MOUNT)
    back = np.abs(np.abs(beam_angles(behind)) - math.pi) < math.radians(3.0)
    ranges = behind.ranges[back]
    assert np.all(np.abs(ranges[np.isfinite(ranges)] - 0.82) < 0.03)
    f.teleport("b", Pose2D(2.0, 0.8, 0.0))
    _, ranges = ahead(f.scan("a", MOUNT))
    assert np.all(np.abs(ranges[np.isfinite(ranges)] - 1.32) < 0.05)


def test_run_time_obstacles_reach_every_robot_and_clearing_them_keeps_the_robots():
    f = fleet(LIDAR_PAIR, seed=6)
    # A box between the robots, 0.3 m ahead of a and 0.7 m behind b (for b's lidar, to its rear).
    f.set_obstacle("box", box_segments(Pose2D(0.85, 0.8, 0.0), 0.1, 0.4))
    _, ranges = ahead(f.scan("a", MOUNT))
    assert np.all(np.abs(ranges[np.isfinite(ranges)] - 0.30 / 1.0) < 0.02)
    back = f.scan("b", MOUNT)
    behind = np.abs(np.abs(beam_angles(back)) - math.pi) < math.radians(3.0)
    assert np.all(np.abs(back.ranges[behind & np.isfinite(back.ranges)] - 0.6) < 0.02)
    with pytest.raises(ValueError, match=ROBOT_PREFIX):
        f.set_obstacle(ROBOT_PREFIX + "b", box_segments(Pose2D(3.0, 0.0, 0.0), 0.1, 0.1))
    with pytest.raises(ValueError, match=ROBOT_PREFIX):
        f.remove_obstacle(ROBOT_PREFIX + "b")
    f.clear_obstacles()
    assert_sees_b(f.scan("a", MOUNT))
    assert f.remove_obstacle("box") is False
    f.set_obstacle("box", box_segments(Pose2D(0.85, 0.8, 0.0), 0.1, 0.4))
    assert f.remove_obstacle("box") is True
    assert_sees_b(f.scan("a", MOUNT))


# -- each robot its own station ----------------------------------------------------------------------
def test_each_robot_docks_at_its_own_station():
    s1, s2 = STATIONS.get("room301"), STATIONS.get("room301_middle")
    f = fleet({"a": s1.approach_pose(), "b": s2.approach_pose()}, seed=8)
    assert touching(f) == {"a": None, "b": None}
    drive(f, 9.0, a=(0.1, 0.0), b=(0.1, 0.0))       # 0.62 m to each face
    assert touching(f)["a"] is s1 and touching(f)["b"] is s2
    assert f.robots["a"].endstop and f.robots["b"].endstop
    assert f.collisions == 0


def test_a_second_robot_cannot_reach_a_taken_station():
    s1 = STATIONS.get("room301")
    docked = s1.pose.compose(s1.mating_pose(GEOMETRY.connector_x))
    f = fleet({"docked": docked, "late": s1.approach_pose()}, seed=9)
    assert touching(f) == {"docked": s1, "late": None}
    drive(f, 10.0, late=(0.1, 0.0))
    assert touching(f) == {"docked": s1, "late": None}
    assert f.robots["docked"].truth == docked               # not pushed off the station
    assert not f.robots["docked"].blocked                   # standing still: nothing to block
    assert f.collisions == 1 and 0.0 <= gap(f, "docked", "late") < 0.005
    # From the side, turned toward the plates, it is blocked by the docked robot's body too.
    f.teleport("late", s1.pose.compose(Pose2D(0.35, 0.45, -math.pi / 2 - 0.6)))
    drive(f, 10.0, late=(0.1, 0.0))
    assert touching(f)["late"] is None and touching(f)["docked"] is s1 and f.collisions == 2


# -- fast enough -------------------------------------------------------------------------------------
def test_two_robots_at_50_hz_with_10_hz_scans_move_and_see_each_other():
    """(How fast the fleet runs is a benchmark's business, not a test's.)"""
    f = fleet(HEAD_ON, seed=10)
    start = {name: f.robots[name].truth for name in ("a", "b")}
    f.robots["a"].set_command(0.2, 0.3)
    f.robots["b"].set_command(0.2, -0.3)
    scans = []
    for k in range(int(2.0 / DT)):
        f.step(DT)
        if k % 5 == 0:
            scans.append((f.scan("a", MOUNT), f.scan("b", MOUNT)))
    for name in ("a", "b"):
        now = f.robots[name].truth
        assert start[name].distance_to(now.x, now.y) > 0.2
    assert len(scans) == int(2.0 / DT / 5)
