"""bench/verify's pieces: suite files, run drawing, one run in the lockstep world, the harness
around it (failures recorded, never fatal), the executors and the report."""
import concurrent.futures
import json
import math
import os

import numpy as np
import pytest

from leela_docking.core.geometry import Pose2D
from leela_docking.verification import cli, report, runner, suites

STATIONS = runner.package_files()["stations"]
STATION = STATIONS.get("room301")


def dock_suite(**start):
    data = {"name": "t", "mode": "dock", "runs": 4, "seed": 3, "groups": [
        {"name": "g", "station": "room301",
         "start": dict({"distance": {"uniform": [0.7, 0.9]}, "bearing_deg": {"uniform": [-3, 3]},
                        "heading_deg": {"uniform": [-3, 3]}}, **start)}]}
    return suites.check_suite(data, "t", STATIONS)


def comparable(record):
    return {k: v for k, v in record.items() if k != "wall_time_s"}


# -- suite files ---------------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["thesis", "wide", "faults", "robot", "moved"])
def test_the_shipped_suites_load(name):
    suite = suites.load_suite(name, STATIONS)
    assert suite["name"] == name and suite["runs"] >= 100


def test_a_missing_field_is_named():
    with pytest.raises(suites.SuiteError, match="seed.*missing"):
        suites.check_suite({"name": "x", "mode": "dock", "runs": 1, "groups": []}, "x.yaml")


@pytest.mark.parametrize("change, where", [
    ({"mode": "drive"}, "mode"),
    ({"runs": 0}, "runs"),
    ({"colour": 1}, "colour"),
    ({"faults": {"camera_frame_drop": -0.1}}, "faults.camera_frame_drop"),
    ({"faults": {"lightning": 0.1}}, "faults.lightning"),
    ({"noise": {"camera": {"dropout_rate": 0.1}}}, "noise.camera.dropout_rate"),
])
def test_a_wrong_field_is_named(change, where):
    data = {"name": "x", "mode": "dock", "runs": 1, "seed": 1, "groups": [
        {"name": "g", "station": "room301",
         "start": {"distance": 1.0, "bearing_deg": 0.0, "heading_deg": 0.0}}]}
    data.update(change)
    with pytest.raises(suites.SuiteError) as error:
        suites.check_suite(data, "x.yaml", STATIONS)
    assert where in str(error.value)


def test_an_unknown_station_and_a_bad_distribution_are_named():
    base = {"name": "x", "mode": "dock", "runs": 1, "seed": 1}
    with pytest.raises(suites.SuiteError, match=r"groups\[0\].station"):
        suites.check_suite(dict(base, groups=[{"name": "g", "station": "nowhere", "start": {
            "distance": 1.0, "bearing_deg": 0.0, "heading_deg": 0.0}}]), "x", STATIONS)
    with pytest.raises(suites.SuiteError, match=r"start.distance.uniform"):
        suites.check_suite(dict(base, groups=[{"name": "g", "station": "room301", "start": {
            "distance": {"uniform": [2.0, 1.0]}, "bearing_deg": 0.0, "heading_deg": 0.0}}]), "x", STATIONS)
    with pytest.raises(suites.SuiteError, match=r"far_points"):
        suites.check_suite(dict(base, mode="cycle", groups=[{"name": "g", "station": "room301"}]), "x", STATIONS)


# -- drawing runs ----------------------------------------------------------------------------------

def test_run_i_does_not_depend_on_how_many_are_drawn():
    suite = suites.load_suite("thesis", STATIONS)
    few = suites.draw_runs(suite, 5, STATIONS)
    many = suites.draw_runs(suite, 50, STATIONS)
    assert few == many[:5]
    assert suites.draw_runs(suite, 2, STATIONS, first=3) == many[3:5]


def test_groups_get_their_share_in_turn():
    suite = suites.load_suite("thesis", STATIONS)
    groups = [c["group"] for c in suites.draw_runs(suite, 10, STATIONS)]
    assert groups == ["station1_B", "station2_DEF"] * 5


