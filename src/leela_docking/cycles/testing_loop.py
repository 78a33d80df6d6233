"""The dock -> charge -> undock test loop's logic (nodes/leela_docking_testing), pure Python.

Its parameters (config/testing.yaml), how a goal is judged (status AND result code), the charge
step (stand for a time, or until the battery is full), the per-cycle line and the RESULT
summary it prints, and each cycle as one record of bench/verify (``verifier_record``), with the
alignment at contact from the ground truth (simulation) or from the docking core's station
estimate (``estimate_alignment``, on the robot). Times in seconds of the caller's clock (the
node: ROS time, sim time in simulation).
"""
from __future__ import annotations

import math
import statistics
from dataclasses import dataclass, field, replace
from typing import Any, Callable, Dict, List, Mapping, NamedTuple, Optional, Sequence, Tuple

from ..core.config import non_negative, one_of, positive
from ..core.errors import DockingResult
from ..core.geometry import Pose2D
from ..core.goal_status import goal_status_name
from ..core.room import Room
from ..core.robot_model import CONNECTOR_X_HOME, default_connector_x
from ..hardware.connector import SupplyStatus
from ..core.station import ConnectorAlignment, connector_alignment
from ..core.station import Station
from .records import RECORD_VERSION, SOURCES

CHARGE_UNTIL = ("time", "full")
RECORD_SOURCES = tuple(s for s in SOURCES if s != "lockstep")   # the test loop runs on ROS


@dataclass
class TestingParams:
    """Parameters of leela_docking_testing. Their defaults, units and meanings are written to
    config/testing.yaml from here (leela_docking.params.config_files)."""

    __test__ = False                   # not a pytest test class, whatever its name

    cycles: int = 3                    # dock -> charge -> undock cycles; 0 runs forever
    mode: str = "cycle"                # cycle: far point, approach point, dock, charge, undock; dock: one
                                       #   docking goal where the robot stands (bench/verify --ros runs);
                                       #   dock_retry: that goal, then while it fails leela_dock's
                                       #   attempts (move_base to the approach point, docking goal)
    attempts: int = 5                  # dock_retry: docking goals at most (leela_dock's attempts)
    # The far points: [] takes the station's from the room (config/rooms.yaml: room301's B, and D,
    # E, F of room301_middle), the first of them, or all with triple (one at random per cycle); a
    # list of [x, y, yaw] (m, m, rad, map) here is used instead.
    far_points: list = field(default_factory=list)
    triple: bool = False               # all the room's far points of the station, not just its first
    rooms_file: str = ""               # "" = this package's config/rooms.yaml
    room: str = ""                     # "" = its first room
    # The charge step (4): "time" stands charge_time s in the station (the thesis' fixed timer);
    # "full" waits for a full battery on battery_state, at most charge_timeout s: status FULL, or the
    # charge current tapered to full_current or less at full_voltage or more (a CC-CV charger at the
    # end of its constant-voltage phase). An unfinished charge is recorded; the robot undocks anyway.
    charge_until: str = "time"         # time | full
    charge_time: float = 5.0           # s standing in the station (thesis verification: 90 s)
    charge_timeout: float = 28800.0    # s, longest wait for a full battery (from 20 %: ~6.5 h in simulation)
    full_voltage: float = 13.4         # V, battery voltage at or above which ...
    full_current: float = 0.2          # A, ... a charge current at or below this means full
    seed: int = 0                      # random choice of the far point
    stations_file: str = ""            # set by the launch file; default: config/stations.yaml here
    station: str = "room301"
    station_manager: str = ""          # "" = dock at station every cycle; else the station manager's
                                       #   namespace (/station_manager): at the far point each cycle
                                       #   reserves the best free station there for robot_name
    robot_name: str = ""               # the robot's name there; "" = its tf_prefix, else "leela"
    # m, for the alignment at contact: not a parameter (TESTING_MOVED), the URDF's connector_joint.
    # It is not written to config/testing.yaml; the comment below the field is, in its place.
    robot_connector_x: float = field(default_factory=default_connector_x)
    # The alignment at contact uses the robot's plates from the URDF (connector_joint, robot_description).
    server_timeout: float = 60.0       # s to wait for move_base and leela_docking
    move_base_timeout: float = 120.0   # s per move_base goal
    docking_timeout: float = 240.0     # s per docking goal
    results_file: str = ""             # if set, a JSON file with every cycle and the summary
    # Each cycle as a bench/verify run record, appended as one JSON line to results_jsonl (empty:
    # none; relative paths are relative to the node's working directory, ROS_HOME under roslaunch).
    # The record's alignment at contact is the ground truth's where base_pose_ground_truth is
    # published (simulation), else the docking core's station estimate (tf odom -> station_estimate).
    results_jsonl: str = ""
    record_source: str = "robot"       # the records' source: robot | ros (the ROS simulation sets ros)
    record_suite: str = "thesis"       # the protocol followed: a suite of config/verification/
    record_group: str = ""             # its part (thesis: station1_B, station2_DEF); launch files set it


