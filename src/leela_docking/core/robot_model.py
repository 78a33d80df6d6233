"""Leela's geometry, read from its URDF (config/leela.urdf): the one home of the robot's sizes.

The core (the mating point: ``DockingParams.robot_connector_x``), the simulator (contact, the
lidar's mount), the test loop (alignment at contact) and the verifier read these numbers here, so
a changed URDF changes them all. Nodes read the URDF from the ``/robot_description`` parameter
when it is set (``ros.params.load_robot_geometry_param``), else the package's file.

``RobotGeometry`` (metres, base_link frame: REP-103, x forward, z up, origin at the centre of the
footprint on the floor):

- ``connector_x``: the contact plates ahead of base_link, ``connector_joint``'s x (the chain from
  base_link to ``connector_link``);
- ``footprint``: (x_min, x_max, y_min, y_max) of the body's box, base_link's collision box, or its
  visual box when it has no collision element; ``height`` its top;
- ``base_T_camera``: ``camera_optical_frame`` in base_link (REP-103 optical axes: z forward);
- ``base_T_laser``: ``laser`` in base_link.

Pure Python (xml.etree, numpy), no rospy.
"""
from __future__ import annotations

import functools
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from typing import Dict, Optional, Tuple

import numpy as np

from .config import package_file
from .geometry import Transform3D

BASE_FRAME = "base_link"
CAMERA_FRAME = "camera_optical_frame"
LASER_FRAME = "laser"
CONNECTOR_FRAME = "connector_link"

# What a parameter that used to hold the connector offset is told (config.reject_moved).
CONNECTOR_X_HOME = ("the robot's contact plates are connector_joint's x in the URDF "
                    "(/robot_description, else config/leela.urdf)")
FOOTPRINT_HOME = ("the robot's footprint is base_link's box in the URDF "
                  "(/robot_description, else config/leela.urdf)")
TURN_RADIUS_HOME = ("the robot's turning circle is the farthest corner of base_link's box in the URDF "
                    "(/robot_description, else config/leela.urdf)")


def default_urdf_file() -> str:
    """config/leela.urdf of the package."""
    return package_file("config", "leela.urdf")


def rotation_from_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF's fixed-axis roll, pitch, yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch),
                              math.cos(yaw), math.sin(yaw))
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _origin(element, what: str) -> Transform3D:
    """The transform of an ``<origin xyz rpy>`` child of ``element`` (identity without one)."""
    origin = element.find("origin")
    try:
        xyz = [float(v) for v in (origin.get("xyz", "0 0 0") if origin is not None else "0 0 0").split()]
        rpy = [float(v) for v in (origin.get("rpy", "0 0 0") if origin is not None else "0 0 0").split()]
    except ValueError:
        raise ValueError(f"{what}: origin xyz and rpy must be numbers")
    if len(xyz) != 3 or len(rpy) != 3:
        raise ValueError(f"{what}: origin needs 3 values in xyz and rpy")
    return Transform3D(rotation_from_rpy(*rpy), np.array(xyz))


def _parse(urdf_xml: str):
    try:
        return ET.fromstring(urdf_xml)
    except ET.ParseError as error:
        raise ValueError(f"robot_description is not XML: {error}")


def _joints(root) -> Dict[str, Tuple[str, Transform3D]]:
    """child link -> (parent link, parent_T_child at the joint's origin)."""
    parent_of = {}
    for joint in root.iter("joint"):
        parent, child = joint.find("parent"), joint.find("child")
        if parent is None or child is None:
            continue
        parent_of[child.get("link")] = (parent.get("link"),
                                        _origin(joint, f"joint '{joint.get('name')}'"))
    return parent_of


def _chain(parent_of, parent_frame: str, child_frame: str) -> Transform3D:
    chain = Transform3D.identity()
    link = child_frame
    for _ in range(len(parent_of) + 1):
        if link == parent_frame:
            return chain
        if link not in parent_of:
            raise ValueError(f"no chain of joints from '{parent_frame}' to '{child_frame}' "
                             f"in robot_description (stuck at '{link}')")
        parent, t = parent_of[link]
        chain = t.compose(chain)
        link = parent
    raise ValueError("robot_description has a loop of joints")


