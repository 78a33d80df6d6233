"""One docking cycle, whatever drives it: far point -> approach point -> dock -> charge -> undock.

The verifier's lockstep world (verification/runner.py) and the ROS test loop
(nodes/leela_docking_testing) both run ``run_cycle`` on a ``CycleBackend`` of their own: the
world's simulated goals, or move_base and the docking action. The steps, leela_dock's further
attempts, the failure classes and the run record (``cycle_record``) are written here once.

Modes (``CyclePlan``): ``cycle`` (thesis 7.3.1: move_base to the far point, reserve the station,
move_base to its approach point, dock, charge, undock); ``dock`` (one docking goal from where the
robot stands); ``dock_retry`` (that goal, then while it fails leela_dock's attempts: move_base to
the approach point and a docking goal, ``attempts`` docking goals in all); ``dock_undock`` (dock
from where the robot stands, charge, undock: the camera mount calibration's cycles).

Plain Python (no rospy, no numpy): the robot's test loop imports it. Times are in seconds of
the back end's clock (simulated, or ROS time).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Dict, List, NamedTuple, Optional, Sequence, Tuple

from ..core.errors import DockingCommand, DockingResult
from ..core.geometry import Pose2D
from ..core.station import ConnectorAlignment, Station
from .records import RecordIdentity, blank_record

MODES = ("cycle", "dock", "dock_retry", "dock_undock")
DOCK_MODES = ("dock", "dock_retry", "dock_undock")   # from where the robot stands: no move_base leg

# The steps, as records name the one that failed (``phase`` of a move_base or station failure).
FAR_POINT, STATION, APPROACH_POINT, DOCK, UNDOCK = "far_point", "station", "approach_point", "dock", "undock"

# Failure classes besides the docking results' names (``undock_<NAME>`` for a failed undock).
MOVE_BASE = "move_base"          # a move_base goal (far point, approach point) did not arrive
NO_STATION = "no_station"        # the station manager reserved no station
NO_RESULT = "dock"               # the docking goal ended without a result code


class GoalEnd(NamedTuple):
    """How one step ended (a move_base goal, a docking goal, the reservation)."""

    ok: bool
    text: str                            # for the operator and the record's message
    docking_result: Optional[int] = None  # docking goals: the result code (None: none came)
    phase: str = ""                      # docking goals: the core's last state (DockingState name)
    status: str = ""                     # ROS: the goal's actionlib status name; "" in the lockstep world


class CyclePlan(NamedTuple):
    """What one cycle does."""

    mode: str                           # one of MODES
    far_point: Optional[Pose2D] = None  # cycle: the far point (map); else where the robot is said to stand
    attempts: int = 1                   # dock_retry: docking goals at most


class CycleBackend:
    """The goals a cycle sends, as one world runs them. Override all but the defaulted ones."""

    def settle(self) -> Optional[Pose2D]:
        """Wait until the sensors flow; where the robot stands (map), None if not known."""
        raise NotImplementedError

    def now(self) -> float:
        raise NotImplementedError

    def navigate(self, goal: Pose2D) -> GoalEnd:
        """One move_base goal (map)."""
        raise NotImplementedError

    def reserve(self, here: Pose2D) -> GoalEnd:
        """Reserve the cycle's station for the robot at ``here`` (several robots); by default there
        is one station and nothing to reserve."""
        return GoalEnd(True, "one station")

    def end_reservation(self, release: bool) -> None:
        """Stop renewing the reservation (``release``: give the station up)."""

    def approach_pose(self) -> Pose2D:
        """The cycle's station's approach point (map)."""
        raise NotImplementedError

    def docking_goal(self, command: int) -> GoalEnd:
        """One goal of the docking action (DockingCommand); a DOCK goal's path is kept."""
        raise NotImplementedError

    def charge(self) -> Dict[str, Any]:
        """Stand in the station; the charge fields (testing_loop.ChargeStep.record's)."""
        raise NotImplementedError

    def contact(self) -> Tuple[Optional[ConnectorAlignment], Optional[ConnectorAlignment]]:
        """The plates' alignment now, at contact: (ground truth, the core's station estimate), None
        where there is none."""
        raise NotImplementedError

    def dock_path(self) -> List[List[float]]:
        """[x, y, yaw] in the station frame during the cycle's DOCK goals."""
        return []

    def stopped(self) -> bool:
        """The cycle must end now (the node shuts down)."""
        return False

    def attempt_ended(self, n: int, end: GoalEnd) -> None:
        """dock_retry: attempt ``n`` (from 1) ended."""


