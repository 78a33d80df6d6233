"""The accuracy analysis (leela_docking.analysis): statistics, threshold search, scenes, the
recorded-folder format and tables without OpenCV; tiny rendered sweeps, the recorded-folder
evaluation and the plots when cv2 (and matplotlib) are installed."""
from __future__ import annotations

import importlib.util
import math
import os
from collections import namedtuple

import numpy as np
import pytest

from leela_docking.analysis import recorded, report, scene, stats, thesis
from leela_docking.core.geometry import Transform3D
from leela_docking.core.station import StationDatabase
from tolerances import ACOS_ZERO_DEG

CONFIG = os.path.join(os.path.dirname(__file__), "..", "..", "config")
STATION = scene.at_origin(StationDatabase.from_yaml_file(os.path.join(CONFIG, "stations.yaml")).stations[0])
HAVE_CV2 = importlib.util.find_spec("cv2") is not None
HAVE_MPL = importlib.util.find_spec("matplotlib") is not None
needs_cv2 = pytest.mark.skipif(not HAVE_CV2, reason="cv2 (opencv-python) not installed")
needs_mpl = pytest.mark.skipif(not (HAVE_CV2 and HAVE_MPL), reason="cv2 or matplotlib not installed")
CENTRE = (0.0, STATION.centre_marker.y, STATION.centre_marker.z)


# --------------------------------------------------------------------------------------------
# Pure parts
# --------------------------------------------------------------------------------------------

@pytest.mark.parametrize("increasing", [True, False])
def test_threshold_search_finds_a_step(increasing):
    step = 1.234
    calls = []

    def rate(d):
        calls.append(d)
        return float(d >= step) if increasing else float(d <= step)

    t = stats.find_threshold(rate, 0.5, 5.0, 0.9, increasing, iterations=10)
    assert t.bound == "="
    assert len(calls) == 12 and len(t.probes) == 12
    lo, hi = t.bracket
    assert lo <= step <= hi and hi / lo < 1.003
    assert rate(t.value) >= 0.9     # the reported end is one where the criterion held


def test_threshold_search_bracket_ends():
    assert stats.find_threshold(lambda d: 1.0, 1.0, 2.0, 0.9, True).bound == "<="
    assert stats.find_threshold(lambda d: 1.0, 1.0, 2.0, 0.9, False) == \
        stats.Threshold(2.0, ">=", (2.0, 2.0), ((1.0, 1.0), (2.0, 1.0)))
    none = stats.find_threshold(lambda d: 0.0, 1.0, 2.0, 0.5, False)
    assert none.bound == "none" and math.isnan(none.value)
    with pytest.raises(ValueError):
        stats.find_threshold(lambda d: 1.0, 2.0, 1.0, 0.5, False)


def test_summary_rate_and_crossing():
    s = stats.summary([1.0, -3.0, float("nan"), None])
    assert s["n"] == 2 and s["mean"] == -1.0 and s["mean_abs"] == 2.0 and s["max_abs"] == 3.0
    assert stats.summary([])["n"] == 0 and math.isnan(stats.summary([])["mean"])
    assert stats.rate([True, False, True, True]) == 0.75 and math.isnan(stats.rate([]))
    assert stats.crossing([0.0, 0.1, 0.2], [1.0, 1.0, 0.5], 0.9) == pytest.approx(0.12)
    assert stats.crossing([0.0, 1.0], [1.0, 1.0], 0.9) is None


