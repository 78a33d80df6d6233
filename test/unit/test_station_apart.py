"""StationDatabase refuses two stations whose bodies overlap or touch, or whose faces overlap,
naming both; stations apart, however close, load."""
import copy
import math
import os

import pytest

yaml = pytest.importorskip("yaml")

from leela_docking.core.errors import ConfigError  # noqa: E402
from leela_docking.core.station import StationDatabase  # noqa: E402

CONFIG = os.path.join(os.path.dirname(__file__), "..", "..", "config", "stations.yaml")


def two_stations(x, y, yaw, **second):
    """room301 of config/stations.yaml at the origin, facing +x, and a copy with other marker
    ids, named 'lab', at (x, y, yaw)."""
    with open(CONFIG) as f:
        first = yaml.safe_load(f)["stations"][0]
    first["pose"] = {"x": 0.0, "y": 0.0, "yaw": 0.0}
    other = copy.deepcopy(first)
    other.update(name="lab", pose={"x": x, "y": y, "yaw": yaw},
                 markers=[dict(m, id=m["id"] + 10) for m in first["markers"]],
                 centre_marker_id=first["centre_marker_id"] + 10, **second)
    return {"stations": [first, other]}


def refusal(data):
    with pytest.raises(ConfigError) as err:
        StationDatabase.from_dict(data)
    assert "room301" in str(err.value) and "lab" in str(err.value)
    return str(err.value)


def test_the_shipped_stations_are_apart():
    assert len(StationDatabase.from_yaml_file(CONFIG)) == 2


def test_one_station_twice_is_refused_by_its_face():
    assert "face" in refusal(two_stations(0.0, 0.0, 0.0))


def test_side_by_side_touching_is_refused_apart_loads():
    # face_width 0.40: the faces meet end to end at y = 0.2.
    assert "overlap or touch" in refusal(two_stations(0.0, 0.4, 0.0))
    assert len(StationDatabase.from_dict(two_stations(0.0, 0.401, 0.0))) == 2


def test_back_to_back_bodies_touching_are_refused():
    # depth 0.20 each: the rears meet at x = -0.2, the faces are 0.4 m apart.
    message = refusal(two_stations(-0.4, 0.0, math.pi))
    assert "body of station 'lab'" in message and "body of station 'room301'" in message
    assert len(StationDatabase.from_dict(two_stations(-0.41, 0.0, math.pi))) == 2


def test_a_turned_station_cutting_a_corner_is_refused():
    # lab's face turned 45 deg, its rear corner 0.05 m inside room301's body at (-0.05, 0.15).
    yaw = math.radians(45.0)
    c, s = math.cos(yaw), math.sin(yaw)
    corner = (-0.2, -0.2)                            # lab's rear right corner, lab frame
    target = (-0.05, 0.15)
    x, y = target[0] - (c * corner[0] - s * corner[1]), target[1] - (s * corner[0] + c * corner[1])
    assert "body" in refusal(two_stations(x, y, yaw))
    away = 0.3                                       # the same, moved out along lab's normal
    assert len(StationDatabase.from_dict(two_stations(x + away * c, y + away * s, yaw))) == 2


def test_contact_plates_are_part_of_the_body():
    # Two stations facing each other 0.06 m apart, lab's plates 0.03 m out of its face: apart.
    data = two_stations(0.06, 0.0, math.pi, connector_offset=0.03)
    assert len(StationDatabase.from_dict(data)) == 2
    # room301's plates 0.03 m out too: the plates meet at x = 0.03.
    data["stations"][0]["connector_offset"] = 0.03
    assert "body" in refusal(data)
    data["stations"][1]["pose"]["x"] = 0.07
    assert len(StationDatabase.from_dict(data)) == 2


def test_shared_marker_ids_are_still_named_first():
    data = two_stations(5.0, 0.0, 0.0)
    data["stations"][1]["markers"][0]["id"] = 0
    with pytest.raises(ConfigError, match="marker id 0 is also used by station 'room301'"):
        StationDatabase.from_dict(data)
