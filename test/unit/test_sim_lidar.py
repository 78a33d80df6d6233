"""The simulated RPLidar A1 (leela_docking.sim.lidar): ray casting, the world, the scan model."""
import math
import os

import numpy as np
import pytest

from leela_docking.core.config import dataclass_from_params
from leela_docking.core.errors import ConfigError
from leela_docking.core.geometry import Pose2D
from leela_docking.safety.zones import (LidarMount, LidarSafetyParams, StationBox, ZoneClassifier,
                                        mask_stations, station_pose_3d)
from leela_docking.core.station import StationDatabase
from leela_docking.core.room import Room, load_room
from leela_docking.sim.lidar import (LIDAR_CHECKS, LIDAR_MOVED, LaserMount, LidarParams, LidarWorld,
                                     SimulatedLidar, box_segments, cast, check_lidar_params, circle_segments,
                                     mount_from_urdf, room_segments, station_segments)

URDF = os.path.join(os.path.dirname(__file__), "..", "..", "config", "leela.urdf")
STATIONS = os.path.join(os.path.dirname(__file__), "..", "..", "config", "stations.yaml")
EXACT = LidarParams(beams_min=361, beams_max=361, angle_jitter_deg=0.0, range_noise=0.0,
                    range_noise_fraction=0.0, dropout=0.0, grazing_dropout=0.0)
ROOM = room_segments(-1.0, 3.0, -2.0, 1.0)       # 4 x 3 m


def rng(seed=0):
    return np.random.default_rng(seed)


def nominal_angle(scan, direction):
    """Index of the beam whose nominal angle is nearest to ``direction`` (rad, laser frame)."""
    angles = scan.angle_min + scan.angle_increment * np.arange(len(scan.ranges))
    return int(np.argmin(np.abs(np.angle(np.exp(1j * (angles - direction))))))


# -- cast --------------------------------------------------------------------------------------
def test_a_beam_hits_each_wall_at_its_distance():
    r, cos_i = cast((0.5, -0.5), np.array([0.0, math.pi / 2, math.pi, -math.pi / 2]), ROOM)
    assert r == pytest.approx([2.5, 1.5, 1.5, 1.5])
    assert cos_i == pytest.approx([1.0, 1.0, 1.0, 1.0])


def test_a_diagonal_beam_and_a_corner():
    # 45 deg from (0, 0): the wall y = 1 at x = 1, distance sqrt(2), incidence 45 deg.
    r, cos_i = cast((0.0, 0.0), np.array([math.pi / 4]), ROOM)
    assert r[0] == pytest.approx(math.sqrt(2.0))
    assert cos_i[0] == pytest.approx(math.cos(math.pi / 4))
    # Straight into the corner (3, 1) from (0, -2): it is on both walls.
    angle = math.atan2(3.0, 3.0)
    r, _ = cast((0.0, -2.0 + 1e-9), np.array([angle]), ROOM)
    assert r[0] == pytest.approx(math.hypot(3.0, 3.0), abs=1e-6)


def test_the_nearest_of_several_segments_wins_and_rays_along_a_segment_do_not_hit_it():
    segments = np.array([[2.0, -1.0, 2.0, 1.0], [1.0, -1.0, 1.0, 1.0], [0.0, 0.0, 5.0, 0.0]])
    r, _ = cast((0.0, 0.0), np.array([0.0, math.pi]), segments)
    assert r[0] == pytest.approx(1.0)
    assert r[1] == math.inf


def test_no_segments_means_no_hits():
    r, cos_i = cast((0.0, 0.0), np.linspace(-3, 3, 7), np.zeros((0, 4)))
    assert np.all(r == math.inf) and np.all(cos_i == 0.0)


# -- world -----------------------------------------------------------------------------------------
def test_the_station_box_has_its_face_in_the_face_plane():
    station = Pose2D(-0.14, -0.69, 0.0)
    seg = station_segments(station, 0.4, 0.2)
    # A robot facing the station with base_link 0.18 m from the face sees it at 0.18 m.
    r, cos_i = cast((0.04, -0.69), np.array([math.pi, math.pi - 0.5]), seg)
    assert r[0] == pytest.approx(0.18)
    assert r[1] == pytest.approx(0.18 / math.cos(0.5))
    # Beside the face (more than 0.2 m off the normal) the beam misses.
    r, _ = cast((0.04, -0.69), np.array([math.pi - math.atan2(0.21, 0.18)]), seg)
    assert r[0] == math.inf
    # From behind, its back side is 0.2 m behind the face.
    r, _ = cast((-1.0, -0.69), np.array([0.0]), seg)
    assert r[0] == pytest.approx(1.0 - 0.34)


