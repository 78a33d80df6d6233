"""Visibility and noise of the fake marker detector (leela_docking.sim.fake_marker)."""
import math

import numpy as np
import pytest

from leela_docking.core.geometry import Pose2D, Transform3D
from leela_docking.sim.fake_marker import (DETECTION_RANGE_TABLE, CameraParams, detection_range,
                                           observe_markers)
from leela_docking.core.station import Station, StationMarker

STATION = Station(name="room301", pose=Pose2D(-0.14, -0.69, 0.0),
                  markers=(StationMarker(0, 0.10, 0.17), StationMarker(1, 0.0, 0.17),
                           StationMarker(2, -0.10, 0.17)),
                  centre_marker_id=1, marker_size=0.05, approach_distance=0.8,
                  target_distance=0.45)
EXACT = CameraParams(dropout=0.0, position_noise_along=0.0, position_noise_lateral=0.0,
                     rotation_noise_deg=0.0, rotation_noise_deg_per_m=0.0)
# base_link -> camera_optical_frame as in config/leela.urdf: x=0.15, z=0.17, then optical axes.
BASE_R_OPTICAL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def camera_of_robot(pose: Pose2D) -> Transform3D:
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    map_T_base = Transform3D(np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]]),
                             np.array([pose.x, pose.y, 0.0]))
    return map_T_base.compose(Transform3D(BASE_R_OPTICAL, np.array([0.15, 0.0, 0.17])))


def robot_on_normal(distance_from_face, yaw_offset=0.0):
    """Robot on the station normal, camera ``distance_from_face`` from the markers."""
    return Pose2D(STATION.pose.x + distance_from_face + 0.15, STATION.pose.y, math.pi + yaw_offset)


def look_at(camera_position, target):
    z = np.asarray(target, float) - np.asarray(camera_position, float)
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])          # right of the view direction (y down)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return Transform3D(np.column_stack([x, y, z]), np.asarray(camera_position, float))


@pytest.mark.parametrize("size, d_min, d_max", DETECTION_RANGE_TABLE)
def test_detection_range_reproduces_table_6_3(size, d_min, d_max):
    assert detection_range(size) == pytest.approx((d_min, d_max), abs=1e-12)


def test_detection_range_interpolates_and_extrapolates_linearly():
    assert detection_range(0.045) == pytest.approx(((0.063 + 0.075) / 2, (2.08 + 2.50) / 2))
    # Past 100 mm: the 80-100 mm slope continued.
    assert detection_range(0.120) == pytest.approx((0.148 + (0.148 - 0.119), 5.36 + (5.36 - 4.30)))
    # Below 30 mm: the 30-40 mm slope continued.
    assert detection_range(0.020) == pytest.approx((0.045 - 0.018, 1.65 - 0.43))
    with pytest.raises(ValueError):
        detection_range(0.0)


def test_the_three_markers_are_seen_at_the_true_pose_from_the_approach_point():
    seen = observe_markers([STATION], camera_of_robot(STATION.approach_pose()), EXACT)
    assert sorted(o.marker_id for o in seen) == [0, 1, 2]
    by_id = {o.marker_id: o.camera_T_marker for o in seen}
    # Worked by hand: the camera is 0.65 m in front of the face looking at it along -x(map);
    # optical x (right) is +y(map), so marker 0 (station y = +0.10) is 0.10 m to the right.
    for marker_id, x in ((0, 0.10), (1, 0.0), (2, -0.10)):
        t = by_id[marker_id]
        assert t.translation == pytest.approx([x, 0.0, 0.65], abs=1e-12)
        # Marker x (right for a viewer) = optical x; marker y (up) = -optical y; z toward us.
        assert t.rotation == pytest.approx(np.diag([1.0, -1.0, -1.0]), abs=1e-12)


def test_a_marker_behind_the_camera_is_not_seen():
    assert observe_markers([STATION], camera_of_robot(robot_on_normal(0.6, math.pi)), EXACT) == []


def test_out_of_the_field_of_view_is_not_seen():
    # Turned 40 deg away: beyond the 30 deg half of the horizontal field of view.
    assert observe_markers([STATION], camera_of_robot(robot_on_normal(0.6, math.radians(40))),
                           EXACT) == []
    # Turned 20 deg: the centre marker is still in the image.
    seen = observe_markers([STATION], camera_of_robot(robot_on_normal(0.6, math.radians(20))),
                           EXACT)
    assert 1 in [o.marker_id for o in seen]


