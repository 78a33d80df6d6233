import math

import numpy as np
import pytest
from hypothesis import given, strategies as st

from leela_docking.core.geometry import (Pose2D, Transform3D, circular_mean, quaternion_from_rotation,
                                         quaternion_from_yaw, rigid_fit_2d, rotation_from_quaternion,
                                         wrap_angle, yaw_from_quaternion)

coord = st.floats(-10, 10)
angle = st.floats(-10, 10)


def close(a: Pose2D, b: Pose2D, tol=1e-9):
    return abs(a.x - b.x) < tol and abs(a.y - b.y) < tol and abs(wrap_angle(a.yaw - b.yaw)) < tol


@given(angle)
def test_wrap_angle_range_and_equivalence(a):
    w = wrap_angle(a)
    assert -math.pi <= w < math.pi
    assert math.isclose(math.cos(w), math.cos(a), abs_tol=1e-9)
    assert math.isclose(math.sin(w), math.sin(a), abs_tol=1e-9)


@given(coord, coord, angle)
def test_inverse_composes_to_identity(x, y, yaw):
    p = Pose2D(x, y, yaw)
    assert close(p.compose(p.inverse()), Pose2D(), 1e-9)
    assert close(p.inverse().compose(p), Pose2D(), 1e-9)


def test_compose_by_hand():
    # A frame at (1, 2) turned 90 deg: its x axis is the parent's y axis.
    a = Pose2D(1.0, 2.0, math.pi / 2)
    assert close(a.compose(Pose2D(1.0, 0.0, 0.0)), Pose2D(1.0, 3.0, math.pi / 2))
    assert a.transform_point(0.0, 1.0) == pytest.approx((0.0, 2.0))
    assert Pose2D(1.0, 3.0, 0.0).relative_to(a) == pytest.approx((1.0, 0.0, -math.pi / 2))


@given(angle)
def test_quaternion_yaw_round_trip(yaw):
    assert wrap_angle(yaw_from_quaternion(*quaternion_from_yaw(yaw)) - yaw) == pytest.approx(0.0, abs=1e-9)


@given(st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(lambda q: sum(c * c for c in q) > 0.01))
def test_rotation_quaternion_round_trip(q):
    r = rotation_from_quaternion(*q)
    assert np.allclose(r @ r.T, np.eye(3), atol=1e-9)
    assert np.allclose(rotation_from_quaternion(*quaternion_from_rotation(r)), r, atol=1e-9)


def test_zero_quaternion_is_an_error():
    with pytest.raises(ValueError):
        rotation_from_quaternion(0, 0, 0, 0)
    with pytest.raises(ValueError):
        rotation_from_quaternion(float("nan"), 0, 0, 1)


def test_transform3d_inverse_and_apply():
    t = Transform3D.from_quaternion([1, 2, 3], quaternion_from_yaw(0.7))
    p = np.array([0.3, -0.2, 0.5])
    assert np.allclose(t.inverse().apply(t.apply(p)), p)
    assert np.allclose(t.compose(t.inverse()).rotation, np.eye(3))


@given(coord, coord, angle)
def test_rigid_fit_recovers_transform(x, y, yaw):
    truth = Pose2D(x, y, yaw)
    model = np.array([[0.0, 0.1], [0.0, 0.0], [0.0, -0.1]])
    observed = np.array([truth.transform_point(*m) for m in model])
    assert close(rigid_fit_2d(model, observed), truth, 1e-6)


def test_rigid_fit_needs_two_points():
    with pytest.raises(ValueError):
        rigid_fit_2d(np.zeros((1, 2)), np.zeros((1, 2)))


def test_circular_mean_across_pi():
    assert abs(wrap_angle(circular_mean([math.pi - 0.1, -math.pi + 0.1]) - math.pi)) < 1e-9
    assert circular_mean([0.0, 1.0], [3.0, 1.0]) == pytest.approx(math.atan2(math.sin(1), 3 + math.cos(1)))
