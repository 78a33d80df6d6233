"""The in-process rendered camera (leela_docking.sim.rendered_camera): the station's markers seen
on the way in, nothing when looking away, seeded noise, and the fast path ("fast": grey, only
the detector's region) giving the detections of whole frames."""
import math
import os

import numpy as np
import pytest

cv2 = pytest.importorskip("cv2")

from leela_docking.core.geometry import Pose2D, Transform3D  # noqa: E402
from leela_docking.camera.detector import published_markers  # noqa: E402
from leela_docking.camera.model import CameraModel  # noqa: E402
from leela_docking.camera.pnp import rotation_angle  # noqa: E402
from leela_docking.sim.fake_marker import map_T_marker  # noqa: E402
from leela_docking.sim.rendered_camera import RenderedCamera  # noqa: E402
from leela_docking.core.station import StationDatabase  # noqa: E402

CONFIG = os.path.join(os.path.dirname(__file__), "..", "..", "config")
STATIONS = StationDatabase.from_yaml_file(os.path.join(CONFIG, "stations.yaml"))
STATION = STATIONS.get("room301")
INFO = CameraModel.from_yaml_file(os.path.join(CONFIG, "camera_info.yaml"))
RATE = 14.0          # Hz, camera_renderer's rate
EXPOSURE = 0.02      # s, config/camera_renderer.yaml
# base_link -> camera_optical_frame as in config/leela.urdf: x=0.15, z=0.17, then optical axes.
BASE_R_OPTICAL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def camera_of_robot(pose: Pose2D) -> Transform3D:
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    map_T_base = Transform3D(np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]]), np.array([pose.x, pose.y, 0.0]))
    return map_T_base.compose(Transform3D(BASE_R_OPTICAL, np.array([0.15, 0.0, 0.17])))


def robot_in_front(distance, lateral=0.0, yaw_offset=0.0) -> Pose2D:
    """The robot ``distance`` m in front of the face (base_link), ``lateral`` m to the side,
    facing the station turned by ``yaw_offset`` rad."""
    return STATION.pose.compose(Pose2D(distance, lateral, math.pi + yaw_offset))


def approach(frames=24, start=0.9, end=0.5, lateral=0.06, turn=0.03):
    """(map_T_camera, the camera an exposure earlier, stamp) of a robot driving in at 0.23 m/s,
    swaying (0.08 rad/s at most)."""
    def at(t):
        u = t / (frames / RATE)
        return camera_of_robot(robot_in_front(start + (end - start) * u, lateral * (1 - u),
                                              turn * math.sin(2 * math.pi * t / 2.5)))
    return [(at(k / RATE), at(k / RATE - EXPOSURE), k / RATE) for k in range(frames)]


def truth(map_T_camera: Transform3D, marker_id: int) -> Transform3D:
    return map_T_camera.inverse().compose(map_T_marker(STATION, STATION.marker(marker_id)))


@pytest.fixture(scope="module")
def cameras():
    """One camera per mode, built once (textures, lens maps); each test resets them."""
    return {mode: RenderedCamera(STATIONS, INFO, rng=np.random.default_rng(1), mode=mode)
            for mode in ("fast", "gray", "bgr")}


def test_the_approach_point_shows_the_three_markers_where_they_are(cameras):
    cam = cameras["fast"]
    cam.reset(np.random.default_rng(2))
    robot = STATION.approach_pose()                  # 0.8 m out, facing the station
    pose = camera_of_robot(robot)
    seen = dict(cam.observe(pose, None, 0.0, 0.0))
    assert sorted(seen) == sorted(STATION.marker_ids)
    for marker_id, camera_T_marker in seen.items():
        true = truth(pose, marker_id)
        # Thesis 6: < 1 cm at < 1 m; the joint solve's heading is a fraction of a degree.
        assert np.linalg.norm(camera_T_marker.translation - true.translation) < 0.01
        assert math.degrees(rotation_angle(camera_T_marker.rotation, true.rotation)) < 1.0
    assert cam.last_timing.full_renders == 1 and cam.last_timing.rendered == (0, 0, 1280, 720)
    assert cam.last_timing.render_ms > 0 and cam.last_timing.detect_ms > 0


def test_it_publishes_what_the_marker_detector_node_would(cameras):
    cam = cameras["fast"]
    cam.reset(np.random.default_rng(3))
    for pose, previous, stamp in approach()[:4]:
        out = cam.observe(pose, previous, 0.0, stamp)
        expected = published_markers(cam.last_result, cam.detector_params.max_reprojection_error)
        assert [(i, t.translation.tolist()) for i, t in out] == \
            [(m.marker_id, m.camera_T_marker.translation.tolist()) for m in expected]
        assert [m.confidence for m in cam.last_published] == [m.confidence for m in expected]


def test_nothing_when_looking_away(cameras):
    cam = cameras["fast"]
    cam.reset(np.random.default_rng(4))
    away = camera_of_robot(robot_in_front(0.8, yaw_offset=math.pi))
    for k in range(3):
        assert cam.observe(away, away, 0.0, k / RATE) == []
        assert cam.last_timing.rendered == (0, 0, 0, 0)      # no marker can be seen: not rendered
    assert cam.detector.planned_roi() is None


