"""The simulated room (config/rooms.yaml) with the stations (config/stations.yaml): Station 1
against the wall, Station 2 free-standing in the middle (thesis 8.3), the far points B and D, E,
F, the checks that hold both files together, and the map drawn from them."""
import copy
import dataclasses
import math
import os

import numpy as np
import pytest

yaml = pytest.importorskip("yaml")

from leela_docking.core.errors import ConfigError  # noqa: E402
from leela_docking.core.geometry import Pose2D, Transform3D  # noqa: E402
from leela_docking.core.robot_model import load_robot_geometry  # noqa: E402
from leela_docking.core.room import (OCCUPIED, Room, body_corners, check_room, load_room,  # noqa: E402
                                map_files, occupancy_grid)
from leela_docking.sim.fake_marker import CameraParams, observe_markers  # noqa: E402
from leela_docking.core.station import StationDatabase  # noqa: E402
from leela_docking.cycles.testing_loop import TestingParams, far_points_for  # noqa: E402

CONFIG = os.path.join(os.path.dirname(__file__), "..", "..", "config")
ROOM = load_room()
STATIONS = StationDatabase.from_yaml_file(os.path.join(CONFIG, "stations.yaml"))
ROBOT = load_robot_geometry()
CLEARANCE = 0.6          # m, far points from the walls and from the stations' bodies


def distance_to_body(station, x, y):
    """Distance (m) of the map point (x, y) from ``station``'s body (0 inside)."""
    local = station.pose.inverse().transform_point(x, y)
    x0, x1, y0, y1 = station.body()
    return math.hypot(max(x0 - local[0], local[0] - x1, 0.0), max(y0 - local[1], local[1] - y1, 0.0))


def segment_clearance(station, a, b, samples=400):
    """Smallest distance of the segment a-b from the station's body (m), sampled."""
    return min(distance_to_body(station, a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]))
               for t in np.linspace(0.0, 1.0, samples))


def test_the_shipped_room_and_stations_agree():
    assert ROOM.name == "room301"
    assert (ROOM.min_x, ROOM.max_x, ROOM.min_y, ROOM.max_y) == (-0.34, 3.66, -2.5, 1.5)
    check_room(ROOM, STATIONS)
    assert sorted(ROOM.far_points) == sorted(s.name for s in STATIONS)


def test_station_2_is_station_1_moved_to_the_middle_of_the_room():
    one, two = STATIONS.get("room301"), STATIONS.get("room301_middle")
    assert two.marker_ids == (3, 4, 5) and two.centre_marker_id == 4
    assert [(m.y, m.z) for m in two.markers] == [(m.y, m.z) for m in one.markers]
    same = ("marker_size", "dictionary", "approach_distance", "target_distance", "connector_offset",
            "contact_lateral_tolerance", "contact_yaw_tolerance", "face_width", "depth", "height")
    assert all(getattr(one, f) == getattr(two, f) for f in same)
    assert one.wall_gap == pytest.approx(0.20) and two.wall_gap is None
    assert one.wall_pose().x == pytest.approx(ROOM.min_x)          # against the room's wall
    centre = ((ROOM.min_x + ROOM.max_x) / 2, (ROOM.min_y + ROOM.max_y) / 2)
    body = body_corners(two).mean(axis=0)
    assert math.hypot(body[0] - centre[0], body[1] - centre[1]) < 0.15   # in the middle


@pytest.mark.parametrize("name", ["room301", "room301_middle"])
def test_each_station_is_dockable_in_geometry_terms(name):
    station = STATIONS.get(name)
    approach = station.approach_pose()                           # A, C
    assert ROOM.clearance(approach.x, approach.y) >= CLEARANCE
    for other in STATIONS:
        assert distance_to_body(other, approach.x, approach.y) >= CLEARANCE, other.name
    # Docked and backed out again (undock_distance 0.5 m), the robot's footprint stays inside.
    mating = station.pose.compose(station.mating_pose(ROBOT.connector_x))
    undocked = mating.compose(Pose2D(-0.5, 0.0, 0.0))
    for pose in (mating, undocked):
        assert ROOM.clearance(pose.x, pose.y) >= ROBOT.radius, pose
    # From the approach point the camera sees the station's three markers (from C not Station 1's,
    # 2.45 m away: Station 2's body stands in the line of sight, sim.occlusion).
    c, s = math.cos(approach.yaw), math.sin(approach.yaw)
    map_T_base = Transform3D(np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]]), np.array([approach.x, approach.y, 0.0]))
    seen = observe_markers(STATIONS, map_T_base.compose(ROBOT.base_T_camera), CameraParams())
    assert set(station.marker_ids) <= {o.marker_id for o in seen}
    # Every far point: inside the room, clear of the walls and of both stations, and a straight
    # drive to the approach point (and back out from the undocked pose) clear of both bodies by
    # more than the robot's turning radius (fake_move_base plans round the stations).
    far = ROOM.far_points_of(name)
    assert len(far) == 3
    for point in far:
        assert ROOM.clearance(point.x, point.y) >= CLEARANCE, point
        for other in STATIONS:
            assert distance_to_body(other, point.x, point.y) >= CLEARANCE, (point, other.name)
            for start in (approach, undocked):
                assert segment_clearance(other, start, point) > ROBOT.radius + 0.1, (point, other.name)


