"""The camera pipeline (leela_docking.camera: images, model, pnp, corners, detector) on synthetic
renders of the station face.

The renderer below is deliberately tiny (one homography warp of a face texture, supersampled,
optional blur and noise); it is not the simulator's renderer (sim/render).
"""
from __future__ import annotations

import math
import os

import numpy as np
import pytest

cv2 = pytest.importorskip("cv2")

from leela_docking.core.geometry import Transform3D  # noqa: E402
from leela_docking.camera.corners import refine_corners_edges  # noqa: E402
from leela_docking.camera.detector import DetectorParams, MarkerDetector, published_markers  # noqa: E402
from leela_docking.camera.images import ImageError, image_to_gray  # noqa: E402
from leela_docking.camera.model import (CameraInfoError, CameraModel, rvec_tvec,  # noqa: E402
                                        transform_from_rvec_tvec)
from leela_docking.camera.pnp import (PoseCandidates, marker_object_points, resolve_ambiguity,  # noqa: E402
                                      rotation_angle, upright_tilt)
from leela_docking.core.station import StationDatabase  # noqa: E402
from tolerances import ACOS_ZERO_DEG  # noqa: E402  (angles that are an acos at 1: see there)

CONFIG = os.path.join(os.path.dirname(__file__), "..", "..", "config")
STATIONS = StationDatabase.from_yaml_file(os.path.join(CONFIG, "stations.yaml"))
STATION = STATIONS.get("room301")
WIDTH, HEIGHT, HFOV = 1280, 720, 60.0
CAMERA = CameraModel.from_fov(WIDTH, HEIGHT, HFOV)


# --------------------------------------------------------------------------------------------
# A tiny renderer
# --------------------------------------------------------------------------------------------

def face_texture(station, dictionary="DICT_APRILTAG_36h11", ids=None, texel=0.05 / 120,
                 face=(0.40, 0.30), black=25, white=225):
    """The station face (grey uint8), a viewer facing it sees +y_s to the right and z_s up.
    Returns (texture, texel (m), y_left (m), z_top (m))."""
    d = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, dictionary))
    w, h = int(round(face[0] / texel)), int(round(face[1] / texel))
    z_top = max(m.z for m in station.markers) + face[1] / 2.0
    y_left = -face[0] / 2.0
    tex = np.full((h, w), white, np.uint8)
    side = int(round(station.marker_size / texel))
    for m in station.markers:
        img = cv2.aruco.generateImageMarker(d, m.id if ids is None else ids[m.id], side)
        img = np.where(img > 127, white, black).astype(np.uint8)
        u0 = int(round((m.y - y_left) / texel - side / 2.0))
        v0 = int(round((z_top - m.z) / texel - side / 2.0))
        tex[v0:v0 + side, u0:u0 + side] = img
    return tex, texel, y_left, z_top


def camera_in_station(distance, bearing_deg=0.0, yaw_offset_deg=0.0, height=0.17,
                      look_at=(0.0, 0.0, 0.17)) -> Transform3D:
    """station_T_camera (optical): the camera ``distance`` m from the station origin along the
    direction ``bearing_deg`` off the face normal, looking at ``look_at`` and then turned by
    ``yaw_offset_deg`` (to the left, about the vertical)."""
    b = math.radians(bearing_deg)
    pos = np.array([distance * math.cos(b), distance * math.sin(b), height])
    fwd = np.asarray(look_at, float) - pos
    heading = math.atan2(fwd[1], fwd[0]) + math.radians(yaw_offset_deg)
    z = np.array([math.cos(heading), math.sin(heading), 0.0])      # optical z: forward, level
    x = np.array([math.sin(heading), -math.cos(heading), 0.0])      # optical x: right
    y = np.cross(z, x)                                              # optical y: down
    return Transform3D(np.column_stack([x, y, z]), pos)


