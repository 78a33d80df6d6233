"""bench/verify --sweep: parsing the parameter and its values, every refusal before a run, and a
small sweep end to end (the same runs for every value, the value in the runs' configuration)."""
import dataclasses

import pytest

from leela_docking.sim.diff_drive import MotorParams
from leela_docking.verification import cli, report, suites, sweep


# -- parsing ----------------------------------------------------------------------------------------

def test_a_float_range_includes_its_stop_on_the_grid():
    values = sweep.parse_values("0:0.05:0.005")
    assert len(values) == 11
    assert values[0] == 0.0 and values[-1] == 0.05
    assert values[3] == 0.015 and values[7] == 0.035        # no 0.015000000000000001
    assert sweep.parse_values("0:0.3:0.1") == [0.0, 0.1, 0.2, 0.3]
    assert sweep.parse_values("0:0.05:0.02") == [0.0, 0.02, 0.04]          # stop off the grid
    assert sweep.parse_values("-0.1:0.1:0.1") == [-0.1, 0.0, 0.1]
    assert sweep.parse_values("0.1:0.1:0.01") == [0.1]
    assert sweep.parse_values("0:1:0.3333333333") == pytest.approx([0, 1 / 3, 2 / 3, 1]) \
        and sweep.parse_values("0:1:0.3333333333")[-1] == 1.0             # within the tolerance


def test_a_list_keeps_its_order():
    assert sweep.parse_values("0,0.01,0.03") == [0.0, 0.01, 0.03]
    assert sweep.parse_values(" 0.03, 0 ,1e-3") == [0.03, 0.0, 0.001]
    assert sweep.parse_values("0.02") == [0.02]


def test_parse_sweep_names_section_field_and_values():
    s = sweep.parse_sweep("motor.linear_noise=0:0.04:0.02")
    assert (s.section, s.field, s.param, s.values) == ("motor", "linear_noise", "motor.linear_noise",
                                                        (0.0, 0.02, 0.04))
    assert sweep.parse_sweep("camera.dropout=0,0.1").values == (0.0, 0.1)
    assert sweep.parse_sweep("docking.cruise_speed=0.1,0.15").section == "docking"
    assert sweep.parse_sweep("faults.camera_frame_drop=0,0.2").field == "camera_frame_drop"
    assert sweep.parse_sweep("timing.camera_latency=0.03,0.06").field == "camera_latency"
    assert sweep.parse_sweep("lidar.station_follow_distance=0,0.3").section == "lidar"
    retries = sweep.parse_sweep("docking.max_retries=0:2:1").values
    assert retries == (0, 1, 2) and all(isinstance(v, int) for v in retries)
    assert [sweep.value_text(v) for v in (0.0, 0.015, 1e-05, 2)] == ["0", "0.015", "1e-05", "2"]


def test_fields_are_read_from_the_dataclasses_when_parsed(monkeypatch):
    """A field added to a section's dataclass can be swept as it lands (no list of names)."""
    extended = dataclasses.make_dataclass("MotorParams", [("deadband", float, 0.0)], bases=(MotorParams,))
    real = suites.noise_class
    monkeypatch.setattr(suites, "noise_class", lambda section: extended if section == "motor" else real(section))
    assert sweep.parse_sweep("motor.deadband=0:0.05:0.005").values[-1] == 0.05
    assert "deadband" in sweep.section_fields("motor")[0]


def test_sweep_configurations_are_the_same_runs_with_the_value_set():
    stations = cli._stations()
    suite = suites.load_suite("wide", stations)
    plan = sweep.parse_sweep("camera.dropout=0,0.2")
    (v0, first), (v1, second) = sweep.configurations(plan, suite, 3, stations, guidance="2a")
    assert (v0, v1) == (0.0, 0.2)
    for a, b in zip(first, second):
        assert (a["run_id"], a["seed"], a["start"]) == (b["run_id"], b["seed"], b["start"])
        assert a["noise"]["camera"]["dropout"] == 0.0 and b["noise"]["camera"]["dropout"] == 0.2
        assert a["docking"]["guidance"] == "2a" and b["sweep"] == {"param": "camera.dropout", "value": 0.2}
        same = {k: v for k, v in a.items() if k not in ("noise", "sweep")}
        assert same == {k: v for k, v in b.items() if k not in ("noise", "sweep")}
    assert suite["noise"]["camera"]["dropout"] == 0.03                    # the suite itself untouched


