"""The lidar safety core: zone limits, resampling of any LaserScan shape, the 0..3 code."""
import math
import os

import numpy as np
import pytest
import yaml
from hypothesis import assume, given, settings, strategies as st

from leela_docking.core.errors import ConfigError
from leela_docking.core.geometry import Pose2D, Transform3D, quaternion_from_yaw
from leela_docking.core.robot_model import load_robot_geometry
from leela_docking.core.geometry import wrap_angle
from leela_docking.safety.zones import (UNKNOWN_CODE, BIN_WIDTH, BOTH_ZONES, DOCK_ZONE, N_BINS, NO_OBSTACLE,
                                        TURN_ZONE, UNDOCK_ZONE, LidarMount, LidarSafetyCore,
                                        LidarSafetyParams, ScanMonitor, circle_limits, StationBox, Zone,
                                        ZoneClassifier, bin_limits, bin_of, in_stations, mask_stations,
                                        ray_limit, resample, scan_problem, station_pose_3d)

DEG = math.pi / 180.0
INF = float("inf")
NAN = float("nan")
CONFIG = os.path.join(os.path.dirname(__file__), "..", "..", "config", "lidar_safety.yaml")

DEFAULTS = LidarSafetyParams()
LEELA = ZoneClassifier(DEFAULTS.dock_zone(), DEFAULTS.undock_zone())
YAW_PI = LidarMount(math.pi)        # RPLidar mounted turned round, as it often is


# -- the reference geometry the tests judge the core by ------------------------------------------
def inside(zone, x, y):
    """Is the point (x, y), relative to the lidar along base_link's axes, strictly inside?"""
    return -zone.back < x < zone.front and -zone.side < y < zone.side


def distance_outside(zone, x, y):
    """Euclidean distance (m) of the point (x, y) from the rectangle; 0 inside or on it."""
    return math.hypot(max(x - zone.front, -zone.back - x, 0.0), max(abs(y) - zone.side, 0.0))


def bin_centre(index):
    """Direction (rad, in [-pi, pi)) of the centre of bin ``index``."""
    return wrap_angle(index * BIN_WIDTH)


def to_lidar(mount, direction):
    """base_link direction (rad) -> beam angle in the lidar frame (rad): LidarMount.to_base inverted."""
    return mount.yaw - direction if mount.mirrored else direction - mount.yaw


# -- scans built from points -------------------------------------------------------------------
def rplidar_scan(points, mount=LidarMount(), n=357, range_min=0.15, range_max=12.0):
    """An RPLidar-A1-like scan (angle_min -pi .. angle_max pi, ``n`` beams, so the beams do not
    fall on whole degrees) of base_link-aligned points (x, y) relative to the lidar: each point
    sets the nearest beam; every 17th beam is NaN, every 23rd +inf, the rest a far wall (5 m)."""
    inc = 2 * math.pi / (n - 1)
    ranges = [NAN if j % 17 == 0 else INF if j % 23 == 0 else 5.0 for j in range(n)]
    for x, y in points:
        theta = to_lidar(mount, math.atan2(y, x))
        j = int(round((theta + math.pi) / inc)) % (n - 1)
        r = math.hypot(x, y)
        ranges[j] = min(r, ranges[j]) if not math.isnan(ranges[j]) else r
    return dict(ranges=ranges, angle_min=-math.pi, angle_increment=inc, range_min=range_min,
                range_max=range_max)


def single_beam_scan(x, y, mount, n, k, inc, range_min, fill):
    """A scan of ``n`` beams whose beam ``k`` points exactly at (x, y); the others ``fill``."""
    theta = to_lidar(mount, math.atan2(y, x))
    ranges = [fill] * n
    ranges[k] = math.hypot(x, y)
    return dict(ranges=ranges, angle_min=theta - k * inc, angle_increment=inc,
                range_min=range_min, range_max=20.0)


def code_of(scan, classifier=LEELA, mount=LidarMount()):
    return classifier.classify_scan(mount=mount, **scan)[0]


# -- the exit distance of a ray ----------------------------------------------------------------
ZONE = Zone(front=0.3, side=0.2, back=0.4)


@pytest.mark.parametrize("angle, expected", [
    (0.0, 0.3), (math.pi, 0.4), (-math.pi, 0.4), (math.pi / 2, 0.2), (-math.pi / 2, 0.2),
    (math.atan2(0.2, 0.3), math.hypot(0.3, 0.2)),          # front-left corner
    (math.atan2(-0.2, 0.3), math.hypot(0.3, 0.2)),         # front-right corner
    (math.atan2(0.2, -0.4), math.hypot(0.4, 0.2)),         # back-left corner
    (math.atan2(-0.2, -0.4), math.hypot(0.4, 0.2)),        # back-right corner
    (30 * DEG, 0.3 / math.cos(30 * DEG)),                  # front side (0.346 < 0.2 / sin 30 = 0.4)
    (60 * DEG, 0.2 / math.sin(60 * DEG)),                  # left side
    (160 * DEG, 0.4 / math.cos(20 * DEG)),                 # back side (0.426 < 0.2 / sin 20 = 0.585)
    (2 * math.pi, 0.3), (-3 * math.pi / 2, 0.2),           # whole turns do not matter
])
def test_ray_limit_by_hand(angle, expected):
    assert float(ray_limit(ZONE, angle)) == pytest.approx(expected, rel=1e-12)


def test_ray_limit_is_vectorised():
    limits = ray_limit(ZONE, np.array([0.0, math.pi / 2, math.pi]))
    assert limits == pytest.approx([0.3, 0.2, 0.4])


# -- bins and precomputed limits ---------------------------------------------------------------
@pytest.mark.parametrize("degrees, index", [
    (0.0, 0), (0.49, 0), (0.5, 1), (-0.49, 0), (-0.51, 359), (1.0, 1), (90.0, 90), (180.0, 180),
    (-180.0, 180), (359.6, 0), (-90.0, 270), (720.2, 0),
])
def test_bin_of(degrees, index):
    assert int(bin_of(degrees * DEG)) == index


def test_bin_limits_by_hand():
    limits = bin_limits(ZONE)
    assert limits.shape == (N_BINS,)
    # Along an axis the limit is the side's distance at the bin's edge, half a degree off.
    assert limits[0] == pytest.approx(0.3 / math.cos(0.5 * DEG))
    assert limits[90] == pytest.approx(0.2 / math.cos(0.5 * DEG))
    assert limits[180] == pytest.approx(0.4 / math.cos(0.5 * DEG))
    assert limits[270] == pytest.approx(0.2 / math.cos(0.5 * DEG))
    # The bin holding a corner direction reaches that corner.
    for cx, cy in ZONE.corners():
        corner_bin = int(bin_of(math.atan2(cy, cx)))
        assert limits[corner_bin] == pytest.approx(math.hypot(cx, cy))


def test_square_zone_corner_beam_at_45_degrees():
    square = Zone(0.25, 0.25, 0.25)
    limits = bin_limits(square)
    for index in (45, 135, 225, 315):
        assert limits[index] == pytest.approx(math.hypot(0.25, 0.25))
    # The neighbours reach only their own edge next to the corner, 0.5 degree away from it.
    assert limits[44] == pytest.approx(0.25 / math.cos(44.5 * DEG))
    assert limits[46] == pytest.approx(0.25 / math.sin(45.5 * DEG))


def test_corner_on_a_bin_edge_counts_for_both_bins():
    # atan2(b, a) = 30.5 deg exactly: the edge between bins 30 and 31.
    a = 1.0
    zone = Zone(a, a * math.tan(30.5 * DEG), 1.0)
    limits = bin_limits(zone)
    corner = math.hypot(zone.front, zone.side)
    assert limits[30] == pytest.approx(corner)
    assert limits[31] == pytest.approx(corner)


@settings(max_examples=200)
@given(st.floats(0.05, 3.0), st.floats(0.05, 3.0), st.floats(0.05, 3.0))
def test_bin_limit_is_the_maximum_over_the_bin(a, b, c):
    zone = Zone(a, b, c)
    limits = bin_limits(zone)
    offsets = np.linspace(-0.5, 0.5, 201) * BIN_WIDTH
    samples = ray_limit(zone, np.arange(N_BINS)[:, None] * BIN_WIDTH + offsets[None, :])
    sampled_max = samples.max(axis=1)
    assert np.all(limits >= sampled_max * (1 - 1e-12))
    # ... and not more than the exit distance can grow over one sample step (slope <= r^2 / d).
    slack = max(a, b, c, math.hypot(max(a, c), b)) ** 2 / min(a, b, c) * (offsets[1] - offsets[0])
    assert np.all(limits <= sampled_max + slack)


