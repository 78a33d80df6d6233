"""The simulator's camera (leela_docking.sim.render): geometry against cv2.projectPoints, detection
of its renders by cv2.aruco, motion blur, seeded randomness, noise and exposure statistics."""
import dataclasses
import math
import os

import numpy as np
import pytest

cv2 = pytest.importorskip("cv2")

from leela_docking.core.geometry import Pose2D, Transform3D  # noqa: E402
from leela_docking.camera.model import CameraModel  # noqa: E402
from leela_docking.sim.render.effects import motion_kernel  # noqa: E402
from leela_docking.sim.render.params import RenderParams, check_params  # noqa: E402
from leela_docking.sim.render.renderer import CameraRenderer  # noqa: E402
from leela_docking.sim.render.scene import marker_corners_3d  # noqa: E402
from leela_docking.core.station import Station, StationMarker  # noqa: E402

CAMERA_INFO_FILE = os.path.join(os.path.dirname(__file__), "..", "..", "config", "camera_info.yaml")
STATION = Station(name="room301", pose=Pose2D(-0.14, -0.69, 0.0),
                  markers=(StationMarker(0, 0.10, 0.17), StationMarker(1, 0.0, 0.17),
                           StationMarker(2, -0.10, 0.17)),
                  centre_marker_id=1, marker_size=0.05, approach_distance=0.8, target_distance=0.45,
                  wall_gap=0.20)
# base_link -> camera_optical_frame as in config/leela.urdf: x=0.15, z=0.17, then optical axes.
BASE_R_OPTICAL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
# Noise, blur, vignetting and light gradient off; gamma 1 makes grey levels linear in light.
CLEAN = RenderParams(noise_sigma=0.0, shot_noise=0.0, vignetting=0.0, light_gradient_x=0.0,
                     light_gradient_y=0.0, light_gradient_z=0.0, exposure_time=0.0)
LINEAR = dataclasses.replace(CLEAN, gamma=1.0)


def camera_of_robot(pose: Pose2D) -> Transform3D:
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    map_T_base = Transform3D(np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]]), np.array([pose.x, pose.y, 0.0]))
    return map_T_base.compose(Transform3D(BASE_R_OPTICAL, np.array([0.15, 0.0, 0.17])))


def robot_on_normal(distance_from_face, yaw_offset=0.0, lateral=0.0):
    """Robot facing the station, its camera ``distance_from_face`` (m) from the markers."""
    return Pose2D(STATION.pose.x + distance_from_face + 0.15, STATION.pose.y + lateral, math.pi + yaw_offset)


def camera_at(distance, yaw_offset=0.0, lateral=0.0):
    return camera_of_robot(robot_on_normal(distance, yaw_offset, lateral))


def aruco(subpix=True):
    params = cv2.aruco.DetectorParameters()
    if subpix:
        params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    return cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, STATION.dictionary)), params)


def detect(img, subpix=True):
    gray = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    corners, ids, _ = aruco(subpix).detectMarkers(gray)
    if ids is None:
        return {}
    return {int(i): np.asarray(c, float).reshape(4, 2) for i, c in zip(np.ravel(ids), corners)}


def projected_corners(map_T_camera, K, D):
    """Marker id -> (4, 2) corners by cv2.projectPoints, computed here independently."""
    camera_T_map = map_T_camera.inverse()
    rvec, _ = cv2.Rodrigues(camera_T_map.rotation)
    out = {}
    for m in STATION.markers:
        px, _ = cv2.projectPoints(marker_corners_3d(STATION, m).reshape(-1, 1, 3), rvec,
                                  camera_T_map.translation.reshape(3, 1), K, D)
        out[m.id] = px.reshape(4, 2)
    return out


