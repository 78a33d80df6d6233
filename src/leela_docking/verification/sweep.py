"""bench/verify --sweep: one suite run once per value of one of its parameters.

    --sweep SECTION.FIELD=START:STOP:STEP   START, START + STEP, ... up to STOP (STOP included
                                            when it falls on the grid, within GRID_TOLERANCE of
                                            a step)
    --sweep SECTION.FIELD=V1,V2,...         the values listed

``SECTION`` is one of ``SECTIONS``: the suite's ``noise`` sections (``camera``, ``motor``,
``navigation``: the model dataclasses of config/simulation.yaml, as suites.py names them), its
``faults`` (sim.lockstep.FaultParams), its ``timing`` (SensorTiming) and ``docking`` (the core's
parameters of config/docking.yaml: CoreNodeParams, SessionParams and DockingParams, those a
suite's ``docking`` section and ``--guidance`` override) or ``lidar`` (LidarSafetyParams, of
config/lidar_safety.yaml). ``FIELD`` is any numeric field of the section's dataclasses, read from
the classes when the sweep is parsed (a field added to a class
can be swept as it lands). Text and true/false fields cannot be swept.

The runs of every value are the same runs (the suite's run ids, seeds and starts), each with the
one parameter set as if the suite file said so; the value is recorded in the run's
configuration (its section, and ``sweep``: ``{param, value}``). Every value is checked before
anything runs: by the suite file's checks, then by every check the run itself makes on its
configuration (the world of the value's first run is built, not run: MOTOR_CHECKS and the like,
and the checks across fields the models make when they are built).
"""
from __future__ import annotations

import decimal
import math
from dataclasses import fields
from typing import Any, Dict, List, Mapping, NamedTuple, Optional, Sequence, Tuple

from . import runner, suites

MAX_VALUES = 100
SECTIONS = tuple(suites.NOISE_SECTIONS) + ("faults", "timing", "docking", "lidar")
GRID_TOLERANCE = 1e-6      # of a step: a STOP this near the grid is on it


class SweepError(ValueError):
    """A --sweep that cannot be run; the message names the problem."""

    def __init__(self, problem: str):
        super().__init__(f"--sweep: {problem}")


class Sweep(NamedTuple):
    """One parameter and its values (in the order given)."""

    section: str
    field: str
    values: Tuple[Any, ...]

    @property
    def param(self) -> str:
        return f"{self.section}.{self.field}"


def section_classes(section: str) -> List[type]:
    """The dataclasses whose fields a section's keys are."""
    if section in suites.NOISE_SECTIONS:
        return [suites.noise_class(section)]
    if section == "faults":
        from ..sim.lockstep import FaultParams
        return [FaultParams]
    if section == "timing":
        from ..sim.lockstep import SensorTiming
        return [SensorTiming]
    if section == "docking":
        from ..core.docking import DockingParams
        from ..core.session import CoreNodeParams, SessionParams
        return [CoreNodeParams, SessionParams, DockingParams]
    if section == "lidar":
        from ..safety.zones import LidarSafetyParams
        return [LidarSafetyParams]
    raise SweepError(f"unknown section {section!r} (sections: {', '.join(SECTIONS)})")


def _excluded(section: str) -> Sequence[str]:
    """Fields of a section's classes that are no keys of it (set from elsewhere)."""
    if section == "docking":
        from ..core.docking import MOVED_PARAMETERS
        return tuple(MOVED_PARAMETERS)
    return ()


def section_fields(section: str) -> Tuple[Dict[str, type], Dict[str, Any]]:
    """(numeric fields: name -> int or float, other fields: name -> default) of ``section``."""
    numeric: Dict[str, type] = {}
    other: Dict[str, Any] = {}
    excluded = _excluded(section)
    for cls in section_classes(section):
        for f in fields(cls):
            if f.name in excluded:
                continue
            if isinstance(f.default, (int, float)) and not isinstance(f.default, bool):
                numeric[f.name] = int if isinstance(f.default, int) else float
            else:
                other[f.name] = f.default
    return numeric, other


def _decimal(text: str, where: str) -> decimal.Decimal:
    try:
        value = decimal.Decimal(text.strip())
    except decimal.InvalidOperation:
        raise SweepError(f"{where}: {text.strip()!r} is not a number") from None
    if not value.is_finite() or not math.isfinite(float(value)):
        raise SweepError(f"{where}: {text.strip()!r} is not a finite number")
    return value