def test_camera_view_looks_at_the_centre_marker_and_errors_are_measured_there():
    for d, bearing in ((0.5, 0.0), (1.2, 30.0), (2.0, -20.0)):
        truth = scene.camera_view(STATION, d, bearing).inverse()
        c = truth.apply(CENTRE)
        assert c[0] == pytest.approx(0.0, abs=1e-9) and c[1] == pytest.approx(0.0, abs=1e-9)
        assert c[2] == pytest.approx(d)
        # Seen from a bearing b the face normal is turned by b in the image.
        assert math.degrees(stats.station_heading(truth)) == pytest.approx(-bearing, abs=1e-9) or \
            math.degrees(stats.station_heading(truth)) == pytest.approx(bearing, abs=1e-9)
        e = stats.pose_error(truth, truth, CENTRE)
        # A pose against itself: the distances and the heading are differences of the same
        # computation on metre-sized values (rounding ~1e-15); the rotation angle is an acos at 1,
        # where a rounding of eps in its cosine is an angle of sqrt(2 eps) (tolerances.py).
        assert (e.distance_error, e.yaw_error_deg, e.position_error) == pytest.approx((0.0, 0.0, 0.0), abs=1e-9)
        assert e.rotation_error_deg == pytest.approx(0.0, abs=ACOS_ZERO_DEG)
    truth = scene.camera_view(STATION, 1.0).inverse()
    # The camera turned by 2 deg: the yaw seen changes by 2 deg, the distance not at all.
    turned = scene.turned(scene.camera_view(STATION, 1.0), math.radians(2.0)).inverse()
    e = stats.pose_error(turned, truth, CENTRE)
    assert abs(e.yaw_error_deg) == pytest.approx(2.0, abs=1e-6)
    assert e.distance_error == pytest.approx(0.0, abs=1e-9) and e.rotation_error_deg == pytest.approx(2.0)
    farther = Transform3D(truth.rotation, truth.translation + [0.0, 0.0, 0.01])
    assert stats.pose_error(farther, truth, CENTRE).distance_error == pytest.approx(0.01, abs=1e-4)


def test_jitter_sign_of_the_bearing_and_the_sweep_wave():
    rng = np.random.default_rng(0)
    a = scene.camera_view(STATION, 1.0, jitter=0.003, jitter_yaw_deg=1.0, rng=rng)
    assert np.all(np.abs(a.translation - [1.0, 0.0, STATION.centre_marker.z]) <= 0.003 + 1e-12)
    assert scene.camera_view(STATION, 1.0, 30.0).translation[1] > 0       # toward station +y
    angles = [scene.triangle_wave(t, 0.5, 0.2)[0] for t in np.linspace(0, 3.2, 200)]
    assert max(angles) <= 0.2 + 1e-12 and min(angles) >= -0.2 - 1e-12
    assert scene.triangle_wave(0.0, 0.5, 0.2) == (-0.2, 1)
    assert scene.triangle_wave(0.8, 0.5, 0.2)[0] == pytest.approx(0.2)


def test_scaled_station_keeps_the_layout():
    big = scene.scaled(STATION, 0.10)
    assert big.marker_size == 0.10
    assert sorted(m.y for m in big.markers) == pytest.approx([-0.2, 0.0, 0.2])
    assert scene.centre_only(big).markers == (big.centre_marker,)


def test_thesis_table():
    assert thesis.alvar_range(0.05) == (0.075, 2.50)
    assert thesis.apriltag_range(0.10) == (0.14, 5.28)
    assert all(math.isnan(v) for v in thesis.alvar_range(0.045))


def test_poses_csv_round_trip_and_errors():
    rows = [("a.png", scene.camera_view(STATION, 0.5, 10.0).inverse(), 0.0),
            ("b.png", scene.camera_view(STATION, 0.8, -5.0).inverse(), 0.25)]
    text = "# recorded by hand\n" + recorded.format_poses(rows)
    frames = recorded.parse_poses(text, "/data")
    assert [f.image for f in frames] == ["/data/a.png", "/data/b.png"]
    assert [f.stamp for f in frames] == [0.0, 0.25]
    for f, (_, t, _) in zip(frames, rows):
        assert np.allclose(f.camera_T_station.rotation, t.rotation, atol=1e-7)
        assert np.allclose(f.camera_T_station.translation, t.translation, atol=1e-7)
    no_stamp = recorded.parse_poses("image,tx,ty,tz,qx,qy,qz,qw\nx.png,0,0,1,0,0,0,1\ny.png,0,0,1,0,0,0,1\n")
    assert [f.stamp for f in no_stamp] == [0.0, pytest.approx(1 / 14.0)]
    with pytest.raises(recorded.FormatError, match="missing"):
        recorded.parse_poses("image,tx,ty,tz\nx.png,0,0,1\n")
    with pytest.raises(recorded.FormatError, match="unit"):
        recorded.parse_poses("image,tx,ty,tz,qx,qy,qz,qw\nx.png,0,0,1,0,0,0,2\n")
    with pytest.raises(recorded.FormatError, match="line 2"):
        recorded.parse_poses("image,tx,ty,tz,qx,qy,qz,qw\nx.png,0,zero,1,0,0,0,1\n")