def test_a_turned_station_box():
    station = Pose2D(1.0, 2.0, math.pi / 2)     # face normal along +y
    seg = station_segments(station, 0.4, 0.2)
    r, _ = cast((1.0, 3.0), np.array([-math.pi / 2]), seg)
    assert r[0] == pytest.approx(1.0)


def test_box_and_circle_obstacles():
    box = box_segments(Pose2D(1.0, 0.0, math.pi / 4), 0.2, 0.2)
    r, _ = cast((0.0, 0.0), np.array([0.0]), box)
    assert r[0] == pytest.approx(1.0 - 0.1 * math.sqrt(2.0))
    leg = circle_segments(1.0, 0.0, 0.05, sides=12)
    r, _ = cast((0.0, 0.0), np.array([0.0]), leg)
    # The polygon contains the circle: its sides touch it, its corners stick out.
    assert 1.0 - 0.05 / math.cos(math.pi / 12) - 1e-9 <= r[0] <= 0.95 + 1e-9


def test_run_time_obstacles_are_added_replaced_and_removed():
    world = LidarWorld(ROOM)
    origin, ahead = (0.0, 0.0), np.array([0.0])
    assert cast(origin, ahead, world.segments)[0][0] == pytest.approx(3.0)
    world.set_obstacle("legs/0", box_segments(Pose2D(1.0, 0.0, 0.0), 0.1, 0.1))
    assert cast(origin, ahead, world.segments)[0][0] == pytest.approx(0.95)
    world.set_obstacle("legs/0", box_segments(Pose2D(0.5, 0.0, 0.0), 0.1, 0.1))
    assert cast(origin, ahead, world.segments)[0][0] == pytest.approx(0.45)
    assert world.remove_obstacle("legs/0")
    assert not world.remove_obstacle("legs/0")
    assert cast(origin, ahead, world.segments)[0][0] == pytest.approx(3.0)
    world.set_obstacle("a", box_segments(Pose2D(1.0, 0.0, 0.0), 0.1, 0.1))
    world.clear_obstacles()
    assert len(world.segments) == 4


def test_the_world_is_the_rooms_walls_and_the_stations_bodies():
    room = load_room()
    world = LidarWorld.from_params(LidarParams(), [Pose2D(-0.14, -0.69, 0.0)])   # the default room
    assert len(world.segments) == 8
    assert world.segments[:4] == pytest.approx(room_segments(room.min_x, room.max_x, room.min_y, room.max_y))
    # Against room301's face from its approach point, past its edge to the wall behind it.
    r, _ = cast((0.66, -0.69), np.array([math.pi]), world.segments)
    assert r[0] == pytest.approx(0.80)
    r, _ = cast((0.66, -0.30), np.array([math.pi]), world.segments)
    assert r[0] == pytest.approx(0.66 - room.min_x)
    other = Room("small", -1.0, 1.0, -1.0, 1.0)
    world = LidarWorld.from_params(LidarParams(), [], other)
    assert cast((0.0, 0.0), np.array([0.0]), world.segments)[0][0] == pytest.approx(1.0)


# -- mounting ------------------------------------------------------------------------------------
def test_the_urdf_mount_of_leela():
    with open(URDF) as f:
        t = mount_from_urdf(f.read(), "base_link", "laser")
    assert t.translation == pytest.approx([0.0, 0.0, 0.21])
    mount = LaserMount.from_transform(t)
    assert mount.tilt == pytest.approx(0.0)
    assert mount.base_directions(np.array([0.3]))[0] == pytest.approx(0.3)


