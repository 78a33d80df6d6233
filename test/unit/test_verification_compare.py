"""bench/verify --compare: the records' check (every line, named), the robot's records as the
test loop builds them, the comparison's figures, summary.md, the plots and the RESULT lines."""
import json
import os

import pytest

from leela_docking.core.geometry import Pose2D
from leela_docking.core.station import connector_alignment
from leela_docking.cycles.cycle import CycleResult, GoalEnd, cycle_record
from leela_docking.cycles.testing_loop import RecordContext
from leela_docking.cycles import records
from leela_docking.verification import cli, compare, runner, suites

STATIONS = runner.package_files()["stations"]
STATION = STATIONS.get("room301")
FAR_B, FAR_D = [1.6, 0.4, 0.0], [0.9, 0.9, 1.57]


def robot_records(n, docked, group="station1_B", far=FAR_B, session="robot-20190520-101500"):
    """``n`` robot cycles as leela_docking_testing writes them, the first ``docked`` successful,
    the others failed with MARKERS_LOST; errors from the station estimate."""
    ctx = RecordContext("robot", "thesis", group, session, 0, {"far_points": [far], "charge_time": 90.0})
    out = []
    for i in range(1, n + 1):
        ok = i <= docked
        base = STATION.pose.compose(STATION.mating_pose(0.18)).compose(Pose2D(0.0, 0.001 * (i % 5 - 2), 0.0))
        result = CycleResult("cycle", start=Pose2D(*far), dock_time_s=20.0 + i,
                             dock=GoalEnd(ok, "dock", 0 if ok else 3, "MATING" if ok else "DOCKING_STATION"),
                             estimate=connector_alignment(STATION, base, 0.18) if ok else None)
        if ok:
            result.undock = GoalEnd(True, "undock", 0)
        else:
            result.failed_step, result.failed = "dock", result.dock
        out.append(cycle_record(ctx.identity(i, STATION, "cycle", Pose2D(*far)), STATION, result, 130.0, 130.5))
    return out


def simulated_records(n, docked, group="station1_B"):
    blank = runner.blank_run_record({"suite": "thesis", "group": group, "seed": 1})
    out = []
    for i in range(n):
        r = dict(blank, run_id=f"thesis-{i:05d}", success=i < docked, start_station_frame=[1.0, 0.5, 3.0],
                 sim_time_s=40.0, wall_time_s=1.0)
        if r["success"]:
            r.update(result=0, result_name="SUCCESS", lateral_mm=0.5 * (i % 7 - 3), longitudinal_mm=1.0,
                     yaw_deg=0.1, dock_time_s=10.0)
        else:
            r.update(failure="move_base", phase="approach_point")
        out.append(r)
    return out


def write(path, lines):
    with open(path, "w") as f:
        for line in lines:
            f.write((line if isinstance(line, str) else json.dumps(line)) + "\n")
    return str(path)


# -- the record ----------------------------------------------------------------------------------

def test_the_record_fields_are_the_lockstep_runners():
    assert set(records.FIELDS) == set(runner.blank_run_record({}))


def test_a_lockstep_record_and_a_harness_error_are_valid_records():
    suite = suites.check_suite({"name": "t", "mode": "dock", "runs": 1, "seed": 3, "groups": [
        {"name": "g", "station": "room301", "start": {"distance": 0.8, "bearing_deg": 0.0, "heading_deg": 0.0}}]},
        "t", STATIONS)
    config = suites.draw_runs(suite, 1, STATIONS)[0]
    assert records.check_record(json.loads(json.dumps(runner.run_one(config)))) is None
    broken = runner.run_one(dict(config, harness_fault="raise"))
    assert records.check_record(json.loads(json.dumps(broken))) is None and broken["failure"] == "harness_error"


def test_the_test_loops_records_are_valid():
    for r in robot_records(4, 3):
        assert records.check_record(json.loads(json.dumps(r))) is None