def edge_corners(gray, corners, half=5):
    """The black square's corners measured from the image alone: on each row (column) crossing
    a side, the sub-pixel edge position is the area under the normalised profile (exact for a
    box-filtered straight edge in linear grey levels); a line fit per side, corners where
    adjacent sides meet. ``corners`` (predicted) only places the windows."""
    g = gray.astype(float)
    lines = []
    for i in range(4):
        a, b = corners[i], corners[(i + 1) % 4]
        vertical = abs(b[1] - a[1]) > abs(b[0] - a[0])
        inside = corners.mean(axis=0)
        samples = []
        lo, hi = sorted((a[1], b[1]) if vertical else (a[0], b[0]))
        for s in range(int(math.ceil(lo)) + 3, int(math.floor(hi)) - 2):
            f = (s - a[1]) / (b[1] - a[1]) if vertical else (s - a[0]) / (b[0] - a[0])
            e = a + f * (b - a)
            c0 = int(round(e[0] if vertical else e[1]))
            if vertical:
                prof = g[s, c0 - half:c0 + half + 1]
                into = 1 if inside[0] > e[0] else -1
            else:
                prof = g[c0 - half:c0 + half + 1, s]
                into = 1 if inside[1] > e[1] else -1
            if into < 0:
                prof = prof[::-1]
            white, black = prof[0], prof[-1]
            dist = ((prof - black) / (white - black)).sum()      # white length from the window start
            pos = (c0 - half - 0.5 + dist) if into > 0 else (c0 + half + 0.5 - dist)
            samples.append((s, pos))
        s, pos = np.array(samples).T
        k, d = np.polyfit(s, pos, 1)                             # pos = k s + d
        # as a x + b y = c
        lines.append((1.0, -k, d) if vertical else (-k, 1.0, d))
    out = []
    for i in range(4):
        (a1, b1, c1), (a2, b2, c2) = lines[i - 1], lines[i]
        out.append(np.linalg.solve([[a1, b1], [a2, b2]], [c1, c2]))
    return np.array(out)


@pytest.fixture(scope="module")
def ideal():
    return CameraModel.from_fov(1280, 720, 60.0)


@pytest.fixture(scope="module")
def webcam():
    return CameraModel.from_yaml_file(CAMERA_INFO_FILE)


@pytest.fixture(scope="module")
def linear_renderer(ideal):
    return CameraRenderer(ideal, [STATION], LINEAR)


@pytest.fixture(scope="module")
def clean_renderer(webcam):
    return CameraRenderer(webcam, [STATION], CLEAN)


# --- calibration -------------------------------------------------------------------------------

def test_camera_info_file_is_a_720p_webcam_with_60_deg_fov(webcam):
    assert (webcam.width, webcam.height) == (1280, 720)
    assert webcam.horizontal_fov_deg == pytest.approx(60.0, abs=1.0)
    assert webcam.distortion_model == "plumb_bob" and len(webcam.D) == 5 and webcam.distorted
    assert len(webcam.P) == 12 and len(webcam.R) == 9


def test_bad_calibration_names_the_key():
    with pytest.raises(ValueError, match="camera_matrix"):
        CameraModel.from_calibration({"image_width": 1280, "image_height": 720,
                                     "camera_matrix": {"rows": 3, "cols": 3, "data": [1, 2]}})


def test_a_camera_the_renderer_cannot_draw_is_refused():
    k = CameraModel.from_fov(320, 180, 60.0).K
    with pytest.raises(ValueError, match="plumb_bob"):
        CameraRenderer(CameraModel(320, 180, k, (0.01,) * 8, "rational_polynomial"), [STATION], CLEAN)
    with pytest.raises(ValueError, match="image size"):
        CameraRenderer(CameraModel(0, 0, k), [STATION], CLEAN)


def test_bad_parameter_is_named():
    with pytest.raises(ValueError, match="dictionary"):
        check_params(dataclasses.replace(CLEAN, dictionary="DICT_NONSENSE"))
    with pytest.raises(ValueError, match="gamma"):
        check_params(dataclasses.replace(CLEAN, gamma=0.0))


# --- geometry ----------------------------------------------------------------------------------

@pytest.mark.parametrize("distance, yaw, lateral", [(0.5, 0.0, 0.0), (0.5, 0.0, 0.0013), (0.7, 0.25, 0.04)])
def test_marker_edges_meet_where_project_points_puts_the_corners(linear_renderer, ideal, distance, yaw, lateral):
    pose = camera_at(distance, yaw, lateral)
    truth = projected_corners(pose, ideal.matrix, ideal.distortion)
    reported = linear_renderer.marker_corners(pose)
    assert sorted(reported) == [0, 1, 2]
    gray = cv2.cvtColor(linear_renderer.render(pose), cv2.COLOR_BGR2GRAY)
    for marker_id, corners in truth.items():
        np.testing.assert_allclose(reported[marker_id], corners, atol=1e-9)
        measured = edge_corners(gray, corners)
        assert np.abs(measured - corners).max() < 0.1, (marker_id, measured - corners)