def test_wide_starts_lie_in_the_suite_distribution():
    suite = suites.load_suite("wide", STATIONS)
    configs = suites.draw_runs(suite, 300, STATIONS)
    away = 0
    for c in configs:
        local = Pose2D(*c["start"]).relative_to(STATION.pose)
        distance = math.hypot(local.x, local.y)
        bearing = math.atan2(local.y, local.x)
        assert 0.4 - 1e-9 <= distance <= 1.5 + 1e-9
        assert abs(bearing) <= math.radians(60) + 1e-9
        facing = math.atan2(-local.y, -local.x)          # direction from the start to the station
        off = math.remainder(local.yaw - facing, 2 * math.pi)
        if abs(off) > math.radians(30) + 1e-6:
            away += 1
            assert abs(abs(off) - math.pi) <= math.radians(30) + 1e-6
    assert 0.04 < away / len(configs) < 0.17            # 10 % facing away (binomial, n = 300)


def test_dock_starts_clear_the_walls_and_the_other_stations():
    """The wide suite's far starts reach Station 2's back: those are drawn again, the others kept."""
    from leela_docking.core.robot_model import load_robot_geometry
    from leela_docking.core.room import load_room
    room, radius = load_room(), load_robot_geometry().radius
    others = [s for s in STATIONS if s.name != "room301"]
    suite = suites.load_suite("wide", STATIONS)
    configs = suites.draw_runs(suite, 1000, STATIONS)
    redrawn = 0
    for c in configs:
        assert suites.start_clearance(Pose2D(*c["start"]), others, room) >= radius
        rng = np.random.default_rng(np.random.SeedSequence([suite["seed"], c["index"]]))
        first = suites.start_pose(STATION.pose, suite["groups"][0]["start"], rng)
        if [round(v, 6) for v in first] != c["start"]:
            redrawn += 1
            assert suites.start_clearance(first, others, room) < radius
    assert 0 < redrawn < 50


def test_start_clearance_is_negative_inside_a_station_body():
    middle = STATIONS.get("room301_middle")
    x0, x1, y0, y1 = middle.body()
    inside = Pose2D(*middle.pose.transform_point(0.5 * (x0 + x1), 0.5 * (y0 + y1)), 0.0)
    assert suites.start_clearance(inside, [middle], None) < 0.0
    beside = Pose2D(*middle.pose.transform_point(x1 + 0.3, 0.5 * (y0 + y1)), 0.0)
    assert suites.start_clearance(beside, [middle], None) == pytest.approx(0.3)


def test_a_start_that_is_never_clear_is_refused_by_name():
    middle = STATIONS.get("room301_middle")
    start = {"distance": 0.0, "bearing_deg": 0.0, "heading_deg": 0.0, "facing_away": 0.0}
    with pytest.raises(suites.SuiteError, match="groups.g.start"):
        suites.clear_start(middle.pose, start, np.random.default_rng(1), [middle], None, 0.2, "groups.g.start")


# -- one run ---------------------------------------------------------------------------------------

def test_a_dock_from_in_front_of_the_station_succeeds_aligned():
    config = suites.draw_runs(dock_suite(), 1, STATIONS)[0]
    record = runner.run_one(config)
    assert record["success"], record["message"]
    assert record["result_name"] == "SUCCESS"
    assert abs(record["lateral_mm"]) < 10.0 and abs(record["yaw_deg"]) < 2.0
    assert abs(record["longitudinal_mm"]) < 10.0
    assert 5.0 < record["dock_time_s"] < 60.0
    assert record["path"] and record["path"][0][0] == pytest.approx(record["start_station_frame"][0], abs=0.05)
    json.dumps(record)                                   # a JSON line as it is


def test_a_replay_is_bit_for_bit():
    config = suites.draw_runs(dock_suite(), 2, STATIONS)[1]
    first, second = runner.run_one(config), runner.run_one(json.loads(json.dumps(config)))
    assert comparable(first) == comparable(second)


def test_the_full_cycle_docks_charges_and_undocks():
    config = suites.draw_runs(suites.load_suite("thesis", STATIONS), 1, STATIONS)[0]
    record = runner.run_one(config)
    assert record["success"], record["message"]
    assert record["undock_result"] == 0
    assert record["sim_time_s"] > record["dock_time_s"] + config["charge_time"]