# -- the lidar mount ---------------------------------------------------------------------------
def test_mount_from_quaternions():
    upright = LidarMount.from_quaternion((0.0, 0.0, 0.21), (0.0, 0.0, 0.0, 1.0))
    assert (upright.yaw, upright.mirrored, upright.x, upright.y) == (0.0, False, 0.0, 0.0)
    assert upright.tilt == pytest.approx(0.0)
    turned = LidarMount.from_quaternion((0.05, -0.01, 0.2), quaternion_from_yaw(math.pi))
    assert abs(turned.yaw) == pytest.approx(math.pi)
    assert not turned.mirrored and (turned.x, turned.y) == (0.05, -0.01)
    # Beam 0 of a lidar turned round looks backwards; its beam at +90 deg looks to the right.
    assert math.cos(float(turned.to_base(0.0))) == pytest.approx(-1.0)
    assert math.sin(float(turned.to_base(math.pi / 2))) == pytest.approx(-1.0)
    upside_down = LidarMount.from_quaternion((0, 0, 0), (1.0, 0.0, 0.0, 0.0))   # roll pi
    assert upside_down.mirrored and upside_down.yaw == pytest.approx(0.0)
    assert float(upside_down.to_base(0.3)) == pytest.approx(-0.3)
    pitched = LidarMount.from_quaternion((0, 0, 0), (0.0, 1.0, 0.0, 0.0))       # pitch pi
    assert pitched.mirrored and abs(pitched.yaw) == pytest.approx(math.pi)
    assert math.sin(float(pitched.to_base(math.pi / 2))) == pytest.approx(1.0)  # still left
    tilted = LidarMount.from_quaternion((0, 0, 0), (math.sin(0.05), 0.0, 0.0, math.cos(0.05)))
    assert tilted.tilt == pytest.approx(0.1)


@given(st.floats(-4, 4), st.booleans(), st.floats(-10, 10))
def test_mount_to_base_inverts_to_lidar(yaw, mirrored, direction):
    mount = LidarMount(yaw, mirrored)
    assert float(mount.to_base(to_lidar(mount, direction))) == pytest.approx(direction, abs=1e-9)


# -- scan headers ------------------------------------------------------------------------------
@pytest.mark.parametrize("header", [
    (360, -math.pi, math.pi, 2 * math.pi / 359, 0.15, 12.0),        # RPLidar A1 (rplidar_ros)
    (357, -math.pi, math.pi, 2 * math.pi / 356, 0.15, 12.0),
    (720, 0.0, 2 * math.pi - 0.5 * DEG, 0.5 * DEG, 0.1, 30.0),      # 720 beams from 0
    (1081, -135 * DEG, 135 * DEG, 0.25 * DEG, 0.02, 30.0),          # 270 deg scanner
    (360, math.pi, -math.pi + DEG, -DEG, 0.15, 12.0),               # negative increment
    (361, -math.pi, math.pi, DEG, 0.15, 12.0),                      # within one beam: accepted
    (1, 0.3, 0.3, 0.0, 0.1, 5.0),                                   # a single beam
])
def test_usable_scan_headers(header):
    assert scan_problem(*header) is None


@pytest.mark.parametrize("header, words", [
    ((0, -math.pi, math.pi, DEG, 0.15, 12.0), "zero beams"),
    ((300, -math.pi, math.pi, DEG, 0.15, 12.0), "imply 361"),
    ((363, -math.pi, math.pi, DEG, 0.15, 12.0), "363 beams"),
    ((360, -math.pi, math.pi, -DEG, 0.15, 12.0), "imply"),             # sign of the increment
    ((360, NAN, math.pi, DEG, 0.15, 12.0), "non-finite"),
    ((360, -math.pi, math.pi, 0.0, 0.15, 12.0), "angle_increment is 0"),
    ((360, -math.pi, math.pi - DEG, DEG, 12.0, 0.15), "inconsistent"),
    ((360, -math.pi, math.pi - DEG, DEG, -1.0, 12.0), "inconsistent"),
])
def test_unusable_scan_headers_are_named(header, words):
    problem = scan_problem(*header)
    assert problem is not None and words in problem


# -- resampling (REP-117) ----------------------------------------------------------------------
def test_resample_rep117_readings():
    # Four beams on the bins of 0, 90, 180 and 270 degrees, upright lidar.
    def nearest(values, range_min=0.15, range_max=12.0):
        return resample(values, 0.0, math.pi / 2, range_min, range_max).nearest[[0, 90, 180, 270]]
    assert list(nearest([1.0, INF, NAN, 0.05])) == [1.0, INF, INF, INF]   # NaN, < min: ignored
    assert list(nearest([-INF, 13.0, 0.15, 12.0])) == [0.0, INF, 0.15, 12.0]  # -inf: 0 (fail safe)
    out = resample([NAN, 0.05, INF, 2.0], 0.0, math.pi / 2, 0.15, 12.0)
    assert out.usable_beams == 2 and out.empty_bins == N_BINS - 2


def test_resample_takes_the_minimum_per_bin_and_leaves_empty_bins_free():
    # Three beams within bin 10 (9.6, 10.0, 10.4 deg) and one in bin 11.
    out = resample([2.0, 0.7, 1.5, 0.4], 9.6 * DEG, 0.4 * DEG, 0.1, 10.0)
    assert out.nearest[10] == 0.7 and out.nearest[11] == 0.4
    assert np.isinf(np.delete(out.nearest, [10, 11])).all()
    assert out.empty_bins == N_BINS - 2


def reference_resample(ranges, angle_min, inc, range_min, range_max, mount):
    """Beam by beam, in plain Python, for comparison."""
    nearest = [INF] * N_BINS
    for j, r in enumerate(ranges):
        if math.isnan(r) or (math.isfinite(r) and r < range_min):
            continue
        value = 0.0 if r == -INF else INF if r > range_max else r
        direction = mount.yaw + (-1 if mount.mirrored else 1) * (angle_min + j * inc)
        degrees = math.degrees(direction) % 360.0
        index = int(math.floor(degrees + 0.5)) % N_BINS
        nearest[index] = min(nearest[index], value)
    return nearest


reading = st.one_of(st.floats(0.0, 15.0), st.sampled_from([INF, -INF, NAN]))


@settings(max_examples=300)
@given(st.lists(reading, min_size=1, max_size=800), st.floats(-7, 7),
       st.sampled_from([DEG, 0.5 * DEG, -DEG, 2 * math.pi / 359, 0.37 * DEG, -0.25 * DEG, 3 * DEG]),
       st.floats(-4, 4), st.booleans())
def test_resample_matches_beam_by_beam(ranges, angle_min, inc, yaw, mirrored):
    mount = LidarMount(yaw, mirrored)
    got = resample(ranges, angle_min, inc, 0.15, 12.0, mount).nearest
    expected = reference_resample(ranges, angle_min, inc, 0.15, 12.0, mount)
    # Beams within 1e-9 deg of a bin edge may land on either side: compare away from edges only.
    directions = np.degrees(mount.to_base(angle_min + inc * np.arange(len(ranges)))) % 1.0
    assume(not np.any(np.abs(directions - 0.5) < 1e-7))
    assert list(got) == expected


# -- the zones as a robot sees them ------------------------------------------------------------
@settings(max_examples=1000)
@given(a=st.floats(0.05, 2.0), b=st.floats(0.05, 2.0), c=st.floats(0.05, 2.0),
       u=st.floats(-1.0, 1.0), v=st.floats(-1.0, 1.0), yaw=st.floats(-math.pi, math.pi),
       mirrored=st.booleans(), n=st.integers(1, 800), k_frac=st.floats(0, 1),
       inc=st.sampled_from([DEG, 2 * math.pi / 359, 0.5 * DEG, -DEG, 0.25 * DEG, 0.83 * DEG]),
       range_min=st.floats(0.0, 0.15), fill=st.sampled_from([INF, NAN, 30.0]))
