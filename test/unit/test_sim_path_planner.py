"""The move_base stand-in's planner (leela_docking.sim.path_planner): round the stations' bodies,
inside the walls."""
import dataclasses
import math

import pytest

from leela_docking.core.config import package_file
from leela_docking.core.geometry import Pose2D
from leela_docking.core.robot_model import load_robot_geometry
from leela_docking.core.room import Room, load_room
from leela_docking.sim.navigation_standin import NavigationParams, make_planner
from leela_docking.sim.path_planner import ConvexPolygon, NoPath, PathPlanner, grown_body
from leela_docking.core.station import StationDatabase

STATIONS = StationDatabase.from_yaml_file(package_file("config", "stations.yaml"))
ROOM = load_room()
RADIUS = load_robot_geometry().radius
PLANNER = make_planner(STATIONS, ROOM, NavigationParams(), RADIUS)
INFLATION = RADIUS + NavigationParams().clearance
A = STATIONS.get("room301").approach_pose()
MIDDLE = STATIONS.get("room301_middle")


def body_distance(station, x, y):
    """Distance (m) from the map point to the station's body box (0 inside)."""
    sx, sy = station.pose.inverse().transform_point(x, y)
    x0, x1, y0, y1 = station.body()
    return math.hypot(max(x0 - sx, 0.0, sx - x1), max(y0 - sy, 0.0, sy - y1))


def samples(start, path, step=0.005):
    """Points every ``step`` m along the polyline start, *path."""
    points = [start] + list(path)
    for (x0, y0), (x1, y1) in zip(points[:-1], points[1:]):
        n = max(1, int(math.hypot(x1 - x0, y1 - y0) / step))
        for i in range(n + 1):
            yield x0 + (x1 - x0) * i / n, y0 + (y1 - y0) * i / n


def length(start, path):
    points = [start] + list(path)
    return sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(points[:-1], points[1:]))


def test_the_approach_point_is_a_known_one():
    assert (A.x, A.y) == pytest.approx((0.66, -0.69))
    assert INFLATION == pytest.approx(0.228 + 0.05, abs=0.001)
    assert PLANNER.inflation == pytest.approx(INFLATION)


@pytest.mark.parametrize("x", [1.7, 1.8, 2.0, 2.2, 2.4])
def test_from_in_front_of_room301_the_path_goes_round_room301_middle(x):
    start = (x, -0.69)
    path = PLANNER.plan(start, (A.x, A.y))
    assert len(path) >= 2 and path[-1] == (A.x, A.y)
    # The straight line goes through the middle station's body ...
    assert min(body_distance(MIDDLE, *p) for p in samples(start, [path[-1]])) == 0.0
    # ... the path never comes within the inflation of it (the start, just in front of the
    # face, is inside it: from there the path comes no nearer the body than the start is).
    start_distance = body_distance(MIDDLE, *start)
    for p in samples(start, path):
        d = body_distance(MIDDLE, *p)
        assert d >= min(INFLATION, start_distance) - 1e-6, p
        assert ROOM.clearance(*p) >= INFLATION - 1e-6, p
    # Round the side nearer the straight line (y < -0.7), and not much longer than it.
    assert min(p[1] for p in path) < MIDDLE.pose.y - MIDDLE.face_width / 2.0 - INFLATION + 0.05
    assert length(start, path) < math.hypot(x - A.x, -0.69 - A.y) + 1.0


def test_a_start_outside_the_grown_body_keeps_out_of_it_altogether():
    start = (2.4, -0.69)
    assert body_distance(MIDDLE, *start) > INFLATION
    path = PLANNER.plan(start, (A.x, A.y))
    assert min(body_distance(MIDDLE, *p) for p in samples(start, path)) >= INFLATION - 1e-6
    assert min(body_distance(STATIONS.get("room301"), *p) for p in samples(start, path)) >= INFLATION - 1e-6


@pytest.mark.parametrize("station", ["room301", "room301_middle"])
def test_a_clear_straight_line_is_the_path(station):
    goal = STATIONS.get(station).approach_pose()
    for far in ROOM.far_points_of(station):
        assert PLANNER.plan((far.x, far.y), (goal.x, goal.y)) == [(goal.x, goal.y)]
    assert PLANNER.plan((2.0, 0.5), (3.0, 0.5)) == [(3.0, 0.5)]