def render(camera_T_station: Transform3D, texture=None, camera=CAMERA, size=(WIDTH, HEIGHT),
           background=128, supersample=3, blur=0.6, noise=2.0, rng=None):
    """The grey image of the station face seen from ``camera_T_station``."""
    tex, texel, y_left, z_top = texture if texture is not None else face_texture(STATION)
    s = supersample
    k = camera.matrix.copy()
    k_hi = np.array([[k[0, 0] * s, 0, s * (k[0, 2] + 0.5) - 0.5],
                     [0, k[1, 1] * s, s * (k[1, 2] + 0.5) - 0.5], [0, 0, 1]])
    r, t = camera_T_station.rotation, camera_T_station.translation
    h = k_hi @ np.column_stack([r[:, 1] * texel, -r[:, 2] * texel,
                                r[:, 1] * (y_left + 0.5 * texel) + r[:, 2] * (z_top - 0.5 * texel) + t])
    w, hh = size
    if isinstance(background, np.ndarray):
        hi = cv2.resize(background, (w * s, hh * s), interpolation=cv2.INTER_NEAREST)
    else:
        hi = np.full((hh * s, w * s), background, np.uint8)
    cv2.warpPerspective(tex, h, (w * s, hh * s), dst=hi, flags=cv2.INTER_LINEAR,
                        borderMode=cv2.BORDER_TRANSPARENT)
    img = cv2.resize(hi, (w, hh), interpolation=cv2.INTER_AREA) if s > 1 else hi
    if blur > 0:
        img = cv2.GaussianBlur(img, (0, 0), blur)
    if noise > 0:
        rng = rng if rng is not None else np.random.default_rng(0)
        img = np.clip(img + rng.normal(0, noise, img.shape), 0, 255).astype(np.uint8)
    return img


def view(distance, bearing_deg=0.0, yaw_offset_deg=0.0, **kw) -> Transform3D:
    """camera_T_station for ``camera_in_station``."""
    return camera_in_station(distance, bearing_deg, yaw_offset_deg, **kw).inverse()


def station_yaw_error(estimated: Transform3D, true: Transform3D) -> float:
    """Error (rad) of the station's heading (its x axis about the vertical) in the camera."""
    def heading(t):   # optical frame: horizontal plane is x (right) and z (forward)
        n = t.rotation[:, 0]
        return math.atan2(n[0], n[2])
    e = heading(estimated) - heading(true)
    return (e + math.pi) % (2 * math.pi) - math.pi


def fresh(**kw) -> MarkerDetector:
    return MarkerDetector(STATIONS, DetectorParams(**kw))


def marker_truth(camera_T_station: Transform3D, marker_id: int) -> Transform3D:
    return camera_T_station.compose(STATION.marker(marker_id).station_T_marker())


# --------------------------------------------------------------------------------------------
# Frames and configuration
# --------------------------------------------------------------------------------------------


def test_config_file_matches_the_parameter_classes():
    import yaml
    from leela_docking.core.config import dataclass_from_params
    from dataclasses import fields
    from leela_docking.camera.activity import DETECTION_ACTIVITY_CHECKS, DetectionActivityParams
    from leela_docking.camera.detector import (DETECTOR_CHECKS, MARKER_DETECTOR_NODE_CHECKS,
                                               MarkerDetectorNodeParams)
    with open(os.path.join(CONFIG, "marker_detector.yaml")) as f:
        data = yaml.safe_load(f)
    detector = dataclass_from_params(DetectorParams, data.pop("detector"), "detector/", DETECTOR_CHECKS)
    activity = {f.name: data.pop(f.name) for f in fields(DetectionActivityParams)}   # the same namespace
    dataclass_from_params(DetectionActivityParams, activity, "", DETECTION_ACTIVITY_CHECKS)
    dataclass_from_params(MarkerDetectorNodeParams, data, "", MARKER_DETECTOR_NODE_CHECKS)
    MarkerDetector(STATIONS, detector)  # the dictionary and refinement exist in this OpenCV


# --------------------------------------------------------------------------------------------
# Image decoding
# --------------------------------------------------------------------------------------------

def _padded(rows: np.ndarray, pad: int) -> tuple:
    """(bytes, step) of an (h, w*bpp) uint8 array with ``pad`` junk bytes after each row."""
    h = rows.shape[0]
    junk = np.full((h, pad), 77, np.uint8)
    full = np.hstack([rows, junk])
    return full.tobytes(), full.shape[1]


