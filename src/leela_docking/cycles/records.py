"""The verifier's run record: its fields, the check of one record, and reading a file of them.

A record is one JSON object per line (``<suite>_runs.jsonl``), one per cycle, written by
cycles.cycle.cycle_record for its three sources: ``runner`` in the lockstep world (``source``
"lockstep"), and leela_docking_testing in the ROS simulation ("ros") and on the robot ("robot").
``bench/verify --compare`` reads the latter, so every field is checked here and a bad line is
named. Plain Python (no numpy, no rospy): the robot's test loop imports it.

Fields (SI units in the names; station frame: x out of the face along its normal, y to its left):

``version``              record layout, ``RECORD_VERSION``
``run_id``               unique in a file; ``suite``, ``group``: the protocol and its part
``seed``                 the run's seed (the test loop's far-point seed on the robot), or null
``source``               "lockstep", "ros" or "robot"
``config``               what the run was asked to do (a mapping)
``success``              the whole run succeeded; then ``failure`` is "", otherwise its class
``result``, ``result_name``  the dock goal's docking_result and its name (null, "" if none ran)
``failure``, ``phase``, ``message``  the failure class (cycles.cycle.failure_of: a DockingResult
                         name, "move_base", "no_station", "undock_<NAME>"; the lockstep
                         harness's "harness_error", "harness_timeout"), where it happened (the
                         core's state, or the step: far_point, approach_point, station), the text
``lateral_mm``, ``longitudinal_mm``, ``yaw_deg``  the plates' alignment at contact (null when
                         the robot did not dock), measured as ``alignment_source`` says:
                         "ground_truth" (simulation) or "station_estimate" (the docking core's
                         estimate of the station, on the robot)
``dock_time_s``          the dock goal's duration (null unless docked); ``undock_result``
``start_station_frame``  [x, y, yaw] of the start (the far point in cycles), or null
``path``                 [[x, y, yaw], ...] during the dock goal, station frame
``faults``               injected faults' counts (a mapping; {} outside the lockstep world)
``sim_time_s``, ``wall_time_s``  the run's simulated (ROS: ROS time) and wall-clock duration

Beside these (not required of a record): ``alignment`` (the errors at contact from the ground
truth and from the station estimate, each null where there is none), ``charge`` (the charge
step's fields, null without one) and ``attempts`` (dock_retry: each attempt's name).
"""
from __future__ import annotations

import json
import math
from typing import Any, Callable, Dict, List, Mapping, NamedTuple, Optional

from ..core.config import all_of, non_negative

RECORD_VERSION = 1
SOURCES = ("lockstep", "ros", "robot")
ALIGNMENT_SOURCES = ("ground_truth", "station_estimate")