@dataclass
class CycleResult:
    """What one cycle did (``run_cycle``)."""

    mode: str
    start: Optional[Pose2D] = None          # the far point, or where the robot stood (map)
    failed_step: str = ""                    # FAR_POINT, STATION, APPROACH_POINT, DOCK, UNDOCK or ""
    failed: Optional[GoalEnd] = None         # the step that failed
    dock: Optional[GoalEnd] = None           # the last docking goal's end (None: none ran)
    attempts: Optional[List[str]] = None     # dock_retry: each attempt (attempt_name)
    dock_time_s: Optional[float] = None      # from the first docking goal's start to the last's end
    truth: Optional[ConnectorAlignment] = None      # at contact, ground truth
    estimate: Optional[ConnectorAlignment] = None   # at contact, the core's station estimate
    charge: Optional[Dict[str, Any]] = None  # the charge fields
    undock: Optional[GoalEnd] = None
    path: Optional[List[List[float]]] = None  # station frame, the DOCK goals'

    @property
    def docked(self) -> bool:
        return self.dock is not None and self.dock.ok

    @property
    def success(self) -> bool:
        return not self.failed_step


def attempt_name(end) -> str:
    """One attempt as the records' ``attempts`` name it: the docking goal's result (DockingResult
    name), or ``move_base`` when the attempt ended before its docking goal (no result code)."""
    code = getattr(end, "docking_result", None)
    return MOVE_BASE if code is None else result_name(code)


def dock_attempts(first: Callable[[], Any], again: Callable[[], Any], attempts: int,
                  stopped: Callable[[], bool] = lambda: False,
                  report: Callable[[int, Any], None] = lambda n, end: None) -> Tuple[Any, List[str]]:
    """leela_dock's attempts: ``first()``, then ``again()`` while the last one failed, up to
    ``attempts`` in all (none more once ``stopped()``); ``report(n, end)`` after attempt n (from
    1). Each returns an end with ``ok`` and ``docking_result`` (GoalEnd, ros.clients.Outcome).
    (The last end, each attempt's name: ``attempt_name``.)"""
    end = first()
    names = [attempt_name(end)]
    report(1, end)
    while not end.ok and len(names) < attempts and not stopped():
        end = again()
        names.append(attempt_name(end))
        report(len(names), end)
    return end, names


def run_cycle(backend: CycleBackend, plan: CyclePlan) -> CycleResult:
    """One cycle of ``plan`` on ``backend``; a failed step ends it (the charge step cannot fail:
    an unfinished charge is recorded and the robot undocks)."""
    if plan.mode not in MODES:
        raise ValueError(f"cycle mode must be one of {list(MODES)}, got {plan.mode!r}")
    result = CycleResult(plan.mode)
    stands = backend.settle()
    result.start = plan.far_point if plan.mode == "cycle" or stands is None else stands

    def failed(step: str, end: GoalEnd) -> CycleResult:
        result.failed_step, result.failed = step, end
        return result

    if plan.mode == "cycle":
        far = plan.far_point
        if far is None:
            raise ValueError("a cycle needs its far point")
        end = backend.navigate(far)
        if not end.ok:
            return failed(FAR_POINT, end)
        end = backend.reserve(far)
        if not end.ok:
            return failed(STATION, end)
        end = backend.navigate(backend.approach_pose())
        if not end.ok:
            backend.end_reservation(release=True)
            return failed(APPROACH_POINT, end)
    started = backend.now()
    end = _dock(backend, plan, result)
    result.dock_time_s = backend.now() - started
    result.path = backend.dock_path()
    backend.end_reservation(release=not end.ok)      # docked: the core keeps the station
    if not end.ok:
        return failed(DOCK, end)
    result.truth, result.estimate = backend.contact()
    if plan.mode in ("cycle", "dock_undock"):
        result.charge = backend.charge()
        result.undock = backend.docking_goal(DockingCommand.UNDOCK)
        if not result.undock.ok:
            return failed(UNDOCK, result.undock)
    return result