def check_far_points(points) -> Optional[str]:
    if not isinstance(points, list) or not all(
            isinstance(p, list) and len(p) == 3 and all(isinstance(c, (int, float)) for c in p) for p in points):
        return "must be a list of [x, y, yaw] ([] = the room's)"
    return None


def far_points_for(params: TestingParams, room: Room) -> List[Pose2D]:
    """The far points a cycle chooses from: ``far_points`` when given, else the room's for the
    station (config/rooms.yaml): the first, or all of them with ``triple``."""
    if params.far_points:
        return [Pose2D(*p) for p in params.far_points]
    points = room.far_points_of(params.station)
    return list(points if params.triple else points[:1])


# Former parameters of leela_docking_testing, and where their values live now.
TESTING_MOVED = {"robot_connector_x": CONNECTOR_X_HOME}

MODES = ("cycle", "dock", "dock_retry")
DOCK_MODES = ("dock", "dock_retry")   # from where the robot stands: no far point, no charge, no undock

TESTING_CHECKS = {
    "mode": one_of(MODES),
    "far_points": check_far_points,
    "cycles": non_negative,
    "attempts": positive,
    "charge_until": one_of(CHARGE_UNTIL),
    "charge_time": non_negative,
    "charge_timeout": positive,
    "full_voltage": positive,
    "full_current": positive,
    "record_source": one_of(RECORD_SOURCES),
    "record_suite": lambda v: None if v else "must be a non-empty text",
}


# -- goals ------------------------------------------------------------------------------------

def status_name(status: Optional[int]) -> str:
    """A goal's actionlib status as the records name it (core.goal_status)."""
    return goal_status_name(status)


def attempt_name(outcome) -> str:
    """One attempt as the records' ``attempts`` name it: the docking goal's result (DockingResult
    name), or ``move_base`` when the attempt ended before its docking goal (no result code)."""
    code = getattr(outcome, "docking_result", None)
    return "move_base" if code is None else _result_name(code)


def dock_attempts(first: Callable[[], Any], again: Callable[[], Any], attempts: int,
                  stopped: Callable[[], bool] = lambda: False,
                  report: Callable[[int, Any], None] = lambda n, outcome: None) -> Tuple[Any, List[str]]:
    """leela_dock's attempts: ``first()``, then ``again()`` while the last one failed, up to
    ``attempts`` in all (none more once ``stopped()``); ``report(n, outcome)`` after attempt n
    (from 1). Each returns an outcome with ``ok`` and ``docking_result`` (ros.clients.Outcome).
    (The last outcome, each attempt's name: ``attempt_name``.)"""
    outcome = first()
    names = [attempt_name(outcome)]
    report(1, outcome)
    while not outcome.ok and len(names) < attempts and not stopped():
        outcome = again()
        names.append(attempt_name(outcome))
        report(len(names), outcome)
    return outcome, names


# -- the charge step ---------------------------------------------------------------------------

class BatterySample(NamedTuple):
    """One sensor_msgs/BatteryState, as far as the loop reads it."""

    stamp: float            # s, header stamp
    present: bool
    status: int             # power_supply_status (SupplyStatus values)
    voltage: float          # V
    current: float          # A, + = into the battery
    percentage: float       # 0..1, NaN when unknown (dock_connector)


def battery_full(sample: BatterySample, full_voltage: float, full_current: float) -> bool:
    """The battery is full: reported FULL (the simulator), or present, not discharging, with the
    charge current tapered to ``full_current`` (A) or less at ``full_voltage`` (V) or more (a
    CC-CV charger at the end of its constant-voltage phase, as dock_connector reports it)."""
    if not sample.present:
        return False
    if sample.status == SupplyStatus.FULL:
        return True
    return (sample.status in (SupplyStatus.CHARGING, SupplyStatus.NOT_CHARGING)
            and math.isfinite(sample.voltage) and math.isfinite(sample.current)
            and sample.voltage >= full_voltage and sample.current <= full_current)