@pytest.mark.parametrize("pad", [0, 5])
def test_image_decoders_honour_the_row_step(pad):
    rng = np.random.default_rng(1)
    w, h = 8, 5
    bgr = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
    gray = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)
    cases = {
        "mono8": gray.reshape(h, w),
        "bgr8": bgr.reshape(h, -1),
        "rgb8": bgr[:, :, ::-1].reshape(h, -1),
        "bgra8": np.dstack([bgr, np.full((h, w), 9, np.uint8)]).reshape(h, -1),
        "rgba8": np.dstack([bgr[:, :, ::-1], np.full((h, w), 9, np.uint8)]).reshape(h, -1),
    }
    for encoding, rows in cases.items():
        data, step = _padded(np.ascontiguousarray(rows), pad)
        out = image_to_gray(encoding, w, h, step, data)
        assert out.shape == (h, w) and out.dtype == np.uint8, encoding
        assert np.abs(out.astype(int) - gray).max() <= 1, encoding
    # YUV 4:2:2: the Y bytes are the grey image. sensor_msgs "yuv422" = UYVY, "yuv422_yuy2" = YUYV.
    chroma = rng.integers(0, 256, (h, w), dtype=np.uint8)
    uyvy = np.empty((h, 2 * w), np.uint8)
    uyvy[:, 0::2], uyvy[:, 1::2] = chroma, gray
    yuyv = np.empty((h, 2 * w), np.uint8)
    yuyv[:, 0::2], yuyv[:, 1::2] = gray, chroma
    for encoding, rows in (("yuv422", uyvy), ("uyvy", uyvy), ("yuv422_yuy2", yuyv), ("yuyv", yuyv)):
        data, step = _padded(rows, pad)
        np.testing.assert_array_equal(image_to_gray(encoding, w, h, step, data), gray, encoding)
    # 16 bit: the high byte, in either byte order.
    words = gray.astype(np.uint16) * 256 + 17
    for big in (False, True):
        rows = words.astype(">u2" if big else "<u2").view(np.uint8).reshape(h, 2 * w)
        data, step = _padded(rows, pad)
        np.testing.assert_array_equal(image_to_gray("mono16", w, h, step, data, is_bigendian=big), gray)


@pytest.mark.parametrize("args, text", [
    (("bayer_rggb8", 4, 2, 4, bytes(8)), "unsupported encoding"),
    (("mono8", 0, 0, 0, b""), "empty"),
    (("bgr8", 4, 2, 8, bytes(16)), "shorter than a row"),
    (("mono8", 4, 2, 4, bytes(7)), "need 8"),
    (("yuv422", 3, 2, 6, bytes(12)), "even width"),
])
def test_bad_images_raise_image_error(args, text):
    with pytest.raises(ImageError, match=text):
        image_to_gray(*args)


def test_camera_info_checks():
    k = [1000.0, 0, 640, 0, 1000.0, 360, 0, 0, 1]
    CameraModel.from_camera_info(k, [0.1, -0.2, 0, 0, 0], "plumb_bob", 1280, 720)
    with pytest.raises(CameraInfoError, match="focal length"):
        CameraModel.from_camera_info([0.0] * 9, [], "", 1280, 720)   # an uncalibrated camera
    with pytest.raises(CameraInfoError, match="distortion_model"):
        CameraModel.from_camera_info(k, [0.1, 0.0, 0.0, 0.0], "equidistant")
    with pytest.raises(CameraInfoError, match="K must be"):
        CameraModel.from_camera_info(k[:8], [], "plumb_bob")


WEBCAM = os.path.join(CONFIG, "camera_info.yaml")
# Points in front of the camera (optical frame, m), in view out to the image corners.
POINTS = np.array([[x * z, y * z, z] for x in (-0.55, 0.0, 0.5) for y in (-0.3, 0.1, 0.3) for z in (0.8, 1.5)])


@pytest.mark.parametrize("camera", [CameraModel.from_yaml_file(WEBCAM), CAMERA], ids=["webcam", "ideal"])
def test_camera_model_distorts_and_undistorts_what_it_projects(camera):
    camera_T_station = view(1.0, 10.0)
    in_station = np.array([camera_T_station.inverse().apply(p) for p in POINTS])
    px = camera.project(camera_T_station, in_station)
    normalised = POINTS[:, :2] / POINTS[:, 2:]
    np.testing.assert_allclose(camera.distort(normalised), px, atol=1e-9)
    np.testing.assert_allclose(camera.undistort(px), normalised, atol=1e-9)
    assert camera.distorted == (camera is not CAMERA)
    pinhole = CameraModel(camera.width, camera.height, camera.K)
    assert (np.abs(px - pinhole.distort(normalised)).max() > 2.0) == camera.distorted    # the lens matters