# -- refusals, before anything runs --------------------------------------------------------------------

@pytest.mark.parametrize("text, problem", [
    ("lights.level=1", "unknown section 'lights'"),
    ("linear_noise=0.1", "is not SECTION.FIELD"),
    ("motor.linear_noise", "SECTION.FIELD=START:STOP:STEP"),
    ("motor.slip=0.1", "unknown field 'slip' of motor (known: angular_noise"),
    ("camera.require_all_corners=0,1", "camera.require_all_corners is not a number"),
    ("docking.guidance=1", "docking.guidance is not a number"),
    ("motor.linear_noise=abc", "'abc' is not a number"),
    ("motor.linear_noise=0,x,0.1", "'x' is not a number"),
    ("motor.linear_noise=inf", "'inf' is not a finite number"),
    ("motor.linear_noise=0.05:0:0.01", "empty range '0.05:0:0.01'"),
    ("motor.linear_noise=0:0.05:0", "the step must be > 0"),
    ("motor.linear_noise=0:0.05:-0.01", "the step must be > 0"),
    ("motor.linear_noise=0:0.05", "a range is START:STOP:STEP"),
    ("motor.linear_noise=", "no values"),
    ("motor.linear_noise=0,0.01,0", "the value 0 is listed twice"),
    ("motor.linear_noise=0:1:0.001", "gives 1001 values; at most 100"),
    ("motor.linear_noise=" + ",".join(str(i) for i in range(101)), "101 values; at most 100"),
])
def test_a_bad_sweep_is_refused_naming_the_problem(text, problem, tmp_path, capsys):
    out = tmp_path / "out"
    assert cli.main(["--suite", "wide", "--runs", "1", "--sweep", text, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--sweep" in err and problem in err
    assert not out.exists()


@pytest.mark.parametrize("text, problem", [
    ("motor.linear_noise=0.02,-0.01", "motor.linear_noise=-0.01: parameter 'leela_simulator/motor/linear_noise': "
                                      "must be >= 0"),
    ("camera.dropout=0,1.5", "camera.dropout=1.5: parameter 'fake_marker/camera/dropout': must be in [0, 1]"),
    ("navigation.xy_tolerance=0:0.02:0.01", "navigation.xy_tolerance=0: parameter "
                                            "'fake_move_base/navigation/xy_tolerance': must be > 0"),
    ("docking.cruise_speed=0.1,-0.1", "docking.cruise_speed=-0.1: parameter 'docking/cruise_speed': must be > 0"),
    ("docking.max_retries=1.5", "docking.max_retries=1.5: parameter 'docking/max_retries': must be an integer"),
    ("faults.camera_frame_drop=-0.5", "faults.camera_frame_drop=-0.5: faults.camera_frame_drop: must be >= 0"),
    ("lidar.station_follow_distance=0,-0.1", "lidar.station_follow_distance=-0.1"),
    # A check across fields, made when the run builds its parameters.
    ("docking.obstacle_window=60,10", "docking.obstacle_window=10: parameter 'docking/obstacle_window': "
                                      "must be >= obstacle_timeout"),
])
def test_a_value_the_parameter_refuses_is_refused_before_the_runs(text, problem, tmp_path, capsys):
    out = tmp_path / "out"
    assert cli.main(["--suite", "wide", "--runs", "1", "--sweep", text, "--out", str(out)]) == 2
    assert problem in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize("extra, message", [
    (["--replay", "wide-00001"], "--sweep cannot be used with --replay"),
    (["--ros"], "--sweep cannot be used with --ros"),
    (["--ros", "2"], "--sweep cannot be used with --ros"),
    (["--compare", "robot.jsonl"], "--sweep cannot be used with --compare"),
    (["--suite", "all"], "--sweep runs one suite (not --suite all)"),
])
def test_sweep_with_replay_ros_compare_or_all_is_refused(extra, message, tmp_path, capsys):
    out = tmp_path / "out"
    assert cli.main(["--sweep", "motor.linear_noise=0,0.02", "--out", str(out)] + extra) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


# -- the report ---------------------------------------------------------------------------------------

def test_sweep_line_has_the_result_lines_figures_and_the_failure_counts():
    records = [{"run_id": f"s-{i}", "success": i < 2, "failure": ["", "", "MARKERS_LOST", "PREEMPTED",
                                                                   "MARKERS_LOST"][i],
                "lateral_mm": 1.0 + i if i < 2 else None, "yaw_deg": 0.1 if i < 2 else None,
                "dock_time_s": 10.0 if i < 2 else None, "sim_time_s": 1.0, "wall_time_s": 0.1} for i in range(5)]
    s = report.summarize(records)
    line = report.sweep_line("wide", "motor.linear_noise", "0.02", s)
    assert line == (f"SWEEP suite=wide param=motor.linear_noise value=0.02 runs=5 success=2/5 "
                    f"ci95_low={100 * s['ci95_low']:.1f} lateral_mm_p99={s['lateral_mm_p99']:.2f} "
                    f"yaw_deg_p99=0.10 dock_s_p50=10.0 failures=MARKERS_LOST:2,PREEMPTED:1")
    assert report.failure_counts(report.summarize(records[:2])) == "none"


# -- end to end -----------------------------------------------------------------------------------------

def test_a_small_sweep_end_to_end(tmp_path, capsys):
    out = tmp_path / "sweep"
    assert cli.main(["--suite", "wide", "--runs", "3", "--workers", "1", "--quiet", "--out", str(out),
                     "--sweep", "motor.linear_noise=0,0.04"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    sweeps = [line for line in lines if line.startswith("SWEEP ")]
    assert [line.split()[3] for line in sweeps] == ["value=0", "value=0.04"]
    for line in sweeps:
        fields = dict(item.split("=", 1) for item in line.split()[1:])
        assert fields["suite"] == "wide" and fields["param"] == "motor.linear_noise" and fields["runs"] == "3"
        assert fields["success"].endswith("/3")
        assert set(fields) == {"suite", "param", "value", "runs", "success", "ci95_low", "lateral_mm_p99",
                               "yaw_deg_p99", "dock_s_p50", "failures"}
    assert lines[-1].startswith("RESULT suite=wide runs=6 success=")
    ids = {}
    for value in ("0", "0.04"):
        records = report.read_jsonl(str(out / f"motor.linear_noise={value}" / "wide_runs.jsonl"))
        ids[value] = [(r["run_id"], r["seed"], r["config"]["start"]) for r in records]
        assert [r["config"]["noise"]["motor"]["linear_noise"] for r in records] == [float(value)] * 3
        assert all(r["config"]["sweep"] == {"param": "motor.linear_noise", "value": float(value)} for r in records)
        assert not [r for r in records if r["failure"].startswith("harness")]
    assert ids["0"] == ids["0.04"] and [i[0] for i in ids["0"]] == ["wide-00000", "wide-00001", "wide-00002"]
    table = (out / "sweep.md").read_text()
    assert "| motor.linear_noise | runs | success |" in table and "\n| 0 | 3 |" in table and "\n| 0.04 | 3 |" in table
    assert (out / "sweep.png").stat().st_size > 10000
    assert (out / "summary.md").stat().st_size > 0


def test_the_sweep_plot_draws_values_with_no_success(tmp_path):
    """0 of N and N of N successes: the interval's bounds equal the rate but for rounding."""
    from leela_docking.verification import report
    summaries = [dict(rate=0.0, ci95_low=1e-17, ci95_high=0.2, dock_s_p50=float("nan")),
                 dict(rate=1.0, ci95_low=0.9, ci95_high=1.0 - 1e-16, dock_s_p50=20.0)]
    path = str(tmp_path / "sweep.png")
    report.plot_sweep([0.05, 0.01], summaries, path, "title", "motor.deadband")
    assert (tmp_path / "sweep.png").stat().st_size > 1000
