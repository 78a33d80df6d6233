"""Run-time lidar obstacles from rviz markers (leela_simulator's ``simulator/obstacles``).

A marker named ``ns/id`` with the action ADD (MODIFY is the same number; so is every action but
DELETE and DELETEALL) places an obstacle that every robot's lidar sees: a CUBE (its pose,
scale.x along its x, scale.y along its y), a CYLINDER (at its position, scale.x the diameter) or
a LINE_STRIP (its points in its pose: a wall). DELETE removes it, DELETEALL removes every
run-time obstacle (the robots' bodies stay). Its frame is the map (``frame_id`` the map frame or
empty) or a robot's base frame: placed once from that robot's ground truth, then fixed in the map.

Plain values in (``ObstacleMarker``: the message's fields), segments out: map, metres. No rospy.

The cameras see the same obstacles with a height (``marker_prisms``: from the floor to scale.z,
``DEFAULT_HEIGHT`` when it is 0) and the other robots' bodies: leela_simulator publishes them
all on ``simulator/bodies`` (visualization_msgs/MarkerArray, in the map: each robot's footprint
box as a CUBE of its height in the namespace ``ROBOT_PREFIX`` + its base frame, every run-time
obstacle as it was placed), which fake_marker and camera_renderer turn into their occluders
(``body_prisms``, leaving out their own robot).
"""
from __future__ import annotations

from typing import Dict, Iterable, List, Mapping, NamedTuple, Sequence, Tuple

import numpy as np

from ..core.geometry import Pose2D
from .lidar import box_segments, circle_segments, polyline_segments
from .occlusion import Prism, box_prism, cylinder_prism, segment_prisms

DEFAULT_HEIGHT = 1.0      # m, the height the cameras give an obstacle marker whose scale.z is 0
ROBOT_PREFIX = "robot/"   # the namespace of a robot's body on simulator/bodies, before its base frame

# visualization_msgs/Marker's numbers (test_ros_sim_obstacles checks them against the message).
CUBE, CYLINDER, LINE_STRIP = 1, 3, 4
ADD, DELETE, DELETEALL = 0, 2, 3      # ADD is also MODIFY


class ObstacleMarker(NamedTuple):
    """The fields of a visualization_msgs/Marker that make a run-time obstacle."""

    ns: str
    id: int
    action: int                                   # ADD (MODIFY), DELETE or DELETEALL
    frame_id: str = ""                            # the map frame, "" or a robot's base frame
    type: int = CUBE                              # CUBE, CYLINDER or LINE_STRIP
    pose: Pose2D = Pose2D()                       # in frame_id: position (m), orientation's yaw (rad)
    scale_x: float = 0.0                          # m
    scale_y: float = 0.0                          # m
    points: Sequence[Tuple[float, float]] = ()    # LINE_STRIP: x, y (m) in ``pose``
    scale_z: float = 0.0                          # m, its height (the cameras'; 0: DEFAULT_HEIGHT)

    @property
    def name(self) -> str:
        return f"{self.ns}/{self.id}"


def marker_pose(frame_id: str, pose: Pose2D, map_frame: str,
                base_poses: Mapping[str, Pose2D]) -> Pose2D:
    """``pose``, given in ``frame_id``, in the map: ``base_poses`` maps each robot's base frame
    to its pose in the map. ValueError for any other frame."""
    frame = frame_id.lstrip("/")
    if frame in ("", map_frame):
        return pose
    if frame in base_poses:
        return base_poses[frame].compose(pose)
    raise ValueError(f"frame_id '{frame}' is neither {map_frame} nor a robot's base frame "
                     f"{sorted(base_poses)}")


def marker_segments(shape: int, pose: Pose2D, scale_x: float, scale_y: float,
                    points: Sequence[Tuple[float, float]]) -> np.ndarray:
    """The sides (k, 4) [x1, y1, x2, y2] (map, m) of a marker's obstacle at ``pose`` (map).
    ValueError for a shape that makes none, or geometry that is not finite."""
    if shape == CUBE and scale_x > 0 and scale_y > 0:
        segments = box_segments(pose, scale_x, scale_y)
    elif shape == CYLINDER and scale_x > 0:
        segments = circle_segments(pose.x, pose.y, scale_x / 2.0)
    elif shape == LINE_STRIP and len(points) >= 2:
        segments = polyline_segments([pose.transform_point(x, y) for x, y in points])
    else:
        raise ValueError("needs a CUBE (scale.x, scale.y > 0), a CYLINDER (scale.x > 0) or a "
                         "LINE_STRIP of >= 2 points")
    if not np.all(np.isfinite(segments)):
        raise ValueError("non-finite geometry")
    return segments