def test_a_cropped_camera_sees_the_same_points_shifted():
    camera = CameraModel.from_yaml_file(WEBCAM)
    crop = camera.crop(100, 40, 320, 240)
    np.testing.assert_allclose(crop.project(Transform3D.identity(), POINTS),
                               camera.project(Transform3D.identity(), POINTS) - (100, 40), atol=1e-9)
    assert (crop.width, crop.height, crop.D) == (320, 240, camera.D)
    assert crop.P[2] == camera.P[2] - 100 and crop.P[6] == camera.P[6] - 40


def test_camera_model_is_a_read_only_value_and_its_yaml_reads_back():
    camera = CameraModel.from_yaml_file(WEBCAM)
    assert camera.camera_name == "leela_webcam" and len(camera.P) == 12 and camera.P[0] != camera.K[0]
    assert CameraModel.from_calibration(camera.to_calibration()) == camera
    assert hash(CameraModel.from_yaml_file(WEBCAM)) == hash(camera)      # a cache key (one renderer per camera)
    assert camera != camera.crop(1, 0, 1280, 720)
    with pytest.raises(ValueError):
        camera.matrix[0, 0] = 1.0
    ideal = CameraModel.from_fov(640, 480, 60.0)
    assert ideal.P == ideal.K[:3] + (0.0,) + ideal.K[3:6] + (0.0, 0.0, 0.0, 1.0, 0.0)   # [K | 0]
    assert ideal.horizontal_fov_deg == pytest.approx(60.0) and len(ideal.distortion) == 5


def test_rvec_tvec_round_trip():
    pose = view(0.8, 20.0, 5.0)
    back = transform_from_rvec_tvec(*rvec_tvec(pose))
    np.testing.assert_allclose(back.rotation, pose.rotation, atol=1e-12)
    np.testing.assert_allclose(back.translation, pose.translation, atol=1e-12)


def test_empty_image_and_size_mismatch_are_errors_not_crashes():
    det = fresh()
    with pytest.raises(ImageError):
        det.process(np.zeros((0, 0), np.uint8), CAMERA)
    with pytest.raises(CameraInfoError, match="camera_info says"):
        det.process(np.zeros((480, 640), np.uint8), CAMERA)
    assert det.process(np.full((HEIGHT, WIDTH), 128, np.uint8), CAMERA).markers == []


# --------------------------------------------------------------------------------------------
# Pose accuracy
# --------------------------------------------------------------------------------------------

@pytest.mark.parametrize("distance, bearing, yaw_offset", [(0.5, 0.0, 0.0), (0.8, 15.0, 5.0),
                                                           (1.0, -25.0, -8.0), (1.5, 30.0, 0.0)])
def test_joint_station_pose(distance, bearing, yaw_offset):
    truth = view(distance, bearing, yaw_offset)
    result = fresh().process(render(truth), CAMERA)
    assert len(result.stations) == 1
    s = result.stations[0]
    assert s.joint and s.marker_ids == (0, 1, 2) and s.name == "room301"
    assert np.linalg.norm(s.camera_T_station.translation - truth.translation) < 0.01 * distance ** 2 + 0.003
    assert abs(math.degrees(station_yaw_error(s.camera_T_station, truth))) < 0.5 + 0.75 * distance
    # Each marker is reported at the pose the joint station pose implies (consistent).
    assert sorted(m.marker_id for m in result.markers) == [0, 1, 2]
    for m in result.markers:
        assert m.source == "joint"
        implied = s.camera_T_station.compose(STATION.marker(m.marker_id).station_T_marker())
        np.testing.assert_allclose(m.camera_T_marker.translation, implied.translation, atol=1e-9)
        assert np.linalg.norm(m.camera_T_marker.translation
                              - marker_truth(truth, m.marker_id).translation) < 0.01 * distance ** 2 + 0.003


@pytest.mark.parametrize("distance, bearing", [(0.4, 20.0), (0.8, 30.0)])
def test_single_marker_pose(distance, bearing):
    # The side markers carry ids of no station: ignored, and the centre marker is alone.
    texture = face_texture(STATION, ids={0: 40, 1: 1, 2: 41})
    truth = view(distance, bearing)
    result = fresh(full_search_downscale=1.0).process(render(truth, texture), CAMERA)
    assert result.rejected.get("unknown_id") == 2
    assert [m.marker_id for m in result.markers] == [1]
    m = result.markers[0]
    assert m.source == "single"
    t = marker_truth(truth, 1)
    assert np.linalg.norm(m.camera_T_marker.translation - t.translation) < 0.01
    assert math.degrees(rotation_angle(m.camera_T_marker.rotation, t.rotation)) < 3.0
    s = result.stations[0]
    assert not s.joint and s.marker_ids == (1,)