class RecordError(ValueError):
    """A file of records that cannot be used; the message names the file, the line, the field."""


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _is_int(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _text(value) -> Optional[str]:
    return None if isinstance(value, str) else "must be a text"


def _nonempty_text(value) -> Optional[str]:
    return None if isinstance(value, str) and value else "must be a non-empty text"


def _int_or_null(value) -> Optional[str]:
    return None if value is None or _is_int(value) else "must be an integer or null"


def _number_or_null(value) -> Optional[str]:
    return None if value is None or _is_number(value) else "must be a finite number or null"


def _number(value) -> Optional[str]:
    return None if _is_number(value) else "must be a finite number"


_duration = all_of(_number, non_negative)     # s, a number >= 0


def _duration_or_null(value) -> Optional[str]:
    return None if value is None else _duration(value)


def _mapping(value) -> Optional[str]:
    return None if isinstance(value, dict) else "must be a mapping"


def _one_of(choices) -> Callable[[Any], Optional[str]]:
    return lambda value: None if value in choices else f"must be one of {list(choices)}"


def _pose(value) -> bool:
    return isinstance(value, list) and len(value) == 3 and all(_is_number(v) for v in value)


def _pose_or_null(value) -> Optional[str]:
    return None if value is None or _pose(value) else "must be [x, y, yaw] or null"


def _path(value) -> Optional[str]:
    if not isinstance(value, list):
        return "must be a list of [x, y, yaw]"
    for i, p in enumerate(value):
        if not _pose(p):
            return f"point {i} must be [x, y, yaw], got {p!r}"
    return None


def _version(value) -> Optional[str]:
    return None if value == RECORD_VERSION else f"must be {RECORD_VERSION} (this verifier's record layout)"


FIELDS: Dict[str, Callable[[Any], Optional[str]]] = {
    "version": _version,
    "run_id": _nonempty_text,
    "suite": _text,
    "group": _text,
    "seed": _int_or_null,
    "source": _one_of(SOURCES),
    "config": _mapping,
    "success": lambda v: None if isinstance(v, bool) else "must be true or false",
    "result": _int_or_null,
    "result_name": _text,
    "failure": _text,
    "phase": _text,
    "message": _text,
    "lateral_mm": _number_or_null,
    "longitudinal_mm": _number_or_null,
    "yaw_deg": _number_or_null,
    "alignment_source": _one_of(ALIGNMENT_SOURCES),
    "dock_time_s": _duration_or_null,
    "undock_result": _int_or_null,
    "start_station_frame": _pose_or_null,
    "path": _path,
    "faults": _mapping,
    "sim_time_s": _duration,
    "wall_time_s": _duration,
}


class RecordIdentity(NamedTuple):
    """What names a run and what it was asked to do (the fields every record starts with)."""

    run_id: str
    suite: str
    group: str
    seed: Optional[int]
    source: str                  # one of SOURCES
    config: Mapping[str, Any]


def blank_record(identity: RecordIdentity) -> Dict[str, Any]:
    """A record of a run that did nothing yet: failed, with no failure class (the writer names
    one). Its alignment is measured on the ground truth, except on the robot (the station estimate)."""
    return {"version": RECORD_VERSION, "run_id": identity.run_id, "suite": identity.suite,
            "group": identity.group, "seed": identity.seed, "source": identity.source,
            "config": dict(identity.config), "success": False, "result": None, "result_name": "",
            "failure": "", "phase": "", "message": "", "lateral_mm": None, "longitudinal_mm": None,
            "yaw_deg": None,
            "alignment_source": "station_estimate" if identity.source == "robot" else "ground_truth",
            "dock_time_s": None, "undock_result": None, "start_station_frame": None, "path": [],
            "faults": {}, "sim_time_s": 0.0, "wall_time_s": 0.0}


def check_record(record: Any) -> Optional[str]:
    """None for a usable record, else what is wrong with it, naming the field. Fields beyond
    ``FIELDS`` are allowed (the test loop adds its charge step's)."""
    if not isinstance(record, dict):
        return f"must be a JSON object, got {type(record).__name__}"
    for name, check in FIELDS.items():
        if name not in record:
            return f"field '{name}' is missing"
        problem = check(record[name])
        if problem:
            return f"field '{name}' {problem}, got {record[name]!r}"
    if record["success"] and record["failure"]:
        return f"field 'failure' must be \"\" for a successful run, got {record['failure']!r}"
    if not record["success"] and not record["failure"]:
        return "field 'failure' must name the failure class of a failed run, got \"\""
    return None


def read_records(path: str) -> List[Dict[str, Any]]:
    """The checked records of a JSON-lines file (blank lines skipped). RecordError naming
    ``path:line`` for a line that is not JSON, not a usable record, or repeats a run_id, and
    for a file without records."""
    records: List[Dict[str, Any]] = []
    seen: Dict[str, int] = {}
    try:
        f = open(path)
    except OSError as error:
        raise RecordError(f"{path}: cannot read: {error.strerror or error}") from None
    with f:
        for number, line in enumerate(f, start=1):
            if not line.strip():
                continue
            try:
                record = json.loads(line)
            except json.JSONDecodeError as error:
                raise RecordError(f"{path}:{number}: not JSON ({error})") from None
            problem = check_record(record)
            if problem:
                raise RecordError(f"{path}:{number}: not a verifier record: {problem}")
            if record["run_id"] in seen:
                raise RecordError(f"{path}:{number}: run_id {record['run_id']!r} repeats line "
                                  f"{seen[record['run_id']]}")
            seen[record["run_id"]] = number
            records.append(record)
    if not records:
        raise RecordError(f"{path}: no records")
    return records


def append_record(path: str, record: Mapping[str, Any]) -> None:
    """Append one record as a JSON line (opened and closed each time: an interrupted run keeps
    every cycle before it, and a long run holds no file open)."""
    with open(path, "a") as f:
        f.write(json.dumps(record, sort_keys=True) + "\n")