@pytest.mark.parametrize("change, named", [
    ({"lateral_mm": "3 mm"}, "field 'lateral_mm' must be a finite number or null"),
    ({"success": 1}, "field 'success' must be true or false"),
    ({"source": "mars"}, "field 'source' must be one of"),
    ({"alignment_source": "guess"}, "field 'alignment_source'"),
    ({"start_station_frame": [1.0, 2.0]}, "field 'start_station_frame' must be [x, y, yaw] or null"),
    ({"path": [[0.1, 0.2, 0.3], [0.1]]}, "field 'path' point 1 must be [x, y, yaw]"),
    ({"version": 2}, "field 'version' must be 1"),
    ({"failure": "MARKERS_LOST"}, "field 'failure' must be \"\" for a successful run"),
    ({"wall_time_s": -1.0}, "field 'wall_time_s' must be >= 0"),
    ({"lateral_mm": float("nan")}, "field 'lateral_mm'"),
])
def test_a_wrong_field_is_named(change, named):
    r = dict(robot_records(1, 1)[0], **change)
    problem = records.check_record(r)
    assert problem is not None and named in problem


def test_a_missing_field_and_a_failure_without_class_are_named():
    r = robot_records(1, 1)[0]
    del r["yaw_deg"]
    assert records.check_record(r) == "field 'yaw_deg' is missing"
    r = dict(robot_records(1, 0)[0], failure="")
    assert "must name the failure class" in records.check_record(r)
    assert "must be a JSON object" in records.check_record([1, 2])


def test_a_malformed_file_names_its_line(tmp_path):
    good = robot_records(3, 2)
    path = write(tmp_path / "r.jsonl", [good[0], "", good[1], "{not json", good[2]])
    with pytest.raises(records.RecordError, match=r"r.jsonl:4: not JSON"):
        records.read_records(path)
    bad = dict(good[1], yaw_deg="x")
    with pytest.raises(records.RecordError, match=r"r.jsonl:2: not a verifier record: field 'yaw_deg'"):
        records.read_records(write(tmp_path / "r.jsonl", [good[0], bad]))
    with pytest.raises(records.RecordError, match=r"r.jsonl:3: run_id 'robot-20190520-101500-00001' repeats line 1"):
        records.read_records(write(tmp_path / "r.jsonl", [good[0], good[1], good[0]]))
    with pytest.raises(records.RecordError, match="no records"):
        records.read_records(write(tmp_path / "r.jsonl", ["", "  "]))
    with pytest.raises(records.RecordError, match="cannot read"):
        records.read_records(str(tmp_path / "missing.jsonl"))
    assert [r["run_id"] for r in records.read_records(write(tmp_path / "r.jsonl", [good[0], "", good[2]]))] == [
        good[0]["run_id"], good[2]["run_id"]]


def test_append_record_adds_one_line(tmp_path):
    path = str(tmp_path / "a.jsonl")
    for r in robot_records(2, 2):
        records.append_record(path, r)
    assert [r["run_id"] for r in records.read_records(path)] == [r["run_id"] for r in robot_records(2, 2)]


# -- the comparison's figures ---------------------------------------------------------------------

def test_the_suite_follows_the_records_unless_given():
    robot = robot_records(2, 2)
    assert compare.choose_suite(None, robot) == ("thesis", [])
    suite, warnings = compare.choose_suite("faults", robot)
    assert suite == "faults" and "compared with suite faults" in warnings[0]
    suite, warnings = compare.choose_suite(None, [dict(r, suite="nowhere") for r in robot])
    assert suite == "thesis" and "nowhere" in warnings[0]
    assert compare.suite_given(["--compare", "x", "--suite", "wide"]) == "wide"
    assert compare.suite_given(["--compare", "x", "--suite=faults", "--runs", "3"]) == "faults"
    assert compare.suite_given(["--compare", "x", "--runs", "3"]) is None


def test_overlapping_and_separate_intervals():
    robot = robot_records(50, 48)
    close = compare.comparison(robot, simulated_records(100, 95))
    far = compare.comparison(robot, simulated_records(100, 60))
    assert close["side"] == "robot" and list(close["rows"]) == ["robot", "simulated"]
    assert close["pairs"] == [("all", "robot", "simulated", True)]
    assert far["pairs"][0][3] is False
    r = close["rows"]["robot"]
    assert (r["runs"], r["success"]) == (50, 48)
    assert r["ci95_low"] == pytest.approx(0.865, abs=1e-3) and r["ci95_high"] == pytest.approx(0.989, abs=1e-3)
    assert close["alignment"] == {"robot": {"station_estimate": 48}, "simulated": {"ground_truth": 95}}
    assert compare.intervals_overlap({"ci95_low": 0.1, "ci95_high": 0.5}, {"ci95_low": 0.5, "ci95_high": 0.9})
    assert not compare.intervals_overlap({"ci95_low": 0.1, "ci95_high": 0.49}, {"ci95_low": 0.5, "ci95_high": 0.9})