FakeRange = namedtuple("FakeRange", "marker_size thresholds probes frames")
FakePoint = namedtuple("FakePoint", "distance rates single fusion joint_fraction single_ms fusion_ms")
FakeSpeed = namedtuple("FakeSpeed", "speed distance rates blur_px fusion")
ALL_RATES = {c: 1.0 for c in stats.CRITERIA}


def fake_results():
    th = {"single_detected@90:near": stats.Threshold(0.08, "=", (0.079, 0.08), ()),
          "single_detected@90:far": stats.Threshold(3.0, ">=", (3.0, 3.0), ()),
          "two_detected@90:far": stats.Threshold(float("nan"), "none", (1.0, 6.0), ())}
    ranges = [FakeRange(0.05, th, {1.0: ALL_RATES}, 4)]
    err = [stats.PoseError(0.002, 0.5, 0.003, 0.6), stats.PoseError(-0.001, -0.3, 0.002, 0.4)]
    points = [FakePoint(d, dict(ALL_RATES, single_posed=0.5), err, err[:1], 1.0, 2.0, 3.0) for d in (0.2, 0.5, 1.0)]
    speeds = [FakeSpeed(w, 1.0, dict(ALL_RATES, single_detected=r, fusion_posed=r), 22.0 * w, err)
              for w, r in ((0.0, 1.0), (0.2, 1.0), (0.4, 0.5), (1.0, 0.0))]
    return ranges, points, speeds


def test_tables_and_csv(tmp_path):
    ranges, points, speeds = fake_results()
    header, rows = report.range_rows(ranges)
    assert rows[0][0] == "50" and rows[0][1] == "8.0" and rows[0][2] == "≥300.0" and rows[0][3] == "-"
    assert rows[0][-4:] == ["7.5", "250.0", "7.5", "265.0"]
    md = report.markdown_table(header, rows)
    assert md.count("\n") == 3 and md.startswith("| h [mm] |")
    header, rows = report.distance_rows(points)
    assert rows[0][:3] == ["0.20", "50", "0.5 ± 1.5"]
    assert report.speed_limit(speeds, "single_detected")[1.0] == pytest.approx(0.24)
    path = tmp_path / "t.csv"
    report.write_csv(str(path), *report.distance_csv_rows(points))
    lines = path.read_text().splitlines()
    assert len(lines) == 1 + 2 * len(points) and lines[1].startswith("0.2,single,2,0.5")
    report.write_csv(str(path), *report.range_csv_rows(ranges))
    assert ",none," in path.read_text() and path.read_text().count("\n") == 4


# --------------------------------------------------------------------------------------------
# With OpenCV: tiny rendered sweeps, the recorded folder
# --------------------------------------------------------------------------------------------

def _harness(station=STATION):
    from leela_docking.analysis import sweeps
    from leela_docking.camera.model import CameraModel
    return sweeps.Harness(station, CameraModel.from_yaml_file(os.path.join(CONFIG, "camera_info.yaml")))


@needs_cv2
def test_tiny_distance_sweep():
    from leela_docking.analysis import sweeps
    h = _harness()
    points = sweeps.distance_sweep(h, [0.3, 1.0], 2, np.random.default_rng(0))
    assert h.frames == 4
    for p in points:
        assert p.rates["single_detected"] == 1.0 and p.rates["fusion_posed"] == 1.0 and p.rates["joint"] == 1.0
        assert len(p.fusion) == 2
        for e in p.fusion:
            assert abs(e.distance_error) < 0.01 and abs(e.yaw_error_deg) < 2.0


@needs_cv2
def test_tiny_range_search_of_a_small_marker():
    from leela_docking.analysis import sweeps
    h = _harness(scene.scaled(STATION, 0.03))
    r = sweeps.detection_range(h, 2, np.random.default_rng(1), iterations=1,
                               searches=(("single_detected", 0.9, "far"),))
    t = r.thresholds["single_detected@90:far"]
    assert t.bound == "=" and 0.6 <= t.value < 3.6      # 20 and 120 marker sides
    assert len(r.probes) == 3 and r.frames == 2