def test_a_camera_that_sees_nothing_ends_station_not_found():
    config = suites.draw_runs(dock_suite(), 1, STATIONS)[0]
    config["faults"] = {"camera_frame_drop": 1.0}
    config["docking"] = {"search_timeout": 20.0}
    record = runner.run_one(config)
    assert not record["success"]
    assert record["failure"] == "STATION_NOT_FOUND" and record["phase"] == "SEARCHING_STATION"
    assert record["faults"]["frames_dropped"] == record["faults"]["camera_frames"] > 0


def test_a_silent_lidar_stops_the_approach():
    config = suites.draw_runs(dock_suite(), 1, STATIONS)[0]
    config["faults"] = {"lidar_silence_rate": 1000.0, "lidar_silence_duration": 1000.0}
    config["docking"] = {"obstacle_timeout": 5.0}
    record = runner.run_one(config)
    assert record["failure"] == "OBSTACLE_TIMEOUT"
    assert record["faults"]["scans"] == 0 and record["faults"]["lidar_silences"] == 1


def test_a_broken_override_is_a_failed_record_not_a_crash():
    config = suites.draw_runs(dock_suite(), 1, STATIONS)[0]
    config["docking"] = {"cruise_speed": -1.0}
    record = runner.run_one(config)
    assert record["failure"] == "harness_error" and "cruise_speed" in record["message"]


def test_runs_that_raise_or_hang_are_recorded_and_the_others_still_run():
    configs = suites.draw_runs(dock_suite(), 3, STATIONS)
    configs[0]["harness_fault"] = "raise"
    configs[1]["harness_fault"] = "hang"
    records = {r["run_id"]: r for r in runner.run_many(configs, None, wall_limit=1.0)}
    assert records["t-00000"]["failure"] == "harness_error" and "raise" in records["t-00000"]["message"]
    assert records["t-00001"]["failure"] == "harness_timeout"
    assert records["t-00002"]["success"]


def test_local_processes_give_the_in_process_records():
    configs = suites.draw_runs(dock_suite(), 2, STATIONS)
    with runner.local_executor(2) as executor:
        parallel = {r["run_id"]: comparable(r) for r in runner.run_many(configs, executor)}
    serial = {r["run_id"]: comparable(r) for r in runner.run_many(configs, None)}
    assert parallel == serial


def test_a_dask_local_cluster_gives_the_same_records():
    distributed = pytest.importorskip("distributed")
    configs = suites.draw_runs(dock_suite(), 2, STATIONS)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        client, executor = runner.dask_executor(cluster.scheduler_address)
        try:
            assert isinstance(executor, concurrent.futures.Executor)
            assert len(client.scheduler_info()["workers"]) == 2
            remote = {r["run_id"]: comparable(r) for r in runner.run_many(configs, executor)}
        finally:
            client.close()
    serial = {r["run_id"]: comparable(r) for r in runner.run_many(configs, None)}
    assert remote == serial


def test_an_unreachable_scheduler_fails_fast_naming_it():
    pytest.importorskip("distributed")
    import time
    started = time.monotonic()
    with pytest.raises(ConnectionError, match="tcp://127.0.0.1:9"):
        runner.dask_executor("tcp://127.0.0.1:9", connect_timeout=2.0)
    assert time.monotonic() - started < 15.0


# -- the report -------------------------------------------------------------------------------------

def test_wilson_interval():
    low, high = report.wilson_interval(95, 100)
    assert low == pytest.approx(0.8883, abs=1e-3) and high == pytest.approx(0.9785, abs=1e-3)
    assert report.wilson_interval(0, 0) == (0.0, 1.0)
    assert report.wilson_interval(10, 10)[1] == pytest.approx(1.0)