# --------------------------------------------------------------------------------------------
# The ambiguity gate
# --------------------------------------------------------------------------------------------

def _rot_y(deg):
    a = math.radians(deg)
    return np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])


def _candidates(e1, e2, deg1=20.0, deg2=-20.0):
    return PoseCandidates((Transform3D(_rot_y(deg1), np.array([0, 0, 1.0])),
                           Transform3D(_rot_y(deg2), np.array([0, 0, 1.0]))), (e1, e2))


def test_ambiguity_gate():
    close, within = math.radians(3.0), math.radians(25.0)
    # A clear winner passes the ratio gate.
    r = resolve_ambiguity(_candidates(0.1, 1.0), 0.2, close)
    assert r.how == "ratio" and r.pose is not None and r.ratio == pytest.approx(0.1)
    # Similar errors, solutions 40 deg apart, nothing to compare with: dropped.
    assert resolve_ambiguity(_candidates(0.5, 0.6), 0.2, close).pose is None
    # ... with a reference, the nearer solution, even when it fits slightly worse.
    r = resolve_ambiguity(_candidates(0.5, 0.6), 0.2, close, reference=_rot_y(-15.0), reference_angle=within)
    assert r.how == "reference" and math.degrees(rotation_angle(r.pose.rotation, _rot_y(-20.0))) < ACOS_ZERO_DEG
    # ... but not a reference far from both.
    assert resolve_ambiguity(_candidates(0.5, 0.6), 0.2, close, reference=_rot_y(90.0),
                             reference_angle=within).pose is None
    # Two nearly equal solutions (frontal view): the best.
    assert resolve_ambiguity(_candidates(0.5, 0.6, 1.0, -1.0), 0.2, close).how == "close"


def test_ambiguous_single_marker_is_resolved_by_the_previous_frame():
    # A far, near-frontal single marker is ambiguous; with the station's pose of the previous
    # frame as reference the right solution is taken, without it the marker is dropped.
    texture = face_texture(STATION, ids={0: 40, 1: 1, 2: 41})
    truth = view(2.0, 6.0)
    img = render(truth, texture, rng=np.random.default_rng(4))
    det = fresh(upright_prior=False)    # the prior settles it without the previous frame (below)
    first = det.process(img, CAMERA, stamp=0.0)
    assert first.markers == [] and first.rejected.get("ambiguous") == 1
    det._last_pose["room301"] = (0.0, truth)
    second = det.process(img, CAMERA, stamp=0.1)
    assert [m.marker_id for m in second.markers] == [1]
    t = marker_truth(truth, 1)
    assert math.degrees(rotation_angle(second.markers[0].camera_T_marker.rotation, t.rotation)) < 15.0
    # Too old a reference is no reference.
    det._last_pose["room301"] = (0.0, truth)
    assert det.process(img, CAMERA, stamp=5.0).markers == []


def _station_pitched(pitch_deg, heading_deg=0.0):
    """camera_T_station of a station 1 m ahead, turned by ``heading_deg`` about the camera's up
    and tilted by ``pitch_deg`` about the camera's x axis (0, 0: upright and facing the camera)."""
    facing = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]])   # x_s toward the camera
    h, p = math.radians(heading_deg), math.radians(pitch_deg)
    yaw = np.array([[math.cos(h), 0, math.sin(h)], [0, 1, 0], [-math.sin(h), 0, math.cos(h)]])
    pitch = np.array([[1, 0, 0], [0, math.cos(p), -math.sin(p)], [0, math.sin(p), math.cos(p)]])
    return Transform3D(pitch @ yaw @ facing, np.array([0.0, 0.0, 1.0]))