def apply_marker(fleet, marker: ObstacleMarker, map_frame: str, base_frames: Mapping[str, str]) -> str:
    """Apply ``marker`` to the run-time obstacles of ``fleet`` (a ``sim.fleet.Fleet``);
    ``base_frames`` maps each robot's base frame to its name in the fleet. Returns what was done;
    ValueError says what was ignored and why (both for the log)."""
    name = marker.name
    if marker.action == DELETEALL:
        fleet.clear_obstacles()
        return "all run-time obstacles removed"
    if marker.action == DELETE:
        try:
            found = fleet.remove_obstacle(name)
        except ValueError as error:
            raise ValueError(f"obstacle {name}: {error}") from None
        return f"obstacle {name} {'removed' if found else 'not found (nothing removed)'}"
    try:
        base_poses = {frame: fleet.robots[robot].truth for frame, robot in base_frames.items()}
        pose = marker_pose(marker.frame_id, marker.pose, map_frame, base_poses)
        segments = marker_segments(marker.type, pose, marker.scale_x, marker.scale_y, marker.points)
        fleet.set_obstacle(name, segments)
    except ValueError as error:
        raise ValueError(f"obstacle {name} ignored: {error}") from None
    return f"obstacle {name} placed at x={pose.x:.3f} y={pose.y:.3f} (map), {len(segments)} sides"


def marker_prisms(marker: ObstacleMarker, pose: Pose2D) -> List[Prism]:
    """The body the cameras see of ``marker`` placed at ``pose`` (map): a box, a cylinder or a
    wall per LINE_STRIP segment, from the floor to ``scale_z`` (``DEFAULT_HEIGHT`` when 0).
    ValueError for a shape that makes none (as ``marker_segments``)."""
    height = marker.scale_z if marker.scale_z > 0 else DEFAULT_HEIGHT
    if marker.type == CUBE and marker.scale_x > 0 and marker.scale_y > 0:
        hx, hy = marker.scale_x / 2.0, marker.scale_y / 2.0
        return [box_prism(pose, -hx, hx, -hy, hy, 0.0, height)]
    if marker.type == CYLINDER and marker.scale_x > 0:
        return [cylinder_prism(pose.x, pose.y, marker.scale_x / 2.0, height)]
    return segment_prisms(marker_segments(marker.type, pose, marker.scale_x, marker.scale_y, marker.points),
                          height)


def robot_marker(base_frame: str, pose: Pose2D, footprint: Tuple[float, float, float, float],
                 height: float) -> ObstacleMarker:
    """A robot's body for simulator/bodies: its footprint box (x_min, x_max, y_min, y_max in
    base_link, m) at ``pose`` (map_T_base) as a CUBE ``height`` tall, named by ``base_frame``."""
    x0, x1, y0, y1 = footprint
    centre = pose.compose(Pose2D((x0 + x1) / 2.0, (y0 + y1) / 2.0, 0.0))
    return ObstacleMarker(ROBOT_PREFIX + base_frame.lstrip("/"), 0, ADD, "", CUBE, centre, x1 - x0, y1 - y0,
                          (), height)


def body_prisms(markers: Iterable[ObstacleMarker], own_base_frame: str = "") -> Dict[str, List[Prism]]:
    """Marker name -> prisms of the bodies on simulator/bodies (poses in the map), leaving out
    the robot whose base frame is ``own_base_frame`` and markers that make no body."""
    own = ROBOT_PREFIX + own_base_frame.lstrip("/")
    out = {}
    for marker in markers:
        if marker.action == ADD and marker.ns != own:
            try:
                out[marker.name] = marker_prisms(marker, marker.pose)
            except ValueError:
                continue
    return out


def track_marker(placed: Dict[str, ObstacleMarker], marker: ObstacleMarker, map_frame: str,
                 base_poses: Mapping[str, Pose2D]) -> None:
    """Keep ``placed`` (name -> the marker placed in the map, ``frame_id`` "") what the run-time
    obstacles are after ``marker`` (applied as ``apply_marker`` does; one it ignores changes
    nothing): for simulator/bodies."""
    if marker.action == DELETEALL:
        placed.clear()
    elif marker.action == DELETE:
        placed.pop(marker.name, None)
    else:
        try:
            pose = marker_pose(marker.frame_id, marker.pose, map_frame, base_poses)
            marker_segments(marker.type, pose, marker.scale_x, marker.scale_y, marker.points)
        except ValueError:
            return
        placed[marker.name] = marker._replace(frame_id="", pose=pose, action=ADD)
