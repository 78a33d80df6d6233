"""When nodes/marker_detector searches its camera frames (its ``detect`` mode), pure Python.

A detector that converts and searches every 14 Hz frame costs a share of a core all day
(0.21-0.25 of one here, more on the thesis' Jetson TK1), while its one consumer, the docking
core, needs detections only during a goal. ``DetectionActivity`` decides for each frame whether
it is searched, and says why (for /diagnostics). Times are inputs (s, one clock for all of them; the node passes
ROS time, so a faster or slower simulation keeps the ratios to actionlib's status period).

Inputs, each with the time it arrived:

- ``on_status(now, codes)``: a GoalStatusArray of the docking action (``<action>/status``), by
  its actionlib_msgs/GoalStatus codes. actionlib publishes it at 5 Hz and on every change; it
  keeps a finished goal in the list (SUCCEEDED, ABORTED, ...) for a few seconds.
- ``on_goal(now)``: a goal sent to the action (``<action>/goal``). The server's next status
  says ACTIVE only up to 0.2 s later; the goal message enables at once.
- ``set_forced(now, on)``: the node's ``enable_detections`` service. ``on`` (True): frames are
  wanted without a goal (a station-teaching tool, a preflight check): searched whatever the
  goals. ``off`` (False): no longer wanted: back to automatic, the mode's own rule. It never
  switches detection off against a goal that needs it (a tool's "off" must not blind a dock),
  and in mode ``always`` it changes nothing. One flag, not counted per caller: the last call wins.

Mode ``while_docking`` searches a frame when, in this order:

1. ``enable_detections`` is on;
2. the latest status lists a goal PENDING, ACTIVE or PREEMPTING (PENDING: accepted and about to
   run; PREEMPTING: still driving until it stops) and is at most ``status_timeout`` old;
3. such a status came within ``hold_time`` (a client's next goal right after one ends, or a
   retry, finds the detector still searching and its track alive), the status topic not silent;
4. a goal message came within ``hold_time`` (whatever the status: the first status of a server
   that just started may not have arrived yet).

Otherwise the detector is idle: a frame is skipped (no conversion, no search, nothing
published), and with ``unsubscribe_idle`` the node drops its image subscription altogether
(``wants_images``), so no image bytes reach it. A status topic silent for more than
``status_timeout`` (the docking core dead or hung) ends rules 2 and 3 at once: nobody is
docking. The first frame searched after the detector was found idle (a skipped frame, or an
idle ``observe``) starts afresh (``fresh_start``: the caller forgets its ROI track and the
previous poses, which are as old as the pause).

A clock that steps back (a simulation restarted, a bag looped) would leave every stored time in
the future, "fresh" until the clock caught up: each such time is moved back to now instead, so a
goal seen just before the step keeps detection on for hold_time, and a silent topic is found
silent status_timeout after the step. Steps are counted.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, NamedTuple, Optional

from ..core.config import non_negative, one_of, positive
from ..core.goal_status import GOAL_STATUS_NAMES, GoalStatusCode

DETECT_MODES = ("always", "while_docking")

# actionlib_msgs/GoalStatus codes, without importing ROS (core/goal_status.py: the one table).
(PENDING, ACTIVE, PREEMPTED, SUCCEEDED, ABORTED, REJECTED, PREEMPTING, RECALLING, RECALLED,
 LOST) = (int(code) for code in GoalStatusCode)
STATUS_NAMES = GOAL_STATUS_NAMES
# A goal in one of these will drive the robot (or still does): it needs the camera.
NEEDS_FRAMES = (ACTIVE, PREEMPTING, PENDING)     # the order says which one a reason names


@dataclass
class DetectionActivityParams:
    """When nodes/marker_detector searches its frames (its private namespace, beside the topics).
    The defaults and these comments are written to config/marker_detector.yaml from here."""

    # while_docking: search frames only while the docking action has a goal that needs them (and
    # hold_time after), or while enable_detections is on; idle otherwise (no conversion, no search,
    # nothing on ar_pose_marker, /diagnostics says why). The robot's default: the docking core is
    # the detector's one consumer, and a robot spends most of its day not docking, while 14 Hz
    # of 1280x720 searches take 0.21-0.25 of a core here (bash bench/detector_idle; more on the
    # thesis' Jetson TK1, whose cores are slower). always: every frame, as before (rviz or
    # recording without a goal; a detector without a docking core).
    detect: str = "while_docking"            # always | while_docking
    docking_action: str = "leela_docking"    # the docking action's namespace (relative, as the
                                             #   core's server): <it>/status and <it>/goal are watched
    hold_time: float = 5.0                   # s, searching goes on this long after the last status
                                             #   listing a goal PENDING, ACTIVE or PREEMPTING (or
                                             #   the last goal message): a retry or the next goal
                                             #   within it finds the detector searching, its track alive
    status_timeout: float = 2.0              # s, a status topic silent this long (10 of actionlib's
                                             #   5 Hz messages: the core dead or hung) disables

    # Idle, rospy still reads and deserialises every 2.7 MB frame it is subscribed to: measured
    # (bash bench/detector_idle, 14 Hz 1280x720 bgr8, 2 cores) 0.07-0.09 CPU s per s dropping
    # each frame at the callback's top, 0.002 s/s without the subscription; always, no marker in
    # view: 0.21-0.25 s/s. A goal message subscribes again at once: the first detection came
    # 0.06-0.12 s after the goal was sent (0.05-0.09 s subscribed; a frame every 0.07 s).
    unsubscribe_idle: bool = True            # drop the image subscription while idle


DETECTION_ACTIVITY_CHECKS = {
    "detect": one_of(DETECT_MODES),
    "docking_action": lambda v: None if v.strip() else "must name the docking action (e.g. leela_docking)",
    "hold_time": non_negative,
    "status_timeout": positive,
}


class Decision(NamedTuple):
    """Whether frames are searched now, and why (a line for /diagnostics and the log)."""

    enabled: bool
    reason: str


class FrameVerdict(NamedTuple):
    """What to do with one frame (``DetectionActivity.frame``)."""

    process: bool        # search it (False: skip it, publish nothing)
    reason: str          # Decision.reason
    fresh_start: bool    # the first searched after skipped ones: forget the track, search it all


class DetectionActivity:
    """The decision of ``DetectionActivityParams.detect`` (see the module's text). Not thread
    safe: the caller holds one lock around every call."""

    def __init__(self, params: DetectionActivityParams = DetectionActivityParams(),
                 status_topic: str = "", goal_topic: str = ""):
        self.params = params
        self.status_topic = status_topic or f"{params.docking_action}/status"
        self.goal_topic = goal_topic or f"{params.docking_action}/goal"
        self.forced = False
        self.skipped = 0                 # frames skipped idle
        self.fresh_starts = 0            # searches begun afresh after skipped frames
        self.clock_steps = 0             # times the clock stepped back
        self._latest = -math.inf         # the latest time seen, to catch a step back
        self._status_at: Optional[float] = None     # arrival of the latest status
        self._status_needs: Optional[int] = None    # the code of its goal needing frames, if any
        self._needed_at: Optional[float] = None     # the latest status listing such a goal
        self._goal_at: Optional[float] = None       # the latest goal message
        self._paused = False             # found idle since the last searched frame

    # -- inputs ------------------------------------------------------------------------------
    def on_status(self, now: float, codes: Iterable[int]) -> None:
        """A GoalStatusArray arrived at ``now``; ``codes``: its goals' GoalStatus.status."""
        self._clock(now)
        listed = set(int(c) for c in codes)
        self._status_at = now
        self._status_needs = next((c for c in NEEDS_FRAMES if c in listed), None)
        if self._status_needs is not None:
            self._needed_at = now

    def on_goal(self, now: float) -> None:
        """A goal was sent to the docking action at ``now``."""
        self._clock(now)
        self._goal_at = now

    def set_forced(self, now: float, on: bool) -> Decision:
        """enable_detections: True searches whatever the goals; False is back to automatic.
        Returns the decision that follows."""
        self._clock(now)
        self.forced = bool(on)
        return self.decide(now)

    # -- the decision ------------------------------------------------------------------------
    def status_age(self, now: float) -> float:
        """s since the latest status (inf: none yet)."""
        return math.inf if self._status_at is None else max(0.0, now - self._status_at)

    def decide(self, now: float) -> Decision:
        """Whether frames are searched at ``now``, and why."""
        self._clock(now)
        p = self.params
        if p.detect == "always":
            return Decision(True, "mode always")
        if self.forced:
            return Decision(True, "enable_detections on (searching without a docking goal)")
        age = self.status_age(now)
        silent = age > p.status_timeout
        if self._status_needs is not None and not silent:
            return Decision(True, f"docking goal {STATUS_NAMES[self._status_needs]}")
        if self._needed_at is not None and not silent and now - self._needed_at <= p.hold_time:
            return Decision(True, f"holding {p.hold_time - (now - self._needed_at):.1f} s more after the "
                                  f"last docking goal (hold_time {p.hold_time:g} s)")
        if self._goal_at is not None and now - self._goal_at <= p.hold_time:
            return Decision(True, f"docking goal sent {now - self._goal_at:.1f} s ago on {self.goal_topic}")
        if self._status_at is None:
            return Decision(False, f"idle: no docking goal active (mode while_docking; no status on "
                                   f"{self.status_topic} yet)")
        if silent:
            return Decision(False, f"idle: {self.status_topic} silent for {age:.1f} s (status_timeout "
                                   f"{p.status_timeout:g} s: docking core gone?)")
        return Decision(False, "idle: no docking goal active (mode while_docking)")

    def observe(self, now: float) -> Decision:
        """``decide``, noting an idle moment: the next frame searched starts afresh."""
        decision = self.decide(now)
        if not decision.enabled:
            self._paused = True
        return decision

    def wants_images(self, now: float) -> bool:
        """Should the node be subscribed to the images at ``now``? (``observe``s.)"""
        return self.observe(now).enabled or not self.params.unsubscribe_idle

    def frame(self, now: float) -> FrameVerdict:
        """A frame arrived at ``now``: search it or skip it (counted)."""
        decision = self.observe(now)
        if not decision.enabled:
            self.skipped += 1
            return FrameVerdict(False, decision.reason, False)
        fresh, self._paused = self._paused, False
        self.fresh_starts += fresh
        return FrameVerdict(True, decision.reason, fresh)

    # -- the clock ---------------------------------------------------------------------------
    def _clock(self, now: float) -> None:
        if now >= self._latest:
            self._latest = now
            return
        self._latest = now
        self.clock_steps += 1
        for name in ("_status_at", "_needed_at", "_goal_at"):
            value = getattr(self, name)
            if value is not None and value > now:
                setattr(self, name, now)