def frame_transform(urdf_xml: str, parent_frame: str, child_frame: str) -> Transform3D:
    """parent_T_child from the joints of a URDF (the chain of joints from ``parent_frame`` down
    to ``child_frame``, each at its origin: movable joints are taken at position 0).
    ValueError when the text is not a URDF or the chain does not exist."""
    return _chain(_joints(_parse(urdf_xml)), parent_frame, child_frame)


def _body_box(root, base_frame: str) -> Tuple[float, float, float, float, float]:
    """(x_min, x_max, y_min, y_max, z_max) of base_frame's box (collision, else visual)."""
    link = next((lk for lk in root.iter("link") if lk.get("name") == base_frame), None)
    if link is None:
        raise ValueError(f"robot_description has no link '{base_frame}'")
    for kind in ("collision", "visual"):
        for element in link.findall(kind):
            box = element.find("geometry/box")
            if box is None:
                continue
            try:
                size = [float(v) for v in box.get("size", "").split()]
            except ValueError:
                size = []
            if len(size) != 3 or not all(v > 0 and math.isfinite(v) for v in size):
                raise ValueError(f"link '{base_frame}': the {kind} box size must be 3 numbers > 0")
            t = _origin(element, f"link '{base_frame}' {kind}")
            half = np.array(size) / 2.0
            corners = np.array([t.apply(half * [sx, sy, sz]) for sx in (-1, 1) for sy in (-1, 1)
                                for sz in (-1, 1)])
            lo, hi = corners.min(axis=0), corners.max(axis=0)
            return float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1]), float(hi[2])
    raise ValueError(f"link '{base_frame}' has no box (collision or visual): the footprint is unknown")


@dataclass(frozen=True)
class RobotGeometry:
    """The robot's sizes and mounts in base_link (m; see the module docstring)."""

    connector_x: float                              # contact plates ahead of base_link
    footprint: Tuple[float, float, float, float]    # (x_min, x_max, y_min, y_max) of the body
    height: float                                   # top of the body above the floor
    base_T_camera: Transform3D                      # camera_optical_frame in base_link
    base_T_laser: Transform3D                       # laser in base_link
    base_T_connector: Transform3D                   # connector_link in base_link

    @property
    def length(self) -> float:
        return self.footprint[1] - self.footprint[0]

    @property
    def width(self) -> float:
        return self.footprint[3] - self.footprint[2]

    @property
    def radius(self) -> float:
        """The farthest corner of the footprint from base_link: the circle it turns in place in."""
        x0, x1, y0, y1 = self.footprint
        return max(math.hypot(x, y) for x in (x0, x1) for y in (y0, y1))


def robot_geometry_from_urdf(urdf_xml: str, base_frame: str = BASE_FRAME,
                             camera_frame: str = CAMERA_FRAME, laser_frame: str = LASER_FRAME,
                             connector_frame: str = CONNECTOR_FRAME) -> RobotGeometry:
    """The robot's geometry from the text of its URDF; ValueError naming what is missing."""
    root = _parse(urdf_xml)
    joints = _joints(root)
    connector = _chain(joints, base_frame, connector_frame)
    connector_x = float(connector.translation[0])
    if not connector_x > 0:
        raise ValueError(f"'{connector_frame}' must be ahead of '{base_frame}' (x > 0), "
                         f"got x = {connector_x}")
    x0, x1, y0, y1, top = _body_box(root, base_frame)
    return RobotGeometry(connector_x, (x0, x1, y0, y1), top,
                         _chain(joints, base_frame, camera_frame),
                         _chain(joints, base_frame, laser_frame), connector)


@functools.lru_cache(maxsize=4)
def _load(path: str) -> RobotGeometry:
    with open(path) as f:
        return robot_geometry_from_urdf(f.read())


def load_robot_geometry(urdf_path: Optional[str] = None) -> RobotGeometry:
    """The geometry of the URDF file ``urdf_path`` (default: the package's config/leela.urdf).
    Read once per path."""
    return _load(urdf_path or default_urdf_file())


def default_turn_radius() -> float:
    """radius of the package's URDF: the default of ``robot_turn_radius``."""
    return load_robot_geometry().radius


def default_footprint() -> Tuple[float, float, float, float]:
    """footprint of the package's URDF: the default of every ``robot_footprint`` field."""
    return load_robot_geometry().footprint


def default_connector_x() -> float:
    """connector_x of the package's URDF: the default of every ``robot_connector_x`` field."""
    return load_robot_geometry().connector_x
