"""Run-time lidar obstacles from rviz markers (leela_docking.sim.obstacles): the shapes, the
frames, the actions, and every marker that is refused."""
import math
import os

import numpy as np
import pytest

from leela_docking.core.geometry import Pose2D
from leela_docking.sim.fleet import ROBOT_PREFIX, Fleet
from leela_docking.sim.obstacles import (ADD, CUBE, CYLINDER, DELETE, DELETEALL, LINE_STRIP, ObstacleMarker,
                                         apply_marker, marker_pose, marker_segments)
from leela_docking.core.station import StationDatabase

NAN, INF = float("nan"), float("inf")
STATIONS = StationDatabase.from_yaml_file(
    os.path.join(os.path.dirname(__file__), "..", "..", "config", "stations.yaml"))
FRAMES = {"leela1/base_link": "a", "leela2/base_link": "b"}
SPHERE = 2                                         # a Marker type that makes no obstacle


def ends(segments):
    """The segments' end points, rounded, as a set: order and direction do not matter."""
    return {tuple(np.round(p, 9)) for s in segments for p in (s[:2], s[2:])}


# -- the shapes ---------------------------------------------------------------------------------
def test_a_cube_is_its_four_sides_turned_with_its_pose():
    sides = marker_segments(CUBE, Pose2D(1.0, 2.0, math.pi / 2), 0.4, 0.2, ())
    assert sides.shape == (4, 4)
    # 0.4 along its x (now the map's y), 0.2 along its y (now -x).
    assert ends(sides) == ends([[0.9, 1.8, 1.1, 1.8], [0.9, 2.2, 1.1, 2.2]])


def test_a_cylinder_is_a_polygon_around_its_circle_whatever_its_heading():
    sides = marker_segments(CYLINDER, Pose2D(1.0, -1.0, 0.7), 0.3, 0.0, ())
    assert sides.shape == (12, 4)
    corners = np.hypot(sides[:, 0] - 1.0, sides[:, 1] + 1.0)
    middles = np.hypot((sides[:, 0] + sides[:, 2]) / 2 - 1.0, (sides[:, 1] + sides[:, 3]) / 2 + 1.0)
    assert np.all(corners > 0.15) and middles == pytest.approx(np.full(12, 0.15))


def test_a_line_strip_joins_its_points_in_its_pose():
    sides = marker_segments(LINE_STRIP, Pose2D(1.0, 0.0, math.pi), 0.0, 0.0,
                            [(0.0, 0.0), (1.0, 0.0), (1.0, 2.0)])
    assert sides == pytest.approx(np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, -2.0]]))


@pytest.mark.parametrize("shape, scale_x, scale_y, points", [
    (CUBE, 0.0, 0.2, ()), (CUBE, 0.2, 0.0, ()), (CUBE, -0.2, 0.2, ()), (CUBE, 0.2, NAN, ()),
    (CYLINDER, 0.0, 0.0, ()), (CYLINDER, -0.1, 0.3, ()), (CYLINDER, NAN, 0.3, ()),
    (LINE_STRIP, 1.0, 1.0, ()), (LINE_STRIP, 1.0, 1.0, [(0.0, 0.0)]),
    (SPHERE, 0.2, 0.2, ()),
])
def test_a_marker_without_a_shape_is_refused(shape, scale_x, scale_y, points):
    with pytest.raises(ValueError, match="needs a CUBE"):
        marker_segments(shape, Pose2D(1.0, 1.0, 0.0), scale_x, scale_y, points)


@pytest.mark.parametrize("shape, pose, scale_x, scale_y, points", [
    (CUBE, Pose2D(NAN, 1.0, 0.0), 0.2, 0.2, ()),
    (CUBE, Pose2D(1.0, 1.0, NAN), 0.2, 0.2, ()),          # a quaternion of NaNs
    (CUBE, Pose2D(1.0, 1.0, 0.0), INF, 0.2, ()),
    (CYLINDER, Pose2D(1.0, NAN, 0.0), 0.3, 0.0, ()),
    (LINE_STRIP, Pose2D(1.0, 1.0, 0.0), 0.0, 0.0, [(0.0, 0.0), (NAN, 1.0)]),
    (LINE_STRIP, Pose2D(1.0, 1.0, 0.0), 0.0, 0.0, [(0.0, 0.0), (1.0, -INF)]),
])
def test_non_finite_geometry_is_refused(shape, pose, scale_x, scale_y, points):
    with pytest.raises(ValueError, match="non-finite geometry"):
        marker_segments(shape, pose, scale_x, scale_y, points)


# -- the frames ---------------------------------------------------------------------------------
@pytest.mark.parametrize("frame", ["map", "/map", ""])
def test_in_the_map_frame_the_pose_is_the_map_pose(frame):
    assert marker_pose(frame, Pose2D(1.0, 2.0, 0.3), "map", {}) == Pose2D(1.0, 2.0, 0.3)