def _dock(backend: CycleBackend, plan: CyclePlan, result: CycleResult) -> GoalEnd:
    """The dock step: one docking goal, and in dock_retry leela_dock's attempts; ``result.dock`` is
    the last docking goal's end (a last attempt that failed in move_base leaves it)."""
    def docking() -> GoalEnd:
        result.dock = backend.docking_goal(DockingCommand.DOCK)
        return result.dock
    if plan.mode != "dock_retry":
        return docking()

    def again() -> GoalEnd:
        end = backend.navigate(backend.approach_pose())
        return docking() if end.ok else end
    end, result.attempts = dock_attempts(docking, again, plan.attempts, backend.stopped, backend.attempt_ended)
    return end


# -- the record -------------------------------------------------------------------------------

def result_name(code: Optional[int]) -> str:
    """A result code as the records name it: its DockingResult name, "" for none, UNKNOWN_<code>
    for one the action does not define."""
    if code is None:
        return ""
    try:
        return DockingResult(code).name
    except ValueError:
        return f"UNKNOWN_{code}"


def failure_of(result: CycleResult) -> Tuple[str, str, str]:
    """(failure class, phase, message) of a cycle: ("", "", "") for one that succeeded. The one set
    of failure classes: ``move_base`` (phase far_point or approach_point), ``no_station``, the
    docking goal's result name (phase: the core's last state), ``undock_<NAME>`` (UNDOCKING)."""
    step, end = result.failed_step, result.failed
    if not step:
        return "", "", ""
    text = end.text if end is not None else ""
    if step in (FAR_POINT, APPROACH_POINT):
        return MOVE_BASE, step, text
    if step == STATION:
        return NO_STATION, step, text
    if step == DOCK:                # the last docking goal's (a last attempt may have failed in move_base)
        dock = result.dock
        return result_name(dock.docking_result) or NO_RESULT, dock.phase, dock.text
    return "undock_" + (result_name(result.undock.docking_result) or "NONE"), "UNDOCKING", text


def alignment_fields(a: Optional[ConnectorAlignment]) -> Optional[Dict[str, float]]:
    """``lateral_mm``, ``longitudinal_mm``, ``yaw_deg`` of an alignment (None for None)."""
    if a is None:
        return None
    return {"lateral_mm": round(a.lateral_m * 1000.0, 3), "longitudinal_mm": round(a.distance_m * 1000.0, 3),
            "yaw_deg": round(math.degrees(a.yaw_error_rad), 4)}


def measured_alignment(result: CycleResult) -> Tuple[Optional[ConnectorAlignment], str]:
    """The alignment at contact a record reports and where it comes from: the ground truth's when
    there is one, else the station estimate's; (None, "") when neither is known."""
    if result.truth is not None:
        return result.truth, "ground_truth"
    if result.estimate is not None:
        return result.estimate, "station_estimate"
    return None, ""


def station_frame(station: Station, pose: Sequence[float]) -> List[float]:
    """[x, y, yaw] of a map pose in the station frame, rounded as records keep them."""
    return [round(v, 4) for v in Pose2D(*pose).relative_to(station.pose)]


def cycle_record(identity: RecordIdentity, station: Station, result: CycleResult,
                 sim_time_s: float = 0.0, wall_time_s: float = 0.0) -> Dict[str, Any]:
    """One cycle as a bench/verify run record (cycles.records). Its errors at contact are the
    ground truth's where there is one (``alignment_source``); both views are kept under
    ``alignment``. A cycle succeeds when every step of its mode did; move_base failures count
    (the thesis counted them)."""
    record = blank_record(identity)
    dock, undock = result.dock, result.undock
    failure, phase, message = failure_of(result)
    record.update({
        "start_station_frame": station_frame(station, result.start) if result.start is not None else None,
        "path": [[round(float(v), 4) for v in p] for p in (result.path or [])],
        "sim_time_s": round(max(sim_time_s, 0.0), 3), "wall_time_s": round(max(wall_time_s, 0.0), 3),
        "alignment": {"ground_truth": alignment_fields(result.truth),
                      "station_estimate": alignment_fields(result.estimate)},
        "charge": result.charge or None,
        "success": result.success, "failure": failure, "phase": phase,
        "undock_result": undock.docking_result if undock is not None else None,
    })
    if dock is not None:
        record.update(result=dock.docking_result, result_name=result_name(dock.docking_result))
    record["message"] = message or (dock.text if dock is not None else "")
    if result.attempts is not None:
        record["attempts"] = list(result.attempts)
    if result.docked:
        record["dock_time_s"] = round(result.dock_time_s, 3)
        measured, source = measured_alignment(result)
        if measured is not None:
            record.update(alignment_fields(measured), alignment_source=source)
    return record
