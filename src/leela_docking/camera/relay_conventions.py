"""The frame conventions of the marker detectors people run on ROS Noetic, and the checks a
detection passes before the relays (nodes/apriltag_relay, nodes/fiducial_relay) put it on
ar_pose_marker. No rospy here: the message code is ``leela_docking.ros.detector_relays``.

Our marker frame (msg/ArMarker.msg, OpenCV's ArUco frame): origin at the marker centre, x right
and y up as seen by a viewer facing the marker, z out of the face toward the viewer; the pose is
in the camera optical frame (x right, y down, z ahead). Both detectors use the same frame:

- apriltag_ros 3.x (``TagDetector::detectTags``, src/common_functions.cpp): "tag frame: looking
  straight at the tag (oriented correctly), x is right, y is up and z is towards you (out of the
  tag)", camera frame x right, y down, z ahead; "oriented correctly" is the AprilTag library's
  own images.
- aruco_detect (``getSingleMarkerObjectPoints``, aruco_detect.cpp): corners (-L/2, L/2, 0),
  (L/2, L/2, 0), (L/2, -L/2, 0), (-L/2, -L/2, 0) in OpenCV's corner order, "Z pointing out";
  OpenCV's images.

What differs is the picture the frame is attached to: OpenCV's DICT_APRILTAG_* bit patterns are
the official AprilTag images turned by 180 deg (changed for OpenCV 5; the 4.11 and 5.1 wheels
pinned here still draw them turned), and leela_docking.tools.marker_sheet prints OpenCV's. A detector that
knows the other picture reports the
marker frame turned by 180 deg about its normal (z); ``detector_T_marker`` undoes that.
"""
from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass
from typing import Iterable, List, NamedTuple, Optional, Sequence, Tuple

import numpy as np

from ..core.config import in_range, non_negative, positive
from ..core.geometry import Transform3D, is_finite

# A rotation by 180 deg about the marker normal (self-inverse).
TURN_ABOUT_NORMAL = Transform3D(np.diag([-1.0, -1.0, 1.0]), np.zeros(3))
IDENTITY = Transform3D.identity()

# Which AprilTag pictures each detector attaches its frame to (ArUco families have only OpenCV's).
APRILTAG_ROS_OFFICIAL_IMAGES = True      # the AprilTag library's own images
ARUCO_DETECT_OFFICIAL_IMAGES = False     # OpenCV 4's (Noetic ships OpenCV 4.2)

# A quaternion whose norm is further than this from 1 is no rotation (garbage, not rounding).
QUATERNION_NORM_TOLERANCE = 0.01


# -- parameters ------------------------------------------------------------------------------
@dataclass
class AprilTagRelayParams:
    """Topics, frames and checks of nodes/apriltag_relay (its private namespace): apriltag_ros's
    detections to ar_pose_marker. The defaults are written to config/detector_relays.yaml from
    here (``leela_docking.params.config_files``)."""

    # stations_file: set by the launch file (default: this package's config/stations.yaml)
    # Topics are relative: under a robot's namespace (robot:=leela2) they are /leela2/...
    input_topic: str = "tag_detections"      # apriltag_ros/AprilTagDetectionArray
                                             #   (apriltag_ros_continuous_node)
    output_topic: str = "ar_pose_marker"     # leela_docking/ArMarkers, what leela_docking_core reads
    camera_frame: str = ""                   # frame_id of the output; "" = the detection's own (the
                                             #   image's; else put under the robot's tf_prefix)
    # The marker sheet (leela_docking.tools.marker_sheet) prints OpenCV's images, which are the official
    # AprilTag images turned by 180 deg: apriltag_ros then reports every tag turned by 180 deg
    # about its normal, undone here. True for tags printed from the AprilTag library's images.
    official_apriltag_images: bool = False   # markers printed from the AprilTag library's images
    # apriltag_ros scales each pose by the size its standalone_tags give the id; a size other
    # than the station's (config/stations.yaml: marker_size) scales the distance as wrongly.
    size_tolerance: float = 0.001            # m, a tag size further from its station's is dropped
    max_view_angle_deg: float = 85.0         # deg, a marker face turned further from the camera
                                             #   (normal vs line of sight) is dropped: no detector
                                             #   reads one, a wrong frame convention gives ~180
    warn_period: float = 5.0                 # s, a repeated warning (dropped detections) at most this often


