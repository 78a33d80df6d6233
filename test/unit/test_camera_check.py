"""leela_docking.camera.check against frames of the package's own renderer: the thesis camera's
calibration passes; a camera_info of another size, a focal length 10 % off, non-square pixels, a
principal point off the image and an unsupported distortion model each fail with the fix named."""
from dataclasses import replace

import numpy as np
import pytest

from leela_docking.camera.check import (FAIL, PASS, SKIP, CameraInfoFields, CheckCameraParams, check_camera,
                                        command_line_params, failed, report)
from leela_docking.camera.model import CameraModel
from leela_docking.core.config import package_file
from leela_docking.core.geometry import Transform3D
from leela_docking.sim.fake_marker import map_T_marker
from leela_docking.sim.render.params import RenderParams
from leela_docking.sim.render.renderer import CameraRenderer
from leela_docking.core.station import StationDatabase

DISTANCE = 0.5     # m, lens to the centre marker, square to it


@pytest.fixture(scope="module")
def scene():
    stations = StationDatabase.from_yaml_file(package_file("config", "stations.yaml"))
    station = stations.get("room301")
    camera = CameraModel.from_yaml_file(package_file("config", "camera_info.yaml"))
    renderer = CameraRenderer(camera, [station], RenderParams())
    # Facing the centre marker: optical x = marker x, optical y, z = -marker y, -z.
    pose = map_T_marker(station, station.centre_marker).compose(
        Transform3D(np.diag([1.0, -1.0, -1.0]), np.array([0.0, 0.0, DISTANCE])))
    grays = [renderer.render(pose, gray=True) for _ in range(3)]
    info = CameraInfoFields(camera.width, camera.height, camera.K, camera.D, camera.distortion_model)
    return stations, info, grays


def lines_of(scene, info=None, distance=DISTANCE, grays=None, **params):
    stations, good, frames = scene
    lines = check_camera(info or good, frames if grays is None else grays, stations,
                         CheckCameraParams(distance=distance, **params))
    return {line.name: line for line in lines}, lines


def scaled_k(info, sx, sy):
    k = list(info.K)
    k[0] *= sx
    k[4] *= sy
    return replace(info, K=tuple(k))


def test_the_calibration_it_was_rendered_with_passes(scene):
    by_name, lines = lines_of(scene)
    assert not failed(lines), report(lines)
    assert [line.name for line in lines] == ["camera_info size", "focal length", "principal point", "distortion",
                                             "marker seen", "distance", "marker side", "marker spacing"]
    assert all(line.status == PASS for line in lines)
    assert "marker 1 at 0.50" in by_name["distance"].value
    assert "markers 0-2" in by_name["marker spacing"].value and "printed 200.0 mm" in by_name["marker spacing"].value
    assert report(lines).endswith("all checks passed")


def test_camera_info_of_another_size_fails_naming_the_resolution(scene):
    _, info, _ = scene
    by_name, lines = lines_of(scene, replace(info, width=640, height=480))
    assert by_name["camera_info size"].status == FAIL
    assert "640 x 480" in by_name["camera_info size"].value and "1280 x 720" in by_name["camera_info size"].value
    assert "image_width/image_height" in by_name["camera_info size"].fix
    assert by_name["distance"].status == SKIP       # no scale from a camera_info of other images


def test_focal_length_10_percent_long_reads_the_distance_10_percent_far(scene):
    _, info, _ = scene
    by_name, lines = lines_of(scene, scaled_k(info, 1.1, 1.1))
    assert by_name["focal length"].status == PASS          # plausible on its own: only the scale tells
    assert by_name["distance"].status == FAIL and "+10.0%" in by_name["distance"].value
    assert by_name["marker side"].status == FAIL and by_name["marker spacing"].status == FAIL
    fix = by_name["distance"].fix
    assert "fx and fy are off" in fix and "x0.909" in fix and "camera_calibration" in fix
    assert "check_camera: 3 failed: distance, marker side, marker spacing" in report(lines)


def test_focal_length_10_percent_short_fails_too(scene):
    _, info, _ = scene
    by_name, _ = lines_of(scene, scaled_k(info, 0.9, 0.9))
    assert by_name["distance"].status == FAIL and "-9.9%" in by_name["distance"].value


def test_non_square_pixels_fail_and_the_side_names_fx(scene):
    _, info, _ = scene
    by_name, _ = lines_of(scene, scaled_k(info, 1.05, 1.0))
    assert by_name["focal length"].status == FAIL and "fx/fy 1.05" in by_name["focal length"].value
    assert by_name["marker side"].status == FAIL and "fx is off" in by_name["marker side"].fix


def test_principal_point_outside_the_image_fails(scene):
    _, info, _ = scene
    k = list(info.K)
    k[2] = 1400.0
    by_name, _ = lines_of(scene, replace(info, K=tuple(k)), distance=0.0)
    assert by_name["principal point"].status == FAIL and "outside the image" in by_name["principal point"].value


def test_unsupported_distortion_model_fails(scene):
    _, info, _ = scene
    by_name, _ = lines_of(scene, replace(info, distortion_model="equidistant", D=(0.1, 0.0, 0.0, 0.0)))
    assert by_name["distortion"].status == FAIL and "plumb_bob" in by_name["distortion"].fix
    assert by_name["marker seen"].status == SKIP


def test_uncalibrated_camera_fails(scene):
    _, info, _ = scene
    by_name, _ = lines_of(scene, replace(info, K=(0.0,) * 9, D=()))
    assert by_name["focal length"].status == FAIL and "uncalibrated" in by_name["focal length"].value


def test_without_a_distance_the_marker_lines_are_skipped(scene):
    by_name, lines = lines_of(scene, distance=0.0)
    assert not failed(lines)
    assert by_name["distance"].status == SKIP and "distance:=" in by_name["distance"].value


def test_wrongly_measured_distance_fails(scene):
    by_name, _ = lines_of(scene, distance=0.55)
    assert by_name["distance"].status == FAIL and by_name["marker side"].status == FAIL


def test_a_wider_tolerance_passes_a_small_error(scene):
    _, info, _ = scene
    by_name, lines = lines_of(scene, scaled_k(info, 1.03, 1.03), tolerance=0.05)
    assert not failed(lines), report(lines)


def test_no_marker_in_view_fails(scene):
    _, info, frames = scene
    blank = [np.full_like(frames[0], 128)]
    by_name, _ = lines_of(scene, grays=blank)
    assert by_name["marker seen"].status == FAIL and "no station marker" in by_name["marker seen"].value
    assert by_name["distance"].status == SKIP


def test_the_spacing_of_markers_side_by_side_names_fx_only(scene):
    _, info, _ = scene
    by_name, _ = lines_of(scene, scaled_k(info, 1.1, 1.1))
    assert "the true fx x0.9" in by_name["marker spacing"].fix and "fy" not in by_name["marker spacing"].fix


def test_command_line_params_leave_remaps_and_private_params_to_rospy():
    argv = ["distance:=0.50", "tolerance:=0.05", "_images:=3", "cv_camera/camera_info:=/x/camera_info",
            "__name:=check", "stations_file:=/tmp/s.yaml", "image_topic:="]
    assert command_line_params(argv) == {"distance": 0.5, "tolerance": 0.05, "stations_file": "/tmp/s.yaml",
                                         "image_topic": ""}
