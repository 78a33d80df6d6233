import copy
import math
import os

import pytest
import yaml

from leela_docking.core.errors import ConfigError
from leela_docking.core.station import StationDatabase

CONFIG = os.path.join(os.path.dirname(__file__), "..", "..", "config", "stations.yaml")


def load():
    with open(CONFIG) as f:
        return yaml.safe_load(f)


def test_shipped_station_file_loads():
    db = StationDatabase.from_yaml_file(CONFIG)
    station = db.get("room301")
    assert station.centre_marker.y == 0.0
    assert len(station.markers) == 3
    assert db.by_marker_id(0) is station and db.by_marker_id(99) is None


def test_approach_point_is_the_thesis_leela_dock_default():
    approach = StationDatabase.from_yaml_file(CONFIG).get("room301").approach_pose()
    assert (approach.x, approach.y) == pytest.approx((0.66, -0.69))
    assert abs(abs(approach.yaw) - math.pi) < 1e-9


def test_mating_pose_faces_the_station():
    station = StationDatabase.from_yaml_file(CONFIG).get("room301")
    mating = station.mating_pose(0.18)
    assert mating.x == pytest.approx(station.connector_offset + 0.18) and mating.yaw == pytest.approx(math.pi)


@pytest.mark.parametrize("edit, name", [
    (lambda s: s.pop("marker_size"), "marker_size"),
    (lambda s: s.update(marker_size=-0.05), "marker_size"),
    (lambda s: s.update(centre_marker_id=7), "centre_marker_id"),
    (lambda s: s.update(target_distance=2.0), "target_distance"),
    (lambda s: s.update(colour="red"), "colour"),
    (lambda s: s["markers"].append({"id": 1, "y": 0.3, "z": 0.1}), "markers"),
    (lambda s: s["markers"][0].update(y=float("nan")), "markers[0].y"),
    (lambda s: s["pose"].pop("yaw"), "pose.yaw"),
    (lambda s: s.update(face_width=0.0), "face_width"),
    (lambda s: s.update(face_width=-0.4), "face_width"),
    (lambda s: s.update(depth=0), "depth"),
    (lambda s: s.update(depth="deep"), "depth"),
    (lambda s: s.update(depth=float("inf")), "depth"),
    (lambda s: s.update(height=0.0), "height"),
    (lambda s: s.update(wall_gap=-0.2), "wall_gap"),
    (lambda s: s.update(wall_gap=0.1), "wall_gap"),          # behind the face but inside the body
    (lambda s: s.update(wall_gap="wall"), "wall_gap"),
])
def test_bad_station_names_the_parameter(edit, name):
    data = load()
    edit(data["stations"][0])
    with pytest.raises(ConfigError) as err:
        StationDatabase.from_dict(data)
    assert name in str(err.value)


def test_marker_ids_unique_across_stations():
    data = load()
    other = copy.deepcopy(data["stations"][0])
    other["name"] = "lab"
    data["stations"].append(other)
    with pytest.raises(ConfigError, match="marker id 0 is also used by station 'room301'"):
        StationDatabase.from_dict(data)


def test_unknown_station_name():
    with pytest.raises(ConfigError, match="no station named 'kitchen'"):
        StationDatabase.from_yaml_file(CONFIG).get("kitchen")


def test_marker_frame_faces_out_of_the_station():
    import numpy as np
    marker = StationDatabase.from_yaml_file(CONFIG).get("room301").marker(0)
    t = marker.station_T_marker()
    assert np.allclose(t.rotation[:, 2], [1, 0, 0])          # z out of the face = station normal
    assert np.allclose(t.rotation[:, 1], [0, 0, 1])          # y up
    assert np.isclose(np.linalg.det(t.rotation), 1.0)        # right-handed
    assert np.allclose(t.translation, [0.0, marker.y, marker.z])


def test_face_width_and_depth_from_the_file_and_their_defaults():
    station = StationDatabase.from_yaml_file(CONFIG).get("room301")
    assert (station.face_width, station.depth) == (0.40, 0.20)
    assert station.body() == pytest.approx((-0.20, 0.0, -0.20, 0.20))
    data = load()
    for key in ("face_width", "depth"):
        data["stations"][0].pop(key)
    station = StationDatabase.from_dict(data).get("room301")
    assert (station.face_width, station.depth) == (0.40, 0.20)      # optional, same defaults


def test_the_wall_behind_a_station_or_none():
    station = StationDatabase.from_yaml_file(CONFIG).get("room301")
    assert (station.height, station.wall_gap) == (0.30, 0.20)
    assert station.wall_pose() == pytest.approx((-0.34, -0.69, 0.0))   # x: into the room
    data = load()
    for value in (None, "absent"):
        if value is None:
            data["stations"][0]["wall_gap"] = None
        else:
            data["stations"][0].pop("wall_gap")
        station = StationDatabase.from_dict(data).get("room301")
        assert station.wall_gap is None and station.wall_pose() is None    # free-standing
    data["stations"][0].update(wall_gap=0.2, depth=0.2)                   # touching the wall
    assert StationDatabase.from_dict(data).get("room301").wall_gap == 0.2
    with pytest.raises(ConfigError, match=r"wall_gap.*>= depth \(0.2\)"):
        data["stations"][0].update(wall_gap=0.15)
        StationDatabase.from_dict(data)


def test_body_reaches_the_contact_plates_where_they_stand_out():
    data = load()
    data["stations"][0].update(face_width=0.5, depth=0.1, connector_offset=0.03)
    assert StationDatabase.from_dict(data).get("room301").body() == pytest.approx((-0.1, 0.03, -0.25, 0.25))
    data["stations"][0].update(connector_offset=-0.01)                # recessed plates: the face
    assert StationDatabase.from_dict(data).get("room301").body()[1] == 0.0



def test_a_moved_database_moves_only_the_named_station_in_its_own_frame():
    from leela_docking.core.geometry import Pose2D
    db = StationDatabase.from_yaml_file(CONFIG)
    moved = db.moved({"room301_middle": Pose2D(0.1, 0.0, 0.0)})
    assert moved.get("room301") == db.get("room301")
    m, before = moved.get("room301_middle"), db.get("room301_middle")
    # 0.1 m out of its face: along its normal (it faces +x in the map).
    assert (m.pose.x - before.pose.x, m.pose.y - before.pose.y) == pytest.approx((0.1, 0.0))
    assert m.markers == before.markers
    with pytest.raises(ConfigError, match="nowhere"):
        db.moved({"nowhere": Pose2D()})