@dataclass
class FiducialRelayParams:
    """Topics, frames and checks of nodes/fiducial_relay (its private namespace): aruco_detect's
    fiducial_transforms to ar_pose_marker. The defaults are written to
    config/detector_relays.yaml from here (``leela_docking.params.config_files``)."""

    # stations_file: set by the launch file (default: this package's config/stations.yaml)
    # Topics are relative: under a robot's namespace (robot:=leela2) they are /leela2/...
    input_topic: str = "fiducial_transforms"  # fiducial_msgs/FiducialTransformArray (aruco_detect)
    output_topic: str = "ar_pose_marker"     # leela_docking/ArMarkers, what leela_docking_core reads
    camera_frame: str = ""                   # frame_id of the output; "" = the message's (aruco_detect:
                                             #   the camera_info's; else put under the robot's tf_prefix)
    # aruco_detect detects with OpenCV, whose AprilTag images the marker sheet prints. True for
    # AprilTag-family markers printed from the AprilTag library's images (turned by 180 deg).
    official_apriltag_images: bool = False   # markers printed from the AprilTag library's images
    # The message carries no size: aruco_detect's own parameter is checked at start against every
    # station's marker_size (a different size scales every distance); "" = not checked.
    fiducial_len_param: str = "aruco_detect/fiducial_len"  # m, aruco_detect's marker side
    size_tolerance: float = 0.001            # m, a fiducial_len further from a station's stops the node
    max_reprojection_error: float = 2.0      # px RMS, confidence 0 here, 100 at 0 (aruco_detect's
                                             #   image_error is its square)
    max_view_angle_deg: float = 85.0         # deg, a marker face turned further from the camera
                                             #   (normal vs line of sight) is dropped: no detector
                                             #   reads one, a wrong frame convention gives ~180
    warn_period: float = 5.0                 # s, a repeated warning (dropped detections) at most this often


_COMMON_CHECKS = {
    "size_tolerance": non_negative,
    "max_view_angle_deg": in_range(0, 90, low_open=True, note="deg"),
    "warn_period": positive,
}
APRILTAG_RELAY_CHECKS = dict(_COMMON_CHECKS)
FIDUCIAL_RELAY_CHECKS = dict(_COMMON_CHECKS, max_reprojection_error=positive)


# -- conventions -----------------------------------------------------------------------------
def detector_T_marker(detector_official_images: bool, printed_official_images: bool,
                      apriltag_family: bool = True) -> Transform3D:
    """Our marker frame in the frame a detector reports: turned by 180 deg about the normal when
    the detector's AprilTag pictures are not the printed ones (ArUco families: always the same)."""
    if apriltag_family and detector_official_images != printed_official_images:
        return TURN_ABOUT_NORMAL
    return IDENTITY


def is_apriltag_family(dictionary: str) -> bool:
    """A cv2.aruco dictionary name of an AprilTag family (DICT_APRILTAG_36h11, ...)."""
    return dictionary.upper().startswith("DICT_APRILTAG")


def marker_pose(camera_T_detected: Transform3D, turn: Transform3D) -> Transform3D:
    """camera_T_marker (our convention) from the pose a detector reported and ``detector_T_marker``."""
    return camera_T_detected.compose(turn)


def detected_pose(camera_T_marker: Transform3D, turn: Transform3D) -> Transform3D:
    """The pose a detector reports for ``camera_T_marker`` (the inverse of ``marker_pose``)."""
    return camera_T_marker.compose(turn.inverse())


def confidence_from_image_error(image_error: float, max_reprojection_error: float) -> int:
    """0..100 from aruco_detect's image_error (mean squared reprojection error, px^2): 100 at 0,
    0 at ``max_reprojection_error`` px RMS and beyond (as nodes/marker_detector's); 0 when unknown."""
    if not is_finite(image_error) or image_error < 0.0:
        return 0
    rms = math.sqrt(image_error)
    return int(round(100.0 * max(0.0, 1.0 - rms / max_reprojection_error)))


def check_detector_size(size: float, stations: Iterable, tolerance: float) -> Optional[str]:
    """What is wrong with a detector's one marker size (m) for ``stations``, or None."""
    if isinstance(size, bool) or not isinstance(size, (int, float)) or not is_finite(size) or size <= 0:
        return f"must be a marker side in m (> 0), got {size!r}"
    wrong = [f"{s.name} ({s.marker_size:g} m)" for s in stations if abs(size - s.marker_size) > tolerance]
    if wrong:
        return (f"{size:g} m differs from the marker_size of station(s) {', '.join(wrong)} by more "
                f"than {tolerance:g} m: every distance would be scaled by the ratio")
    return None


# -- one frame of detections -----------------------------------------------------------------
class RawDetection(NamedTuple):
    """One detection as a detector reported it, message types left behind."""

    ids: Tuple[int, ...]                     # apriltag_ros: id[] (several: a bundle); aruco_detect: 1
    sizes: Optional[Tuple[float, ...]]       # m per id; None when the detector does not say
    translation: Tuple[float, float, float]  # m, marker origin in the camera optical frame
    quaternion: Tuple[float, float, float, float]  # x, y, z, w of the reported marker frame
    frame_id: str                            # the camera frame ("" = unknown)
    confidence: int = 0                      # 0..100 (ArMarker.confidence)