def test_side_markers_cut_by_the_image_border_are_not_seen_when_all_corners_are_required():
    # At 0.2 m the side markers' outer edges (0.125 m off axis) are past tan(30 deg) * 0.2.
    pose = robot_on_normal(0.2)
    strict = observe_markers([STATION], camera_of_robot(pose), EXACT)
    assert [o.marker_id for o in strict] == [1]
    centre_only = CameraParams(**{**EXACT.__dict__, "require_all_corners": False})
    assert sorted(o.marker_id for o in observe_markers([STATION], camera_of_robot(pose),
                                                       centre_only)) == [0, 1, 2]


def test_too_far_is_not_seen():
    assert [o.marker_id for o in observe_markers([STATION], camera_of_robot(robot_on_normal(2.45)),
                                                 EXACT)] == [0, 1, 2]
    assert observe_markers([STATION], camera_of_robot(robot_on_normal(2.55)), EXACT) == []


def test_too_close_is_not_seen():
    wide = CameraParams(**{**EXACT.__dict__, "require_all_corners": False})
    assert [o.marker_id for o in observe_markers([STATION], camera_of_robot(robot_on_normal(0.08)),
                                                 wide)] == [1]
    assert observe_markers([STATION], camera_of_robot(robot_on_normal(0.07)), wide) == []


@pytest.mark.parametrize("angle_deg, seen", [(75.0, True), (85.0, False), (100.0, False)])
def test_oblique_view_beyond_80_deg_is_not_seen(angle_deg, seen):
    centre = np.array([STATION.pose.x, STATION.pose.y, 0.17])
    a = math.radians(angle_deg)
    camera = centre + 1.0 * np.array([math.cos(a), math.sin(a), 0.0])
    ids = [o.marker_id for o in observe_markers([STATION], look_at(camera, centre), EXACT)]
    assert (1 in ids) is seen


def test_noise_is_zero_mean_and_grows_with_the_square_of_distance():
    params = CameraParams(dropout=0.0, position_noise_along=0.004, position_noise_lateral=0.0,
                          rotation_noise_deg=2.0, rotation_noise_deg_per_m=0.0)
    rng = np.random.default_rng(5)
    camera = camera_of_robot(robot_on_normal(2.0))
    z = []
    angles = []
    for _ in range(2000):
        obs = {o.marker_id: o.camera_T_marker for o in observe_markers([STATION], camera, params, rng)}
        z.append(obs[1].translation[2])
        r = obs[1].rotation.T @ np.diag([1.0, -1.0, -1.0])
        angles.append(math.degrees(math.acos(max(-1.0, min(1.0, (np.trace(r) - 1) / 2)))))
    assert np.mean(z) == pytest.approx(2.0, abs=0.002)
    assert np.std(z) == pytest.approx(0.004 * 2.0 ** 2, rel=0.1)
    # Three independent 2 deg axes: the rotation angle's RMS is 2 * sqrt(3) deg.
    assert math.sqrt(np.mean(np.square(angles))) == pytest.approx(2.0 * math.sqrt(3), rel=0.1)


def test_dropout_and_fast_turns_hide_markers():
    camera = camera_of_robot(STATION.approach_pose())
    rng = np.random.default_rng(1)
    always = CameraParams(**{**EXACT.__dict__, "dropout": 1.0})
    assert observe_markers([STATION], camera, always, rng) == []
    assert len(observe_markers([STATION], camera, EXACT, rng, camera_angular_speed=0.1)) == 3
    assert observe_markers([STATION], camera, EXACT, rng, camera_angular_speed=1.0) == []


def test_mount_error_is_a_small_yaw_and_shift_of_the_optical_frame():
    from leela_docking.sim.fake_marker import mount_error
    params = CameraParams(mount_yaw_error_deg=0.5, mount_lateral_error=0.002)
    errors = [mount_error(params, np.random.default_rng(seed)) for seed in range(200)]
    yaws = [math.degrees(math.atan2(e.rotation[0, 2], e.rotation[0, 0])) for e in errors]
    shifts = [e.translation[0] for e in errors]
    assert 0.35 < np.std(yaws) < 0.65 and 0.0014 < np.std(shifts) < 0.0026
    assert all(abs(e.rotation[1, 1] - 1.0) < 1e-12 for e in errors)  # only about the optical y axis
    none = mount_error(CameraParams(mount_yaw_error_deg=0.0, mount_lateral_error=0.0), np.random.default_rng(0))
    assert np.allclose(none.rotation, np.eye(3)) and np.allclose(none.translation, 0.0)
