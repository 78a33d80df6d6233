"""Message code of the detector relays (nodes/apriltag_relay, nodes/fiducial_relay): upstream
detections to ``RawDetection``, relayed markers to leela_docking/ArMarkers, and the node both
relays run. The conventions and checks are ``leela_docking.camera.relay_conventions``.

The upstream message packages (apriltag_ros, fiducial_msgs) are optional: a relay imports its
package when it starts (``import_messages``) and stops with the package's name when it is missing.
"""
from __future__ import annotations

import importlib
import math
import threading
import time
from typing import Callable, Dict, List, Sequence

import diagnostic_updater
import rospy
from diagnostic_msgs.msg import DiagnosticStatus

from ..camera.relay_conventions import (RawDetection, RelayedMarker, RelayRules, confidence_from_image_error,
                                        detected_pose, relay_frame)
from ..msg import ArMarker, ArMarkers
from ..core.throttle import WarningThrottle
from .conversions import pose_from_transform3d, transform3d_from_pose

# What to install on a robot for each optional message package (ROS Noetic's Debian names).
INSTALL_HINTS = {
    "apriltag_ros": "sudo apt install ros-noetic-apriltag-ros",
    "fiducial_msgs": "sudo apt install ros-noetic-fiducial-msgs (or ros-noetic-aruco-detect)",
}


class MissingMessagePackage(RuntimeError):
    """An optional message package (or one of its messages) is not installed."""


def import_messages(package: str, names: Sequence[str]):
    """The message classes ``names`` of ``package`` (a tuple, in order); MissingMessagePackage
    naming the package and how to install it when it is not there."""
    hint = INSTALL_HINTS.get(package, f"install the ROS package {package}")
    try:
        module = importlib.import_module(package + ".msg")
    except ImportError as error:
        raise MissingMessagePackage(f"the message package '{package}' is not installed ({error}): {hint}, "
                                    "or build it in the workspace") from None
    missing = [n for n in names if not hasattr(module, n)]
    if missing:
        raise MissingMessagePackage(f"the message package '{package}' has no {', '.join(missing)}: "
                                    f"not the upstream package? ({hint})")
    return tuple(getattr(module, n) for n in names)


# -- upstream messages -> RawDetection ---------------------------------------------------------
def _pose_values(position, orientation):
    return ((position.x, position.y, position.z),
            (orientation.x, orientation.y, orientation.z, orientation.w))


def raw_from_apriltag(msg) -> List[RawDetection]:
    """apriltag_ros/AprilTagDetectionArray -> one RawDetection per detection (bundles included:
    ``relay_frame`` drops them). The frame is the pose's header's, else the array's."""
    out = []
    for d in msg.detections:
        p = d.pose.pose.pose
        t, q = _pose_values(p.position, p.orientation)
        out.append(RawDetection(tuple(int(i) for i in d.id), tuple(float(s) for s in d.size), t, q,
                                d.pose.header.frame_id or msg.header.frame_id, 0))
    return out


def raw_from_fiducial(msg, max_reprojection_error: float) -> List[RawDetection]:
    """fiducial_msgs/FiducialTransformArray -> one RawDetection per transform (camera_T_fiducial,
    no size), confidence from its image_error."""
    out = []
    for f in msg.transforms:
        t, q = _pose_values(f.transform.translation, f.transform.rotation)
        out.append(RawDetection((int(f.fiducial_id),), None, t, q, msg.header.frame_id,
                                confidence_from_image_error(f.image_error, max_reprojection_error)))
    return out


def ar_markers(header, markers: Sequence[RelayedMarker], camera_frame: str = "") -> ArMarkers:
    """leela_docking/ArMarkers of one relayed frame, stamped as the detector's message (an empty
    list: the frame was processed and no usable marker was in it)."""
    out = ArMarkers()
    out.header.stamp = header.stamp
    out.header.frame_id = camera_frame or header.frame_id or (markers[0].frame_id if markers else "")
    for m in markers:
        am = ArMarker()
        am.header.stamp = header.stamp
        am.header.frame_id = m.frame_id
        am.id = m.marker_id
        am.confidence = max(0, min(100, m.confidence))
        am.pose.header = am.header
        am.pose.pose = pose_from_transform3d(m.camera_T_marker)
        out.markers.append(am)
    return out