def test_lens_distortion_is_the_one_camera_info_reports(webcam):
    """Undistorting the render with OpenCV and the calibration gives straight edges that meet
    at the pinhole projection of the corners."""
    renderer = CameraRenderer(webcam, [STATION], LINEAR)
    pose = camera_at(0.5, 0.3, 0.12)                      # markers off the image centre
    img = cv2.cvtColor(renderer.render(pose), cv2.COLOR_BGR2GRAY)
    K = webcam.matrix
    m1, m2 = cv2.initUndistortRectifyMap(K, webcam.distortion, np.eye(3), K, (webcam.width, webcam.height),
                                         cv2.CV_32FC1)
    straight = cv2.remap(img, m1, m2, cv2.INTER_LINEAR)
    pinhole = projected_corners(pose, K, np.zeros(5))
    distorted = projected_corners(pose, K, webcam.distortion)
    assert max(np.abs(distorted[i] - pinhole[i]).max() for i in pinhole) > 2.0   # the lens matters
    for marker_id, corners in pinhole.items():
        assert np.abs(edge_corners(straight, corners) - corners).max() < 0.2, marker_id


@pytest.mark.parametrize("distance", [0.5, 1.5])
def test_aruco_finds_the_three_markers_straight_on(clean_renderer, webcam, distance):
    pose = camera_at(distance)
    found = detect(clean_renderer.render(pose))
    assert sorted(found) == [0, 1, 2]
    truth = projected_corners(pose, webcam.matrix, webcam.distortion)
    for marker_id, corners in found.items():
        # CORNER_REFINE_SUBPIX sits ~0.3 px inside a blurred L-corner (the edge fit above is exact).
        assert np.abs(corners - truth[marker_id]).max() < 0.6


def test_aruco_finds_them_with_the_default_noise_and_lighting(webcam):
    renderer = CameraRenderer(webcam, [STATION])
    for distance in (0.3, 0.8, 1.5):
        assert sorted(detect(renderer.render(camera_at(distance)))) == [0, 1, 2], distance
    # Near Table 6.3's 2.5 m range OpenCV's default detector misses some (4.11 more than 5.x):
    # the centre marker must still be there.
    assert STATION.centre_marker_id in detect(renderer.render(camera_at(2.2)))


def test_nothing_is_found_when_facing_away(clean_renderer):
    pose = camera_at(0.8, yaw_offset=math.pi)
    assert clean_renderer.marker_corners(pose) == {}
    assert detect(clean_renderer.render(pose)) == {}


def test_oblique_and_partly_out_of_view(clean_renderer):
    pose = camera_at(0.3, yaw_offset=0.3)                # one side marker out of the image
    seen = clean_renderer.marker_corners(pose)
    assert 0 < len(seen) < 3
    assert set(detect(clean_renderer.render(pose))) == set(seen)


def test_very_close_and_behind_the_face(clean_renderer):
    assert sorted(detect(clean_renderer.render(camera_at(0.12)))) == [1]
    behind = camera_of_robot(Pose2D(STATION.pose.x - 0.6, STATION.pose.y, 0.0))   # looking at its back
    assert detect(clean_renderer.render(behind)) == {}


# --- motion blur -------------------------------------------------------------------------------

def turning(distance, rate, exposure):
    """(pose, pose one exposure earlier) of a robot turning in place at ``rate`` rad/s."""
    r = robot_on_normal(distance)
    return camera_of_robot(r), camera_of_robot(Pose2D(r.x, r.y, r.yaw - rate * exposure))