def test_upright_prior_picks_the_upright_solution_or_refuses():
    close, limit = math.radians(3.0), math.radians(15.0)
    assert math.degrees(upright_tilt(_station_pitched(0.0, 20.0).rotation)) == pytest.approx(0.0, abs=ACOS_ZERO_DEG)
    assert math.degrees(upright_tilt(_station_pitched(30.0).rotation)) == pytest.approx(30.0)

    def cand(pitch1, pitch2):
        return PoseCandidates((_station_pitched(pitch1, 10.0), _station_pitched(pitch2, 12.0)), (0.50, 0.52))
    # One upright (the second, fitting slightly worse), one tilted 30 deg: the upright one.
    upright_second = cand(30.0, 2.0)
    r = resolve_ambiguity(upright_second, 0.2, close, upright_limit=limit)
    assert r.how == "upright" and r.pose is upright_second.poses[1]
    # Both within the limit, or neither: the prior refuses, today's gate drops them.
    assert resolve_ambiguity(cand(5.0, -5.0), 0.2, close, upright_limit=limit).how == "ambiguous"
    assert resolve_ambiguity(cand(30.0, -25.0), 0.2, close, upright_limit=limit).how == "ambiguous"
    # Without the prior the first case is dropped too.
    assert resolve_ambiguity(cand(30.0, 2.0), 0.2, close).pose is None


def test_upright_prior_poses_a_far_frontal_station_without_a_previous_frame():
    # Straight on from 2-2.5 m the joint solutions are the pitch mirror about the line of sight,
    # both a little tilted, same heading: dropped without a previous frame; with the prior the
    # levelled solution (upright, their heading) is output, close to the truth.
    dropped = 0
    for k, (distance, bearing) in enumerate([(2.0, 1.0), (2.25, -1.0), (2.5, 0.5), (2.0, -0.5), (2.25, 2.0),
                                             (2.5, -1.5), (2.75, 0.0), (2.5, 1.0)]):
        truth = view(distance, bearing)
        img = render(truth, rng=np.random.default_rng(k), blur=1.0, noise=6.0)
        before = fresh(upright_prior=False).process(img, CAMERA)
        after = fresh().process(img, CAMERA)
        if not after.stations:        # the prior may refuse too (tilted or heading-mirrored)
            assert not before.stations
            continue
        s = after.stations[0]
        if before.stations and before.stations[0].joint:     # today's gate decided: unchanged
            np.testing.assert_allclose(s.camera_T_station.rotation, before.stations[0].camera_T_station.rotation)
            continue
        dropped += 1
        assert s.joint and math.degrees(upright_tilt(s.camera_T_station.rotation)) < ACOS_ZERO_DEG
        assert abs(math.degrees(station_yaw_error(s.camera_T_station, truth))) < 2.0
        assert np.linalg.norm(s.camera_T_station.translation - truth.translation) < 0.03
    # A constructed pitch-mirror pair around an upright truth: the levelled solution is the truth.
    from leela_docking.camera.pnp import levelled_solution
    truth = _station_pitched(0.0, 7.0)
    obj = np.concatenate([np.array([STATION.marker(i).station_T_marker().apply(c)
                                    for c in marker_object_points(STATION.marker_size)]) for i in (0, 1, 2)])
    img, _ = cv2.projectPoints(obj.reshape(-1, 1, 3), cv2.Rodrigues(truth.rotation)[0], truth.translation,
                               CAMERA.matrix, CAMERA.distortion)
    pair = PoseCandidates((_station_pitched(8.0, 7.0), _station_pitched(-8.0, 7.0)), (0.3, 0.31))
    level = levelled_solution(pair, obj, img.reshape(-1, 2), CAMERA, math.radians(15.0), math.radians(3.0))
    assert math.degrees(rotation_angle(level.rotation, truth.rotation)) < 0.2
    assert math.degrees(upright_tilt(level.rotation)) < ACOS_ZERO_DEG
    np.testing.assert_allclose(level.translation, truth.translation, atol=1e-3)
    assert levelled_solution(pair, obj, img.reshape(-1, 2), CAMERA, math.radians(5.0), math.radians(3.0)) is None
    # One square marker: its two solutions differ in heading (a yaw mirror), which no up axis
    # settles: still dropped.
    texture = face_texture(STATION, ids={0: 40, 1: 1, 2: 41})
    img = render(view(2.0, 6.0), texture, rng=np.random.default_rng(4))
    assert fresh().process(img, CAMERA).markers == []


# --------------------------------------------------------------------------------------------
# Corner refinement
# --------------------------------------------------------------------------------------------

def _true_corners(camera_T_station, marker_id):
    pts = [marker_truth(camera_T_station, marker_id).apply(c) for c in marker_object_points(STATION.marker_size)]
    return np.array([[CAMERA.matrix[0, 0] * p[0] / p[2] + CAMERA.matrix[0, 2],
                      CAMERA.matrix[1, 1] * p[1] / p[2] + CAMERA.matrix[1, 2]] for p in pts])