def test_a_point_inside_a_zone_is_always_flagged(a, b, c, u, v, yaw, mirrored, n, k_frac, inc,
                                                 range_min, fill):
    zone = Zone(a, b, c)
    x = u * (a if u > 0 else c)
    y = v * b
    assume(inside(zone, x, y) and min(a - x, x + c, b - abs(y)) > 1e-9)
    assume(math.hypot(x, y) >= range_min)       # nearer than range_min the lidar cannot see it
    mount = LidarMount(yaw, mirrored)
    scan = single_beam_scan(x, y, mount, n, int(k_frac * (n - 1)), inc, range_min, fill)
    far = Zone(0.01, 0.01, 0.01)                # the other zone: empty around the lidar
    assert code_of(scan, ZoneClassifier(zone, far), mount) & DOCK_ZONE
    assert code_of(scan, ZoneClassifier(far, zone), mount) & UNDOCK_ZONE


@settings(max_examples=1000)
@given(a=st.floats(0.05, 2.0), b=st.floats(0.05, 2.0), c=st.floats(0.05, 2.0),
       x=st.floats(-5.0, 5.0), y=st.floats(-5.0, 5.0), yaw=st.floats(-math.pi, math.pi),
       mirrored=st.booleans(), n=st.integers(1, 800), k_frac=st.floats(0, 1),
       inc=st.sampled_from([DEG, 2 * math.pi / 359, 0.5 * DEG, -DEG, 0.25 * DEG, 0.83 * DEG]),
       fill=st.sampled_from([INF, NAN, 30.0]))
def test_a_point_outside_a_zone_beyond_the_bin_width_is_never_flagged(a, b, c, x, y, yaw, mirrored,
                                                                      n, k_frac, inc, fill):
    # A bin's limit is the farthest exit of its rays, so the flagged sector may over-reach the
    # rectangle by at most the chord of one bin at the point's range: range * BIN_WIDTH.
    zone = Zone(a, b, c)
    r = math.hypot(x, y)
    assume(distance_outside(zone, x, y) > r * (BIN_WIDTH + 1e-8) + 1e-9)
    mount = LidarMount(yaw, mirrored)
    scan = single_beam_scan(x, y, mount, n, int(k_frac * (n - 1)), inc, 0.0, fill)
    assert code_of(scan, ZoneClassifier(zone, zone), mount) == NO_OBSTACLE


@settings(max_examples=300)
@given(a=st.floats(0.05, 2.0), b=st.floats(0.05, 2.0), c=st.floats(0.05, 2.0),
       index=st.integers(0, N_BINS - 1), s=st.floats(0.0, 3.0))
def test_flagged_exactly_when_nearer_than_the_bin_limit(a, b, c, index, s):
    # At a bin's centre ray the code follows the precomputed limit exactly, and that limit is
    # never below the ray's own exit distance (so the exact zone test is never looser).
    zone = Zone(a, b, c)
    classifier = ZoneClassifier(zone, zone)
    centre = bin_centre(index)
    limit = classifier.dock_limits[index]
    assert limit >= float(ray_limit(zone, centre))
    r = s * limit
    assume(abs(r - limit) > 1e-12)
    nearest = np.full(N_BINS, INF)
    nearest[index] = r
    assert classifier.classify(nearest) == (BOTH_ZONES if r < limit else NO_OBSTACLE)
    x, y = r * math.cos(centre), r * math.sin(centre)
    if inside(zone, x, y):
        assert r < limit


# -- Leela's default zones ---------------------------------------------------------------------
ROBOT = load_robot_geometry()
# m, half of the URDF's 36 x 28 cm body; lidar at the centre; the plates on its front.
BODY_FRONT, BODY_SIDE = ROBOT.footprint[1], ROBOT.footprint[3]


@pytest.mark.parametrize("point, code", [
    ((0.5, 0.0), NO_OBSTACLE),                    # ahead, beyond the body: the docking way
    ((0.30, 0.0), DOCK_ZONE),                     # 12 cm ahead of the body: in the way driving on
    ((0.0, 0.19), BOTH_ZONES),                    # 5 cm beside the body
    ((0.0, 0.22), NO_OBSTACLE),                   # 8 cm beside: only the turning circle's (below)
    ((-0.20, 0.22), NO_OBSTACLE),
    ((-0.35, 0.0), UNDOCK_ZONE),                  # 17 cm behind the body: in the way backing out
    ((-0.43, 0.15), UNDOCK_ZONE),
    ((-0.22, 0.0), UNDOCK_ZONE),                  # 4 cm behind the body: not driving forward
    ((0.0, -0.17), BOTH_ZONES),                   # 3 cm beside the body
    ((0.16, 0.0), BOTH_ZONES),                    # over the body's front (e.g. a hand)
    ((-0.30, 0.23), NO_OBSTACLE),                 # beside and behind both
])
@pytest.mark.parametrize("mount", [LidarMount(), YAW_PI, LidarMount(0.0, True),
                                   LidarMount(math.pi / 2)])
def test_leela_default_zones(point, code, mount):
    assert code_of(rplidar_scan([point], mount), mount=mount) == code


@pytest.mark.parametrize("mount", [LidarMount(), YAW_PI])
def test_station_face_at_contact_is_an_obstacle_without_the_mask(mount):
    assert ROBOT.connector_x == BODY_FRONT == pytest.approx(0.18)
    assert ROBOT.base_T_laser.translation[:2] == pytest.approx([0.0, 0.0])
    # The front is watched now (aD 0.35): the face at contact (x = 0.18 m, the URDF's plates) is
    # in the dock zone unless masked; just outside the undock zone's front (aU 0.17).
    face = [(BODY_FRONT, y) for y in np.linspace(-0.2, 0.2, 161)]
    assert code_of(rplidar_scan(face, mount), mount=mount) == DOCK_ZONE
    # 1.5 cm nearer it is something on the robot's front: both zones.
    face = [(BODY_FRONT - 0.015, y) for y in np.linspace(-0.2, 0.2, 161)]
    assert code_of(rplidar_scan(face, mount), mount=mount) == BOTH_ZONES


def test_default_zones_cover_the_footprint_turning_circle_behind_and_beside():
    # Turning in place, the body's corners sweep a circle of radius hypot(0.18, 0.14) = 0.228 m;
    # the turning circle (TURN_ZONE) holds it everywhere, ahead too (the station is masked).
    from leela_docking.core.docking import DockingParams
    from leela_docking.sim.diff_drive import MotorParams
    radius = math.hypot(BODY_FRONT, BODY_SIDE)
    classifier = ZoneClassifier(DEFAULTS.dock_zone(), DEFAULTS.undock_zone(), radius + DEFAULTS.turn_clearance)
    limits = classifier.turn_limits(LidarMount())
    for angle in np.radians(np.arange(0, 360, 1.0)):
        assert limits[bin_of(angle)] > radius, math.degrees(angle)
    # Driving forward at the cruise speed: a scan, its latency and a control period (0.22 s), the
    # motors' lag (the core's stop is at once), and 5 cm more.
    cruise = DockingParams().cruise_speed
    assert DEFAULTS.aD - BODY_FRONT > 0.22 * cruise + cruise * MotorParams().time_constant + 0.05
    # Driving forward, 6 cm beside the body for the approach's curves.
    assert DEFAULTS.bD - BODY_SIDE == pytest.approx(0.06)
    # The undock zone's front stays just inside the body: the face at contact is outside it.
    assert DEFAULTS.aU < BODY_FRONT
    # Backing out at the undock zone: 27 cm clear behind the body.
    assert DEFAULTS.cU - BODY_FRONT == pytest.approx(0.27)
    assert DEFAULTS.bU > BODY_SIDE


# -- the station mask ---------------------------------------------------------------------------
BODY = StationBox(-0.20, 0.0, -0.20, 0.20)     # config/stations.yaml: face 0.40 wide, 0.20 deep
MARGIN = DEFAULTS.station_mask_margin


def pose3(x, y, yaw, mirrored=False, z=0.0):
    """A rigid 3D pose on the floor (turned by ``yaw``); ``mirrored``: seen from a frame upside
    down (turned by pi about its x axis), as an inverted lidar sees the world."""
    c, s = math.cos(yaw), math.sin(yaw)
    rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    if mirrored:
        rotation = np.diag([1.0, -1.0, -1.0]) @ rotation
    return Transform3D(rotation, np.array([x, y, z]))


def docked(turned=0.0, connector_x=BODY_FRONT):
    """lidar_T_station for a lidar at base_link's origin, the robot's plates on the face's
    centre, heading turned by ``turned`` (rad) from facing the station."""
    robot = Pose2D(-connector_x * math.cos(math.pi + turned), -connector_x * math.sin(math.pi + turned),
                   math.pi + turned)                       # base_link in the station frame
    return station_pose_3d(*robot).inverse()


