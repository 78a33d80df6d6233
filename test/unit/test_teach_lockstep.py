"""A station taught from the simulated camera docks 10/10 in the lockstep simulation.

The world stands room301_middle 0.3 m and 10 deg off config/stations.yaml; it is taught from
fake_marker's detection model (noise, dropouts, the shipped camera parameters) with the robot
0.8 m in front of it. Docking with the taught file is the runner's "station moved" case: the
robot believes the taught pose P, the station stands at the truth T, so the world's station
stands P^-1 T off the pose the robot reads (station_offsets)."""
import math

import numpy as np

from leela_docking.core.geometry import Pose2D
from leela_docking.core.robot_model import load_robot_geometry
from leela_docking.core.session import MarkerSighting
from leela_docking.sim.fake_marker import observe_markers
from leela_docking.sim.lockstep import pose3d
from leela_docking.tools.teach import TeachFrame, TeachParams, check_new_station, teach
from leela_docking.verification import runner, suites

STATIONS = runner.package_files()["stations"]
NAME = "room301_middle"
MOVED = Pose2D(0.24, 0.18, math.radians(10.0))      # 0.3 m and 10 deg: the file pose is no use


def taught_station(seed: int = 0, frames: int = 42):
    world = STATIONS.moved({NAME: MOVED})
    truth = world.get(NAME).pose
    camera = runner._model("fake_marker", "camera", {})
    mount = load_robot_geometry().base_T_camera
    base = truth.compose(Pose2D(0.8, 0.0, math.pi))
    rng = np.random.default_rng(seed)
    recorded = []
    for i in range(frames):                          # 3 s at the camera's 14 Hz
        seen = observe_markers(list(world), pose3d(base).compose(mount), camera, rng)
        recorded.append(TeachFrame(i / 14.0, base, tuple(MarkerSighting(o.marker_id, mount, o.camera_T_marker)
                                                         for o in seen)))
    params = TeachParams(name=NAME, marker_ids="3,4,5")
    result = teach(recorded, params)
    return result, truth


def test_the_taught_pose_is_the_worlds():
    result, truth = taught_station()
    p = result.station.pose
    assert math.hypot(p.x - truth.x, p.y - truth.y) < 0.01
    assert abs(p.yaw - truth.yaw) < math.radians(0.5)
    others = [("config/stations.yaml", s) for s in STATIONS if s.name != NAME]
    assert len(check_new_station(result.station, others)) == 2


def test_docking_with_the_taught_file_succeeds_10_of_10():
    result, truth = taught_station(seed=1)
    offset = truth.relative_to(result.station.pose)  # P^-1 T: where it stands, in the taught frame
    data = {"name": "taught", "mode": "dock", "runs": 10, "seed": 11, "groups": [
        {"name": "g", "station": NAME,
         "start": {"distance": {"uniform": [0.7, 0.9]}, "bearing_deg": {"uniform": [-3, 3]},
                   "heading_deg": {"uniform": [-3, 3]}}}]}
    configs = suites.draw_runs(suites.check_suite(data, "taught", STATIONS), 10, STATIONS)
    failures = []
    for config in configs:
        config["station_offsets"] = {NAME: [offset.x, offset.y, math.degrees(offset.yaw)]}
        record = runner.run_one(config)
        if not (record["success"] and abs(record["lateral_mm"]) < 10.0):
            failures.append((record.get("message"), record.get("lateral_mm")))
    assert not failures, failures
