import math
import os

import numpy as np
import pytest

from leela_docking.core.geometry import Pose2D, Transform3D, wrap_angle
from leela_docking.core.perception import (MarkerObservation, PoseHistory, StationEstimate, StationTracker,
                                           TrackerParams, estimate_station_in_base, observation_from_camera)
from leela_docking.core.station import StationDatabase

STATION = StationDatabase.from_yaml_file(
    os.path.join(os.path.dirname(__file__), "..", "..", "config", "stations.yaml")).get("room301")


def observe(station_T_base: Pose2D, ids=(0, 1, 2), pos_noise=0.0, yaw_noise=0.0, rng=None):
    """Exact (or noisy) planar observations of the station's markers from a robot pose."""
    base_T_station = station_T_base.inverse()
    out = []
    for marker_id in ids:
        m = STATION.marker(marker_id)
        x, y = base_T_station.transform_point(0.0, m.y)
        yaw = base_T_station.yaw
        if rng is not None:
            x, y = x + rng.normal(0, pos_noise), y + rng.normal(0, pos_noise)
            yaw += rng.normal(0, yaw_noise)
        out.append(MarkerObservation(marker_id, x, y, yaw))
    return out


def assert_pose(a: Pose2D, b: Pose2D, tol=1e-9):
    assert a.x == pytest.approx(b.x, abs=tol) and a.y == pytest.approx(b.y, abs=tol)
    assert abs(wrap_angle(a.yaw - b.yaw)) < tol


@pytest.mark.parametrize("ids", [(1,), (0,), (0, 1), (0, 1, 2), (2, 0)])
def test_exact_observations_give_exact_pose(ids):
    robot = Pose2D(0.7, 0.12, math.pi - 0.2)
    est = estimate_station_in_base(STATION, observe(robot, ids))
    assert_pose(est.base_T_station.inverse(), robot, 1e-9)
    assert est.marker_ids == tuple(sorted(ids))
    assert est.centre_seen == (1 in ids)


def test_fusion_beats_the_centre_marker_alone():
    rng = np.random.default_rng(4)
    robot = Pose2D(0.8, 0.05, math.pi + 0.1)
    errors = {1: [], 3: []}
    for _ in range(300):
        for ids in ((1,), (0, 1, 2)):
            est = estimate_station_in_base(STATION, observe(robot, ids, 0.004, math.radians(4), rng))
            errors[len(ids)].append(abs(wrap_angle(est.base_T_station.inverse().yaw - robot.yaw)))
    assert np.median(errors[3]) < 0.6 * np.median(errors[1])


def test_foreign_and_non_finite_markers_are_ignored():
    robot = Pose2D(0.6, 0.0, math.pi)
    obs = observe(robot, (1,)) + [MarkerObservation(42, 0.1, 0.1, 0.0),
                                  MarkerObservation(0, float("nan"), 0.0, 0.0)]
    est = estimate_station_in_base(STATION, obs)
    assert est.marker_ids == (1,)
    assert_pose(est.base_T_station.inverse(), robot, 1e-9)
    assert estimate_station_in_base(STATION, [MarkerObservation(42, 0.1, 0.1, 0.0)]) is None


# Camera optical frame (z forward, x right, y down) 0.15 m ahead and 0.17 m above base_link.
OPTICAL = np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0]], dtype=float)
BASE_T_CAMERA = Transform3D(OPTICAL, np.array([0.15, 0.0, 0.17]))


def test_observation_from_camera_projects_to_the_floor_plane():
    # A marker 0.5 m straight ahead facing the camera: its z axis points back at the robot.
    marker_in_base = Transform3D(np.array([[0, 0, -1], [-1, 0, 0], [0, 1, 0]], dtype=float),
                                 np.array([0.65, 0.02, 0.17]))
    camera_T_marker = BASE_T_CAMERA.inverse().compose(marker_in_base)
    obs = observation_from_camera(1, BASE_T_CAMERA, camera_T_marker)
    assert (obs.x, obs.y) == pytest.approx((0.65, 0.02))
    assert abs(wrap_angle(obs.normal_yaw - math.pi)) < 1e-9
    bad = Transform3D(camera_T_marker.rotation, np.array([np.nan, 0, 0]))
    assert observation_from_camera(1, BASE_T_CAMERA, bad) is None


def test_pose_history_interpolates():
    h = PoseHistory(horizon=1.0)
    h.add(0.0, Pose2D(0.0, 0.0, math.pi - 0.1))
    h.add(1.0, Pose2D(1.0, 2.0, -math.pi + 0.1))
    mid = h.at(0.5)
    assert (mid.x, mid.y) == pytest.approx((0.5, 1.0))
    assert abs(wrap_angle(mid.yaw - math.pi)) < 1e-9  # across the +-pi seam, not through 0
    assert h.at(5.0) is None and h.at(1.4) == Pose2D(1.0, 2.0, -math.pi + 0.1)
    h.add(3.0, Pose2D())
    assert h.at(0.5) is None  # beyond the horizon