def cast_box(box, lidar_T_station, n=357, wall=5.0):
    """An RPLidar-like scan (lidar frame) of the box's four sides and a round wall at ``wall``."""
    inc = 2 * math.pi / (n - 1)
    theta = -math.pi + inc * np.arange(n)
    station_T_lidar = lidar_T_station.inverse()
    origin = station_T_lidar.translation[:2]
    dirs = (station_T_lidar.rotation[:2, :2] @ np.vstack([np.cos(theta), np.sin(theta)])).T
    corners = [(box.x_max, box.y_max), (box.x_min, box.y_max), (box.x_min, box.y_min),
               (box.x_max, box.y_min)]
    ranges = np.full(n, wall)
    for (ax, ay), (bx, by) in zip(corners, corners[1:] + corners[:1]):
        e = np.array([bx - ax, by - ay])
        for j, d in enumerate(dirs):
            den = d[0] * -e[1] + e[0] * d[1]
            if abs(den) < 1e-12:
                continue
            w = np.array([ax, ay]) - origin
            t = (w[0] * -e[1] + e[0] * w[1]) / den
            u = (d[0] * w[1] - d[1] * w[0]) / den
            if t > 0 and 0 <= u <= 1:
                ranges[j] = min(ranges[j], t)
    return dict(ranges=list(ranges), angle_min=-math.pi, angle_increment=inc, range_min=0.15,
                range_max=12.0)


def masked(scan, stations, margin=MARGIN):
    return dict(scan, ranges=list(mask_stations(stations=stations, margin=margin, **scan).ranges))


@pytest.mark.parametrize("x, y, distance", [
    (-0.1, 0.0, 0.0), (0.0, 0.2, 0.0), (-0.2, -0.2, 0.0),        # inside, on the face, a corner
    (0.05, 0.0, 0.05), (-0.1, 0.26, 0.06), (-0.3, 0.0, 0.1),     # ahead, beside, behind
    (0.03, 0.24, 0.05), (-0.23, -0.24, 0.05),                    # beyond corners: Euclidean
])
def test_station_box_distance_by_hand(x, y, distance):
    assert float(BODY.distance(x, y)) == pytest.approx(distance)


def test_in_stations_by_hand():
    pose = docked()                 # face 0.18 m ahead of the lidar, its normal towards it
    points = np.array([
        [0.18, 0.10, 0.0],          # on the face
        [0.25, 0.0, 0.0],           # inside the body
        [0.13, 0.0, 0.0],           # 5 cm in front of the face: within the 6 cm margin
        [0.11, 0.0, 0.0],           # 7 cm in front: seen
        [0.13, 0.25, 0.0],          # 5 cm off the face and 5 cm beside: 7.1 cm from the corner
        [0.18, -0.255, 0.0],        # 5.5 cm beside the face's edge
        [0.45, 0.0, 0.0],           # 7 cm behind the station's back
    ])
    expected = [True, True, True, False, False, True, False]
    assert list(in_stations(points, [(BODY, pose)], MARGIN)) == expected
    assert not in_stations(points, [], MARGIN).any()
    # Two stations: either masks. Heights do not matter (a prism).
    other = pose3(-1.0, 0.0, 0.0)
    points2 = np.vstack([points, [[-1.1, 0.0, 0.5]]])
    assert list(in_stations(points2, [(BODY, pose), (BODY, other)], MARGIN)) == expected + [True]


def test_in_stations_with_a_lidar_upside_down():
    # The same world seen by an upside-down lidar: y (and z) of every point flip, so do the poses.
    flip = pose3(0.0, 0.0, 0.0, mirrored=True)
    station = docked(math.radians(6.0))
    points = np.column_stack([np.random.default_rng(1).uniform(-0.5, 0.6, (400, 2)), np.zeros(400)])
    upright = in_stations(points, [(BODY, station)], MARGIN)
    flipped = in_stations(points @ flip.rotation.T, [(BODY, flip.compose(station))], MARGIN)
    assert upright.any() and (~upright).any()
    assert list(upright) == list(flipped)


def test_mask_only_touches_returns():
    pose = docked()
    # Beams straight ahead (angle 0): on the face; NaN, -inf, +inf, below range_min, over max.
    scan = dict(ranges=[0.18, np.nan, -np.inf, np.inf, 0.10, 20.0, 0.18], angle_min=0.0,
                angle_increment=0.0, range_min=0.15, range_max=12.0)
    out = mask_stations(stations=[(BODY, pose)], margin=MARGIN, **scan)
    assert out.masked == 2
    assert out.ranges[0] == INF and out.ranges[6] == INF
    assert math.isnan(out.ranges[1]) and out.ranges[2] == -INF and out.ranges[3] == INF
    assert out.ranges[4] == 0.10 and out.ranges[5] == 20.0
    nothing = mask_stations(stations=[], margin=MARGIN, **scan)
    assert nothing.masked == 0 and nothing.ranges[0] == 0.18


@pytest.mark.parametrize("degrees", [0.0, 2.0, 4.0, 5.0, -5.0, 8.0, -8.0])
@pytest.mark.parametrize("mount", [LidarMount(), YAW_PI])
def test_docked_turned_the_station_is_masked(degrees, mount):
    # Docked, turned by up to contact_yaw_tolerance (8 deg): without the mask the face is in the
    # dock zone (and, from ~2.3 deg on, its edge in both zones' sides); with it, no obstacle.
    base_T_station = docked(math.radians(degrees))
    # A lidar turned round on its mount sees the same base_link world in its own frame.
    lidar_T_base = pose3(0.0, 0.0, -mount.yaw)
    pose = lidar_T_base.compose(base_T_station)
    scan = cast_box(BODY, pose)
    raw = code_of(scan, mount=mount)
    assert raw & DOCK_ZONE
    if abs(degrees) >= 4.0:
        assert raw == BOTH_ZONES
    assert code_of(masked(scan, [(BODY, pose)]), mount=mount) == NO_OBSTACLE


def test_docked_the_mask_does_not_hide_obstacles_away_from_the_station():
    pose = docked(math.radians(5.0))
    scan = cast_box(BODY, pose)
    for point, code in (((-0.35, 0.0), UNDOCK_ZONE),          # behind
                        ((0.05, 0.19), BOTH_ZONES),           # beside
                        ((0.16, 0.0), BOTH_ZONES)):           # over the body's front: 2 cm from the face
        j = int(round((math.atan2(point[1], point[0]) + math.pi) / scan["angle_increment"]))
        with_obstacle = dict(scan, ranges=list(scan["ranges"]))
        with_obstacle["ranges"][j] = math.hypot(*point)
        if point[0] == 0.16:
            # Within the margin of the face: masked like the face (the price of the margin).
            assert code_of(masked(with_obstacle, [(BODY, pose)])) == NO_OBSTACLE
        else:
            assert code_of(masked(with_obstacle, [(BODY, pose)])) == code


def test_approaching_an_obstacle_ahead_is_seen():
    # 0.5 m from the face, a box 0.25 m ahead of the lidar (25 cm from the face): dock zone.
    pose = station_pose_3d(*Pose2D(0.5, 0.0, math.pi)).inverse()
    scan = cast_box(BODY, pose)
    assert code_of(masked(scan, [(BODY, pose)])) == NO_OBSTACLE      # face at 0.5 > aD
    obstacle = cast_box(StationBox(0.24, 0.26, -0.02, 0.02), pose3(0.0, 0.0, 0.0))
    both = dict(scan, ranges=list(np.minimum(scan["ranges"], obstacle["ranges"])))
    assert code_of(both) == DOCK_ZONE
    assert code_of(masked(both, [(BODY, pose)])) == DOCK_ZONE


# Random poses of a station box in the lidar frame, upright or upside down.
box_poses = st.builds(pose3, st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(-math.pi, math.pi),
                      st.booleans())
boxes = st.builds(lambda x0, dx, y0, dy: StationBox(x0, x0 + dx, y0, y0 + dy),
                  st.floats(-0.5, 0.0), st.floats(0.01, 0.6), st.floats(-0.5, 0.0), st.floats(0.01, 0.6))