def test_motion_kernel_is_a_normalised_line():
    assert motion_kernel((0.05, 0.0)) is None
    k = motion_kernel((6.0, 0.0))
    assert k.sum() == pytest.approx(1.0)
    r = k.shape[0] // 2
    assert k[r, r:r + 7].sum() == pytest.approx(1.0)
    assert k[:, :r].sum() == pytest.approx(0.0)          # smears toward the earlier position only


def test_blur_grows_with_angular_speed_and_detection_fails_at_high_rates(webcam):
    params = dataclasses.replace(CLEAN, exposure_time=0.02)
    renderer = CameraRenderer(webcam, [STATION], params)
    lengths, sharpness, found = [], [], []
    for rate in (0.0, 0.15, 0.5, 1.0, 2.0):
        pose, previous = turning(1.0, rate, params.exposure_time)
        lengths.append(math.hypot(*renderer.image_motion(pose, previous)))
        frame = renderer.render(pose, previous)
        img = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
        box = renderer.marker_corners(pose)[1]
        x0, y0 = box.min(axis=0).astype(int)
        x1, y1 = box.max(axis=0).astype(int)
        sharpness.append(float(np.square(np.diff(img[y0:y1, x0:x1].astype(float), axis=1)).mean()))
        found.append(len(detect(frame, subpix=False)))
    assert lengths[0] == 0.0
    assert all(b > a for a, b in zip(lengths, lengths[1:]))
    # ~ rate * exposure * fx (plus the camera's swing 0.15 m ahead of the turning axis)
    assert lengths[1] == pytest.approx(0.15 * 0.02 * webcam.K[0], rel=0.25)
    assert all(b < a for a, b in zip(sharpness, sharpness[1:]))
    assert found[0] == 3 and found[1] == 3                 # Fig 6.10: fine at 0.15 rad/s
    assert found[3] == 0 and found[4] == 0                 # much faster: lost


def test_blur_does_not_darken_the_image_border():
    """The scene goes on beyond the image border: blurred, the border pixels are what a wider
    camera sees there (not the face's transparent outside smeared in over the blur's length)."""
    params = dataclasses.replace(CLEAN, exposure_time=0.02)
    narrow = CameraModel.from_fov(1280, 720, 60.0)
    k = list(narrow.K)
    k[2] += 50.0
    wide = CameraModel(1380, 720, tuple(k))               # the same pixels and 50 more on each side
    robot = robot_on_normal(0.3, 0.3)                    # the left marker cut by the right border
    pose, previous = camera_of_robot(robot), camera_of_robot(Pose2D(robot.x, robot.y, robot.yaw - 0.02))
    a = cv2.cvtColor(CameraRenderer(narrow, [STATION], params).render(pose, previous), cv2.COLOR_BGR2GRAY)
    b = cv2.cvtColor(CameraRenderer(wide, [STATION], params).render(pose, previous), cv2.COLOR_BGR2GRAY)
    diff = np.abs(a.astype(int) - b[:, 50:1330])
    assert diff[:, :1200].max() <= 2
    assert (diff > 8).sum() < 500            # the edge pixels of an image repeated: close, not exact


# --- the cheaper ways to the same frame -------------------------------------------------------------

def poses_near_and_far():
    """(pose, pose one exposure earlier): from 2 m to 0.15 m, straight on and oblique, turning."""
    out = []
    for distance, yaw, lateral, rate in ((2.0, 0.05, 0.0, 0.1), (1.0, -0.1, 0.05, 0.3), (0.6, 0.2, -0.05, 0.0),
                                         (0.4, 0.05, 0.02, 0.15), (0.25, 0.0, 0.0, 0.2), (0.15, -0.05, 0.01, 0.1)):
        r = robot_on_normal(distance, yaw, lateral)
        out.append((camera_of_robot(r), camera_of_robot(Pose2D(r.x + 0.002, r.y, r.yaw - rate * 0.02))))
    return out