def test_edge_refinement_reduces_the_corner_error():
    errors = {"subpix": [], "edges": []}
    for k, (distance, bearing, yaw) in enumerate([(0.4, 10.0, 3.0), (0.7, -20.0, -5.0), (1.0, 25.0, 0.0)]):
        truth = view(distance, bearing, yaw)
        img = render(truth, rng=np.random.default_rng(k), blur=0.8, noise=3.0)
        for how in errors:
            for m in fresh(corner_refinement=how).process(img, CAMERA).markers:
                errors[how].append(np.linalg.norm(m.corners - _true_corners(truth, m.marker_id), axis=1))
    sub, edge = (np.concatenate(errors[h]) for h in ("subpix", "edges"))
    assert len(sub) == len(edge) == 36
    assert np.sqrt(np.mean(edge ** 2)) < 0.7 * np.sqrt(np.mean(sub ** 2))
    # A blank patch has no edges: the corners stay where they were.
    flat = np.full((100, 100), 128, np.uint8)
    square = np.array([[30.0, 30.0], [70.0, 30.0], [70.0, 70.0], [30.0, 70.0]])
    np.testing.assert_array_equal(refine_corners_edges(flat, square, CAMERA), square)


# --------------------------------------------------------------------------------------------
# Tracking
# --------------------------------------------------------------------------------------------

def test_roi_tracking_and_recovery_after_a_jump():
    det = fresh(full_search_period=4)
    a = view(0.9, 10.0)
    img_a = render(a)
    assert det.process(img_a, CAMERA, 0.0).search in ("full", "coarse+roi")
    second = det.process(img_a, CAMERA, 0.033)
    assert second.search == "roi" and len(second.markers) == 3
    assert det.process(img_a, CAMERA, 0.066).search == "roi"
    assert det.process(img_a, CAMERA, 0.1).search == "roi"
    # The periodic full search, every 4th frame.
    assert det.process(img_a, CAMERA, 0.133).search in ("full", "coarse+roi")
    # The station jumps across the image: the ROI finds nothing, the full search recovers it.
    b = view(0.9, 10.0, yaw_offset_deg=-22.0)
    jumped = det.process(render(b), CAMERA, 0.166)
    assert jumped.search.startswith("roi+") and len(jumped.markers) == 3
    assert np.linalg.norm(jumped.stations[0].camera_T_station.translation - b.translation) < 0.01
    assert det.process(render(b), CAMERA, 0.2).search == "roi"


def test_planned_roi_is_what_the_next_frame_reads_and_full_frame_is_asked_for_the_rest():
    """A detector told ``full_frame`` reads only ``planned_roi()`` of its image, and asks for
    the whole frame before it searches more: blank outside the ROI, the results are the same."""
    a, b = view(0.9, 10.0), view(0.9, 10.0, yaw_offset_deg=-22.0)
    frames = [render(a)] * 5 + [render(b)] * 2          # the 5th a periodic full search, the 6th a jump
    lazy, whole = fresh(full_search_period=4), fresh(full_search_period=4)
    asked = []
    for k, img in enumerate(frames):
        roi = lazy.planned_roi()
        assert (roi is None) == (k in (0, 4))
        part = np.zeros_like(img)
        if roi is not None:
            x0, y0, x1, y1 = roi
            part[y0:y1, x0:x1] = img[y0:y1, x0:x1]
        got = lazy.process(part if roi is not None else img, CAMERA, 0.033 * k,
                           full_frame=None if roi is None else lambda img=img, k=k: asked.append(k) or img)
        want = whole.process(img, CAMERA, 0.033 * k)
        assert got.search == want.search
        assert [(m.marker_id, m.corners.tolist()) for m in got.markers] == \
            [(m.marker_id, m.corners.tolist()) for m in want.markers]
    assert asked == [5]                                 # only where the ROI lost the station
    with pytest.raises(ImageError):
        fresh().process(frames[0], CAMERA, full_frame=lambda: frames[0][:100])


def test_nothing_to_see_is_process_on_a_frame_without_markers():
    blank = render(view(0.9, 10.0, yaw_offset_deg=90.0))          # the face out of view
    for tracked in (False, True):
        told, shown = fresh(), fresh()
        if tracked:
            for det in (told, shown):
                det.process(render(view(0.9, 10.0)), CAMERA, 0.0)
            assert told.planned_roi() is not None
        expected = shown.process(blank, CAMERA, 0.1)
        got = told.nothing_to_see(WIDTH, HEIGHT)
        assert (got.markers, got.stations, got.search) == (expected.markers, expected.stations, expected.search)
        assert told.planned_roi() == shown.planned_roi() is None
        again = render(view(0.9, 10.0))
        assert told.process(again, CAMERA, 0.2).search == shown.process(again, CAMERA, 0.2).search