def test_a_chain_of_joints_turned_round_and_upside_down():
    urdf = """<robot name="r"><link name="base_link"/><link name="plate"/><link name="laser"/>
      <joint name="a" type="fixed"><parent link="base_link"/><child link="plate"/>
        <origin xyz="0.1 0 0.2" rpy="0 0 1.5707963267948966"/></joint>
      <joint name="b" type="fixed"><parent link="plate"/><child link="laser"/>
        <origin xyz="0.05 0 0" rpy="0 0 1.5707963267948966"/></joint></robot>"""
    mount = LaserMount.from_transform(mount_from_urdf(urdf, "base_link", "laser"))
    assert (mount.x, mount.y) == pytest.approx((0.1, 0.05))
    assert mount.base_directions(np.array([0.0, 0.5])) == pytest.approx([math.pi, -math.pi + 0.5])
    flipped = LaserMount.planar(upside_down=True)
    assert flipped.base_directions(np.array([0.5]))[0] == pytest.approx(-0.5)
    assert flipped.tilt == pytest.approx(math.pi)
    with pytest.raises(ValueError, match="no chain"):
        mount_from_urdf(urdf, "base_link", "camera")
    with pytest.raises(ValueError, match="not XML"):
        mount_from_urdf("<robot", "base_link", "laser")


# -- the scan ------------------------------------------------------------------------------------
def test_an_exact_scan_in_the_laser_frame_of_a_turned_lidar():
    world = LidarWorld(ROOM)
    robot = Pose2D(0.5, -0.5, math.pi / 2)           # facing the wall y = 1, 1.5 m away
    mount = LaserMount.planar(0.1, 0.0, math.pi)     # lidar 0.1 m ahead, turned round
    scan = SimulatedLidar(EXACT, rng()).scan(world, robot, mount)
    assert len(scan.ranges) == 361
    assert (scan.angle_min, scan.angle_max) == (-math.pi, math.pi)
    assert scan.angle_increment == pytest.approx(2 * math.pi / 360)
    # Laser angle pi (its back) is the robot's front: the wall 1.5 - 0.1 m away.
    assert scan.ranges[nominal_angle(scan, math.pi)] == pytest.approx(1.4)
    assert scan.ranges[0] == pytest.approx(1.4)      # -pi: the same direction
    # Laser angle 0 is the robot's back: the wall y = -2, 1.6 m behind the lidar at y = -0.4.
    assert scan.ranges[nominal_angle(scan, 0.0)] == pytest.approx(1.6)
    # Laser angle +pi/2 is the robot's right (map +x): the wall x = 3, 2.5 m away.
    assert scan.ranges[nominal_angle(scan, math.pi / 2)] == pytest.approx(2.5)


def test_beams_into_free_space_and_beyond_range_max_are_inf_and_too_near_is_minus_inf():
    p = LidarParams(**{**EXACT.__dict__, "range_max": 4.0})
    world = LidarWorld(np.array([[5.0, -1.0, 5.0, 1.0]]))
    scan = SimulatedLidar(p, rng()).scan(world, Pose2D(), LaserMount.planar())
    assert scan.ranges[nominal_angle(scan, 0.0)] == math.inf          # 5 m > range_max 4 m
    assert scan.ranges[nominal_angle(scan, math.pi / 2)] == math.inf  # nothing there
    world = LidarWorld(np.array([[0.1, -1.0, 0.1, 1.0]]))
    scan = SimulatedLidar(p, rng()).scan(world, Pose2D(), LaserMount.planar())
    assert scan.ranges[nominal_angle(scan, 0.0)] == -math.inf         # 0.1 m < range_min 0.15
    i = nominal_angle(scan, 1.0)
    beam = scan.angle_min + i * scan.angle_increment
    assert scan.ranges[i] == pytest.approx(0.1 / math.cos(beam))


def test_noise_beam_count_and_dropouts_are_seeded_and_plausible():
    world = LidarWorld(ROOM)
    p = LidarParams()
    a = [SimulatedLidar(p, rng(7)).scan(world, Pose2D(0.5, -0.5, 0.3), LaserMount.planar())
         for _ in range(2)]
    np.testing.assert_array_equal(a[0].ranges, a[1].ranges)
    lidar = SimulatedLidar(p, rng(7))
    scans = [lidar.scan(world, Pose2D(0.5, -0.5, 0.3), LaserMount.planar()) for _ in range(200)]
    counts = {len(s.ranges) for s in scans}
    assert counts <= set(range(355, 363)) and len(counts) >= 6
    assert not np.array_equal(scans[0].ranges[:300], scans[1].ranges[:300])
    # The beam straight ahead: noise about 1 mm + 0.5 % of ~2.6 m.
    exact = SimulatedLidar(EXACT, rng()).scan(world, Pose2D(0.5, -0.5, 0.3), LaserMount.planar())
    truth = exact.ranges[nominal_angle(exact, 0.0)]
    ahead = np.array([s.ranges[nominal_angle(s, 0.0)] for s in scans])
    ahead = ahead[np.isfinite(ahead)]
    sigma = p.range_noise + p.range_noise_fraction * truth
    assert abs(np.mean(ahead) - truth) < 4 * sigma
    assert 0.5 * sigma < np.std(ahead) < 2.0 * sigma
    # Dropouts: about 1 % of the beams, plus grazing ones; never NaN.
    dropped = np.mean([np.mean(s.ranges == math.inf) for s in scans])
    assert 0.003 < dropped < 0.05
    assert not any(np.isnan(s.ranges).any() for s in scans)
    assert all(((s.intensities > 0) == np.isfinite(s.ranges)).all() for s in scans)