@pytest.mark.parametrize("gray", [False, True])
def test_a_region_is_rendered_as_in_the_whole_frame(webcam, gray):
    """render(region=...) gives the whole frame's pixels there (bit for bit), zeros elsewhere,
    and draws the same noise, so the frames after it are the same too."""
    whole, part = CameraRenderer(webcam, [STATION]), CameraRenderer(webcam, [STATION])
    regions = [(500, 250, 800, 470), (-20, 300, 200, 900), (1000, -5, 1400, 120), (0, 0, 1280, 720),
               (640, 360, 641, 361), (300, 100, 1100, 600)]
    for (pose, previous), (x0, y0, x1, y1) in zip(poses_near_and_far(), regions):
        full = whole.render(pose, previous, gray=gray)
        crop = part.render(pose, previous, gray=gray, region=(x0, y0, x1, y1))
        x0, y0, x1, y1 = max(0, x0), max(0, y0), min(1280, x1), min(720, y1)
        assert part.last_window == (x0, y0, x1, y1)
        assert np.array_equal(crop[y0:y1, x0:x1], full[y0:y1, x0:x1]), (x0, y0, x1, y1)
        crop[y0:y1, x0:x1] = 0
        assert not crop.any()
    assert np.array_equal(whole.render(*poses_near_and_far()[0]), part.render(*poses_near_and_far()[0]))


def test_what_the_face_hides_is_skipped_not_changed(webcam):
    """Close to the station its face hides the room: the renderer leaves the background out
    there (all of it when the face fills the frame), and the frame is the same."""
    fast, slow = CameraRenderer(webcam, [STATION]), CameraRenderer(webcam, [STATION])
    slow.skip_hidden = False
    for pose, previous in poses_near_and_far():
        for gray in (False, True):
            assert np.array_equal(fast.render(pose, previous, gray=gray), slow.render(pose, previous, gray=gray))
    camera_T_map = camera_at(0.25).inverse()
    assert fast.warp.covers(camera_T_map, fast.faces[0], (0, 0, 1280, 720), 3)
    assert not fast.warp.covers(camera_at(0.6).inverse(), fast.faces[0], (0, 0, 1280, 720), 3)
    box = fast.warp.opaque_box(camera_at(0.6).inverse(), fast.faces[0], (0, 0, 1280, 720), 3)
    assert box is not None and (box[2] - box[0]) * (box[3] - box[1]) > 0.3 * 1280 * 720
    assert fast.warp.opaque_box(camera_at(2.0).inverse(), fast.faces[0], (0, 0, 1280, 720), 3) is None


def test_a_body_shows_the_surfaces_turned_to_the_camera():
    from leela_docking.sim.occlusion import station_prism
    from leela_docking.sim.render.bodies import TOP_SHADE, surfaces
    body = station_prism(STATION)
    x, y = STATION.pose.transform_point(0.8, 0.0)
    front, = surfaces(body, np.array([x, y, 0.17]))              # the face only, its shade
    assert np.allclose(front[0][:, 0], STATION.pose.x) and front[1] == 1.0
    x, y = STATION.pose.transform_point(0.8, 0.5)
    assert sorted(s for _, s in surfaces(body, np.array([x, y, 0.5]))) == [0.75, 1.0, TOP_SHADE]
    x, y = STATION.pose.transform_point(-0.5, 0.0)               # from behind: the back
    back, = surfaces(body, np.array([x, y, 0.17]))
    assert np.allclose(back[0][:, 0], STATION.pose.x - STATION.depth)


def bodies_near_and_far():
    """Bodies in front of the station for poses_near_and_far: a person's leg, a robot, a low box."""
    from leela_docking.sim.occlusion import box_prism, cylinder_prism
    return [[cylinder_prism(*STATION.pose.transform_point(0.8, 0.05), 0.06, 0.85)],
            [box_prism(STATION.pose.compose(Pose2D(0.5, 0.12, 0.4)), -0.18, 0.18, -0.14, 0.14, 0.02, 0.19)],
            [cylinder_prism(*STATION.pose.transform_point(0.3, -0.08), 0.05, 1.7)],
            [box_prism(STATION.pose, 0.05, 0.2, -0.3, 0.0, 0.0, 0.08)],
            [cylinder_prism(*STATION.pose.transform_point(0.1, 0.02), 0.02, 0.5)],
            [cylinder_prism(*STATION.pose.transform_point(0.06, -0.01), 0.015, 0.5)]]