def parse_values(text: str, where: str = "values") -> List[float]:
    """The values of ``START:STOP:STEP`` or ``V1,V2,...`` (SweepError naming the problem)."""
    text = text.strip()
    if not text:
        raise SweepError(f"{where}: no values")
    if ":" in text:
        parts = text.split(":")
        if len(parts) != 3:
            raise SweepError(f"{where}: a range is START:STOP:STEP, got {text!r}")
        start, stop, step = (_decimal(p, where) for p in parts)
        if step <= 0:
            raise SweepError(f"{where}: the step must be > 0, got {parts[2].strip()}")
        if stop < start:
            raise SweepError(f"{where}: empty range {text!r}: stop {parts[1].strip()} is below start "
                             f"{parts[0].strip()}")
        steps = (stop - start) / step
        last = int((steps + decimal.Decimal(GRID_TOLERANCE)).to_integral_value(decimal.ROUND_FLOOR))
        if last + 1 > MAX_VALUES:
            raise SweepError(f"{where}: {text!r} gives {last + 1} values; at most {MAX_VALUES}")
        values = [start + i * step for i in range(last + 1)]
        if abs(values[-1] - stop) <= step * decimal.Decimal(GRID_TOLERANCE):
            values[-1] = stop
        return [float(v) for v in values]
    items = text.split(",")
    if len(items) > MAX_VALUES:
        raise SweepError(f"{where}: {len(items)} values; at most {MAX_VALUES}")
    values = [float(_decimal(item, where)) for item in items]
    for i, v in enumerate(values):
        if v in values[:i]:
            raise SweepError(f"{where}: the value {value_text(v)} is listed twice")
    return values


def parse_sweep(text: str) -> Sweep:
    """``SECTION.FIELD=VALUES`` checked against the section's dataclasses (not yet against the
    parameter's own checks: ``configurations`` does that, for a suite)."""
    param, eq, values = text.partition("=")
    param = param.strip()
    if not eq or not param:
        raise SweepError(f"must be SECTION.FIELD=START:STOP:STEP or SECTION.FIELD=V1,V2,...; got {text!r}")
    section, dot, name = param.partition(".")
    if not dot or not section or not name:
        raise SweepError(f"{param!r} is not SECTION.FIELD (sections: {', '.join(SECTIONS)})")
    if section not in SECTIONS:
        raise SweepError(f"unknown section {section!r} in {param!r} (sections: {', '.join(SECTIONS)})")
    numeric, other = section_fields(section)
    if name in other:
        raise SweepError(f"{param} is not a number (its default is {other[name]!r}): only numeric fields "
                         f"can be swept (numeric fields of {section}: {', '.join(sorted(numeric))})")
    if name not in numeric:
        raise SweepError(f"unknown field {name!r} of {section} (known: {', '.join(sorted(numeric))})")
    parsed = parse_values(values, param)
    if numeric[name] is int:
        parsed = [int(v) if float(v).is_integer() else v for v in parsed]
    return Sweep(section, name, tuple(parsed))


def value_text(value) -> str:
    """A value as the SWEEP lines, the table and the folder names show it."""
    return str(value) if isinstance(value, int) else f"{value:.12g}"


def apply(container: Mapping[str, Any], section: str, name: str, value) -> Dict[str, Any]:
    """A copy of a suite or a run configuration (the same layout) with ``section.name`` set."""
    out = dict(container)
    if section in suites.NOISE_SECTIONS:
        noise = dict(out.get("noise") or {})
        noise[section] = dict(noise.get(section) or {}, **{name: value})
        out["noise"] = noise
    else:
        out[section] = dict(out.get(section) or {}, **{name: value})
    return out


def configurations(sweep: Sweep, suite: Mapping[str, Any], runs: int, stations, camera: str = "fake",
                   guidance: Optional[str] = None) -> List[Tuple[Any, List[Dict[str, Any]]]]:
    """(value, the run configurations of that value) for every value of ``sweep``: runs 0 ..
    runs - 1 of ``suite``, the same for every value but for the parameter. SweepError naming
    the parameter and the value when a value fails the suite file's or the run's own checks."""
    base = suites.draw_runs(suite, runs, stations, camera, guidance)
    batches = []
    for value in sweep.values:
        where = f"{sweep.param}={value_text(value)}"
        try:
            suites.check_suite(apply(suite, sweep.section, sweep.field, value), where, stations)
            configs = [dict(apply(c, sweep.section, sweep.field, value), sweep={"param": sweep.param, "value": value})
                       for c in base]
            runner.build_world(configs[0])
        except Exception as error:  # SuiteError, ConfigError; anything else: named
            message = str(error) if isinstance(error, ValueError) else f"{type(error).__name__}: {error}"
            if not message.startswith(where):
                message = f"{where}: {message}"
            raise SweepError(message) from None
        batches.append((value, configs))
    return batches


def folder_name(sweep: Sweep, value) -> str:
    """The report's sub-folder of one value (its <suite>_runs.jsonl: --replay RUN_ID --out it)."""
    return f"{sweep.param}={value_text(value)}"
