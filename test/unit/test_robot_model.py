"""The robot's geometry from its URDF (robot_model): one home, read by every consumer."""
import math
import os

import numpy as np
import pytest

from leela_docking.core.config import dataclass_from_params
from leela_docking.core.docking import DockingParams
from leela_docking.core.errors import ConfigError
from leela_docking.core.robot_model import (default_urdf_file, frame_transform, load_robot_geometry,
                                            robot_geometry_from_urdf)
from leela_docking.sim.world import WorldParams
from leela_docking.cycles.testing_loop import TESTING_CHECKS, TESTING_MOVED, TestingParams

CONFIG = os.path.join(os.path.dirname(__file__), "..", "..", "config")


def urdf(connector="0.18 0 0.05",
         body='<visual><origin xyz="0 0 0.105"/><geometry><box size="0.36 0.28 0.17"/></geometry></visual>'):
    return f"""<robot name="r">
  <link name="base_link">{body}</link>
  <link name="laser"/><link name="camera_link"/><link name="camera_optical_frame"/><link name="connector_link"/>
  <joint name="laser_joint" type="fixed"><parent link="base_link"/><child link="laser"/>
    <origin xyz="0 0 0.21" rpy="0 0 0"/></joint>
  <joint name="camera_joint" type="fixed"><parent link="base_link"/><child link="camera_link"/>
    <origin xyz="0.15 0 0.17"/></joint>
  <joint name="camera_optical_joint" type="fixed"><parent link="camera_link"/><child link="camera_optical_frame"/>
    <origin rpy="-1.5707963267948966 0 -1.5707963267948966"/></joint>
  <joint name="connector_joint" type="fixed"><parent link="base_link"/><child link="connector_link"/>
    <origin xyz="{connector}"/></joint>
</robot>"""


def test_the_package_urdf_gives_leelas_sizes_and_mounts():
    g = load_robot_geometry()
    assert os.path.samefile(default_urdf_file(), os.path.join(CONFIG, "leela.urdf"))
    assert g.connector_x == pytest.approx(0.18)
    assert g.footprint == pytest.approx((-0.18, 0.18, -0.14, 0.14))     # 36 x 28 cm (SPEC 1)
    assert (g.length, g.width) == pytest.approx((0.36, 0.28))
    assert g.height == pytest.approx(0.19)
    assert g.radius == pytest.approx(math.hypot(0.18, 0.14))
    assert g.base_T_camera.translation == pytest.approx([0.15, 0.0, 0.17])
    # The optical frame looks forward (z along base x), x to the right (-y), y down (-z).
    assert g.base_T_camera.rotation @ np.array([0, 0, 1.0]) == pytest.approx([1.0, 0, 0], abs=1e-12)
    assert g.base_T_camera.rotation @ np.array([1.0, 0, 0]) == pytest.approx([0, -1.0, 0], abs=1e-12)
    assert g.base_T_laser.translation == pytest.approx([0.0, 0.0, 0.21])
    assert load_robot_geometry() is g                                    # read once


def test_every_consumer_of_the_connector_offset_reads_the_urdf():
    x = load_robot_geometry().connector_x
    assert DockingParams().robot_connector_x == x          # the docking core (mating point)
    assert WorldParams().robot_connector_x == x            # the simulator's contact
    assert TestingParams().robot_connector_x == x          # the test loop's alignment at contact
    with pytest.raises(ConfigError, match="leela_docking_testing/robot_connector_x': is no longer"):
        dataclass_from_params(TestingParams, {"robot_connector_x": 0.18}, "leela_docking_testing/",
                              TESTING_CHECKS, TESTING_MOVED)


def test_a_changed_urdf_changes_the_geometry():
    g = robot_geometry_from_urdf(urdf(connector="0.21 0.01 0.05"))
    assert g.connector_x == pytest.approx(0.21)
    assert DockingParams.from_params({}, robot=g).robot_connector_x == pytest.approx(0.21)
    # A collision box is the footprint when there is one; an offset box is placed by its origin.
    body = ('<visual><geometry><box size="1 1 1"/></geometry></visual>'
            '<collision><origin xyz="0.02 0 0.1" rpy="0 0 1.5707963267948966"/>'
            '<geometry><box size="0.4 0.3 0.2"/></geometry></collision>')
    g = robot_geometry_from_urdf(urdf(body=body))
    assert g.footprint == pytest.approx((0.02 - 0.15, 0.02 + 0.15, -0.2, 0.2))
    assert g.height == pytest.approx(0.2)


@pytest.mark.parametrize("text, match", [
    (urdf(connector="-0.1 0 0"), "ahead of"),
    (urdf(body=""), "no box"),
    (urdf(body='<visual><geometry><box size="0.3 0"/></geometry></visual>'), "box size"),
    (urdf().replace("connector_link", "plates"), "no chain of joints from 'base_link' to 'connector_link'"),
    ("<robot", "not XML"),
])
def test_a_urdf_without_what_the_geometry_needs_is_refused(text, match):
    with pytest.raises(ValueError, match=match):
        robot_geometry_from_urdf(text)


def test_frame_transform_composes_the_chain():
    t = frame_transform(urdf(), "base_link", "camera_optical_frame")
    assert t.apply([0, 0, 1.0]) == pytest.approx([1.15, 0.0, 0.17])


def test_move_bases_footprint_is_the_urdfs_body():
    yaml = pytest.importorskip("yaml")
    with open(os.path.join(CONFIG, "navigation", "costmap_common.yaml")) as f:
        points = np.array(yaml.safe_load(f)["footprint"])
    x0, x1, y0, y1 = load_robot_geometry().footprint
    assert (points[:, 0].min(), points[:, 0].max(), points[:, 1].min(), points[:, 1].max()) == \
        pytest.approx((x0, x1, y0, y1))