def test_a_scan_of_the_default_world_with_legs_sees_the_nearest_leg():
    """(Its speed is a benchmark's business, not a test's.)"""
    p = LidarParams()
    world = LidarWorld.from_params(p, [Pose2D(-0.14, -0.69, 0.0)])
    for i in range(5):   # ~30 segments: 8 fixed plus a few legs
        world.set_obstacle(f"leg{i}", circle_segments(1.0 + 0.2 * i, -0.69, 0.04, sides=4))
    assert 25 <= len(world.segments) <= 35
    lidar = SimulatedLidar(p, rng())
    scan = lidar.scan(world, Pose2D(0.66, -0.69, 0.0), LaserMount.planar())
    ahead = np.asarray(scan.ranges)[np.abs(np.asarray(scan.angle_min + scan.angle_increment
                                                       * np.arange(len(scan.ranges)))) < 0.02]
    finite = ahead[np.isfinite(ahead)]
    assert finite.size and abs(float(np.min(finite)) - (1.0 - 0.04 - 0.66)) < 0.03   # the first leg


# -- against the lidarSafety zones (config/lidar_safety.yaml's defaults) --------------------------
STATION = StationDatabase.from_yaml_file(STATIONS).get("room301")     # face at (-0.14, -0.69)
OLD_ZONES = dict(aD=0.17, aU=0.17)         # before the station mask: the front not watched


def zones_code(robot, p=EXACT, mask=True, margin=None, **zones):
    """lidarSafety's code for a scan of the default world from ``robot`` (map), the station
    masked as the node does it (the robot perfectly localised) unless ``mask`` is false."""
    world = LidarWorld.from_params(p, [STATION])
    safety = LidarSafetyParams(**zones)
    classifier = ZoneClassifier(safety.dock_zone(), safety.undock_zone())
    scan = SimulatedLidar(p, rng()).scan(world, robot, LaserMount.planar())
    ranges = scan.ranges
    if mask:
        box = StationBox(*STATION.body())
        lidar_T_station = station_pose_3d(*robot).inverse().compose(station_pose_3d(*STATION.pose))
        ranges = mask_stations(ranges, scan.angle_min, scan.angle_increment, scan.range_min,
                               scan.range_max, [(box, lidar_T_station)],
                               safety.station_mask_margin if margin is None else margin).ranges
    code, _ = classifier.classify_scan(ranges, scan.angle_min, scan.angle_increment,
                                       scan.range_min, scan.range_max, LidarMount())
    return code


def mating(yaw_error=0.0):
    """base_link with the plates (0.18 m ahead) on room301's face, turned by ``yaw_error``."""
    yaw = math.pi + yaw_error
    return Pose2D(-0.14 - 0.18 * math.cos(yaw), -0.69 - 0.18 * math.sin(yaw), yaw)


def test_the_station_face_at_contact_is_masked_out_of_the_zones():
    assert zones_code(Pose2D(0.66, -0.69, math.pi), mask=False) == 0
    for deg in (0.0, 2.0, -2.6, 4.0, 8.0, -8.0):
        assert zones_code(mating(math.radians(deg))) == 0, deg
        assert zones_code(mating(math.radians(deg)), p=LidarParams()) == 0, deg
    # Unmasked, the face at 0.18 m is inside the dock zone's front (aD 0.35 m).
    assert zones_code(mating(), mask=False) == 1