def one_beam(point, k=5, n=12, inc=0.4 * DEG):
    """A scan whose beam ``k`` ends exactly at the lidar-frame ``point``; the rest +inf."""
    theta = math.atan2(point[1], point[0])
    ranges = [INF] * n
    ranges[k] = math.hypot(point[0], point[1])
    return dict(ranges=ranges, angle_min=theta - k * inc, angle_increment=inc, range_min=0.01,
                range_max=20.0)


@settings(max_examples=300, deadline=None)
@given(boxes, box_poses, st.floats(0.0, 1.0), st.floats(0.0, 1.0), st.floats(-math.pi, math.pi),
       st.floats(0.005, 0.15))
def test_a_point_on_the_face_within_the_margin_is_always_masked(box, pose, along, reach, direction,
                                                               margin):
    y = box.y_min + along * (box.y_max - box.y_min)
    r = reach * margin * (1.0 - 1e-6)
    local = np.array([box.x_max + r * math.cos(direction), y + r * math.sin(direction), 0.0])
    point = pose.apply(local)
    assume(0.02 < math.hypot(point[0], point[1]) < 19.0)
    out = mask_stations(stations=[(box, pose)], margin=margin, **one_beam(point))
    assert out.masked == 1 and out.ranges[5] == INF


def near_corner(box, corner, angle, beyond):
    """A point off ``corner`` (0..3) of ``box``, in its outward quadrant (``angle`` in [0, 1]),
    ``beyond`` (m) from it: there, distances to the box are Euclidean, not per axis."""
    sx, sy = ((1, 1), (-1, 1), (-1, -1), (1, -1))[corner]
    cx = box.x_max if sx > 0 else box.x_min
    cy = box.y_max if sy > 0 else box.y_min
    a = angle * math.pi / 2
    return cx + sx * beyond * math.cos(a), cy + sy * beyond * math.sin(a)


anywhere = st.tuples(st.floats(-1.5, 1.5), st.floats(-1.5, 1.5))


@settings(max_examples=400, deadline=None)
@given(boxes, box_poses, st.one_of(anywhere, st.tuples(st.integers(0, 3), st.floats(0.0, 1.0),
                                                      st.floats(0.0, 0.25))),
       st.floats(0.0, 0.15))
def test_a_point_beyond_the_margin_is_never_masked(box, pose, where, margin):
    x, y = where if len(where) == 2 else near_corner(box, *where)
    nearest = (min(max(x, box.x_min), box.x_max), min(max(y, box.y_min), box.y_max))
    assume(math.hypot(x - nearest[0], y - nearest[1]) > margin + 1e-6)   # not box.distance
    point = pose.apply([x, y, 0.0])
    assume(0.02 < math.hypot(point[0], point[1]) < 19.0)
    out = mask_stations(stations=[(box, pose)], margin=margin, **one_beam(point))
    assert out.masked == 0 and out.ranges[5] == pytest.approx(math.hypot(point[0], point[1]))


reading = st.one_of(st.floats(0.0, 3.0), st.sampled_from([INF, -INF, NAN, 0.05, 20.0]))


@settings(max_examples=200, deadline=None)
@given(st.lists(reading, min_size=1, max_size=400), st.floats(-math.pi, math.pi),
       st.floats(0.2 * DEG, 2.0 * DEG), st.lists(st.tuples(boxes, box_poses), max_size=3),
       st.floats(0.0, 0.15), st.sampled_from([LidarMount(), YAW_PI, LidarMount(0.3, True)]))
def test_masking_never_adds_an_obstacle(ranges, angle_min, inc, stations, margin, mount):
    scan = dict(ranges=ranges, angle_min=angle_min, angle_increment=inc, range_min=0.15,
                range_max=12.0)
    before, raw = LEELA.classify_scan(mount=mount, **scan)
    after, out = LEELA.classify_scan(mount=mount, **masked(scan, stations, margin))
    assert after & ~before == 0                       # never a bit that was not set
    assert np.all(out.nearest >= raw.nearest)        # every bin as far or farther
    assert out.usable_beams == raw.usable_beams      # masked returns are free, still usable


# -- every scan shape gives the same answer ----------------------------------------------------
def shaped_scan(points, n, angle_min, inc, mount=LidarMount()):
    """``n`` beams from ``angle_min`` by ``inc``, all +inf except the beams nearest the points."""
    ranges = [INF] * n
    for x, y in points:
        theta = to_lidar(mount, math.atan2(y, x))
        j = int(round(((theta - angle_min) / inc))) % int(round(2 * math.pi / abs(inc)))
        if j < n:
            ranges[j] = math.hypot(x, y)
    return dict(ranges=ranges, angle_min=angle_min, angle_increment=inc, range_min=0.15,
                range_max=12.0)


SHAPES = {
    "rplidar 360 irregular": (357, -math.pi, 2 * math.pi / 356),
    "720 from 0": (720, 0.0, 0.5 * DEG),
    "270 deg, front": (1081, -135 * DEG, 0.25 * DEG),
    "negative increment from pi": (360, math.pi, -DEG),
    "from -pi": (360, -math.pi, DEG),
}


@pytest.mark.parametrize("shape", sorted(SHAPES))
@pytest.mark.parametrize("mount", [LidarMount(), YAW_PI])
@pytest.mark.parametrize("points, code", [
    ([(0.25, 0.15)], DOCK_ZONE), ([(-0.35, 0.01)], UNDOCK_ZONE),
    ([(0.25, 0.15), (-0.35, 0.01)], BOTH_ZONES), ([(1.0, 0.0)], NO_OBSTACLE),
])
def test_every_scan_shape_gives_the_same_code(shape, mount, points, code):
    n, angle_min, inc = SHAPES[shape]
    scan = shaped_scan(points, n, angle_min, inc, mount)
    assert scan_problem(n, angle_min, angle_min + (n - 1) * inc, inc, 0.15, 12.0) is None
    if shape.startswith("270"):
        # Only what the 270 degree scanner faces is watched: behind the lidar it is blind.
        seen = [(x, y) for x, y in points
                if abs(math.remainder(to_lidar(mount, math.atan2(y, x)), 2 * math.pi)) < 135 * DEG]
        code = code_of(shaped_scan(seen, *SHAPES["from -pi"], mount), mount=mount)
    assert code_of(scan, mount=mount) == code


def test_a_270_degree_scan_leaves_the_blind_sector_free_and_counts_it():
    # The readings alone (ZoneClassifier): the blind sector is empty, not an obstacle; the core
    # reports it as an unknown sector (test_a_270_degree_scanner_s_blind_sector_is_unknown).
    n, angle_min, inc = SHAPES["270 deg, front"]
    out = resample([INF] * n, angle_min, inc, 0.15, 12.0)
    assert out.empty_bins == 89                    # 135.5 .. 224.5 deg: no beam
    assert code_of(shaped_scan([(-0.35, 0.0)], n, angle_min, inc)) == NO_OBSTACLE


def test_minus_inf_anywhere_flags_both_zones():
    scan = rplidar_scan([])
    scan["ranges"][100] = -INF
    assert code_of(scan) == BOTH_ZONES


def test_nan_and_below_range_min_readings_are_ignored():
    scan = rplidar_scan([])
    for j in range(0, 357, 3):
        scan["ranges"][j] = NAN
    for j in range(1, 357, 3):
        scan["ranges"][j] = 0.05            # below range_min 0.15: invalid (e.g. the lidar's mast)
    assert code_of(scan) == NO_OBSTACLE


def test_all_nan_scan_is_free_but_has_no_usable_beam():
    code, out = LEELA.classify_scan([NAN] * 360, -math.pi, 2 * math.pi / 359, 0.15, 12.0)
    assert code == NO_OBSTACLE and out.usable_beams == 0 and out.empty_bins == N_BINS


# -- unknown directions ------------------------------------------------------------------------
class FakeStation:
    """What LidarSafetyCore needs of a Station: its body box and its pose in the map."""

    def __init__(self, box=None, pose=(0.0, 0.0, 0.0)):
        self.box = box or BODY
        self.pose = pose

    def body(self):
        return tuple(self.box)


def core_verdict(scan, mount=LidarMount(), stations=(), map_T_lidar=None, params=DEFAULTS):
    """LidarSafetyCore.on_scan of one scan (dict as the helpers above make them)."""
    from leela_docking.safety.zones import LidarSafetyCore
    core = LidarSafetyCore(params, stations, 0.0)
    n, inc = len(scan["ranges"]), scan["angle_increment"]
    return core.on_scan(1.0, scan["ranges"], scan["angle_min"], scan["angle_min"] + (n - 1) * inc,
                        inc, scan["range_min"], scan["range_max"], mount, map_T_lidar)