@pytest.mark.parametrize("gray", [False, True])
def test_bodies_in_front_are_painted_over_the_face_the_same_in_a_region_and_when_hiding(webcam, gray):
    """Bodies before the face (a leg, a robot, a box): a region's pixels are the whole frame's,
    the frame with what the face hides skipped is the one without skipping, and the bodies
    change the frame where they stand."""
    whole, part, slow = (CameraRenderer(webcam, [STATION]) for _ in range(3))
    slow.skip_hidden = False
    regions = [(500, 250, 800, 470), (-20, 300, 700, 900), (1000, -5, 1400, 420), (0, 0, 1280, 720),
               (600, 300, 700, 400), (300, 100, 1100, 600)]
    for (pose, previous), (x0, y0, x1, y1), bodies in zip(poses_near_and_far(), regions, bodies_near_and_far()):
        full = whole.render(pose, previous, gray=gray, bodies=bodies)
        assert np.array_equal(full, slow.render(pose, previous, gray=gray, bodies=bodies))
        crop = part.render(pose, previous, gray=gray, region=(x0, y0, x1, y1), bodies=bodies)
        x0, y0, x1, y1 = max(0, x0), max(0, y0), min(1280, x1), min(720, y1)
        assert np.array_equal(crop[y0:y1, x0:x1], full[y0:y1, x0:x1]), (x0, y0, x1, y1)
        # Against the frame without the body, with the same noise draw (fresh renderers):
        plain = CameraRenderer(webcam, [STATION]).render(pose, previous, gray=gray)
        full = CameraRenderer(webcam, [STATION]).render(pose, previous, gray=gray, bodies=bodies)
        box = whole.bodies.image_box(pose.inverse(), bodies[0], 12)     # grown by the blur
        assert box is not None
        difference = np.abs(full.astype(int) - plain.astype(int))
        changed = np.argwhere((difference if gray else difference.max(axis=-1)) > 30)
        assert len(changed) > 200
        # Where the frame changed: the body's box.
        assert np.all((changed[:, 1] >= box[0]) & (changed[:, 1] < box[2]) & (changed[:, 0] >= box[1])
                      & (changed[:, 0] < box[3]))


def test_gray_rendering_is_the_grey_of_the_bgr_frame(webcam):
    """render(gray=True) = cv2.COLOR_BGR2GRAY of the BGR frame up to rounding; with noise, the
    noise that survives the conversion of independent per-channel noise."""
    clean = CameraRenderer(webcam, [STATION], dataclasses.replace(CLEAN, exposure_time=0.02))
    for pose, previous in poses_near_and_far():
        bgr = cv2.cvtColor(clean.render(pose, previous), cv2.COLOR_BGR2GRAY).astype(int)
        diff = np.abs(clean.render(pose, previous, gray=True).astype(int) - bgr)
        assert diff.max() <= 2 and diff.mean() < 0.2
    pose = camera_at(0.8)
    noisy = CameraRenderer(webcam, [STATION], dataclasses.replace(CLEAN, noise_sigma=3.0, shot_noise=0.1))
    reference = cv2.cvtColor(clean.render(pose), cv2.COLOR_BGR2GRAY).astype(float)
    from_bgr = cv2.cvtColor(noisy.render(pose), cv2.COLOR_BGR2GRAY).astype(float) - reference
    direct = noisy.render(pose, gray=True).astype(float) - reference
    sel = (reference > 60) & (reference < 200)
    assert direct[sel].std() == pytest.approx(from_bgr[sel].std(), rel=0.1)
    assert abs(direct[sel].mean()) < 0.3


# --- randomness, noise, exposure -----------------------------------------------------------------

def test_same_seed_same_frames_other_seed_other_frames(webcam):
    pose = camera_at(0.8)
    a, b = CameraRenderer(webcam, [STATION]), CameraRenderer(webcam, [STATION])
    other = CameraRenderer(webcam, [STATION], RenderParams(seed=7))
    frames_a = [a.render(pose) for _ in range(2)]
    frames_b = [b.render(pose) for _ in range(2)]
    assert all(np.array_equal(x, y) for x, y in zip(frames_a, frames_b))
    assert not np.array_equal(frames_a[0], frames_a[1])              # fresh noise every frame
    assert not np.array_equal(frames_a[0], other.render(pose))