def test_without_the_mask_the_face_enters_both_zones_beyond_about_2_3_degrees_of_yaw_error():
    # The limit that made the station mask necessary, with the zones of before (aD = aU = 0.17 m,
    # bD 0.25, bU 0.20) and the 0.4 m wide face: the plates touch at 0.18 m, but with a heading
    # error err the face's edge, 0.2 m to the side, comes 0.2 * tan(err) nearer, inside
    # a = 0.17 m (less the 1-degree bins' over-reach) from err ~2.3 deg on, and it lies within
    # both zones' sides. The endstop closes up to 8 deg (contact_yaw_tolerance).
    for deg in (0.0, 1.0, 2.0, -2.0):
        assert zones_code(mating(math.radians(deg)), mask=False, **OLD_ZONES) == 0, deg
    for deg in (2.6, -2.6, 4.0, 8.0):
        assert zones_code(mating(math.radians(deg)), mask=False, **OLD_ZONES) == 3, deg


def test_parameter_checks():
    ok = dataclass_from_params(LidarParams, {"obstacles": [[1, 2, 0, 0.1, 0.1]]}, "l/", LIDAR_CHECKS)
    assert ok.obstacles == [[1, 2, 0, 0.1, 0.1]]
    with pytest.raises(ConfigError, match="l/obstacles"):
        dataclass_from_params(LidarParams, {"obstacles": [[1, 2, 0]]}, "l/", LIDAR_CHECKS)
    with pytest.raises(ConfigError, match="l/dropout"):
        dataclass_from_params(LidarParams, {"dropout": 1.5}, "l/", LIDAR_CHECKS)
    with pytest.raises(ConfigError, match="l/beams_max"):
        check_lidar_params(LidarParams(beams_min=362, beams_max=355), "l/")
    with pytest.raises(ConfigError, match="l/room_max_x': is no longer a parameter: .*config/rooms.yaml"):
        dataclass_from_params(LidarParams, {"room_max_x": 2.66}, "l/", LIDAR_CHECKS, LIDAR_MOVED)
    check_lidar_params(LidarParams())


# -- the horizon (the lockstep world casts only what lidarSafety's zones can see) ---------------
@pytest.mark.parametrize("pose", [Pose2D(0.5, -0.5, 0.3), Pose2D(-0.7, 0.6, 2.0),    # near walls
                                  Pose2D(1.0, -0.5, -1.0)])                        # open floor
@pytest.mark.parametrize("horizon", [0.3, 0.6, 1.2])
def test_a_horizon_keeps_the_draws_and_every_reading_within_it(pose, horizon):
    world = LidarWorld(np.vstack([ROOM, circle_segments(0.9, -0.1, 0.06)]))
    params = LidarParams()
    full_lidar, near_lidar = SimulatedLidar(params, rng(4)), SimulatedLidar(params, rng(4))
    mount = LaserMount.planar(0.05, 0.0)
    for _ in range(3):     # the next scans too: the same random stream
        full = full_lidar.scan(world, pose, mount)
        near = near_lidar.scan(world, pose, mount, horizon=horizon)
        assert len(full.ranges) == len(near.ranges)
        within = np.abs(full.ranges) <= horizon - 0.05     # noise: a few mm
        assert np.array_equal(full.ranges[within], near.ranges[within])
        assert np.all(np.isposinf(near.ranges[np.abs(full.ranges) > horizon + 0.05]))
    assert full_lidar.rng.random() == near_lidar.rng.random()


def test_nothing_within_the_horizon_reads_plus_inf_everywhere():
    scan = SimulatedLidar(LidarParams(), rng(2)).scan(LidarWorld(ROOM), Pose2D(1.0, -0.5, 0.0),
                                                     LaserMount.planar(), horizon=0.5)
    assert np.all(np.isposinf(scan.ranges)) and len(scan.ranges) >= LidarParams().beams_min


def test_near_holds_every_segment_within_the_horizon_and_follows_new_obstacles():
    world = LidarWorld(ROOM)
    g = np.random.default_rng(5)
    for x, y in g.uniform([-0.9, -1.9], [2.9, 0.9], size=(200, 2)):
        near = world.near(x, y, 0.6)
        exact = world.geometry.select(world.geometry.distance((x, y)) <= 0.6)
        kept = {tuple(c) for c in near.cols.T.tolist()}
        assert {tuple(c) for c in exact.cols.T.tolist()} <= kept
        assert np.all(near.distance((x, y)) <= 0.6 + LidarWorld.NEAR_CELL)
    assert len(world.near(1.0, -0.5, 0.6)) == 0                   # the middle of the room
    world.set_obstacle("person", circle_segments(1.3, -0.5, 0.06))
    assert len(world.near(1.0, -0.5, 0.6)) == 12                  # the cache follows the world
    world.remove_obstacle("person")
    assert len(world.near(1.0, -0.5, 0.6)) == 0
