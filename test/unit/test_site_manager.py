"""SiteManager: the station manager's choice by path length, its saved state across a restart."""
import json
import math
import os

import pytest

from leela_docking.core.geometry import Pose2D
from leela_docking.site.manager import SiteManager, StationManagerParams, name_list
from leela_docking.site.paths import load_map_yaml
from leela_docking.site.reservations import ReservationCode, ReservationError
from leela_docking.core.station import StationDatabase

CONFIG = os.path.join(os.path.dirname(__file__), "..", "..", "config")
STATIONS = StationDatabase.from_yaml_file(os.path.join(CONFIG, "stations.yaml"))
RADIUS = 0.23
BEHIND_STATION_2 = Pose2D(1.3, -0.5, 0.0)     # its approach point C is 1.16 m away through the station


def manager(**params):
    return SiteManager(STATIONS, StationManagerParams(robots=["leela1", "leela2"], **params), RADIUS)


def test_straight_distances_without_a_map_path_lengths_with_one():
    m = manager()
    straight = m.distances(BEHIND_STATION_2)
    assert straight["room301_middle"] == pytest.approx(1.16, abs=1e-6)
    m.grid = load_map_yaml(os.path.join(CONFIG, "map", "room301.yaml"))
    by_path = m.distances(BEHIND_STATION_2)
    assert by_path["room301_middle"] > straight["room301_middle"] + 0.25     # round the station's body
    assert by_path["room301"] == pytest.approx(straight["room301"], rel=0.1)  # a free line


def test_reserve_gives_the_station_its_approach_point_and_distance():
    m = manager()
    got = m.reserve("leela1", Pose2D(0.9, -0.4, 0.0), 10.0)
    assert got.station.name == "room301" and got.lease.robot == "leela1"
    assert got.distance == pytest.approx(math.hypot(0.9 - 0.66, -0.4 + 0.69), abs=1e-6)
    other = m.reserve("leela2", Pose2D(0.9, -0.4, 0.0), 10.0)
    assert other.station.name == "room301_middle"


def test_a_pose_that_is_not_finite_is_an_invalid_request():
    with pytest.raises(ReservationError) as raised:
        manager().reserve("leela1", Pose2D(math.nan, 0.0, 0.0), 10.0)
    assert raised.value.code == ReservationCode.INVALID_REQUEST


def test_a_restart_restores_the_leases_and_keeps_disabled_stations(tmp_path):
    path = str(tmp_path / "state" / "reservations.json")
    m = manager()
    m.reserve("leela2", Pose2D(2.8, -0.3, 0.0), 10.0)
    m.reservations.disable("room301", "repair")
    m.save(path)
    assert json.load(open(path))["leases"][0]["robot"] == "leela2"
    restarted = manager()
    assert restarted.load(path, 500.0) == []
    lease = restarted.reservations.lease_of("leela2")
    assert lease.station == "room301_middle" and lease.expires == pytest.approx(515.0)
    assert "room301" in restarted.reservations.disabled
    assert manager().load(str(tmp_path / "missing.json"), 0.0) == []


def test_a_broken_state_file_is_named(tmp_path):
    path = tmp_path / "broken.json"
    path.write_text("{not json")
    with pytest.raises(ValueError, match="broken.json"):
        manager().load(str(path), 0.0)


def test_stations_disabled_by_parameter_are_never_granted():
    m = manager(disabled=["room301"])
    assert m.reserve("leela1", Pose2D(0.9, -0.4, 0.0), 0.0).station.name == "room301_middle"


@pytest.mark.parametrize("value, allow_empty, ok", [(["a", "b"], False, True), ([], False, False), ([], True, True),
                                                      (["a", "a"], True, False), ("a", True, False), ([""], True, False)])
def test_name_lists(value, allow_empty, ok):
    assert (name_list(allow_empty)(value) is None) == ok


def test_station_manager_yaml_is_valid_and_equals_the_code_defaults():
    yaml = pytest.importorskip("yaml")
    from dataclasses import asdict
    from leela_docking.core.config import dataclass_from_params
    from leela_docking.site.manager import STATION_MANAGER_CHECKS
    with open(os.path.join(CONFIG, "station_manager.yaml")) as f:
        values = yaml.safe_load(f)
    params = dataclass_from_params(StationManagerParams, values, prefix="m/", checks=STATION_MANAGER_CHECKS)
    assert asdict(params) == asdict(StationManagerParams())


@pytest.mark.parametrize("name, value", [("lease_timeout", 0.0), ("robots", []), ("robots", ["a", "a"]),
                                         ("disabled", "room301"), ("planning_resolution", -0.1)])
def test_a_bad_station_manager_parameter_is_named(name, value):
    from leela_docking.core.config import dataclass_from_params
    from leela_docking.core.errors import ConfigError
    from leela_docking.site.manager import STATION_MANAGER_CHECKS
    with pytest.raises(ConfigError, match=f"m/{name}"):
        dataclass_from_params(StationManagerParams, {name: value}, prefix="m/", checks=STATION_MANAGER_CHECKS)