def test_without_stations_or_walls_every_path_is_straight():
    planner = PathPlanner([], None, INFLATION)
    assert planner.plan((-5.0, 3.0), (7.0, -2.0)) == [(7.0, -2.0)]


def test_a_start_beside_a_body_leaves_it_without_coming_nearer():
    # Just undocked from room301_middle: 0.25 m in front of its face, inside the grown body.
    start = MIDDLE.pose.compose(Pose2D(0.25, 0.0, 0.0))
    start = (start.x, start.y)
    assert body_distance(MIDDLE, *start) < INFLATION
    # Behind the station: round it, never nearer the body than the start.
    goal = (MIDDLE.pose.x - 0.8, MIDDLE.pose.y)
    path = PLANNER.plan(start, goal)
    assert len(path) > 1
    assert min(body_distance(MIDDLE, *p) for p in samples(start, path)) >= 0.25 - 1e-6
    # Straight away from it: the straight line.
    assert PLANNER.plan(start, (3.0, -0.5)) == [(3.0, -0.5)]


def test_a_goal_beside_a_body_is_entered_along_the_straight_line():
    goal = MIDDLE.pose.compose(Pose2D(0.3, 0.0, 0.0))       # inside the grown body
    path = PLANNER.plan((3.0, -0.5), (goal.x, goal.y))
    assert path == [(goal.x, goal.y)]


@pytest.mark.parametrize("goal, why", [
    ((MIDDLE.pose.x - 0.1, MIDDLE.pose.y), "inside station room301_middle's body"),
    ((5.0, 0.0), "outside room room301's walls"),
])
def test_a_goal_in_a_body_or_outside_the_walls_has_no_path(goal, why):
    with pytest.raises(NoPath, match="no valid plan") as error:
        PLANNER.plan((2.5, 0.5), goal)
    assert why in str(error.value)


def test_a_goal_cut_off_by_a_body_across_a_corridor_has_no_path():
    # A corridor 0.9 m wide, a free-standing station across it leaving 0.25 m each side: the
    # robot's turning circle (0.228 m + clearance) passes neither side.
    corridor = Room("corridor", -2.0, 2.0, -0.45, 0.45)
    station = dataclasses.replace(MIDDLE, pose=Pose2D(0.1, 0.0, 0.0), wall_gap=None)
    planner = make_planner([station], corridor, NavigationParams(), RADIUS)
    with pytest.raises(NoPath, match=r"no valid plan from \(-1.500, 0.000\) to \(1.500, 0.000\)"):
        planner.plan((-1.5, 0.0), (1.5, 0.0))
    # With a wider corridor it goes round.
    wide = Room("wide", -2.0, 2.0, -1.0, 1.0)
    path = make_planner([station], wide, NavigationParams(), RADIUS).plan((-1.5, 0.0), (1.5, 0.0))
    assert len(path) > 1 and path[-1] == (1.5, 0.0)


def test_the_grown_body_holds_the_inflation_circle_round_the_body():
    grown = grown_body(MIDDLE, INFLATION)
    assert len(grown.corners) == 8
    for k in range(360):
        a = math.radians(k)
        for cx, cy in (MIDDLE.pose.compose(Pose2D(x, y, 0.0))[:2] for x in (-0.2, 0.0) for y in (-0.2, 0.2)):
            # Points just inside the circle round each body corner are inside the polygon.
            assert grown.contains(cx + 0.999 * INFLATION * math.cos(a), cy + 0.999 * INFLATION * math.sin(a))
    # ... and its corners are not much farther out (octagon: at most 8 % of the inflation).
    for x, y in grown.corners:
        assert INFLATION - 1e-9 <= body_distance(MIDDLE, x, y) <= INFLATION / math.cos(math.pi / 8) + 1e-9


def test_legs_along_an_edge_or_through_a_corner_do_not_cross():
    square = ConvexPolygon([(0, 0), (1, 0), (1, 1), (0, 1)])
    assert not square.crosses((0, 0), (1, 0))            # along an edge
    assert not square.crosses((-1, 1), (1, -1))          # through a corner
    assert not square.crosses((2, 0), (2, 1))
    assert square.crosses((-1, 0.5), (2, 0.5))
    assert square.crosses((0.5, 0.5), (0.6, 0.6))        # inside
