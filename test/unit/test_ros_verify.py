"""bench/verify's ROS path without the ROS graph: what a run carries to leela_docking_simulation.launch
and what it refuses. The runs through a real roslaunch are test/integration/ros_graph/test_verify_ros_graph.py
(the integration stage)."""
import pytest

from leela_docking.verification import ros_runner, runner, suites

STATIONS = runner.package_files()["stations"]


ROBOT_RUNS = 40


def robot_runs(count=ROBOT_RUNS):
    return suites.draw_runs(suites.load_suite("robot", STATIONS), count, STATIONS)


def launch_args(config):
    files = {"simulation": "/tmp/s.yaml", "docking": "/tmp/d.yaml", "results": "/tmp/r.jsonl"}
    command = ros_runner.launch_command(config, files, 11311)
    return dict(a.split(":=", 1) for a in command if ":=" in a)


def test_every_run_of_the_robot_suite_goes_through_the_ros_graph():
    runs = robot_runs()
    assert {c["group"] for c in runs} == {g["name"] for g in suites.load_suite("robot", STATIONS)["groups"]}
    for config in runs:
        ros_runner.check_runnable(config)


def test_a_retry_run_carries_its_mode_attempts_time_limits_station_and_start():
    config = next(c for c in robot_runs() if c["mode"] == "dock_retry")
    args = launch_args(config)
    assert (args["mode"], args["attempts"], args["station"]) == ("dock_retry", str(config["attempts"]), "room301")
    assert float(args["docking_timeout"]) == config["time_limits"]["dock"]
    assert float(args["move_base_timeout"]) == config["time_limits"]["navigation"]
    assert [float(args[k]) for k in ("x", "y", "yaw")] == config["start"]
    free_standing = next(c for c in robot_runs() if c["station"] == "room301_middle")
    assert launch_args(free_standing)["station"] == "room301_middle"


def test_the_runs_noise_reaches_the_simulations_parameter_file():
    config = robot_runs(1)[0]
    config["noise"] = {"motor": {"deadband": 0.02}, "camera": {"dropout": 0.1},
                       "navigation": {"xy_tolerance": 0.05}}
    params = ros_runner.simulation_params(config)
    assert params["leela_simulator"]["motor"]["deadband"] == 0.02
    assert params["fake_marker"]["camera"]["dropout"] == 0.1
    assert params["fake_move_base"]["navigation"]["xy_tolerance"] == 0.05


@pytest.mark.parametrize("change, says", [
    ({"faults": {"camera_frame_drop": 0.1}}, "injected faults"),
    ({"harness_fault": "hang"}, "harness_fault"),
    ({"station_offsets": {"room301": [0.05, 0.0, 2.0]}}, "station moved"),
    ({"timing": {"camera_latency": 0.2}}, "timing overrides"),
    ({"lidar": {"scan_timeout": 1.0}}, "lidar overrides"),
    ({"noise": {"navigation": {"localisation_sigma": 0.1}}}, "amcl's error"),
    ({"urdf": "/tmp/calibrated.urdf"}, "urdf"),
    ({"camera_mount_error": [1.0, 0.0]}, "camera_mount_error"),
    ({"mode": "dock_undock"}, "mode 'dock_undock'"),
])
def test_what_exists_only_in_the_lockstep_world_is_refused_by_name(change, says):
    config = dict(robot_runs(1)[0], **change)
    with pytest.raises(ros_runner.RosRunError, match=says):
        ros_runner.check_runnable(config)


def test_amcls_default_error_is_not_refused():
    config = robot_runs(1)[0]
    defaults = runner.package_files()["simulation"]["fake_move_base"]["navigation"]
    config["noise"] = dict(config["noise"], navigation={"localisation_sigma": defaults["localisation_sigma"]})
    ros_runner.check_runnable(config)


def test_a_loop_that_died_before_its_record_is_a_harness_error(tmp_path, monkeypatch):
    class DiedAtStart:              # roslaunch whose test loop left an empty results file
        def __init__(self, command, **kw):
            results = next(a.split(":=", 1)[1] for a in command if a.startswith("results_jsonl:="))
            open(results, "w").close()
            self.pid = 0

        def wait(self, timeout=None):
            return 1
    monkeypatch.setattr(ros_runner.subprocess, "Popen", DiedAtStart)
    record = ros_runner.ros_run(robot_runs(1)[0], keep=str(tmp_path))
    assert not record["success"] and record["failure"] == "harness_error" and record["source"] == "ros"
    assert "wrote no record" in record["message"]