def test_summary_and_result_line():
    records = [{"run_id": f"s-{i}", "success": i < 3, "failure": "" if i < 3 else "MARKERS_LOST",
                "lateral_mm": [1.0, -2.0, 3.0, None][i], "longitudinal_mm": 0.0, "yaw_deg": [0.1, -0.2, 0.3, None][i],
                "dock_time_s": 10.0, "sim_time_s": 20.0, "wall_time_s": 0.1} for i in range(4)]
    s = report.summarize(records)
    assert (s["runs"], s["success"]) == (4, 3)
    assert s["lateral_mm_p50"] == pytest.approx(2.0) and s["yaw_deg_p50"] == pytest.approx(0.2)
    assert s["failures"] == {"MARKERS_LOST": ["s-3"]}
    assert s["rtf"] == pytest.approx(200.0)
    line = report.result_line("wide", s)
    assert line.startswith("RESULT suite=wide runs=4 success=3/4 ci95_low=")
    assert "lateral_mm_p50=2.00" in line and "rtf=200" in line


def test_jsonl_round_trip_and_a_bad_line_named(tmp_path):
    path = str(tmp_path / "runs.jsonl")
    records = [dict(runner.blank_run_record({"run_id": name, "suite": "s"}), failure="MARKERS_LOST") for name in "ab"]
    report.write_jsonl(path, records)
    assert [r["run_id"] for r in report.read_jsonl(path)] == ["a", "b"]
    with open(path, "a") as f:
        f.write("{not json\n")
    with pytest.raises(ValueError, match=":3:"):       # records.RecordError is a ValueError
        report.read_jsonl(path)


# -- the command line -------------------------------------------------------------------------------

def test_cli_refuses_bad_arguments(tmp_path, capsys):
    with pytest.raises(SystemExit):
        cli.main(["--guidance", "9z"])
    assert cli.main(["--suite", "nowhere", "--out", str(tmp_path)]) == 2
    assert "nowhere" in capsys.readouterr().err
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\nmode: dock\nruns: 2\ngroups: []\n")
    assert cli.main(["--suite", str(bad), "--out", str(tmp_path)]) == 2
    assert "seed" in capsys.readouterr().err


def test_cli_unreachable_scheduler(tmp_path, capsys):
    pytest.importorskip("distributed")
    assert cli.main(["--suite", "wide", "--runs", "1", "--scheduler", "tcp://127.0.0.1:9",
                     "--out", str(tmp_path)]) == 1
    assert "tcp://127.0.0.1:9" in capsys.readouterr().err