def _rounded(value: float, digits: int) -> Optional[float]:
    return round(value, digits) if value is not None and math.isfinite(value) else None


class ChargeStep:
    """Step 4 of a cycle: stand in the station. Started at contact (the dock goal's success,
    ``start``); fed with battery samples; ``finished(now)`` names how it ended."""

    def __init__(self, params: TestingParams, start: float):
        self.p = params
        self.start = start
        self.at_contact: Optional[BatterySample] = None   # the first sample after contact
        self.last: Optional[BatterySample] = None
        self.charging_seen = False
        self.full_seen = False

    def on_battery(self, sample: BatterySample) -> None:
        if sample.stamp < self.start:
            return   # from before contact
        if self.at_contact is None:
            self.at_contact = sample
        self.last = sample
        if sample.present and sample.status in (SupplyStatus.CHARGING, SupplyStatus.FULL):
            self.charging_seen = True
        if battery_full(sample, self.p.full_voltage, self.p.full_current):
            self.full_seen = True

    def finished(self, now: float) -> Optional[str]:
        """None while it goes on; "time" (charge_time has passed), "full" or "timeout"."""
        elapsed = now - self.start
        if self.p.charge_until == "time":
            return "time" if elapsed >= self.p.charge_time else None
        if self.full_seen:
            return "full"
        return "timeout" if elapsed >= self.p.charge_timeout else None

    def record(self, end: str, now: float) -> Dict[str, Any]:
        """The cycle record's charge fields (None where no battery_state came)."""
        first, last = self.at_contact, self.last
        return {
            "charge_end": end,
            "charge_s": round(now - self.start, 2),
            "charging_seen": self.charging_seen,
            "charge_current_a": _rounded(first.current, 3) if first else None,
            "charge_status": _status(first.status) if first else None,
            "voltage_at_contact_v": _rounded(first.voltage, 3) if first else None,
            "soc_at_contact": _rounded(first.percentage, 4) if first else None,
            "voltage_after_v": _rounded(last.voltage, 3) if last else None,
            "current_after_a": _rounded(last.current, 3) if last else None,
            "soc_after": _rounded(last.percentage, 4) if last else None,
        }


def _status(value: int) -> str:
    try:
        return SupplyStatus(value).name
    except ValueError:
        return str(value)


# -- the report -------------------------------------------------------------------------------

def _docking_result(code: Optional[int]) -> Optional[DockingResult]:
    """The DockingResult of a goal's result code; None for no code or one the action does not define."""
    if code is None:
        return None
    try:
        return DockingResult(code)
    except ValueError:
        return None


def result_name(code: Optional[int]) -> str:
    """A result code as the cycle line shows it: ``NAME(code)``, ``-`` for none."""
    if code is None:
        return "-"
    result = _docking_result(code)
    return str(code) if result is None else f"{result.name}({code})"


def _goal_text(record: Dict[str, Any], which: str) -> str:
    text = result_name(record.get(f"{which}_result"))
    status = record.get(f"{which}_status")
    if status is not None and status != "SUCCEEDED":
        text = f"{status}:{text}"
    return text


def charge_text(record: Dict[str, Any]) -> str:
    if "charge_end" not in record:
        return ""
    if record["charge_current_a"] is None:
        return f" charge={record['charge_end']} (no battery_state)"
    text = f" charge_A={record['charge_current_a']:+.2f}"
    if record["voltage_after_v"] is not None:
        text += f" after_V={record['voltage_after_v']:.2f}"
    if record["soc_after"] is not None:
        text += f" after_soc={100.0 * record['soc_after']:.1f}%"
    if record["charge_end"] != "time":
        text += f" charge={record['charge_end']}({record['charge_s']:.0f}s)"
    return text


def cycle_line(n: int, total, record: Dict[str, Any], robot: str = "") -> str:
    """The line printed after each cycle (``robot``: the robot's name, one of several)."""
    who = f" {robot} at {record['station']}" if robot and record.get("station") else ""
    line = f"cycle {n}/{total}{who}: dock={_goal_text(record, 'dock')}"
    if "lateral_mm" in record:
        line += f" lateral_mm={record['lateral_mm']:+.1f} yaw_deg={record['yaw_deg']:+.2f}"
        if record.get("alignment_source") == "station_estimate":
            line += " (station estimate)"
    if "dock_time_s" in record:
        line += f" dock_time_s={record['dock_time_s']:.1f}"
    line += charge_text(record)
    line += f" undock={_goal_text(record, 'undock')}"
    if "failure" in record:
        line += f" [{record['failure']}]"
    return line