@needs_cv2
def test_tiny_speed_sweep_blurs_and_loses_the_markers():
    from leela_docking.analysis import sweeps
    h = _harness()
    slow, fast = sweeps.speed_sweep(h, [0.0, 1.0], 1.0, 3, np.random.default_rng(2))
    assert slow.blur_px == 0.0 and slow.rates["single_detected"] == 1.0 and slow.rates["two_detected"] == 1.0
    assert 15.0 < fast.blur_px < 30.0                    # 1 rad/s x 20 ms x 1105 px
    assert fast.rates["single_detected"] < 1.0


@needs_cv2
def test_recorded_folder_round_trip(tmp_path):
    h = _harness()
    frames = []
    for k, d in enumerate((0.4, 0.45, 0.7)):
        pose = scene.camera_view(h.station, d, 10.0 * k)
        frames.append((f"img{k}.png", h.render(pose), pose.inverse(), k / 14.0))
    folder = str(tmp_path / "rec")
    recorded.write_folder(folder, h.camera, frames, os.path.join(CONFIG, "stations.yaml"))
    assert sorted(os.listdir(folder)) == ["camera_info.yaml", "img0.png", "img1.png", "img2.png",
                                          "poses.csv", "stations.yaml"]
    rs = recorded.load_folder(folder)
    assert rs.station.name == STATION.name and len(rs.frames) == 3
    assert np.allclose(rs.frames[2].camera_T_station.translation, frames[2][2].translation)
    obs, points = recorded.evaluate(rs, bin_width=0.1)
    assert len(obs) == 3 and [len(p.fusion) for p in points] == [2, 1]
    assert points[0].distance == pytest.approx(0.425)
    for p in points:
        for e in p.fusion:
            assert abs(e.distance_error) < 0.01 and abs(e.yaw_error_deg) < 2.0
    with pytest.raises(recorded.FormatError, match="cannot read"):
        os.remove(os.path.join(folder, "img1.png"))
        recorded.evaluate(recorded.load_folder(folder))


@needs_mpl
def test_plots_are_written(tmp_path):
    ranges, points, speeds = fake_results()
    for name, draw in (("r.png", lambda p: report.plot_range(ranges, p, "note")),
                       ("d.png", lambda p: report.plot_distance_error(points, p)),
                       ("a.png", lambda p: report.plot_angle_error(points, p)),
                       ("s.png", lambda p: report.plot_speed(speeds, p, 0.02, 1105.0))):
        path = str(tmp_path / name)
        draw(path)
        with open(path, "rb") as f:
            assert f.read(8) == b"\x89PNG\r\n\x1a\n"


@needs_mpl
def test_command_end_to_end(tmp_path, monkeypatch, capsys):
    from leela_docking.analysis import accuracy
    monkeypatch.setitem(accuracy.QUICK, "sizes", (0.05,))
    monkeypatch.setitem(accuracy.QUICK, "range_frames", 1)
    monkeypatch.setitem(accuracy.QUICK, "range_iterations", 0)
    monkeypatch.setitem(accuracy.QUICK, "distances", [0.5])
    monkeypatch.setitem(accuracy.QUICK, "distance_frames", 1)
    monkeypatch.setitem(accuracy.QUICK, "speeds", [0.0, 0.5])
    monkeypatch.setitem(accuracy.QUICK, "speed_frames", 1)
    out = str(tmp_path / "out")
    assert accuracy.main(["--quick", "--out-dir", out]) == 0
    files = sorted(os.listdir(out))
    assert files == ["accuracy.md", "accuracy_distance.csv", "accuracy_range.csv", "accuracy_range_probes.csv",
                     "accuracy_speed.csv", "images"]
    assert sorted(os.listdir(os.path.join(out, "images"))) == [
        "accuracy_angle_error.png", "accuracy_angular_speed.png", "accuracy_distance_error.png", "accuracy_range.png"]
    md = open(os.path.join(out, "accuracy.md")).read()
    assert "## Table 6.3" in md and "## Fig 6.10" in md and "--quick" in md
    printed = capsys.readouterr().out
    assert "range h=50 mm" in printed and "speed sweep d=1.0 m" in printed
    with pytest.raises(SystemExit):
        accuracy.parse_args(["--only", "nothing"])