def test_noise_follows_its_documented_sigma(ideal):
    pose = camera_at(0.8)
    clean = CameraRenderer(ideal, [STATION], CLEAN).render(pose).astype(float)
    for sigma, shot in ((3.0, 0.0), (1.0, 0.2)):
        noisy = CameraRenderer(ideal, [STATION], dataclasses.replace(CLEAN, noise_sigma=sigma, shot_noise=shot))
        diff = noisy.render(pose).astype(float) - clean
        level = clean[..., 0]
        for lo, hi in ((40, 90), (150, 230)):
            sel = (level >= lo) & (level < hi)
            expected = np.sqrt(sigma ** 2 + shot * level[sel]).mean()
            assert diff[..., 0][sel].std() == pytest.approx(expected, rel=0.15), (sigma, shot, lo)
            assert abs(diff[..., 0][sel].mean()) < 0.3


def test_exposure_gain_gamma_and_saturation(ideal):
    pose = camera_at(0.8)
    base = CameraRenderer(ideal, [STATION], CLEAN)
    img = base.render(pose)
    corners = base.marker_corners(pose)[1]
    # The black border, half a cell inside the top-left corner.
    cell = (corners[1, 0] - corners[0, 0]) / 6.0
    bx, by = (corners[0] + cell / 2).astype(int)
    for gamma in (1.0, 2.2):
        r = CameraRenderer(ideal, [STATION], dataclasses.replace(CLEAN, gamma=gamma))
        black = int(r.render(pose)[by, bx, 1])
        assert black == pytest.approx(255 * CLEAN.marker_black ** (1 / gamma), abs=2)
    bright = CameraRenderer(ideal, [STATION], dataclasses.replace(CLEAN, light_gain=4.0)).render(pose)
    dark = CameraRenderer(ideal, [STATION], dataclasses.replace(CLEAN, light_gain=0.5)).render(pose)
    assert dark.mean() < img.mean() < bright.mean()
    assert (bright == 255).mean() > 0.5 > (img == 255).mean()           # saturated, clipped at 255
    assert int(dark[by, bx, 1]) == pytest.approx(255 * (0.5 * CLEAN.marker_black) ** (1 / 2.2), abs=2)


def test_vignetting_darkens_the_corners(ideal):
    pose = camera_at(0.8, yaw_offset=math.pi)          # the room only
    flat = CameraRenderer(ideal, [STATION], CLEAN).render(pose).astype(float)
    vig = CameraRenderer(ideal, [STATION], dataclasses.replace(CLEAN, vignetting=0.4)).render(pose).astype(float)
    ratio = vig[:40, :40].mean() / flat[:40, :40].mean()
    assert ratio == pytest.approx(0.6 ** (1 / 2.2), abs=0.05)
    assert vig[340:380, 620:660].mean() == pytest.approx(flat[340:380, 620:660].mean(), abs=1.0)


def test_the_scene_is_not_a_clean_background(webcam):
    img = CameraRenderer(webcam, [STATION]).render(camera_at(1.5))
    gray = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    # Wall and floor away from the station: texture, clutter and light, not one flat colour.
    assert gray[:200].std() > 3.0 and gray[-150:].std() > 3.0
    assert len(np.unique(gray)) > 100


def test_config_file_lists_the_code_defaults():
    yaml = pytest.importorskip("yaml")
    from leela_docking.core.config import dataclass_from_params
    from leela_docking.sim.render.params import (CAMERA_RENDERER_NODE_CHECKS, RENDER_CHECKS,
                                                 CameraRendererNodeParams)
    path = os.path.join(os.path.dirname(__file__), "..", "..", "config", "camera_renderer.yaml")
    with open(path) as f:
        section = dict(yaml.safe_load(f)["camera_renderer"])
    render = section.pop("render")
    assert dataclass_from_params(RenderParams, render, "render/", RENDER_CHECKS) == RenderParams()
    assert sorted(render) == sorted(f.name for f in dataclasses.fields(RenderParams))
    node = dataclass_from_params(CameraRendererNodeParams, section, "", CAMERA_RENDERER_NODE_CHECKS)
    assert node == CameraRendererNodeParams()