def plain_scan(n=357, fill=5.0, range_min=0.15):
    """An RPLidar-A1-like scan (-pi .. pi, ``n`` beams at irregular angles), every beam ``fill``."""
    return dict(ranges=[fill] * n, angle_min=-math.pi, angle_increment=2 * math.pi / (n - 1),
                range_min=range_min, range_max=12.0)


def one_degree_scan(fill=5.0):
    """360 beams from 0 by 1 degree: beam j on bin j (upright lidar)."""
    return dict(ranges=[fill] * N_BINS, angle_min=0.0, angle_increment=DEG, range_min=0.15,
                range_max=12.0)


def set_sector(scan, mount, centre_deg, width_deg, value):
    """Set every beam whose base_link direction is within ``width_deg / 2`` of ``centre_deg``."""
    n = len(scan["ranges"])
    directions = np.degrees(mount.to_base(scan["angle_min"] + scan["angle_increment"] * np.arange(n)))
    off = np.abs((directions - centre_deg + 180.0) % 360.0 - 180.0)
    for j in np.flatnonzero(off <= width_deg / 2.0):
        scan["ranges"][j] = value
    return scan


def test_359_nan_and_one_return_report_both_zones_with_the_reason():
    scan = plain_scan(360, fill=NAN)
    scan["ranges"][90] = 5.0
    verdict = core_verdict(scan)
    assert verdict.code == BOTH_ZONES
    assert verdict.warning.startswith("unknown sector: 359 deg without usable readings (bins ")
    assert verdict.warning.endswith("): every zone treated as blocked")
    assert verdict.resampled.usable_beams == 1 and verdict.resampled.empty_bins == 359


@pytest.mark.parametrize("mount", [LidarMount(), YAW_PI, LidarMount(0.0, True)])
@pytest.mark.parametrize("n", [355, 357, 360, 362])
def test_a_40_degree_nan_sector_behind_the_robot_reports_both_zones(mount, n):
    # Backing out towards a person whose direction reads NaN: not clear.
    scan = set_sector(plain_scan(n), mount, 180.0, 40.0, NAN)
    verdict = core_verdict(scan, mount)
    assert verdict.code == BOTH_ZONES
    assert "unknown sector: " in verdict.warning and "every zone treated as blocked" in verdict.warning
    width = int(verdict.warning.split("unknown sector: ")[1].split(" deg")[0])
    assert 39 <= width <= 42
    first, last = (int(b) for b in verdict.warning.split("(bins ")[1].split(")")[0].split(".."))
    assert 158 <= first <= 161 and 199 <= last <= 202


@pytest.mark.parametrize("mount", [LidarMount(), YAW_PI, LidarMount(0.0, True)])
@pytest.mark.parametrize("n", range(355, 363))
@pytest.mark.parametrize("fill", [5.0, INF])
def test_a_normal_irregular_scan_with_a_few_empty_bins_is_clear(mount, n, fill):
    # 355-362 beams a turn (the A1, the simulated lidar): single bins without a beam are no
    # unknown sector. INF: every beam free, the core's shortcut.
    verdict = core_verdict(plain_scan(n, fill), mount)
    assert verdict.code == NO_OBSTACLE and verdict.warning == ""
    if n < N_BINS:
        assert verdict.resampled.empty_bins > 0
    # Isolated NaN beams (every 17th) and dropouts (every 23rd, +inf) as well.
    scan = rplidar_scan([], mount, n=n)
    verdict = core_verdict(scan, mount)
    assert verdict.code == NO_OBSTACLE and verdict.warning == ""


def test_a_two_degree_nan_gap_is_closed_by_its_neighbours():
    from leela_docking.safety.zones import close_gaps
    scan = one_degree_scan()
    scan["ranges"][179] = scan["ranges"][180] = NAN
    verdict = core_verdict(scan)
    assert verdict.resampled.empty_bins == 2
    assert verdict.code == NO_OBSTACLE and verdict.warning == ""
    # Something 0.2 m behind the lidar on both sides of the gap: in the undock zone (behind the
    # dock zone's back, 0.17 m), and the gap takes its range (bounded by its neighbours).
    scan["ranges"][178] = scan["ranges"][181] = 0.2
    verdict = core_verdict(scan)
    assert verdict.code == UNDOCK_ZONE and verdict.warning == ""
    closed = close_gaps(verdict.resampled.nearest, verdict.resampled.covered, DEFAULTS.max_unknown_gap)
    assert list(closed.nearest[178:182]) == [0.2] * 4
    # The gap's own directions count: at the dock zone's front-left corner the bins beside a
    # two-bin gap over the corner reach less far than the corner's bins.
    corner = math.degrees(math.atan2(DEFAULTS.bD, DEFAULTS.aD))
    c0 = int(math.floor(corner))
    c1, before, after = c0 + 1, c0 - 1, c0 + 2
    limits = LEELA.dock_limits
    r = 0.5 * (max(limits[before], limits[after]) + min(limits[c0], limits[c1]))
    assert limits[before] < r and limits[after] < r     # beyond the neighbours' limits ...
    assert limits[c0] > r and limits[c1] > r            # ... within those of the gap's bins
    scan = one_degree_scan()
    scan["ranges"][before] = scan["ranges"][after] = r
    assert core_verdict(scan).code == NO_OBSTACLE
    scan["ranges"][c0] = scan["ranges"][c1] = NAN
    verdict = core_verdict(scan)
    assert verdict.code == DOCK_ZONE and verdict.warning == ""


def test_a_three_degree_gap_is_unknown_and_gaps_wrap_at_360():
    scan = one_degree_scan()
    for j in (359, 0, 1):
        scan["ranges"][j] = NAN
    verdict = core_verdict(scan)
    assert verdict.code == BOTH_ZONES
    assert "3 deg without usable readings (bins 359..1)" in verdict.warning
    # Two bins across 0 are closed by bins 358 and 1.
    scan["ranges"][1] = 0.3
    verdict = core_verdict(scan)
    assert verdict.code == DOCK_ZONE and verdict.warning == ""    # 0.3 ahead: in aD, not in aU
    # A wider max_unknown_gap closes the three.
    scan["ranges"][1] = NAN
    wide = LidarSafetyParams(max_unknown_gap=math.radians(3.0))
    assert core_verdict(scan, params=wide).code == NO_OBSTACLE


def test_several_unknown_sectors_name_the_widest():
    scan = one_degree_scan()
    for j in list(range(10, 15)) + list(range(100, 130)) + list(range(200, 204)):
        scan["ranges"][j] = NAN
    verdict = core_verdict(scan)
    assert verdict.code == BOTH_ZONES
    assert verdict.warning == ("unknown sector: 30 deg without usable readings (bins 100..129; "
                               "3 unknown sectors, 39 deg in all): every zone treated as blocked")


@pytest.mark.parametrize("mount", [LidarMount(), YAW_PI])
def test_readings_below_range_min_in_a_wide_sector_report_both_zones(mount):
    # Finite below range_min is invalid (REP-117), as NaN: a sector of them is unknown.
    scan = set_sector(plain_scan(357), mount, 90.0, 30.0, 0.05)
    verdict = core_verdict(scan, mount)
    assert verdict.code == BOTH_ZONES and "unknown sector" in verdict.warning
    # A single such beam (the lidar's mast) is a narrow gap.
    scan = plain_scan(357)
    scan["ranges"][100] = 0.05
    assert core_verdict(scan, mount).code == NO_OBSTACLE


def test_masked_station_returns_are_free_not_unknown():
    # Docked: the station's face fills ~100 degrees ahead; masked, its returns are +inf (usable
    # and free), so the sector is neither an obstacle nor unknown.
    lidar_T_station = docked(math.radians(3.0))
    scan = cast_box(BODY, lidar_T_station)
    verdict = core_verdict(scan, stations=[FakeStation()], map_T_lidar=lidar_T_station.inverse())
    assert verdict.masked > 80
    assert verdict.code == NO_OBSTACLE and verdict.warning == ""


def test_a_270_degree_scanner_s_blind_sector_is_unknown():
    n, angle_min, inc = SHAPES["270 deg, front"]
    verdict = core_verdict(dict(ranges=[INF] * n, angle_min=angle_min, angle_increment=inc,
                                range_min=0.15, range_max=12.0))
    assert verdict.code == BOTH_ZONES
    assert "89 deg without usable readings (bins 136..224)" in verdict.warning