def _docked_figures(cycles: Sequence[Mapping[str, Any]]) -> str:
    docked = [c for c in cycles if c["docked"]]
    lateral = [abs(c["lateral_mm"]) for c in docked if "lateral_mm" in c]
    yaw = [abs(c["yaw_deg"]) for c in docked if "yaw_deg" in c]
    def median(v: Sequence[float], digits: int) -> str:
        return f"{statistics.median(v):.{digits}f}" if v else "nan"
    return f"docked={len(docked)}/{len(cycles)} lateral_mm_median={median(lateral, 1)} yaw_deg_median={median(yaw, 2)}"


def summary(cycles: List[Dict[str, Any]], robot: str = "") -> str:
    """``RESULT docked=K/N lateral_mm_median=X yaw_deg_median=Y`` (medians of |values|), with
    ``robot=NAME`` first for a robot of several."""
    return "RESULT " + (f"robot={robot} " if robot else "") + _docked_figures(cycles)


def fleet_summary(cycles_by_robot: Mapping[str, Sequence[Mapping[str, Any]]],
                  collisions: Optional[int]) -> str:
    """``RESULT robots=R docked=K/N lateral_mm_median=X yaw_deg_median=Y collisions=C``: every
    robot's cycles together, and the collisions between robots the simulator counted (None:
    not known, ``collisions=unknown``)."""
    every = [c for cycles in cycles_by_robot.values() for c in cycles]
    counted = "unknown" if collisions is None else collisions
    return f"RESULT robots={len(cycles_by_robot)} {_docked_figures(every)} collisions={counted}"


def fleet_results(results_by_robot: Mapping[str, Mapping[str, Any]],
                  collisions: Optional[int]) -> Dict[str, Any]:
    """The combined results of several robots (leela_docking_fleet_report's results_file, read by
    analysis/trajectories.py) from each robot's test-loop results (robot -> its results_file's
    ``cycles``, ``summary``, ``meta``; in the robots' order): every cycle with its ``robot``,
    the ``fleet_summary`` line, ``collisions`` (None: not known) and each robot's summary and
    meta."""
    cycles = {robot: results["cycles"] for robot, results in results_by_robot.items()}
    return {"cycles": [dict(c, robot=robot) for robot, robot_cycles in cycles.items() for c in robot_cycles],
            "summary": fleet_summary(cycles, collisions), "collisions": collisions,
            "robots": {robot: {"summary": results["summary"], "meta": results.get("meta", {})}
                       for robot, results in results_by_robot.items()}}


# -- the verifier's record ----------------------------------------------------------------------

def estimate_alignment(station: Station, odom_T_station: Pose2D, odom_T_base: Pose2D,
                       robot_connector_x: float) -> ConnectorAlignment:
    """The plates' alignment as the docking core sees it: base_link (``odom_T_base``, /odom)
    expressed in the station frame the core estimates (``odom_T_station``, its tf
    ``odom -> station_estimate``), measured by the simulator's own ``connector_alignment`` with
    the station placed at that frame's origin (its ``connector_offset`` kept)."""
    station_T_base = odom_T_base.relative_to(odom_T_station)
    return connector_alignment(replace(station, pose=Pose2D(0.0, 0.0, 0.0)), station_T_base,
                               robot_connector_x)


def alignment_fields(a: Optional[ConnectorAlignment]) -> Optional[Dict[str, float]]:
    """``lateral_mm``, ``longitudinal_mm``, ``yaw_deg`` of an alignment (None for None), rounded
    as the lockstep runner rounds them."""
    if a is None:
        return None
    return {"lateral_mm": round(a.lateral_m * 1000.0, 3), "longitudinal_mm": round(a.distance_m * 1000.0, 3),
            "yaw_deg": round(math.degrees(a.yaw_error_rad), 4)}


class RecordContext(NamedTuple):
    """What every record of one test-loop session shares."""

    source: str                 # robot | ros
    suite: str                  # the protocol followed (a suite of config/verification/)
    group: str                  # its part (thesis: station1_B, station2_DEF)
    session: str                # the run ids' prefix, unique per session (e.g. robot-20190520-101500)
    seed: int                   # the far-point seed
    station: Station
    config: Mapping[str, Any]   # the session's configuration (far points, charge, limits, ...)