@pytest.mark.parametrize("suite", ["thesis", "wide", "faults"])
def test_smoke_20_runs_of_each_suite(suite, tmp_path, capsys):
    """The README's test command runs 20 runs of every suite: the report is complete and the
    last line is the RESULT line; every failure is a named class, none the harness's."""
    assert cli.main(["--suite", suite, "--runs", "20", "--workers", "2", "--out", str(tmp_path), "--quiet"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[-1].startswith(f"RESULT suite={suite} runs=20 success=")
    records = report.read_jsonl(str(tmp_path / f"{suite}_runs.jsonl"))
    assert sorted(r["config"]["index"] for r in records) == list(range(20))
    assert not [r for r in records if r["failure"].startswith("harness")]
    for name in ("summary.md", f"{suite}_success_map.png", f"{suite}_errors.png", f"{suite}_failure_paths.png"):
        assert os.path.getsize(str(tmp_path / name)) > 0
        if name.endswith(".png"):     # a picture, not an empty or broken file
            picture = (tmp_path / name).read_bytes()
            assert picture[:8] == b"\x89PNG\r\n\x1a\n" and len(picture) > 5000, name
            assert f"]({name})" in (tmp_path / "summary.md").read_text(), f"summary.md does not show {name}"
    if suite == "thesis":   # the thesis' own protocol docks nearly always (95/100 on the robot)
        assert sum(r["success"] for r in records) >= 17


def test_cli_replay_reproduces_a_stored_run(tmp_path, capsys):
    assert cli.main(["--suite", "wide", "--runs", "2", "--workers", "1", "--out", str(tmp_path), "--quiet"]) == 0
    capsys.readouterr()
    assert cli.main(["--replay", "wide-00001", "--out", str(tmp_path)]) == 0
    assert "identical to the stored record" in capsys.readouterr().out


def test_the_verifier_drives_the_pure_session_replayable_bit_for_bit():
    """What the lockstep world fed its DockingSession, replayed into a fresh one, gives the same
    commands (the rostest session_equivalence.test checks the same for the ROS node)."""
    import io
    from leela_docking.core.session import DockingSession, read_core_params
    from leela_docking.core.session_log import read_log, replay
    log = io.StringIO()
    config = suites.draw_runs(dock_suite(), 1, STATIONS)[0]
    assert runner.run_one(config, session_log=log)["success"]
    calls = read_log(log.getvalue().splitlines())
    _node, session_params, machine_params = read_core_params(dict(runner.package_files()["docking"]))
    compared, mismatches = replay(calls, DockingSession(machine_params, session_params, STATION, STATIONS))
    assert compared > 50 and mismatches == []
    # A different parameter makes a difference: the comparison can fail.
    machine_params.cruise_speed *= 0.5
    _compared, mismatches = replay(calls, DockingSession(machine_params, session_params, STATION, STATIONS))
    assert mismatches


# -- the ROS graph cross-check (its pure parts; verify_ros.test runs it for real) -----------------

def test_ros_runs_get_the_runs_start_noise_and_seed():
    from leela_docking.verification import ros_runner
    config = suites.draw_runs(suites.load_suite("thesis", STATIONS), 1, STATIONS)[0]
    params = ros_runner.simulation_params(config)
    assert params["fake_move_base"]["navigation"]["position_sigma"] == config["noise"]["navigation"]["position_sigma"]
    command = ros_runner.launch_command(config, {"simulation": "S", "docking": "D", "results": "R"}, 12345)
    assert command[:3] == ["roslaunch", "-p", "12345"]
    assert f"x:={config['start'][0]!r}" in command and "mode:=cycle" in command and "params_file:=S" in command
    assert f"seed:={config['seed'] % ros_runner.SEED_MODULUS}" in command
    assert "far_points:=" + json.dumps([config["start"]]) in command


def test_ros_runs_refuse_faults_that_only_the_lockstep_world_injects():
    from leela_docking.verification import ros_runner
    config = suites.draw_runs(suites.load_suite("faults", STATIONS), 1, STATIONS)[0]
    with pytest.raises(ros_runner.RosRunError, match="camera_frame_drop"):
        ros_runner.check_runnable(config)
    ros_runner.check_runnable(suites.draw_runs(suites.load_suite("wide", STATIONS), 1, STATIONS)[0])


def test_agreement_of_lockstep_and_ros_records():
    from leela_docking.verification import ros_runner

    def records(n_ok, n, lateral):
        return [{"run_id": str(i), "success": i < n_ok, "failure": "" if i < n_ok else "MARKERS_LOST",
                 "lateral_mm": lateral + 0.1 * (i % 5), "yaw_deg": 0.3 + 0.01 * (i % 7), "dock_time_s": 10.0,
                 "sim_time_s": 10.0, "wall_time_s": 0.1} for i in range(n)]
    same = ros_runner.agreement(records(28, 30, 2.0), records(27, 30, 2.0))
    assert same["agree"] and same["checks"] == {"success": True, "lateral_mm": True, "yaw_deg": True}
    worse = ros_runner.agreement(records(29, 30, 2.0), records(10, 30, 2.0))
    assert not worse["agree"] and not worse["checks"]["success"]
    shifted = ros_runner.agreement(records(30, 30, 2.0), records(30, 30, 6.0))
    assert not shifted["checks"]["lateral_mm"]
    assert "| success |" in ros_runner.agreement_table(shifted)


def test_a_run_that_kills_its_worker_loses_only_itself():
    configs = suites.draw_runs(dock_suite(), 3, STATIONS)
    configs[1]["harness_fault"] = "crash"
    with runner.local_executor(2) as executor:
        records = {r["run_id"]: r for r in runner.run_many(configs, executor)}
    assert sorted(records) == ["t-00000", "t-00001", "t-00002"]
    assert records["t-00001"]["failure"] == "harness_error" and "worker" in records["t-00001"]["message"]
    assert records["t-00000"]["success"] and records["t-00002"]["success"]


def test_guidance_table_runs_every_variant_and_behaviour_on_the_same_runs(tmp_path):
    from leela_docking.verification import guidance_table
    rows = guidance_table.compare(1, 1, variants=("2a", "graceful"), suite_names=("wide",), progress=lambda m: None)
    assert [(r["variant"], r["behaviour"]) for r in rows] == [("2a", "thesis"), ("2a", "extended"),
                                                            ("graceful", "thesis"), ("graceful", "extended")]
    configs = [guidance_table.configs_for("wide", 1, v, o)[0] for v in ("2a", "graceful")
               for o in guidance_table.BEHAVIOURS.values()]
    assert len({tuple(c["start"]) for c in configs}) == 1 and len({c["seed"] for c in configs}) == 1
    assert configs[1]["docking"]["max_retries"] == guidance_table.EXTENDED["max_retries"]
    assert configs[0]["docking"]["max_retries"] == 0 and configs[2]["docking"]["guidance"] == "graceful"
    text = guidance_table.markdown(rows, 1, "bash bench/guidance_table --runs 1")
    assert text.count("\n| 2a |") == 2 and "robust" in text and "not in the thesis" in text
    line = guidance_table.result_line(rows[3])
    assert line.startswith("RESULT variant=graceful behaviour=extended suite=wide runs=1 success=")
    guidance_table.plot(rows, str(tmp_path / "table.png"))
    assert (tmp_path / "table.png").stat().st_size > 10000


def test_guidance_table_refuses_an_unknown_variant():
    from leela_docking.verification import guidance_table
    with pytest.raises(SystemExit):
        guidance_table.main(["--variants", "2a,4", "--runs", "1"])


# -- a station moved since the stations file was written ------------------------------------------

def moved_suite(**moved):
    data = {"name": "m", "mode": "dock", "runs": 4, "seed": 5, "groups": [
        {"name": "g", "station": "room301_middle",
         "station_moved": dict({"dx": {"uniform": [-0.1, 0.1]}, "dy": {"uniform": [-0.1, 0.1]},
                                "dyaw_deg": {"uniform": [-5, 5]}}, **moved),
         "start": {"distance": {"uniform": [0.7, 0.9]}, "bearing_deg": {"uniform": [-3, 3]},
                   "heading_deg": {"uniform": [-3, 3]}}}]}
    return suites.check_suite(data, "m", STATIONS)


def test_the_moved_suite_loads_and_draws_where_each_station_stands():
    suite = suites.load_suite("moved", STATIONS)
    configs = suites.draw_runs(suite, 20, STATIONS)
    for c in configs:
        (name, (dx, dy, dyaw)), = c["station_offsets"].items()
        assert name == c["station"]
        assert abs(dx) <= 0.10 and abs(dy) <= 0.10 and abs(dyaw) <= 5.0
    assert len({tuple(c["station_offsets"][c["station"]]) for c in configs}) == 20
    # The suites without station_moved draw no offsets (and their runs are what they were).
    assert all("station_offsets" not in c for c in suites.draw_runs(suites.load_suite("wide", STATIONS), 5, STATIONS))


def test_a_moved_station_stands_in_the_world_and_the_robot_still_reads_the_file():
    config = suites.draw_runs(moved_suite(), 1, STATIONS)[0]
    config["station_offsets"] = {"room301_middle": [0.05, -0.08, 3.0]}
    world, station, _ = runner.build_world(config)
    standing = next(s for s in world.sim.stations if s.name == "room301_middle")
    expected = STATIONS.get("room301_middle").pose.compose(Pose2D(0.05, -0.08, math.radians(3.0)))
    assert standing.pose.distance_to(expected.x, expected.y) < 1e-9
    assert station.pose == STATIONS.get("room301_middle").pose        # the robot's belief
    assert world.session.station.pose == STATIONS.get("room301_middle").pose


@pytest.mark.parametrize("offsets, where", [
    ({"nowhere": [0.0, 0.0, 0.0]}, "nowhere"),
    ({"room301": [0.0, 0.1]}, "station_offsets.room301"),
    ({"room301": [0.0, math.nan, 0.0]}, "station_offsets.room301"),
    ([0.0, 0.0, 0.0], "station_offsets"),
])
def test_bad_station_offsets_are_named(offsets, where):
    from leela_docking.core.errors import ConfigError
    with pytest.raises(ConfigError) as error:
        runner.displaced_stations(STATIONS, offsets)
    assert where in str(error.value)


@pytest.mark.parametrize("change, where", [
    ({"dx": None}, "station_moved.dx"),
    ({"dz": 0.1}, "station_moved.dz"),
    ({"dyaw_deg": {"uniform": [5, -5]}}, "station_moved.dyaw_deg"),
])
def test_a_bad_station_moved_is_named(change, where):
    moved = {k: v for k, v in change.items() if v is not None}
    with pytest.raises(suites.SuiteError) as error:
        if None in change.values():
            data = moved_suite()
            del data["groups"][0]["station_moved"]["dx"]
            suites.check_suite(data, "m", STATIONS)
        else:
            moved_suite(**moved)
    assert where in str(error.value)


@pytest.mark.parametrize("lidar, where", [({"station_follow_distanc": 0.1}, "lidar.station_follow_distanc"),
                                          ({"station_follow_distance": -1.0}, "lidar.station_follow_distance")])
def test_bad_lidar_overrides_are_named(lidar, where):
    data = moved_suite()
    data["lidar"] = lidar
    with pytest.raises(suites.SuiteError) as error:
        suites.check_suite(data, "m", STATIONS)
    assert where in str(error.value)


def test_amcls_error_is_its_own_figure_not_move_bases_arrival_scatter():
    """The localisation error of a run comes from navigation.localisation_sigma and
    localisation_yaw_sigma_deg (amcl near a station), not from move_base's arrival scatter."""
    config = suites.draw_runs(dock_suite(), 1, STATIONS)[0]
    default = runner.build_world(config)[0].localisation_error
    assert 0.0 < math.hypot(default.x, default.y) < 0.25
    scattered = dict(config, noise=dict(config["noise"], navigation={"position_sigma": 0.3, "yaw_sigma_deg": 9.0}))
    assert runner.build_world(scattered)[0].localisation_error == default
    exact = dict(config, noise=dict(config["noise"], navigation={"localisation_sigma": 0.0,
                                                                 "localisation_yaw_sigma_deg": 0.0}))
    assert tuple(runner.build_world(exact)[0].localisation_error) == (0.0, 0.0, 0.0)


def _dock_path(ghost_duration, docking=None):
    """One wide-suite dock from 1.2 m on room301's normal; a ghost of every detection 0.25 m to
    the camera's left from 2 s into the goal for ``ghost_duration`` s: (outcome, {t: pose})."""
    from leela_docking.core.errors import DockingCommand
    config = suites.draw_runs(suites.load_suite("wide", STATIONS), 1, STATIONS, first=3)[0]
    config["start"] = list(STATION.pose.compose(Pose2D(1.2, 0.0, math.pi)))
    config["faults"] = dict(config["faults"], ghost_duration=ghost_duration, ghost_start=2.0)
    config["docking"] = dict(config["docking"], **(docking or {}))
    world, station, _ = runner.build_world(config)
    world.stand(0.5)
    path = {}
    step = world.session.step

    def recorded(now):
        out = step(now)
        path[round(now, 2)] = world.sim.truth.relative_to(station.pose)
        return out
    world.session.step = recorded
    return world.dock_goal(DockingCommand.DOCK, 120.0), path, world


def _deviation(a, b):
    return max(math.hypot(a[t].x - b[t].x, a[t].y - b[t].y) for t in a if t in b)


def test_a_ghost_of_the_station_for_2_s_does_not_pull_the_path_aside():
    """A reflection or a second sheet with the same ids, repeating every detection 0.25 m to the
    camera's left for 2 s: the confident estimate drops them, the path moves less than 3 cm and
    the robot docks. With the gate off (never confident) the same ghost pulls it 0.1 m or more."""
    clean, clean_path, _ = _dock_path(0.0)
    ghosted, ghost_path, world = _dock_path(2.0)
    assert clean.ok and ghosted.ok
    assert world.counts["ghost_frames"] > 10 and world.session.dropped["contradicts_estimate"] > 10
    assert _deviation(clean_path, ghost_path) < 0.03
    ungated = {"tracker_confident_after": 10 ** 6}
    _, ungated_clean, _ = _dock_path(0.0, ungated)
    _, ungated_ghost, _ = _dock_path(2.0, ungated)
    assert _deviation(ungated_clean, ungated_ghost) > 0.1