def test_frames_without_a_marker_in_view_are_skipped_and_change_nothing(cameras):
    """Turning from looking away to the station: "fast" skips the frames where no marker can be
    seen and detects as "gray", which renders and searches every one of them, frame by frame."""
    fast, gray = cameras["fast"], cameras["gray"]
    for cam in (fast, gray):
        cam.reset(np.random.default_rng(11))
    skipped = 0
    # 52 deg away, turning in at 0.84 rad/s, then 6 deg away at 0.14 rad/s (Fig 6.10: sharp).
    turn = [(0.9 - 0.06 * k, 0.06) for k in range(7)] + [(0.1 - 0.01 * k, 0.01) for k in range(9)]
    for k, (yaw, step) in enumerate(turn):
        robot = robot_in_front(0.8, 0.05, yaw)
        now = camera_of_robot(robot)
        before = camera_of_robot(Pose2D(robot.x, robot.y, robot.yaw + step * EXPOSURE * RATE))
        a, b = fast.observe(now, before, 0.0, k / RATE), gray.observe(now, before, 0.0, k / RATE)
        assert [(i, t.translation.tolist()) for i, t in a] == [(i, t.translation.tolist()) for i, t in b]
        assert fast.last_result.search == gray.last_result.search
        skipped += fast.last_timing.rendered == (0, 0, 0, 0)
    assert skipped >= 3 and len(a) == 3


def test_the_same_seed_gives_the_same_frames(cameras):
    def run(seed):
        cam = cameras["fast"]
        cam.reset(np.random.default_rng(seed))
        return [[(i, t.translation.tolist(), t.rotation.tolist()) for i, t in cam.observe(frame[0], frame[1], 0.0, frame[2])]
                for frame in approach()[:6]]
    first, again, other = run(5), run(5), run(6)
    assert first == again
    assert all(len(f) == 3 for f in first)
    assert first != other                                # another noise draw moves the corners


def test_fast_path_renders_only_the_tracked_region_and_detects_as_on_whole_frames(cameras):
    """Same seed: "fast" (grey, only the detector's ROI) and "gray" (whole grey frames) give the
    same detections frame by frame (the region's pixels are the whole frame's, bit for bit); the
    nodes' BGR frames ("bgr", other noise) the same markers, poses within the noise."""
    for cam in cameras.values():
        cam.reset(np.random.default_rng(7))
    partial = 0
    for pose, previous, stamp in approach():
        out = {mode: cam.observe(pose, previous, 0.0, stamp) for mode, cam in cameras.items()}
        fast, gray, bgr = out["fast"], out["gray"], out["bgr"]
        assert [i for i, _ in fast] == [i for i, _ in gray]
        for (_, a), (_, b) in zip(fast, gray):
            assert np.array_equal(a.translation, b.translation) and np.array_equal(a.rotation, b.rotation)
        assert sorted(i for i, _ in fast) == sorted(i for i, _ in bgr) == sorted(STATION.marker_ids)
        for (i, a), (j, b) in zip(sorted(fast, key=lambda e: e[0]), sorted(bgr, key=lambda e: e[0])):
            assert np.linalg.norm(a.translation - b.translation) < 0.005          # 5 mm at 0.5-0.9 m
            assert math.degrees(rotation_angle(a.rotation, b.rotation)) < 1.0
        timing = cameras["fast"].last_timing
        x0, y0, x1, y1 = timing.rendered
        assert timing.full_renders == (1 if timing.search != "roi" else 0)
        partial += (x1 - x0) * (y1 - y0) < 0.7 * 1280 * 720
    assert partial >= 12                                 # tracked: the markers' region only


def test_a_face_just_outside_the_image_is_no_error(cameras):
    """bench/verify, a navigation turn at 1 rad/s: room301's face just beyond the right border,
    through the lens a sliver of a few pixels (once an IndexError in the renderer)."""
    from leela_docking.analysis.scene import level_camera
    now = level_camera((2.292679978038914, -0.6124491911616806, 0.17), -2.483703353849521)
    before = level_camera((2.2957186078525007, -0.616149818230588, 0.17), -2.4517818333393273)
    for cam in cameras.values():
        cam.reset(np.random.default_rng(10))
        assert cam.observe(now, before, 0.0, 17.22) == []


def test_reset_forgets_the_track(cameras):
    cam = cameras["fast"]
    cam.reset(np.random.default_rng(8))
    for frame in approach()[:3]:
        cam.observe(frame[0], frame[1], 0.0, frame[2])
    assert cam.detector.planned_roi() is not None
    cam.reset()
    assert cam.detector.planned_roi() is None and cam.last_timing is None


