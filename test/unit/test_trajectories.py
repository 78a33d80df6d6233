import json
import math
import os

import pytest

from leela_docking.geometry import Pose2D
from leela_docking.station import StationDatabase

CONFIG = os.path.join(os.path.dirname(__file__), "..", "..", "config", "stations.yaml")
STATION = StationDatabase.from_yaml_file(CONFIG).get("room301")


def test_paths_are_drawn_in_the_station_frame():
    from leela_docking.analysis.trajectories import to_station_frame
    docked = STATION.pose.compose(STATION.mating_pose(0.18))
    (p,) = to_station_frame(STATION, [list(docked)])
    assert (p.x, p.y) == pytest.approx((0.18, 0.0)) and abs(abs(p.yaw) - math.pi) < 1e-9


def test_plot_of_a_results_file(tmp_path):
    pytest.importorskip("matplotlib")
    from leela_docking.analysis.trajectories import main
    path = [list(STATION.pose.compose(Pose2D(x, 0.02 * x, math.pi))) for x in (0.8, 0.6, 0.4, 0.2)]
    results = {"cycles": [{"cycle": 1, "docked": True, "path": path}, {"cycle": 2, "docked": False}],
               "summary": "RESULT docked=1/2", "meta": {"station": "room301", "stations_file": CONFIG,
                                                        "robot_connector_x": 0.18}}
    src = tmp_path / "run.json"
    src.write_text(json.dumps(results))
    assert main([str(src)]) == 0
    png = tmp_path / "run.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10000
    results["cycles"] = [{"cycle": 1, "docked": False}]   # cycles but no path at all: an error
    src.write_text(json.dumps(results))
    assert main([str(src)]) == 1


def test_plot_of_a_two_robot_run_shows_the_room(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    from leela_docking.analysis.trajectories import main
    middle = StationDatabase.from_yaml_file(CONFIG).get("room301_middle")
    paths = {s.name: [list(s.pose.compose(Pose2D(x, 0.0, math.pi))) for x in (0.8, 0.4, 0.2)]
             for s in (STATION, middle)}
    results = {"cycles": [{"robot": "leela1", "docked": True, "path": paths["room301"]},
                          {"robot": "leela2", "docked": True, "path": paths["room301_middle"]},
                          {"robot": "leela2", "docked": False}],
               "summary": "RESULT robots=2 docked=2/3", "collisions": 0,
               "robots": {"leela1": {"meta": {"stations_file": CONFIG}}, "leela2": {"meta": {}}}}
    src = tmp_path / "fleet.json"
    src.write_text(json.dumps(results))
    assert main([str(src)]) == 0
    assert "2 docking paths of 2 robots" in capsys.readouterr().out
    assert (tmp_path / "fleet.png").read_bytes()[:4] == b"\x89PNG"