def test_groups_both_sides_have_get_their_own_rows():
    robot = robot_records(20, 19)                                     # set 1 only: station1_B
    sim = simulated_records(10, 10, "station1_B") + [
        dict(r, run_id="thesis-1" + r["run_id"][-4:]) for r in simulated_records(10, 2, "station2_DEF")]
    c = compare.comparison(robot, sim)
    assert list(c["rows"]) == ["robot", "simulated", "robot station1_B", "simulated station1_B"]
    assert c["rows"]["simulated station1_B"]["runs"] == 10 and c["rows"]["simulated"]["runs"] == 20
    assert [p[0] for p in c["pairs"]] == ["all", "station1_B"]


def test_summary_md_has_both_rows_the_intervals_and_the_sources():
    c = compare.comparison(robot_records(50, 48), simulated_records(100, 60))
    text = compare.markdown(c, {"suite": "thesis"}, ["/x/compare_errors.png"])
    assert "| robot | 50 | 48 (96.0 %) | 86.5-98.9 % |" in text
    assert "| simulated | 100 | 60 (60.0 %) |" in text
    assert "| all | 48/50 (96.0 %, 86.5-98.9 %) | 60/100 (60.0 %, 50.2-69.1 %) | DO NOT overlap |" in text
    assert "- robot: 48 from the station estimate" in text and "- simulated: 60 from the ground truth" in text
    assert "## Failures of robot" in text and "MARKERS_LOST" in text
    assert text.index("## Success rates") < text.index("## Plots") and "![compare_errors](compare_errors.png)" in text


def test_result_lines():
    c = compare.comparison(robot_records(50, 48), simulated_records(100, 95))
    line = compare.result_line("robot", "thesis", c["rows"]["robot"], True, c["alignment"]["robot"])
    assert line.startswith("RESULT side=robot suite=thesis runs=50 success=48/50 ci95_low=86.5 lateral_mm_p50=")
    assert line.endswith(" ci95_high=98.9 ci95_overlap=yes alignment=station_estimate")


def test_the_plots_are_written(tmp_path):
    sim = simulated_records(30, 25)
    paths = compare.write_plots(robot_records(10, 8), sim, "robot", str(tmp_path), "thesis")
    assert [os.path.basename(p) for p in paths] == ["compare_success_maps.png", "compare_errors.png"]
    assert all(os.path.getsize(p) > 1000 for p in paths)
    compare.write_plots(robot_records(3, 0), sim, "robot", str(tmp_path), "thesis")   # nothing docked


# -- the command ----------------------------------------------------------------------------------

def test_compare_runs_the_suite_and_reports_both_sides(tmp_path, capsys):
    robot = robot_records(3, 2) + robot_records(2, 2, "station2_DEF", FAR_D, session="robot-20190521-090000")
    path = write(tmp_path / "robot.jsonl", robot)
    out = tmp_path / "report"
    argv = ["--compare", path, "--runs", "4", "--workers", "1", "--out", str(out), "--quiet"]
    assert cli.main(argv) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[-2].startswith("RESULT side=robot suite=thesis runs=5 success=4/5 ")
    assert lines[-2].endswith("alignment=station_estimate")
    assert lines[-1].startswith("RESULT side=simulated suite=thesis runs=4 ")
    assert any(line.startswith("compare station1_B: robot 2/3") for line in lines)
    summary = (out / "summary.md").read_text()
    assert "| robot | 5 |" in summary and "| simulated | 4 |" in summary
    assert "| robot station2_DEF | 2 |" in summary
    for name in ("compare_success_maps.png", "compare_errors.png", "thesis_runs.jsonl", "compared_runs.jsonl"):
        assert (out / name).stat().st_size > 0
    assert len(records.read_records(str(out / "compared_runs.jsonl"))) == 5


def test_compare_refuses_a_malformed_file_before_any_run(tmp_path, capsys):
    good = robot_records(2, 2)
    path = write(tmp_path / "robot.jsonl", [good[0], dict(good[1], success="yes")])
    out = tmp_path / "report"
    assert cli.main(["--compare", path, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "robot.jsonl:2: not a verifier record: field 'success' must be true or false" in err
    assert not out.exists()
    assert cli.main(["--compare", path[:-6] + "missing.jsonl"]) == 2
    assert cli.main(["--compare", write(tmp_path / "ok.jsonl", good), "--suite", "nowhere"]) == 2
    assert "nowhere" in capsys.readouterr().err