def reference_close_gaps(nearest, covered, max_bins):
    """Bin by bin, in plain Python: (closed nearest, unknown bins)."""
    closed, unknown = list(nearest), 0
    for i in range(N_BINS):
        if covered[i]:
            continue
        left = next(k for k in range(1, N_BINS) if covered[(i - k) % N_BINS])
        right = next(k for k in range(1, N_BINS) if covered[(i + k) % N_BINS])
        if left + right - 1 <= max_bins:
            closed[i] = min(nearest[(i - left) % N_BINS], nearest[(i + right) % N_BINS])
        else:
            unknown += 1
    return closed, unknown


@settings(max_examples=300, deadline=None)
@given(st.lists(st.integers(0, N_BINS - 1), min_size=1, max_size=40),
       st.lists(st.tuples(st.integers(0, N_BINS - 1), st.integers(1, 12)), max_size=5),
       st.sampled_from([0.001, 0.02, 0.05, 0.1, 0.5]), st.integers(0, 2 ** 32 - 1))
def test_close_gaps_matches_bin_by_bin(holes, runs, max_gap, seed):
    from leela_docking.safety.zones import close_gaps, gap_bins
    covered = np.ones(N_BINS, dtype=bool)
    covered[holes] = False
    for first, width in runs:
        covered[np.arange(first, first + width) % N_BINS] = False
    assume(covered.any())
    nearest = np.random.default_rng(seed).choice([0.0, 0.2, 0.5, 3.0, INF], N_BINS)
    nearest[~covered] = INF
    before = nearest.copy()
    got = close_gaps(nearest, covered, max_gap)
    expected, unknown = reference_close_gaps(nearest, covered, gap_bins(max_gap))
    assert list(got.nearest) == expected
    assert got.unknown_bins == unknown and (got.sectors > 0) == (unknown > 0)
    assert np.array_equal(nearest, before)           # the input is left as it was
    if unknown:
        assert 1 <= got.widest_bins <= unknown and not covered[got.widest_first]
        assert covered[(got.widest_first - 1) % N_BINS]
        assert covered[(got.widest_first + got.widest_bins) % N_BINS]


def test_max_unknown_gap_holds_two_bins_by_default():
    from leela_docking.safety.zones import gap_bins
    assert DEFAULTS.max_unknown_gap == pytest.approx(math.radians(3.0), abs=0.003)
    assert gap_bins(DEFAULTS.max_unknown_gap) == 2
    assert gap_bins(math.radians(3.0)) == 3 and gap_bins(math.radians(1.0)) == 1


# -- the scan monitor ---------------------------------------------------------------------------
def test_monitor_silence_from_start_and_after_scans():
    monitor = ScanMonitor(timeout=0.5, now=100.0)
    assert not monitor.silent(100.4)
    assert monitor.silent(100.6)               # never a scan: silent after the timeout
    monitor.accept(100.7)
    assert not monitor.silent(101.1)
    monitor.reject("scan has zero beams")      # unusable scans are no sign of life
    assert monitor.silent(101.3)
    assert (monitor.accepted, monitor.rejected, monitor.last_problem) == (1, 1, "scan has zero beams")


def test_monitor_rate_and_clock_jump_back():
    monitor = ScanMonitor(timeout=0.5, now=0.0, rate_window=3.0)
    assert monitor.rate(0.0) == 0.0
    for i in range(1, 12):
        monitor.accept(i * 0.2)
    assert monitor.rate(2.2) == pytest.approx(5.0)
    assert monitor.rate(20.0) == 0.0           # old scans leave the window
    assert monitor.silent(20.0)
    assert not monitor.silent(1.0)             # simulation restarted: time begins again
    assert not monitor.silent(1.4) and monitor.silent(1.6)


# -- parameters -----------------------------------------------------------------------------------
def test_config_file_holds_every_parameter_with_the_code_defaults():
    with open(CONFIG) as f:
        values = yaml.safe_load(f)
    assert LidarSafetyParams.from_params(values) == LidarSafetyParams()
    assert set(values) == set(vars(LidarSafetyParams()))


@pytest.mark.parametrize("values, name", [
    ({"aD": -0.1}, "/lidarSafety/aD"), ({"cU": 0.0}, "/lidarSafety/cU"),
    ({"scan_timeout": 0}, "/lidarSafety/scan_timeout"), ({"bD": "wide"}, "/lidarSafety/bD"),
    ({"a_D": 0.3}, "/lidarSafety/a_D"), ({"max_tilt": 2.0}, "/lidarSafety/max_tilt"),
    ({"publish_zones": 1}, "/lidarSafety/publish_zones"),
    ({"station_mask_margin": -0.01}, "/lidarSafety/station_mask_margin"),
    ({"station_mask_margin": 1.0}, "/lidarSafety/station_mask_margin"),
    ({"mask_tf_max_age": 0.0}, "/lidarSafety/mask_tf_max_age"),
    ({"mask_stations": "yes"}, "/lidarSafety/mask_stations"),
    ({"max_unknown_gap": 0.0}, "/lidarSafety/max_unknown_gap"),
    ({"max_unknown_gap": -0.05}, "/lidarSafety/max_unknown_gap"),
    ({"max_unknown_gap": math.pi}, "/lidarSafety/max_unknown_gap"),
    ({"max_unknown_gap": "3 deg"}, "/lidarSafety/max_unknown_gap"),
])
def test_wrong_parameters_are_named(values, name):
    with pytest.raises(ConfigError) as error:
        LidarSafetyParams.from_params(values, prefix="/lidarSafety/")
    assert error.value.name == name


# -- the core's shortcuts give what the general path gives --------------------------------------
@settings(max_examples=60, deadline=None)
@given(st.lists(st.sampled_from([INF, 0.3, 0.6, 2.0, 5.0, -INF, NAN]), min_size=10, max_size=40),
       st.floats(0.0, 1.5), st.floats(-1.2, 1.2), st.floats(-math.pi, math.pi), st.booleans())
def test_the_core_judges_a_scan_as_its_parts_do(choices, x, y, yaw, all_free):
    """LidarSafetyCore.on_scan (cached bins, the all-free shortcut, stations culled by reach)
    against mask_stations on every station and resample computed afresh."""
    from leela_docking.safety.zones import LidarSafetyCore, LidarSafetyParams
    from leela_docking.core.station import StationDatabase
    stations = StationDatabase.from_yaml_file(os.path.join(os.path.dirname(__file__), "..", "..",
                                                           "config", "stations.yaml"))
    core = LidarSafetyCore(LidarSafetyParams(), stations, 0.0)
    n = 361
    ranges = np.full(n, INF) if all_free else np.resize(np.array(choices), n)
    scan = dict(angle_min=-math.pi, angle_increment=2 * math.pi / (n - 1), range_min=0.15, range_max=12.0)
    map_T_lidar = pose3(x, y, yaw)
    verdict = core.on_scan(1.0, ranges, scan["angle_min"], math.pi, scan["angle_increment"],
                           scan["range_min"], scan["range_max"], LidarMount(), map_T_lidar)
    boxes = [(StationBox(*s.body()), station_pose_3d(*s.pose).inverse().compose(map_T_lidar))
             for s in stations]
    expected_mask = mask_stations(ranges, stations=boxes, margin=LidarSafetyParams().station_mask_margin,
                                  inverted=True, **scan)
    expected = resample(expected_mask.ranges, **scan)
    assert verdict.masked == expected_mask.masked
    assert np.array_equal(verdict.resampled.nearest, expected.nearest)
    assert verdict.resampled[1:3] == expected[1:3]
    assert np.array_equal(verdict.resampled.covered, expected.covered)
    if expected.usable_beams == 0:
        assert verdict.code is None
        return
    from leela_docking.safety.zones import close_gaps
    coverage = close_gaps(expected.nearest, expected.covered, LidarSafetyParams().max_unknown_gap)
    assert verdict.warning == coverage.warning()
    assert verdict.code == (BOTH_ZONES if coverage.unknown_bins else LEELA.classify(coverage.nearest))


