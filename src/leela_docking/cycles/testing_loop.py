"""The dock -> charge -> undock test loop's logic (nodes/leela_docking_testing), pure Python.

Its parameters (config/testing.yaml), how a goal is judged (status AND result code), the charge
step (stand for a time, or until the battery is full), the per-cycle line and the RESULT
summary it prints, the node's own record of a cycle (``loop_record``; the cycle and its
bench/verify record are cycles.cycle's), and the alignment at contact from the docking core's
station estimate (``estimate_alignment``, on the robot). Times in seconds of the caller's clock (the
node: ROS time, sim time in simulation).
"""
from __future__ import annotations

import math
import statistics
from dataclasses import dataclass, field, replace
from typing import Any, Dict, List, Mapping, NamedTuple, Optional, Sequence

from ..core.config import non_negative, one_of, positive
from ..core.geometry import Pose2D
from ..core.room import Room
from ..core.robot_model import CONNECTOR_X_HOME, default_connector_x
from ..hardware.connector import SupplyStatus
from ..core.station import ConnectorAlignment, connector_alignment
from ..core.station import Station
from .cycle import MODES, CycleResult, alignment_fields, measured_alignment, result_name
from .records import SOURCES, RecordIdentity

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
                                       #   attempts (move_base to the approach point, docking goal);
                                       #   dock_undock: dock where the robot stands, charge, undock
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

def result_label(code: Optional[int]) -> str:
    """A result code as the cycle line shows it: ``NAME(code)``, the bare code for one the action
    does not define, ``-`` for none."""
    if code is None:
        return "-"
    name = result_name(code)
    return str(code) if name.startswith("UNKNOWN_") else f"{name}({code})"


def _goal_text(record: Dict[str, Any], which: str) -> str:
    text = result_label(record.get(f"{which}_result"))
    status = record.get(f"{which}_status")
    if status is not None and status != "SUCCEEDED":
        text = f"{status}:{text}"
    return text


def charge_text(record: Dict[str, Any]) -> str:
    """The cycle line's charge part ("" without a charge step; fields it lacks are not shown)."""
    if "charge_end" not in record:
        return ""
    if record.get("charge_current_a") is None:
        return f" charge={record['charge_end']} (no battery_state)"
    text = f" charge_A={record['charge_current_a']:+.2f}"
    if record.get("voltage_after_v") is not None:
        text += f" after_V={record['voltage_after_v']:.2f}"
    if record.get("soc_after") is not None:
        text += f" after_soc={100.0 * record['soc_after']:.1f}%"
    if record["charge_end"] != "time":
        text += f" charge={record['charge_end']}({record.get('charge_s', 0.0):.0f}s)"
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


# -- the records ----------------------------------------------------------------------------------

def estimate_alignment(station: Station, odom_T_station: Pose2D, odom_T_base: Pose2D,
                       robot_connector_x: float) -> ConnectorAlignment:
    """The plates' alignment as the docking core sees it: base_link (``odom_T_base``, /odom)
    expressed in the station frame the core estimates (``odom_T_station``, its tf
    ``odom -> station_estimate``), measured by the simulator's own ``connector_alignment`` with
    the station placed at that frame's origin (its ``connector_offset`` kept)."""
    station_T_base = odom_T_base.relative_to(odom_T_station)
    return connector_alignment(replace(station, pose=Pose2D(0.0, 0.0, 0.0)), station_T_base,
                               robot_connector_x)


class RecordContext(NamedTuple):
    """What every record of one test-loop session shares."""

    source: str                 # robot | ros
    suite: str                  # the protocol followed (a suite of config/verification/)
    group: str                  # its part (thesis: station1_B, station2_DEF)
    session: str                # the run ids' prefix, unique per session (e.g. robot-20190520-101500)
    seed: int                   # the far-point seed
    config: Mapping[str, Any]   # the session's configuration (far points, charge, limits, ...)

    def identity(self, n: int, station: Station, mode: str, start: Optional[Pose2D]) -> RecordIdentity:
        """The record identity of cycle ``n`` (at ``station``, from ``start``)."""
        config = dict(self.config, mode=mode, station=station.name, index=n,
                      start=list(start) if start is not None else None)
        return RecordIdentity(f"{self.session}-{n:05d}", self.suite, self.group, int(self.seed), self.source, config)


def loop_record(n: int, result: CycleResult, station: str, map_path: Sequence[Sequence[float]]) -> Dict[str, Any]:
    """The node's own record of cycle ``n`` (its line, its results_file): each goal's result code,
    actionlib status and text, the step that failed, the alignment at contact, the charge fields,
    and the DOCK goals' path in the map (``map_path``)."""
    record: Dict[str, Any] = {"cycle": n, "mode": result.mode, "station": station, "docked": result.docked,
                              "dock_result": None, "undock_result": None,
                              "far_point": list(result.start) if result.start is not None else None}
    for which, end in (("dock", result.dock), ("undock", result.undock)):
        if end is not None:
            record.update({f"{which}_result": end.docking_result, f"{which}_status": end.status,
                           f"{which}_message": end.text})
    if result.dock_time_s is not None:
        record.update(dock_phase=result.dock.phase if result.dock is not None else "",
                      dock_time_s=round(result.dock_time_s, 2), path=[list(p) for p in map_path])
    if result.attempts is not None:
        record["attempts"] = list(result.attempts)
    measured, source = measured_alignment(result)
    if result.docked and measured is not None:
        record.update(alignment_fields(measured), alignment_source=source)
    record.update(result.charge or {})
    if result.failed_step:
        record.update(failed_step=result.failed_step, failure=result.failed.text if result.failed else "")
    return record