def test_tracker_propagates_with_odometry_and_resets_on_jump():
    tracker = StationTracker(TrackerParams(smoothing=0.5, reset_distance=0.2, reset_angle=0.3))
    odom_T_station = Pose2D(2.0, 1.0, 0.3)
    robot_in_station = Pose2D(0.8, 0.1, math.pi)
    odom_T_base = odom_T_station.compose(robot_in_station)
    est = StationEstimate(robot_in_station.inverse(), (0, 1, 2), True)
    tracker.update(1.0, odom_T_base, est)
    assert_pose(tracker.odom_T_station, odom_T_station, 1e-9)
    # The robot drives on; no new detection: its station pose follows from odometry alone.
    moved = odom_T_base.compose(Pose2D(0.2, 0.0, 0.1))
    assert_pose(tracker.station_T_base(moved), robot_in_station.compose(Pose2D(0.2, 0.0, 0.1)), 1e-9)
    # A small disagreement is smoothed, a large one restarts the estimate.
    shifted = StationEstimate(Pose2D(0.1, 0.0, 0.0).compose(est.base_T_station), (1,), True)
    tracker.update(2.0, odom_T_base, shifted)
    assert tracker.odom_T_station.distance_to(odom_T_station.x, odom_T_station.y) == pytest.approx(0.05, abs=1e-6)
    far = StationEstimate(Pose2D(0.5, 0.0, 0.0).compose(est.base_T_station), (0,), False)
    tracker.update(3.0, odom_T_base, far)
    assert tracker.odom_T_station.distance_to(odom_T_station.x, odom_T_station.y) == pytest.approx(0.5, abs=1e-6)
    assert tracker.last_seen == 3.0 and tracker.last_centre_seen == 2.0 and tracker.markers_visible == 1


def test_tracker_moves_its_heading_less_for_one_marker_than_for_a_fit_of_several():
    """One marker's heading is its face normal alone (noisy): it moves the filtered heading by
    smoothing x single_marker_yaw_weight; several markers' fit by smoothing. Position: smoothing."""
    tracker = StationTracker(TrackerParams(smoothing=0.4, single_marker_yaw_weight=0.1))
    robot_in_station = Pose2D(0.5, 0.0, math.pi)
    est = StationEstimate(robot_in_station.inverse(), (0, 1, 2), True)
    tracker.update(1.0, Pose2D(), est)
    turned = StationEstimate(Pose2D(0.0, 0.0, 0.1).compose(est.base_T_station), (1,), True)
    tracker.update(2.0, Pose2D(), turned)
    assert wrap_angle(tracker.odom_T_station.yaw - est.base_T_station.yaw) == pytest.approx(0.004, abs=1e-9)
    tracker.reset()
    tracker.update(1.0, Pose2D(), est)
    tracker.update(2.0, Pose2D(), turned._replace(marker_ids=(0, 1)))
    assert wrap_angle(tracker.odom_T_station.yaw - est.base_T_station.yaw) == pytest.approx(0.04, abs=1e-9)


def confident_tracker(**params):
    """A tracker that has agreed on the station at the odom origin five times, the robot 0.8 m
    in front of it; (tracker, the robot's pose, an exact estimate)."""
    tracker = StationTracker(TrackerParams(**params))
    robot = Pose2D(0.8, 0.0, math.pi)
    est = StationEstimate(robot.inverse(), (0, 1, 2), True)
    for k in range(5):
        assert tracker.update(float(k), robot, est)
    return tracker, robot, est


def shifted(est, dy, ids=(0, 1, 2)):
    """``est`` with the station seen ``dy`` m to the robot's side (a ghost)."""
    return StationEstimate(Pose2D(0.0, dy, 0.0).compose(est.base_T_station), ids, True)


def test_a_confident_tracker_drops_a_contradicting_detection_and_keeps_its_estimate():
    tracker, robot, est = confident_tracker()
    assert not tracker.update(5.0, robot, shifted(est, 0.25))
    assert tracker.contradictions == 1 and tracker.last_seen == 4.0
    assert_pose(tracker.odom_T_station, Pose2D(), 1e-9)
    assert tracker.update(5.1, robot, est)                    # the real one agrees: merged
    assert tracker.contradicting_since is None and tracker.last_seen == 5.1


def test_ghosts_interleaved_with_real_detections_never_take_over():
    tracker, robot, est = confident_tracker()
    for k in range(100):                                      # 10 s of a ghost beside every frame
        assert not tracker.update(5.0 + 0.1 * k, robot, shifted(est, 0.25))
        assert tracker.update(5.05 + 0.1 * k, robot, est)
    assert_pose(tracker.odom_T_station, Pose2D(), 1e-9)


def test_contradictions_that_persist_with_nothing_agreeing_re_estimate_the_station():
    tracker, robot, est = confident_tracker(contradiction_persist=3.0)
    moved = shifted(est, 0.25)
    for k in range(30):                                       # 2.9 s: still dropped
        assert not tracker.update(5.0 + 0.1 * k, robot, moved)
    assert tracker.update(8.0, robot, moved)                  # 3 s: the station moved
    assert_pose(tracker.odom_T_station, robot.compose(moved.base_T_station), 1e-9)
    assert tracker.agreed == 1


def test_the_position_gate_widens_with_range_and_one_marker_is_not_gated_on_heading():
    tracker, robot, est = confident_tracker()
    # 0.10 m off at 0.8 m: beyond 0.08 + 0.02 * 0.64 = 0.093 m; a single marker turned 15 deg
    # but in place is merged (its normal alone is too noisy to judge).
    assert not tracker.update(5.0, robot, shifted(est, 0.10))
    turned = StationEstimate(est.base_T_station.compose(Pose2D(0.0, 0.0, math.radians(15))), (1,), True)
    assert tracker.update(5.1, robot, turned)
    far = StationTracker(TrackerParams())
    far_robot = Pose2D(2.0, 0.0, math.pi)
    far_est = StationEstimate(far_robot.inverse(), (0, 1, 2), True)
    for k in range(5):
        assert far.update(float(k), far_robot, far_est)
    assert far.update(5.0, far_robot, shifted(far_est, 0.12))  # within the 0.16 m gate at 2 m