# -- the turning circle (TURN_ZONE) ------------------------------------------------------------
def _point_scan(x, y, n=720):
    """A 360-degree scan (lidar at base_link) with one return at base_link (x, y), all else free."""
    ranges = np.full(n, np.inf)
    angle = math.atan2(y, x) % (2 * math.pi)
    ranges[int(round(angle / (2 * math.pi / n))) % n] = math.hypot(x, y)
    return ranges, 0.0, 2 * math.pi / n


@pytest.mark.parametrize("bearing_deg", [0, 45, 90, 135, 180, 270])
def test_the_turning_circle_flags_a_return_inside_it_only(bearing_deg):
    radius = load_robot_geometry().radius
    params = LidarSafetyParams()
    core = LidarSafetyCore(params, (), 0.0, radius)
    a = math.radians(bearing_deg)
    for distance, inside_circle in ((radius + params.turn_clearance - 0.01, True),
                                    (radius + params.turn_clearance + 0.01, False)):
        ranges, amin, inc = _point_scan(distance * math.cos(a), distance * math.sin(a))
        verdict = core.on_scan(0.0, ranges, amin, amin + inc * (len(ranges) - 1), inc, 0.05, 12.0,
                               LidarMount(), None)
        assert bool(verdict.code & TURN_ZONE) == inside_circle, (distance, verdict.code)


def test_a_wall_ahead_in_the_dock_zone_but_outside_the_circle_leaves_turning_free():
    core = LidarSafetyCore(LidarSafetyParams(), (), 0.0, load_robot_geometry().radius)
    ranges, amin, inc = _point_scan(0.32, 0.0)          # 0.32 m ahead: dock zone (aD 0.35)
    code = core.on_scan(0.0, ranges, amin, amin + inc * (len(ranges) - 1), inc, 0.05, 12.0,
                        LidarMount(), None).code
    assert code & DOCK_ZONE and not code & TURN_ZONE


def test_the_circle_is_about_base_link_wherever_the_lidar_sits():
    """A lidar 0.10 m ahead of base_link, a 0.25 m circle: it ends 0.15 m ahead of the lidar and
    0.35 m behind it."""
    limits = circle_limits(0.25, -0.10, 0.0)
    assert limits[bin_of(0.0)] == pytest.approx(0.15, abs=0.005)
    assert limits[bin_of(math.pi)] == pytest.approx(0.35, abs=0.005)
    assert limits[bin_of(math.pi / 2)] == pytest.approx(math.sqrt(0.25 ** 2 - 0.10 ** 2), abs=0.01)


def test_without_a_robot_radius_the_codes_are_the_thesis_0_to_3():
    core = LidarSafetyCore(LidarSafetyParams(), (), 0.0)
    ranges, amin, inc = _point_scan(0.05, 0.05)
    assert core.on_scan(0.0, ranges, amin, amin + inc * (len(ranges) - 1), inc, 0.01, 12.0,
                        LidarMount(), None).code == BOTH_ZONES
    assert core.unknown_code == BOTH_ZONES
    assert LidarSafetyCore(LidarSafetyParams(), (), 0.0, 0.228).unknown_code == UNKNOWN_CODE


def test_an_unknown_sector_blocks_the_turning_circle_too():
    core = LidarSafetyCore(LidarSafetyParams(), (), 0.0, load_robot_geometry().radius)
    ranges = np.full(720, np.nan)        # nothing measured anywhere
    ranges[:10] = 5.0
    inc = 2 * math.pi / 720
    verdict = core.on_scan(0.0, ranges, 0.0, inc * 719, inc, 0.05, 12.0, LidarMount(), None)
    assert verdict.code == UNKNOWN_CODE


def test_a_bad_turn_clearance_is_refused_by_name():
    with pytest.raises(ConfigError) as err:
        LidarSafetyParams.from_params({"turn_clearance": -0.01}, "~")
    assert "~turn_clearance" in str(err.value)


def test_only_the_goals_station_is_masked_once_named():
    """Docking to room301, the free-standing room301_middle is an obstacle like any other."""
    from leela_docking.core.station import StationDatabase
    from leela_docking.sim.lidar import LaserMount, LidarParams, LidarWorld, SimulatedLidar
    stations = StationDatabase.from_yaml_file(os.path.join(os.path.dirname(__file__), "..", "..", "config",
                                                           "stations.yaml"))
    middle = stations.get("room301_middle")
    # Behind room301_middle (it faces +x), facing it: its back 0.28 m ahead of base_link.
    assert middle.pose.yaw == 0.0
    robot = Pose2D(middle.pose.x - middle.depth - 0.28, middle.pose.y, 0.0)
    lidar = SimulatedLidar(LidarParams(), np.random.default_rng(1))
    world = LidarWorld.from_params(LidarParams(), list(stations))
    scan = lidar.scan(world, robot, LaserMount.planar())
    core = LidarSafetyCore(LidarSafetyParams(), list(stations), 0.0, load_robot_geometry().radius)
    map_T_lidar = station_pose_3d(robot.x, robot.y, robot.yaw)
    args = (scan.ranges, scan.angle_min, scan.angle_max, scan.angle_increment, scan.range_min,
            scan.range_max, LidarMount(), map_T_lidar)
    assert not core.on_scan(0.0, *args).code & DOCK_ZONE           # every station masked
    core.mask_only("room301")
    assert core.masked_station == "room301"
    assert core.on_scan(0.1, *args).code & DOCK_ZONE               # room301_middle ahead
    core.mask_only("nowhere")
    assert core.masked_station is None and not core.on_scan(0.2, *args).code & DOCK_ZONE


def _moved_station_scan(offset_y: float):
    """room301_middle standing ``offset_y`` m to its left of its file pose; the robot at its
    mating distance in front of where it really stands, facing it: (core docking to it, scan
    args, its true pose)."""
    from leela_docking.core.station import StationDatabase
    from leela_docking.sim.lidar import LaserMount, LidarParams, LidarWorld, SimulatedLidar
    stations = StationDatabase.from_yaml_file(os.path.join(os.path.dirname(__file__), "..", "..", "config",
                                                           "stations.yaml"))
    true = stations.moved({"room301_middle": Pose2D(0.0, offset_y, 0.0)})
    station = true.get("room301_middle")
    robot = station.pose.compose(Pose2D(0.20, 0.0, math.pi))
    lidar = SimulatedLidar(LidarParams(), np.random.default_rng(1))
    scan = lidar.scan(LidarWorld.from_params(LidarParams(), list(true)), robot, LaserMount.planar())
    core = LidarSafetyCore(LidarSafetyParams(), list(stations), 0.0, load_robot_geometry().radius)
    core.mask_only("room301_middle")
    args = (scan.ranges, scan.angle_min, scan.angle_max, scan.angle_increment, scan.range_min,
            scan.range_max, LidarMount(), station_pose_3d(robot.x, robot.y, robot.yaw))
    return core, args, station.pose


def test_the_mask_follows_the_station_where_the_markers_put_it():
    """Slid 0.15 m along its face, the station's edge stands outside its file-pose mask, in the
    dock zone; masked where the core saw it, the zone is clear."""
    core, args, seen = _moved_station_scan(0.15)
    assert core.on_scan(0.0, *args).code & DOCK_ZONE
    assert core.follow("room301_middle", seen.x, seen.y, seen.yaw) == ""
    assert core.followed == (seen.x, seen.y, seen.yaw)
    assert not core.on_scan(0.1, *args).code & DOCK_ZONE
    core.mask_only("room301_middle")                 # a new goal: back to the file's pose
    assert core.followed is None and core.on_scan(0.2, *args).code & DOCK_ZONE


@pytest.mark.parametrize("name, pose, why", [
    ("room301", (1.66, -0.35, 0.0), "not the one masked"),
    ("room301_middle", (math.nan, -0.35, 0.0), "non-finite"),
    ("room301_middle", (1.66, 0.0, 0.0), "beyond station_follow_distance"),
    ("room301_middle", (1.66, -0.5, 0.5), "beyond station_follow_distance"),
])
def test_the_mask_does_not_follow_another_station_a_bad_pose_or_one_too_far(name, pose, why):
    core, args, _ = _moved_station_scan(0.15)
    assert why in core.follow(name, *pose)
    assert core.followed is None and core.on_scan(0.0, *args).code & DOCK_ZONE


def test_bad_follow_limits_are_refused_by_name():
    for key in ("station_follow_distance", "station_follow_angle"):
        with pytest.raises(ConfigError) as err:
            LidarSafetyParams.from_params({key: -0.1}, "~")
        assert f"~{key}" in str(err.value)