CHARGE_FIELDS = ("charge_end", "charge_s", "charging_seen", "charge_current_a", "charge_status",
                 "voltage_at_contact_v", "soc_at_contact", "voltage_after_v", "current_after_a",
                 "soc_after")


def _result_name(code: Optional[int]) -> str:
    """A result code as the records name it: its DockingResult name, "" for none."""
    if code is None:
        return ""
    result = _docking_result(code)
    return f"UNKNOWN_{code}" if result is None else result.name


def verifier_record(ctx: RecordContext, cycle: Mapping[str, Any], truth: Optional[ConnectorAlignment],
                    estimate: Optional[ConnectorAlignment], path: Sequence[Sequence[float]],
                    ros_time_s: float, wall_time_s: float) -> Dict[str, Any]:
    """One cycle of the test loop as a bench/verify run record (cycles.records).

    ``cycle`` is the node's cycle record: ``cycle`` (its number), ``far_point`` (map), ``docked``,
    ``dock_result``, ``dock_message``, ``dock_phase`` (the core's last state during the dock
    goal), ``undock_result``, ``undock_message``, ``failed_step`` ("far point", "approach
    point", "dock", "undock" or absent), ``failure`` (its text), the charge fields and, in
    dock_retry mode, ``attempts`` (each attempt's name, as the lockstep record has them; the
    dock fields are then the last docking goal's, ``dock_time_s`` from the first goal's start).
    ``truth`` and ``estimate``: the alignment at contact from the ground truth and from the
    station estimate (None where there is none); the record's errors are the ground truth's
    when there is one (``alignment_source``), both are kept under ``alignment``. ``path``: the
    dock goal's [x, y, yaw] in the station frame. A cycle succeeds when it docked and undocked,
    as a lockstep cycle does; move_base failures count (the thesis counted them).
    """
    n = int(cycle["cycle"])
    far = list(cycle["far_point"])
    step = cycle.get("failed_step")
    code = cycle.get("dock_result")
    record: Dict[str, Any] = {
        "version": RECORD_VERSION, "run_id": f"{ctx.session}-{n:05d}", "suite": ctx.suite,
        "group": ctx.group, "seed": int(ctx.seed), "source": ctx.source,
        "config": dict(ctx.config, mode=cycle.get("mode", "cycle"), station=ctx.station.name, start=far, index=n),
        "success": False, "result": code, "result_name": _result_name(code), "failure": "",
        "phase": "", "message": cycle.get("dock_message") or "", "lateral_mm": None,
        "longitudinal_mm": None, "yaw_deg": None,
        # The robot has no ground truth; the ROS simulation has, unless it was not published.
        "alignment_source": "station_estimate" if ctx.source == "robot" else "ground_truth",
        "dock_time_s": None, "undock_result": cycle.get("undock_result"),
        "start_station_frame": [round(v, 4) for v in Pose2D(*far).relative_to(ctx.station.pose)],
        "path": [[round(float(v), 4) for v in p] for p in path], "faults": {},
        "sim_time_s": round(max(ros_time_s, 0.0), 3), "wall_time_s": round(max(wall_time_s, 0.0), 3),
        "alignment": {"ground_truth": alignment_fields(truth), "station_estimate": alignment_fields(estimate)},
        "charge": {k: cycle[k] for k in CHARGE_FIELDS if k in cycle} or None,
    }
    if "attempts" in cycle:                  # dock_retry: each attempt's result (attempt_name)
        record["attempts"] = list(cycle["attempts"])
    if step in ("far point", "approach point"):
        record.update(failure="move_base", phase="far_point" if step == "far point" else "move_base",
                      message=cycle.get("failure", ""))
    elif not cycle.get("docked"):
        record.update(failure=_result_name(code) or "dock", phase=cycle.get("dock_phase") or "",
                      message=cycle.get("dock_message") or cycle.get("failure", ""))
    else:
        record["dock_time_s"] = cycle.get("dock_time_s")
        measured = truth if truth is not None else estimate
        if measured is not None:
            record.update(alignment_fields(measured))
            record["alignment_source"] = "ground_truth" if truth is not None else "station_estimate"
        undock = cycle.get("undock_result")
        if cycle.get("mode") in DOCK_MODES:     # docking goals only, no undock
            record["success"] = True
        elif undock == DockingResult.SUCCESS and step != "undock":
            record["success"] = True
        else:
            record.update(failure="undock_" + (_result_name(undock) or "NONE"), phase="UNDOCKING",
                          message=cycle.get("undock_message") or cycle.get("failure", ""))
    return record
