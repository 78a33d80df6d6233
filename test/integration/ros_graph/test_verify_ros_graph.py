"""bench/verify's ROS path for real: a run's start and noise through leela_docking_simulation.launch
(one roslaunch with its own master, through leela_docking.verification.ros_runner) ends as the
lockstep run does. Not a rostest node: scripts/test.sh's integration stage runs this folder with
pytest, after the test/integration/*.test files."""
import shutil

import pytest

from leela_docking.verification import ros_runner, runner, suites

STATIONS = runner.package_files()["stations"]


@pytest.fixture(autouse=True)
def ros_environment():
    # A missing ROS environment fails here rather than skipping: this stage exists to run these.
    assert shutil.which("roslaunch"), "roslaunch not on PATH: source scripts/env.sh (bash scripts/test.sh does)"


def robot_runs(count=40):
    return suites.draw_runs(suites.load_suite("robot", STATIONS), count, STATIONS)


def test_a_dock_run_through_the_ros_graph_ends_as_in_the_lockstep_world(tmp_path):
    suite = suites.check_suite({"name": "r", "mode": "dock", "runs": 1, "seed": 5, "groups": [
        {"name": "g", "station": "room301", "start": {
            "distance": {"uniform": [0.8, 0.9]}, "bearing_deg": 0.0, "heading_deg": 0.0}}]}, "r", STATIONS)
    config = suites.draw_runs(suite, 1, STATIONS)[0]
    # No retries: one approach each, so that the dock times compare (a retry adds ~10 s, and
    # whether a borderline heading triggers one differs with the ROS graph's timing).
    config["docking"] = dict(config["docking"], max_retries=0)
    lockstep = runner.run_one(config)
    ros = ros_runner.ros_run(config, timeout=240.0, keep=str(tmp_path))
    assert lockstep["success"], lockstep["message"]
    assert ros["success"], f"{ros['failure']}: {ros['message']} (log {ros.get('ros_log')})"
    assert ros["source"] == "ros" and ros["run_id"] == config["run_id"]
    assert ros["start_station_frame"] == lockstep["start_station_frame"]
    assert abs(ros["lateral_mm"]) < 10.0 and abs(ros["yaw_deg"]) < 2.0
    assert abs(ros["dock_time_s"] - lockstep["dock_time_s"]) < 0.5 * lockstep["dock_time_s"]


def test_an_out_of_sight_retry_run_through_the_ros_graph_retries_as_in_the_lockstep_world(tmp_path):
    # The robot suite's first out_of_sight run: the free-standing station hides the wall station,
    # the first goal ends APPROACH_BLOCKED, move_base to the approach point and the second docks.
    config = next(c for c in robot_runs() if c["group"] == "out_of_sight")
    lockstep = runner.run_one(config)
    ros = ros_runner.ros_run(config, timeout=300.0, keep=str(tmp_path))
    assert lockstep["success"] and lockstep["attempts"][0] == "APPROACH_BLOCKED", lockstep["attempts"]
    assert ros["success"], f"{ros['failure']}: {ros['message']} (log {ros.get('ros_log')})"
    assert ros["config"]["mode"] == "dock_retry" and ros["run_id"] == config["run_id"]
    assert ros["attempts"][0] == lockstep["attempts"][0] and ros["attempts"][-1] == "SUCCESS"
    assert 2 <= len(ros["attempts"]) <= config["attempts"]
    assert abs(ros["lateral_mm"]) < 10.0 and abs(ros["yaw_deg"]) < 2.0
