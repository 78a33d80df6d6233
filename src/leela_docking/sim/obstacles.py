"""Run-time lidar obstacles from rviz markers (leela_simulator's ``simulator/obstacles``).

A marker named ``ns/id`` with the action ADD (MODIFY is the same number; so is every action but
DELETE and DELETEALL) places an obstacle that every robot's lidar sees: a CUBE (its pose,
scale.x along its x, scale.y along its y), a CYLINDER (at its position, scale.x the diameter) or
a LINE_STRIP (its points in its pose: a wall). DELETE removes it, DELETEALL removes every
run-time obstacle (the robots' bodies stay). Its frame is the map (``frame_id`` the map frame or
empty) or a robot's base frame: placed once from that robot's ground truth, then fixed in the map.

Plain values in (``ObstacleMarker``: the message's fields), segments out: map, metres. No rospy.
"""
from __future__ import annotations

from typing import Mapping, NamedTuple, Sequence, Tuple

import numpy as np

from ..geometry import Pose2D
from .lidar import box_segments, circle_segments, polyline_segments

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
