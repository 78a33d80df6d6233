"""The dock -> charge -> undock test loop's logic (nodes/leela_docking_testing), pure Python.

Its parameters (config/testing.yaml), how a goal is judged (status AND result code), the charge
step (stand for a time, or until the battery is full), and the per-cycle line and the RESULT
summary it prints. Times in seconds of the caller's clock (the node: ROS time, sim time in
simulation).
"""
from __future__ import annotations

import math
import statistics
from dataclasses import dataclass, field
from typing import Any, Dict, List, NamedTuple, Optional

from .config import non_negative, one_of, positive
from .errors import DockingResult
from .geometry import Pose2D
from .room import Room
from .robot_model import CONNECTOR_X_HOME, default_connector_x
from .sim.battery import SupplyStatus

# actionlib_msgs/GoalStatus values (test_ros_testing_loop.py checks them against the message).
GOAL_STATUS_NAMES = {0: "PENDING", 1: "ACTIVE", 2: "PREEMPTED", 3: "SUCCEEDED", 4: "ABORTED",
                     5: "REJECTED", 6: "PREEMPTING", 7: "RECALLING", 8: "RECALLED", 9: "LOST"}

CHARGE_UNTIL = ("time", "full")


@dataclass
class TestingParams:
    """Parameters of leela_docking_testing (config/testing.yaml)."""

    __test__ = False                   # not a pytest test class, whatever its name

    cycles: int = 3                    # cycles to run; 0 runs forever
    # [x, y, yaw] in map, one at random per cycle; [] = the room's far points of `station`
    # (config/rooms.yaml): its first, or all of them with `triple`
    far_points: list = field(default_factory=list)
    triple: bool = False
    rooms_file: str = ""               # "" = the package's config/rooms.yaml
    room: str = ""                     # "" = its first room
    charge_until: str = "time"         # time: stand charge_time; full: until the battery is full
    charge_time: float = 5.0           # s standing in the station (thesis verification: 90 s)
    charge_timeout: float = 28800.0    # s, longest wait for a full battery (charge_until: full)
    full_voltage: float = 13.4         # V, with full_current: a full battery on a CC-CV charger ...
    full_current: float = 0.2          # A, ... tapers below this at above full_voltage
    seed: int = 0                      # random choice of far point
    stations_file: str = ""
    station: str = "room301"
    # m, for the alignment at contact: not a parameter (TESTING_MOVED), the URDF's connector_joint
    robot_connector_x: float = field(default_factory=default_connector_x)
    server_timeout: float = 60.0       # s
    move_base_timeout: float = 120.0   # s
    docking_timeout: float = 240.0     # s
    results_file: str = ""             # if set, a JSON file with every cycle and the summary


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
    "far_points": check_far_points,
    "cycles": non_negative,
    "charge_until": one_of(CHARGE_UNTIL),
    "charge_time": non_negative,
    "charge_timeout": positive,
    "full_voltage": positive,
    "full_current": positive,
}


# -- goals ------------------------------------------------------------------------------------

def status_name(status: Optional[int]) -> str:
    return GOAL_STATUS_NAMES.get(status, str(status))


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

def result_name(code: Optional[int]) -> str:
    if code is None:
        return "-"
    try:
        return f"{DockingResult(code).name}({code})"
    except ValueError:
        return str(code)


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


def cycle_line(n: int, total, record: Dict[str, Any]) -> str:
    """The line printed after each cycle."""
    line = f"cycle {n}/{total}: dock={_goal_text(record, 'dock')}"
    if "lateral_mm" in record:
        line += f" lateral_mm={record['lateral_mm']:+.1f} yaw_deg={record['yaw_deg']:+.2f}"
    if "dock_time_s" in record:
        line += f" dock_time_s={record['dock_time_s']:.1f}"
    line += charge_text(record)
    line += f" undock={_goal_text(record, 'undock')}"
    if "failure" in record:
        line += f" [{record['failure']}]"
    return line


def summary(cycles: List[Dict[str, Any]]) -> str:
    """``RESULT docked=K/N lateral_mm_median=X yaw_deg_median=Y`` (medians of |values|)."""
    docked = [c for c in cycles if c["docked"]]
    lateral = [abs(c["lateral_mm"]) for c in docked if "lateral_mm" in c]
    yaw = [abs(c["yaw_deg"]) for c in docked if "yaw_deg" in c]
    med = (lambda v: f"{statistics.median(v):.1f}" if v else "nan")
    med_yaw = (lambda v: f"{statistics.median(v):.2f}" if v else "nan")
    return (f"RESULT docked={len(docked)}/{len(cycles)} lateral_mm_median={med(lateral)} "
            f"yaw_deg_median={med_yaw(yaw)}")