def test_in_a_robots_base_frame_the_pose_is_from_that_robot():
    robots = {"leela1/base_link": Pose2D(1.0, 1.0, math.pi / 2), "leela2/base_link": Pose2D()}
    pose = marker_pose("/leela1/base_link", Pose2D(0.5, 0.0, 0.0), "map", robots)
    assert tuple(pose) == pytest.approx((1.0, 1.5, math.pi / 2))


def test_another_frame_is_refused_naming_the_known_ones():
    with pytest.raises(ValueError) as error:
        marker_pose("odom", Pose2D(), "map", {"leela2/base_link": Pose2D(), "leela1/base_link": Pose2D()})
    assert str(error.value) == ("frame_id 'odom' is neither map nor a robot's base frame "
                                "['leela1/base_link', 'leela2/base_link']")


# -- the actions, on a fleet --------------------------------------------------------------------
@pytest.fixture
def fleet():
    return Fleet(list(STATIONS), {"a": Pose2D(0.5, 0.8, 0.0), "b": Pose2D(1.5, 0.8, 0.0)}, seed=0)


def obstacles(fleet, robot="a"):
    """The run-time obstacles robot ``robot``'s lidar sees, robots' bodies left out."""
    world = fleet.robots[robot].lidar_world.dynamic
    return {name: segments for name, segments in world.items() if not name.startswith(ROBOT_PREFIX)}


def box(action=ADD, ns="box", id=1, frame="map", pose=Pose2D(1.0, 0.2, 0.0), **kwargs):
    return ObstacleMarker(ns, id, action, frame, CUBE, pose, kwargs.pop("scale_x", 0.2),
                          kwargs.pop("scale_y", 0.1), **kwargs)


def test_add_places_the_obstacle_for_every_lidar_and_says_where(fleet):
    done = apply_marker(fleet, box(), "map", FRAMES)
    assert done == "obstacle box/1 placed at x=1.000 y=0.200 (map), 4 sides"
    for robot in ("a", "b"):
        assert list(obstacles(fleet, robot)) == ["box/1"]
        assert ends(obstacles(fleet, robot)["box/1"]) == ends(
            [[0.9, 0.15, 1.1, 0.15], [0.9, 0.25, 1.1, 0.25]])


@pytest.mark.parametrize("action", [ADD, 1, 5])      # MODIFY is ADD; unknown actions too
def test_adding_again_replaces_the_obstacle_of_that_name(fleet, action):
    apply_marker(fleet, box(), "map", FRAMES)
    apply_marker(fleet, box(action, pose=Pose2D(2.0, 2.0, 0.0)), "map", FRAMES)
    assert list(obstacles(fleet)) == ["box/1"]
    assert np.mean(obstacles(fleet)["box/1"][:, 0]) == pytest.approx(2.0)


def test_an_obstacle_in_a_robots_frame_is_fixed_where_it_was_placed(fleet):
    done = apply_marker(fleet, box(frame="leela2/base_link", pose=Pose2D(-0.5, 0.0, 0.0)), "map", FRAMES)
    assert done.startswith("obstacle box/1 placed at x=1.000 y=0.800 (map)")
    before = obstacles(fleet)["box/1"].copy()
    fleet.robots["b"].set_command(0.2, 0.5)
    for _ in range(50):
        fleet.step(0.02)
    assert fleet.robots["b"].truth != Pose2D(1.5, 0.8, 0.0)
    assert np.array_equal(obstacles(fleet)["box/1"], before)


def test_delete_removes_one_and_says_when_there_was_none(fleet):
    apply_marker(fleet, box(id=1), "map", FRAMES)
    apply_marker(fleet, box(id=2, pose=Pose2D(2.0, 2.0, 0.0)), "map", FRAMES)
    assert apply_marker(fleet, box(DELETE, id=1), "map", FRAMES) == "obstacle box/1 removed"
    assert list(obstacles(fleet)) == ["box/2"]
    assert (apply_marker(fleet, box(DELETE, id=1), "map", FRAMES)
            == "obstacle box/1 not found (nothing removed)")


def test_deleteall_removes_every_obstacle_but_keeps_the_robots(fleet):
    apply_marker(fleet, box(id=1), "map", FRAMES)
    apply_marker(fleet, box(ns="legs", id=0, pose=Pose2D(2.0, 2.0, 0.0)), "map", FRAMES)
    assert apply_marker(fleet, box(DELETEALL), "map", FRAMES) == "all run-time obstacles removed"
    assert obstacles(fleet) == {} and list(fleet.robots["a"].lidar_world.dynamic) == [ROBOT_PREFIX + "b"]