def test_the_far_points_are_the_thesis_b_and_d_e_f_on_three_sides():
    b = ROOM.far_points_of("room301")[0]
    assert (b.x, b.y) == (1.6, 0.4)                     # B, the leela_docking_testing default
    two = STATIONS.get("room301_middle")
    sides = sorted(round(math.degrees(math.atan2(*reversed(two.pose.inverse().transform_point(p.x, p.y)))))
                   for p in ROOM.far_points_of("room301_middle"))
    assert sides[0] < -45 and -45 <= sides[1] <= 45 and sides[2] > 45     # right, front, left


def test_the_test_loop_takes_its_far_points_from_the_room():
    assert far_points_for(TestingParams(), ROOM) == [Pose2D(1.6, 0.4, 0.0)]
    assert far_points_for(TestingParams(triple=True), ROOM) == list(ROOM.far_points_of("room301"))
    assert far_points_for(TestingParams(station="room301_middle", triple=True), ROOM) == \
        list(ROOM.far_points_of("room301_middle"))
    assert far_points_for(TestingParams(far_points=[[1.0, 0.0, 0.0]], triple=True), ROOM) == [Pose2D(1.0, 0.0, 0.0)]
    with pytest.raises(ConfigError, match="far_points.*station 'kitchen'"):
        far_points_for(TestingParams(station="kitchen"), ROOM)


def bad_room(**walls):
    return dataclasses.replace(ROOM, **walls)


@pytest.mark.parametrize("room, stations_edit, field", [
    (bad_room(min_x=-0.46), None, "stations.room301.wall_gap"),        # the wall 0.32 m behind
    (ROOM, ("room301", dict(wall_gap=0.30)), "stations.room301.wall_gap"),
    (ROOM, ("room301", dict(wall_gap=None)), "stations.room301.wall_gap"),   # against it, "free"
    (ROOM, ("room301_middle", dict(wall_gap=0.5)), "stations.room301_middle.wall_gap"),
    (bad_room(max_x=1.6), None, "stations.room301_middle.pose"),        # outside the walls
    (dataclasses.replace(ROOM, far_points=dict(ROOM.far_points, kitchen=(Pose2D(1, 0, 0),))), None,
     "rooms.room301.far_points.kitchen"),
])
def test_a_room_and_stations_that_disagree_are_refused_naming_the_field(room, stations_edit, field):
    stations = list(STATIONS)
    if stations_edit:
        name, change = stations_edit
        stations = [dataclasses.replace(s, **change) if s.name == name else s for s in stations]
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        check_room(room, stations)


@pytest.mark.parametrize("edit, field", [
    (lambda r: r["walls"].update(max_x=-1.0), "rooms[room301].walls.max_x"),
    (lambda r: r["walls"].pop("min_y"), "rooms[room301].walls.min_y"),
    (lambda r: r["walls"].update(height=3.0), "rooms[room301].walls.height"),
    (lambda r: r["far_points"]["room301"].append([9.0, 0.0, 0.0]), "rooms[room301].far_points.room301[3]"),
    (lambda r: r["far_points"]["room301"].append([1.0, 0.0]), "rooms[room301].far_points.room301[3]"),
    (lambda r: r.update(doors=2), "rooms[room301].doors"),
])
def test_a_bad_room_entry_is_refused_naming_it(edit, field):
    with open(os.path.join(CONFIG, "rooms.yaml")) as f:
        data = yaml.safe_load(f)["rooms"][0]
    data = copy.deepcopy(data)
    edit(data)
    with pytest.raises(ConfigError, match=re_escape(field)):
        Room.from_dict(data)


def re_escape(text):
    import re
    return re.escape(text)


def test_the_map_is_drawn_from_the_room_and_the_stations():
    with open(os.path.join(CONFIG, "map", "room301.pgm"), "rb") as f:
        pgm = f.read()
    with open(os.path.join(CONFIG, "map", "room301.yaml")) as f:
        text = f.read()
    assert (pgm, text) == map_files(ROOM, tuple(STATIONS), "room301.pgm"), \
        "config/map/room301.* are stale: python3 -m leela_docking.core.room --write-map"
    grid, (ox, oy) = occupancy_grid(ROOM, tuple(STATIONS))
    meta = yaml.safe_load(text)
    assert meta["origin"][:2] == pytest.approx([ox, oy])

    def cell(x, y):
        return grid[grid.shape[0] - 1 - int((y - oy) / 0.05), int((x - ox) / 0.05)]
    for station in STATIONS:                                  # the bodies are obstacles
        assert cell(*station.pose.transform_point(-0.1, 0.0)) == OCCUPIED
    for x, y in [(0.66, -0.69), (2.46, -0.5), (1.6, 0.4), (3.06, -0.5)]:
        assert cell(x, y) == 254                              # approach and far points free


def test_a_rooms_file_is_read_again_when_it_changes(tmp_path):
    path = tmp_path / "rooms.yaml"
    path.write_text("rooms:\n  - {name: lab, walls: {min_x: 0, max_x: 2, min_y: 0, max_y: 2}}\n")
    assert load_room(path=str(path)).max_x == 2.0
    room = load_room("lab", str(path))
    room.far_points["x"] = ()                                  # a caller's edit stays its own
    assert load_room(path=str(path)).far_points == {}
    path.write_text("rooms:\n  - {name: lab, walls: {min_x: 0, max_x: 3, min_y: 0, max_y: 2}}\n")
    os.utime(path, ns=(1, 10 ** 18))                             # a new modification time
    assert load_room(path=str(path)).max_x == 3.0
    with pytest.raises(ConfigError, match="no room named 'hall'"):
        load_room("hall", str(path))