# -- the other way: what a detector would publish (simulation and tests) ----------------------
def apriltag_array_from_markers(msg: ArMarkers, stations, rules: RelayRules, array_type, detection_type):
    """apriltag_ros/AprilTagDetectionArray that apriltag_ros would publish for the markers of
    ``msg`` (our convention): each a standalone tag of its station's marker_size, its pose in
    apriltag_ros's convention (``rules``: which images were printed). Markers of no station are
    left out, as apriltag_ros leaves out tags it has no description of."""
    out = array_type()
    out.header = msg.header
    for m in msg.markers:
        station = stations.by_marker_id(m.id)
        if station is None:
            continue
        d = detection_type()
        d.id = [int(m.id)]
        d.size = [float(station.marker_size)]
        d.pose.header.stamp = msg.header.stamp
        d.pose.header.frame_id = m.pose.header.frame_id or m.header.frame_id or msg.header.frame_id
        camera_T_marker = transform3d_from_pose(m.pose.pose)
        d.pose.pose.pose = pose_from_transform3d(detected_pose(camera_T_marker, rules.turn(station)))
        out.detections.append(d)
    return out


# -- the node --------------------------------------------------------------------------------
class RelayNode:
    """Subscribes to a detector's topic, publishes one ArMarkers per message (``convert`` turns
    the message into RawDetections), counts what it drops by reason and reports it on
    /diagnostics. Never raises out of a callback: an unreadable message is counted and dropped."""

    def __init__(self, name: str, params, rules: RelayRules, stations, msg_type,
                 convert: Callable[[object], List[RawDetection]]):
        self.name = name
        self.params = params
        self.rules = rules
        self.stations = stations
        self.convert = convert
        self.lock = threading.Lock()
        self.counts = {"messages": 0, "markers relayed": 0, "empty frames": 0}
        self.dropped: Dict[str, int] = {}
        self.recent: Dict[str, int] = {}   # drops since the last diagnostics report
        self.warnings = WarningThrottle(params.warn_period)
        self.pub = rospy.Publisher(params.output_topic, ArMarkers, queue_size=5)
        self.updater = diagnostic_updater.Updater()
        self.updater.setHardwareID("camera")
        self.updater.add(f"{name}", self.diagnose)
        self.input = rospy.resolve_name(params.input_topic)
        rospy.Subscriber(params.input_topic, msg_type, self.on_message, queue_size=5)
        rospy.Timer(rospy.Duration(1.0), lambda _e: self.updater.update(), reset=True)
        rospy.loginfo("%s: %s -> %s, stations %s", name, self.input,
                      rospy.resolve_name(params.output_topic),
                      ", ".join(f"{s.name} {list(s.marker_ids)} ({s.marker_size:g} m)" for s in stations))

    def drop(self, reason: str, text: str, n: int = 1) -> None:
        """Count ``n`` drops for ``reason``; warn at most once per warn_period per reason."""
        with self.lock:
            self.dropped[reason] = self.dropped.get(reason, 0) + n
            self.recent[reason] = self.recent.get(reason, 0) + n
            total = self.dropped[reason]
            if not self.warnings.due(reason, time.monotonic()):
                return
        rospy.logwarn(f"{self.name}: dropped {text} ({reason}: {total} so far)")

    def on_message(self, msg) -> None:
        try:
            result = relay_frame(self.convert(msg), self.stations, self.rules)
            out = ar_markers(msg.header, result.markers, self.rules.camera_frame)
        except Exception as error:  # a malformed message must not end the relay
            self.drop("unreadable_message", f"a message on {self.input} that could not be read: {error!r}")
            return
        self.pub.publish(out)
        with self.lock:
            self.counts["messages"] += 1
            self.counts["markers relayed"] += len(out.markers)
            self.counts["empty frames"] += not out.markers
        by_reason: Dict[str, List[str]] = {}
        for problem in result.problems:
            by_reason.setdefault(problem.reason, []).append(problem.text)
        for reason, texts in by_reason.items():
            self.drop(reason, texts[0], len(texts))

    def diagnose(self, stat):
        with self.lock:
            counts, dropped, recent = dict(self.counts), dict(self.dropped), dict(self.recent)
            self.recent = {}
        if counts["messages"] == 0:
            stat.summary(DiagnosticStatus.WARN, f"no message on {self.input} yet")
        elif recent:
            stat.summary(DiagnosticStatus.WARN, "dropped since the last report: " + ", ".join(
                f"{n} {reason}" for reason, n in sorted(recent.items())))
        else:
            stat.summary(DiagnosticStatus.OK, f"{counts['messages']} messages relayed")
        stat.add("input", self.input)
        for k, v in counts.items():
            stat.add(k, str(v))
        for k, v in sorted(dropped.items()):
            stat.add(f"dropped: {k}", str(v))
        return stat


def max_view_angle(params) -> float:
    """The relay's ``max_view_angle_deg`` in rad."""
    return math.radians(params.max_view_angle_deg)

