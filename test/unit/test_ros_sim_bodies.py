"""simulator/bodies (leela_docking.ros.bodies): the bodies leela_simulator publishes reach the
camera nodes' occluders as they were placed, the camera's own robot left out."""
import math

import numpy as np
import pytest

pytest.importorskip("visualization_msgs.msg")

import rospy

from leela_docking.core.geometry import Pose2D
from leela_docking.ros.bodies import bodies_message, markers_from_message
from leela_docking.sim.obstacles import (ADD, CUBE, CYLINDER, LINE_STRIP, ObstacleMarker, body_prisms,
                                         robot_marker)
from leela_docking.sim.occlusion import Occluders


def test_bodies_survive_the_message():
    footprint = (-0.18, 0.18, -0.14, 0.14)
    markers = [robot_marker("leela1/base_link", Pose2D(0.5, 0.8, 0.3), footprint, 0.19),
               robot_marker("leela2/base_link", Pose2D(1.5, 0.8, -2.0), footprint, 0.19),
               ObstacleMarker("box", 1, ADD, "", CUBE, Pose2D(1.0, 0.2, 0.5), 0.2, 0.1, (), 0.4),
               ObstacleMarker("leg", 2, ADD, "", CYLINDER, Pose2D(2.0, 0.3, 0.0), 0.12),
               ObstacleMarker("wall", 3, ADD, "", LINE_STRIP, Pose2D(0.1, 0.0, 0.2), 0.0, 0.0,
                              [(0.0, 0.0), (1.0, 0.0)], 2.0)]
    msg = bodies_message(markers, rospy.Time(3.0), "map")
    assert [m.header.frame_id for m in msg.markers] == ["map"] * 5
    cube = msg.markers[2]
    assert (cube.pose.position.z, cube.scale.z) == (pytest.approx(0.2), pytest.approx(0.4))   # on the floor
    back = markers_from_message(msg)
    assert [m.name for m in back] == [m.name for m in markers]
    before, after = body_prisms(markers, "leela1/base_link"), body_prisms(back, "leela1/base_link")
    assert sorted(before) == sorted(after) == ["box/1", "leg/2", "robot/leela2/base_link/0", "wall/3"]
    for name in before:
        for a, b in zip(before[name], after[name]):
            assert np.allclose(a.polygon, b.polygon, atol=1e-6) and (a.z_min, a.z_max) == pytest.approx((b.z_min, b.z_max))
    assert len(Occluders(after).prisms()) == 4
    assert math.isclose(after["leg/2"][0].z_max, 1.0)        # no scale.z: DEFAULT_HEIGHT


def test_the_listener_swaps_whole_occluders_and_keeps_an_empty_one():
    from leela_docking.ros.bodies import BodiesListener
    listener = BodiesListener.__new__(BodiesListener)          # without a subscriber
    listener.own, listener.occluders = "leela1/base_link", Occluders()
    footprint = (-0.18, 0.18, -0.14, 0.14)
    alone = bodies_message([robot_marker("leela1/base_link", Pose2D(0.5, 0.8, 0.3), footprint, 0.19)],
                           rospy.Time(1.0), "map")
    empty = listener.occluders
    listener.on_bodies(alone)                                  # only itself: nothing to see, the same object
    assert listener.occluders is empty
    two = bodies_message([robot_marker("leela1/base_link", Pose2D(0.5, 0.8, 0.3), footprint, 0.19),
                          robot_marker("leela2/base_link", Pose2D(1.5, 0.8, 0.0), footprint, 0.19)],
                         rospy.Time(2.0), "map")
    listener.on_bodies(two)
    first = listener.occluders
    assert first is not empty and first.names == ("robot/leela2/base_link/0",)
    listener.on_bodies(alone)
    assert listener.occluders is not first and listener.occluders.prisms() == () and first.names