@pytest.mark.parametrize("marker, why", [
    (box(frame="odom"), "obstacle box/1 ignored: frame_id 'odom' is neither map nor a robot's base frame"),
    (box(scale_x=0.0), "obstacle box/1 ignored: needs a CUBE"),
    (box(pose=Pose2D(NAN, 0.0, 0.0)), "obstacle box/1 ignored: non-finite geometry"),
    (box(ns="robot", id="b"), "obstacle robot/b ignored: obstacle name 'robot/b'"),
    (ObstacleMarker("box", 1, ADD, "map", LINE_STRIP, Pose2D(), points=[(0.0, 0.0)]),
     "obstacle box/1 ignored: needs a CUBE"),
])
def test_a_refused_marker_changes_nothing_and_says_why(fleet, marker, why):
    apply_marker(fleet, box(pose=Pose2D(2.0, 2.0, 0.0)), "map", FRAMES)
    before = {name: segments.copy() for name, segments in obstacles(fleet).items()}
    with pytest.raises(ValueError) as error:
        apply_marker(fleet, marker, "map", FRAMES)
    assert str(error.value).startswith(why)
    assert obstacles(fleet).keys() == before.keys()
    assert all(np.array_equal(obstacles(fleet)[n], before[n]) for n in before)


def test_a_robots_body_cannot_be_deleted(fleet):
    with pytest.raises(ValueError, match="obstacle robot/b: obstacle name 'robot/b'"):
        apply_marker(fleet, box(DELETE, ns="robot", id="b"), "map", FRAMES)
    assert ROBOT_PREFIX + "b" in fleet.robots["a"].lidar_world.dynamic


# -- what the cameras see: simulator/bodies -----------------------------------------------------
def test_the_cameras_see_a_marker_as_a_body_with_its_height():
    from leela_docking.sim.obstacles import DEFAULT_HEIGHT, marker_prisms
    cube, = marker_prisms(box(scale_z=0.5), Pose2D(1.0, 0.2, 0.0))
    assert (cube.z_min, cube.z_max) == (0.0, 0.5)
    assert np.allclose(sorted(map(tuple, cube.polygon)), [(0.9, 0.15), (0.9, 0.25), (1.1, 0.15), (1.1, 0.25)])
    leg, = marker_prisms(ObstacleMarker("leg", 0, ADD, "", CYLINDER, Pose2D(), 0.12), Pose2D(2.0, 1.0, 0.0))
    assert leg.z_max == DEFAULT_HEIGHT and np.allclose(leg.polygon.mean(axis=0), (2.0, 1.0))
    wall = marker_prisms(ObstacleMarker("wall", 0, ADD, "", LINE_STRIP, Pose2D(), points=[(0, 0), (1, 0), (1, 1)],
                                        scale_z=2.0), Pose2D())
    assert len(wall) == 2 and all(w.z_max == 2.0 for w in wall)
    with pytest.raises(ValueError):
        marker_prisms(ObstacleMarker("s", 0, ADD, "", SPHERE, Pose2D(), 0.1, 0.1), Pose2D())


def test_body_prisms_leave_out_the_cameras_own_robot():
    from leela_docking.sim.obstacles import body_prisms, robot_marker
    footprint = (-0.18, 0.18, -0.14, 0.14)
    markers = [robot_marker("leela1/base_link", Pose2D(0.5, 0.8, 0.0), footprint, 0.19),
               robot_marker("/leela2/base_link", Pose2D(1.5, 0.8, math.pi / 2), footprint, 0.19),
               box(frame="", scale_z=0.4), ObstacleMarker("s", 0, ADD, "", SPHERE, Pose2D(), 0.1, 0.1)]
    bodies = body_prisms(markers, "leela1/base_link")
    assert sorted(bodies) == ["box/1", "robot/leela2/base_link/0"]
    other, = bodies["robot/leela2/base_link/0"]
    assert other.z_max == 0.19
    assert np.allclose(sorted(map(tuple, np.round(other.polygon, 9))),
                       [(1.36, 0.62), (1.36, 0.98), (1.64, 0.62), (1.64, 0.98)])
    assert sorted(body_prisms(markers, "")) == ["box/1", "robot/leela1/base_link/0", "robot/leela2/base_link/0"]


def test_track_marker_keeps_the_obstacles_placed_in_the_map():
    from leela_docking.sim.obstacles import track_marker
    placed = {}
    base = {"leela1/base_link": Pose2D(1.0, 0.0, math.pi / 2)}
    track_marker(placed, box(frame="leela1/base_link", pose=Pose2D(0.5, 0.0, 0.0)), "map", base)
    track_marker(placed, box(id=2), "map", base)
    track_marker(placed, box(id=3, frame="elsewhere"), "map", base)            # refused: not kept
    track_marker(placed, ObstacleMarker("s", 0, ADD, "", SPHERE, Pose2D(), 0.1, 0.1), "map", base)
    assert sorted(placed) == ["box/1", "box/2"]
    assert placed["box/1"].frame_id == "" and np.allclose(placed["box/1"].pose[:2], (1.0, 0.5))
    track_marker(placed, box(action=DELETE, id=2), "map", base)
    assert sorted(placed) == ["box/1"]
    track_marker(placed, box(action=DELETEALL), "map", base)
    assert placed == {}