def test_from_package_is_the_ros_simulations_camera_for_the_lockstep_world():
    from leela_docking.sim.lockstep import CameraSource
    a = RenderedCamera.from_package(STATIONS, np.random.default_rng(9))
    b = RenderedCamera.from_package(STATIONS, np.random.default_rng(9))
    assert isinstance(a, CameraSource) and a.uses_previous_frame
    assert a.renderer is b.renderer                      # built once per process
    assert a.camera == INFO and a.detector_params.corner_refinement == "edges"
    frames = approach()[:4]
    first = [a.observe(p, q, 0.0, t) for p, q, t in frames]
    second = [b.observe(p, q, 0.0, t) for p, q, t in frames]   # the same run on the shared renderer
    assert [[(i, x.translation.tolist()) for i, x in f] for f in first] == \
        [[(i, x.translation.tolist()) for i, x in f] for f in second]
    assert all(sorted(i for i, _ in f) == sorted(STATION.marker_ids) for f in first)


def facing(distance, lateral=0.0) -> Pose2D:
    """The robot ``distance`` m out on room301's normal, ``lateral`` m to its side, turned to
    its centre marker."""
    p = STATION.pose.compose(Pose2D(distance, lateral, 0.0))
    return Pose2D(p.x, p.y, math.atan2(STATION.pose.y - p.y, STATION.pose.x - p.x))


def detected(cam, pose, bodies=(), frames=3):
    """The marker ids the detector publishes in each of ``frames`` frames from ``pose``
    (standing still), with ``bodies`` in the camera's world."""
    cam.reset(np.random.default_rng(12))
    cam.occluders.set("bodies", bodies)
    try:
        return [sorted(i for i, _ in cam.observe(camera_of_robot(pose), None, 0.0, k / RATE)) for k in range(frames)]
    finally:
        cam.occluders.remove("bodies")


def test_room301_behind_room301_middle_is_not_detected_beside_it_and_alone_it_is(cameras):
    """The real detector on rendered frames 2.2 m out from room301: room301_middle's body (its
    side and top, painted over room301's face) hides all of room301's markers; with the line of
    sight beside the body, and with room301 alone in the room, the detector finds them."""
    from leela_docking.core.station import StationDatabase as Database
    behind = facing(2.2, 0.1)
    for mode in ("fast", "bgr"):
        assert not set().union(*detected(cameras[mode], behind)) & set(STATION.marker_ids), mode
    alone = RenderedCamera(Database([STATION]), INFO, rng=np.random.default_rng(1), mode="gray")
    # 2 m from the markers, near the detector's range: a frame may miss one (none is hidden);
    # once it tracks them, all three.
    for found in (detected(alone, behind, frames=5), detected(cameras["fast"], facing(2.0, -0.3), frames=5)):
        assert found[-1] == sorted(STATION.marker_ids), found


def test_a_person_or_a_robot_in_the_line_of_sight_hides_the_markers_in_the_image(cameras):
    from leela_docking.sim.fleet import body_at
    from leela_docking.sim.occlusion import box_prism, person_prisms, robot_prism
    cam, pose = cameras["fast"], STATION.approach_pose()
    person = person_prisms(STATION.pose.compose(Pose2D(0.45, 0.0, math.pi / 2)))
    assert detected(cam, pose, person) == [[]] * 3
    aside = person_prisms(STATION.pose.compose(Pose2D(0.45, 0.45, math.pi / 2)))
    assert detected(cam, pose, aside) == [sorted(STATION.marker_ids)] * 3
    robot = [robot_prism(body_at(STATION.pose.compose(Pose2D(0.45, 0.0, 0.3)), (-0.18, 0.18, -0.14, 0.14)), 0.19)]
    assert detected(cam, pose, robot) == [[]] * 3
    low = [box_prism(STATION.pose, 0.3, 0.5, -0.3, 0.3, 0.0, 0.10)]      # below the line of sight
    assert detected(cam, pose, low) == [sorted(STATION.marker_ids)] * 3


def test_a_person_crossing_fast_detects_as_whole_frames(cameras):
    """A person walking across the line of sight: "fast" (the region, or no frame at
    all) publishes what "gray" (whole frames) does, frame by frame, and loses the markers while
    the legs pass."""
    from leela_docking.sim.occlusion import person_prisms
    fast, gray = cameras["fast"], cameras["gray"]
    for cam in (fast, gray):
        cam.reset(np.random.default_rng(13))
    lost = 0
    for k, (pose, previous, stamp) in enumerate(approach(frames=16, end=0.7)):
        at = STATION.pose.compose(Pose2D(0.3, -0.4 + 0.05 * k, math.pi / 2))     # 0.7 m/s across
        out = []
        for cam in (fast, gray):
            cam.occluders.set("person", person_prisms(at))
            out.append([(i, t.translation.tolist()) for i, t in cam.observe(pose, previous, 0.0, stamp)])
        assert out[0] == out[1], k
        lost += len(out[0]) < 3
    for cam in (fast, gray):
        cam.occluders.clear()
    assert lost >= 3 and len(out[0]) == 3


def test_a_bad_mode_is_named():
    with pytest.raises(ValueError, match="mode"):
        RenderedCamera([STATION], INFO, mode="colour")