def test_published_markers_are_the_reported_poses_with_a_confidence():
    truth = view(0.8, 15.0)
    params = DetectorParams()
    result = MarkerDetector(STATIONS, params).process(render(truth), CAMERA)
    published = published_markers(result, params.max_reprojection_error)
    assert [p.marker_id for p in published] == [m.marker_id for m in result.markers] and len(published) == 3
    for p, m in zip(published, result.markers):
        assert p.camera_T_marker is m.camera_T_marker                    # the joint pose's, per marker
        assert p.confidence == round(100 * (1 - m.reprojection_error / params.max_reprojection_error))
        assert 0 <= p.confidence <= 100
    assert published_markers(result, 1e-6)[0].confidence == 0


def test_far_station_needs_the_full_resolution_search():
    truth = view(3.0, 0.0)
    result = fresh().process(render(truth), CAMERA)
    assert result.search == "full"   # 18 px markers: too small for the half-resolution pass
    # The full pass finds all three, but head-on at 3 m each marker and the joint pose are
    # mirror-ambiguous: without a previous frame, none is output.
    assert result.markers == [] and result.rejected == {"ambiguous": 3, "joint_ambiguous": 1}


# --------------------------------------------------------------------------------------------
# Bad input
# --------------------------------------------------------------------------------------------

def test_marker_cut_by_the_border_is_dropped():
    # Turned so that marker 0 (on the viewer's right) straddles the image's right border.
    for yaw in np.arange(14.0, 22.0, 0.5):
        truth = view(0.5, 0.0, yaw_offset_deg=yaw)
        corners = [(truth.compose(STATION.marker(0).station_T_marker())).apply(c)
                   for c in ((-0.025, 0, 0), (0.025, 0, 0))]
        u = [CAMERA.matrix[0, 0] * p[0] / p[2] + CAMERA.matrix[0, 2] for p in corners]
        if min(u) < WIDTH - 8 < max(u) < WIDTH + 30:
            break
    else:
        pytest.fail("no view cuts marker 0")
    result = fresh().process(render(truth), CAMERA)
    ids = sorted(m.marker_id for m in result.markers)
    assert 0 not in ids and ids == [1, 2]


def test_markers_of_another_station_never_enter_this_stations_pose():
    two = StationDatabase.from_dict({"stations": [
        {"name": "room301", "pose": {"x": 0, "y": 0, "yaw": 0}, "markers": [
            {"id": 0, "y": 0.1, "z": 0.17}, {"id": 1, "y": 0.0, "z": 0.17}, {"id": 2, "y": -0.1, "z": 0.17}],
         "centre_marker_id": 1, "marker_size": 0.05, "approach_distance": 0.8, "target_distance": 0.45},
        {"name": "kitchen", "pose": {"x": 5, "y": 0, "yaw": 0}, "markers": [
            {"id": 3, "y": 0.1, "z": 0.17}, {"id": 4, "y": 0.0, "z": 0.17}, {"id": 5, "y": -0.1, "z": 0.17}],
         "centre_marker_id": 4, "marker_size": 0.05, "approach_distance": 0.8, "target_distance": 0.45}]})
    # A face with room301's markers 1, 2 and, in marker 0's place, kitchen's marker 5.
    texture = face_texture(STATION, ids={0: 5, 1: 1, 2: 2})
    truth = view(0.7, 10.0)
    result = MarkerDetector(two, DetectorParams()).process(render(truth, texture), CAMERA)
    room = [s for s in result.stations if s.name == "room301"][0]
    assert room.marker_ids == (1, 2) and room.joint
    assert np.linalg.norm(room.camera_T_station.translation - truth.translation) < 0.01
    assert {m.marker_id: m.station_name for m in result.markers}[5] == "kitchen"


def test_noise_images_give_no_detection():
    rng = np.random.default_rng(11)
    det = fresh()
    for _ in range(3):
        img = rng.normal(128, 60, (HEIGHT, WIDTH)).clip(0, 255).astype(np.uint8)
        assert det.process(img, CAMERA).markers == []