class RelayedMarker(NamedTuple):
    marker_id: int
    frame_id: str
    camera_T_marker: Transform3D             # our convention
    confidence: int


class Problem(NamedTuple):
    reason: str                              # a name for counting ("bad_pose")
    text: str                                # what was dropped and why


class RelayRules(NamedTuple):
    """What ``relay_frame`` checks and converts with (from a relay's parameters)."""

    detector_official_images: bool
    printed_official_images: bool
    size_tolerance: float = 0.001            # m
    max_view_angle: float = math.radians(85.0)  # rad
    camera_frame: str = ""                   # "" = each detection's frame_id

    def turn(self, station) -> Transform3D:
        return detector_T_marker(self.detector_official_images, self.printed_official_images,
                                 is_apriltag_family(station.dictionary))


class FrameResult(NamedTuple):
    markers: List[RelayedMarker]
    problems: List[Problem]


def _check(d: RawDetection, stations, rules: RelayRules):
    """(RelayedMarker, None) or (None, Problem) for one detection."""
    ids = tuple(d.ids)
    if not ids:
        return None, Problem("empty_id", "a detection with an empty id list")
    if len(ids) > 1:
        return None, Problem("bundle", f"tag bundle {list(ids)}: only single tags are relayed "
                                       "(list the station's tags as standalone_tags)")
    marker_id = int(ids[0])
    if marker_id < 0:
        return None, Problem("negative_id", f"marker id {marker_id} (ids are >= 0)")
    size = None
    if d.sizes is not None:
        sizes = tuple(d.sizes)
        if len(sizes) != 1 or not is_finite(sizes[0]) or sizes[0] <= 0.0:
            return None, Problem("bad_size", f"marker {marker_id}: size {list(sizes)} is not one side in m")
        size = sizes[0]
    station = stations.by_marker_id(marker_id)
    if station is None:
        return None, Problem("unknown_id", f"marker {marker_id}: of no station (stations_file)")
    if size is not None and abs(size - station.marker_size) > rules.size_tolerance:
        return None, Problem("size_mismatch",
                             f"marker {marker_id}: the detector's size {size:g} m is not station "
                             f"{station.name}'s marker_size {station.marker_size:g} m (+-{rules.size_tolerance:g})")
    t, q = tuple(d.translation), tuple(d.quaternion)
    if len(t) != 3 or len(q) != 4 or not is_finite(*t) or not is_finite(*q):
        return None, Problem("bad_pose", f"marker {marker_id}: non-finite pose {t} {q}")
    norm = math.sqrt(sum(c * c for c in q))
    if abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
        return None, Problem("bad_pose", f"marker {marker_id}: quaternion {q} of norm {norm:.3f} is no rotation")
    frame = rules.camera_frame or d.frame_id
    if not frame:
        return None, Problem("no_frame", f"marker {marker_id}: no frame_id (set ~camera_frame)")
    if not t[2] > 0.0:
        return None, Problem("behind_camera", f"marker {marker_id}: z = {t[2]:.3f} m, not in front of the camera")
    camera_T_marker = marker_pose(Transform3D.from_quaternion(t, q), rules.turn(station))
    normal = camera_T_marker.rotation[:, 2]
    to_camera = -np.asarray(t, dtype=float) / np.linalg.norm(t)
    angle = math.acos(max(-1.0, min(1.0, float(normal @ to_camera))))
    if angle > rules.max_view_angle:
        return None, Problem("facing_away",
                             f"marker {marker_id}: its face is turned {math.degrees(angle):.0f} deg from "
                             "the camera (is the detector's frame convention the one configured?)")
    return RelayedMarker(marker_id, frame, camera_T_marker, int(d.confidence)), None


def relay_frame(detections: Sequence[RawDetection], stations, rules: RelayRules) -> FrameResult:
    """The markers of one detector message that pass every check, in our convention, and what was
    dropped. An id seen twice in one frame is dropped both times (at least one is a misreading)."""
    markers: List[RelayedMarker] = []
    problems: List[Problem] = []
    for d in detections:
        marker, problem = _check(d, stations, rules)
        if problem is not None:
            problems.append(problem)
        else:
            markers.append(marker)
    counts = Counter(m.marker_id for m in markers)
    for marker_id, n in sorted(counts.items()):
        if n > 1:   # one problem per dropped detection, so the counts add up
            problems.extend([Problem("duplicate_id", f"marker {marker_id} seen {n} times in one frame")] * n)
    return FrameResult([m for m in markers if counts[m.marker_id] == 1], problems)
