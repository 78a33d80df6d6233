"""Where the camera stands in the measurements (numpy only).

The station sits at the map origin with yaw 0, so the map frame is the station frame (x out of
the face, y to a viewer's right, z up) and the truth ``camera_T_station`` is simply
``station_T_camera.inverse()``. The camera is level (the thesis' fixture, Fig 6.3: camera and
markers at one height, alpha = beta = 0 for Figs 6.7 and 6.8).
"""
from __future__ import annotations

import dataclasses
import math
from typing import Optional

import numpy as np

from ..core.geometry import Pose2D, Transform3D
from ..core.station import Station, StationMarker


def at_origin(station: Station) -> Station:
    """``station`` moved to the map origin (yaw 0)."""
    return dataclasses.replace(station, pose=Pose2D(0.0, 0.0, 0.0))


def scaled(station: Station, marker_size: float) -> Station:
    """``station`` with markers of side ``marker_size`` (m), their spacing scaled alike (the
    layout keeps its proportions: 50 mm markers 0.10 m apart become 100 mm markers 0.20 m
    apart), centres at the same height."""
    k = marker_size / station.marker_size
    centre = station.centre_marker
    markers = tuple(StationMarker(m.id, centre.y + k * (m.y - centre.y), m.z) for m in station.markers)
    return dataclasses.replace(station, marker_size=marker_size, markers=markers)


def centre_only(station: Station) -> Station:
    """The same station with its centre marker only (what a single-marker detector knows)."""
    return dataclasses.replace(station, name=station.name + "_centre", markers=(station.centre_marker,))


def level_camera(position, heading: float) -> Transform3D:
    """station_T_camera (optical frame) of a level camera at ``position`` (station frame, m)
    looking along ``heading`` (rad, about z from the station's x axis)."""
    z = np.array([math.cos(heading), math.sin(heading), 0.0])    # optical z: forward
    x = np.array([math.sin(heading), -math.cos(heading), 0.0])   # optical x: right
    y = np.cross(z, x)                                           # optical y: down
    return Transform3D(np.column_stack([x, y, z]), np.asarray(position, dtype=float))


def camera_view(station: Station, distance: float, bearing_deg: float = 0.0, yaw_offset_deg: float = 0.0,
                height: Optional[float] = None, jitter: float = 0.0, jitter_yaw_deg: float = 0.0,
                rng: Optional[np.random.Generator] = None) -> Transform3D:
    """station_T_camera: a level camera ``distance`` m from the centre marker's centre, on the
    ray ``bearing_deg`` off the face normal (positive toward station +y), at the marker's height
    unless ``height`` (m) is given, looking at the centre marker and then turned by
    ``yaw_offset_deg`` to the left. ``jitter`` (m) and ``jitter_yaw_deg``: uniform random
    offsets of each position coordinate and of the heading (the fixture's placement error)."""
    c = station.centre_marker
    target = np.array([0.0, c.y, c.z])
    b = math.radians(bearing_deg)
    pos = target + np.array([distance * math.cos(b), distance * math.sin(b), 0.0])
    if height is not None:
        pos[2] = height
    yaw = math.radians(yaw_offset_deg)
    if rng is not None and (jitter > 0 or jitter_yaw_deg > 0):
        pos = pos + rng.uniform(-jitter, jitter, 3)
        yaw += math.radians(rng.uniform(-jitter_yaw_deg, jitter_yaw_deg))
    heading = math.atan2(target[1] - pos[1], target[0] - pos[0]) + yaw
    return level_camera(pos, heading)


def turned(station_T_camera: Transform3D, angle: float) -> Transform3D:
    """The same camera turned by ``angle`` (rad) to the left about the vertical through it."""
    c, s = math.cos(angle), math.sin(angle)
    rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return Transform3D(rz @ np.asarray(station_T_camera.rotation), np.asarray(station_T_camera.translation))


def triangle_wave(t: float, speed: float, amplitude: float, phase: float = 0.0):
    """Angle (rad) and direction (+1/-1) at time ``t`` (s) of a sweep back and forth between
    -amplitude and +amplitude (rad) at constant ``speed`` (rad/s), starting at ``phase`` (0..1
    of a period) - the thesis' stepper-motor fixture (Fig 6.9) without its slow turn-arounds."""
    if speed <= 0 or amplitude <= 0:
        return 0.0, 1
    period = 4.0 * amplitude / speed
    u = ((t / period) + phase) % 1.0
    if u < 0.5:
        return -amplitude + 4.0 * amplitude * u, 1
    return amplitude - 4.0 * amplitude * (u - 0.5), -1
