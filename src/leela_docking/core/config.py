"""Checked reading of parameters from plain dicts (YAML or the ROS parameter server).

Every reader names the parameter in the ``ConfigError`` it raises, so a node stops at start-up
with a message such as ``parameter 'docking/cruise_speed': must be > 0, got -0.1``.
"""
from __future__ import annotations

import math
import os
from dataclasses import fields
from typing import TYPE_CHECKING, Any, Callable, Mapping, Optional

from .errors import ConfigError

if TYPE_CHECKING:  # for the annotation only: read_pose2d imports it when called
    from .geometry import Pose2D

_MISSING = object()


def package_file(*parts: str) -> str:
    """A file of the leela_docking package, e.g. ``package_file("config", "stations.yaml")``: in
    the source tree this module lives in (also a catkin devel space), else where rospkg finds the
    installed package."""
    here = os.path.dirname(os.path.abspath(__file__))
    path = os.path.normpath(os.path.join(here, "..", "..", "..", *parts))
    if os.path.exists(path):
        return path
    try:
        import rospkg
        return os.path.join(rospkg.RosPack().get_path("leela_docking"), *parts)
    except Exception:  # no ROS: the source-tree path, so the error names the file looked for
        return path


def read_number(source: Mapping[str, Any], name: str, default: Any = _MISSING, *,
                prefix: str = "", minimum: Optional[float] = None,
                maximum: Optional[float] = None, strict_minimum: bool = False,
                integer: bool = False) -> float:
    """Read a finite number named ``name`` from ``source``; check its range."""
    full = prefix + name
    value = source.get(name, default)
    if value is _MISSING:
        raise ConfigError(full, "is missing")
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(full, f"must be a number, got {value!r}")
    if integer and int(value) != value:
        raise ConfigError(full, f"must be an integer, got {value!r}")
    if not math.isfinite(value):
        raise ConfigError(full, f"must be finite, got {value!r}")
    if minimum is not None:
        if strict_minimum and not value > minimum:
            raise ConfigError(full, f"must be > {minimum}, got {value!r}")
        if not strict_minimum and not value >= minimum:
            raise ConfigError(full, f"must be >= {minimum}, got {value!r}")
    if maximum is not None and not value <= maximum:
        raise ConfigError(full, f"must be <= {maximum}, got {value!r}")
    return int(value) if integer else float(value)


def read_choice(source: Mapping[str, Any], name: str, choices, default: Any = _MISSING, *,
                prefix: str = "") -> Any:
    value = source.get(name, default)
    if value is _MISSING:
        raise ConfigError(prefix + name, "is missing")
    if value not in choices:
        raise ConfigError(prefix + name, f"must be one of {sorted(choices)}, got {value!r}")
    return value


def read_string(source: Mapping[str, Any], name: str, default: Any = _MISSING, *,
                prefix: str = "") -> str:
    value = source.get(name, default)
    if value is _MISSING:
        raise ConfigError(prefix + name, "is missing")
    if not isinstance(value, str) or not value:
        raise ConfigError(prefix + name, f"must be a non-empty string, got {value!r}")
    return value


def reject_unknown(source: Mapping[str, Any], known, prefix: str = "") -> None:
    """A misspelt parameter is an error, not a silently ignored default."""
    unknown = sorted(set(source) - set(known))
    if unknown:
        raise ConfigError(prefix + unknown[0], f"is not a known parameter (known: {sorted(known)})")


def dataclass_from_params(cls, source: Mapping[str, Any], prefix: str = "",
                          checks: Mapping[str, Callable[[Any], Optional[str]]] = None,
                          moved: Optional[Mapping[str, str]] = None):
    """Build the dataclass ``cls`` from ``source``: defaults from the class, unknown keys rejected.

    Numeric fields must be numbers; ``checks`` maps a field to a function returning an error text
    (or None) for its value (see ``in_range`` and the checks below). ``moved`` names parameters
    whose value now lives elsewhere (``reject_moved``); such a key is refused even where it is
    still a field of ``cls`` (filled in by the caller from its one home).
    """
    checks = checks or {}
    reject_moved(source, moved or {}, prefix)
    names = [f.name for f in fields(cls) if f.name not in (moved or {})]
    reject_unknown(source, names, prefix)
    values = {}
    for f in fields(cls):
        if f.name not in source:
            continue
        value = source[f.name]
        default = f.default
        if isinstance(default, bool):
            if not isinstance(value, bool):
                raise ConfigError(prefix + f.name, f"must be true or false, got {value!r}")
        elif isinstance(default, (int, float)):
            value = read_number(source, f.name, prefix=prefix, integer=isinstance(default, int))
        elif isinstance(default, str):
            if default == "" and value == "":
                pass  # an optional text left empty: the documented "use the default" value
            else:
                value = read_string(source, f.name, prefix=prefix)
        values[f.name] = value
    instance = cls(**values)
    run_checks(instance, checks, prefix)
    return instance


# -- checks ---------------------------------------------------------------------------------
# A check takes a parameter's value and returns None when it is good, else what is wrong with it
# ("must be > 0"); the readers above add the name and the value. One set for every parameter of
# the package: build a range with ``in_range``, join several with ``all_of``.
Check = Callable[[Any], Optional[str]]


def _number_text(v: float) -> str:
    return f"{v:g}"


def in_range(low: Optional[float] = None, high: Optional[float] = None, *, low_open: bool = False,
             high_open: bool = False, note: str = "") -> Check:
    """A check that a number lies in [low, high] (either end open, or absent: no limit there).

    ``note`` is added to the message: a unit ("Hz") or what a limit value means ("(0: never)").
    """
    if low is None and high is None:
        raise ValueError("in_range needs a low or a high limit")
    if low is not None and high is not None:
        text = (f"must be in {'(' if low_open else '['}{_number_text(low)}, {_number_text(high)}"
                f"{')' if high_open else ']'}")
    elif low is not None:
        text = f"must be {'>' if low_open else '>='} {_number_text(low)}"
    else:
        text = f"must be {'<' if high_open else '<='} {_number_text(high)}"
    if note:
        text += " " + note

    def check(value) -> Optional[str]:
        if low is not None and not (value > low if low_open else value >= low):
            return text
        if high is not None and not (value < high if high_open else value <= high):
            return text
        return None
    return check


def at_least(low: float, note: str = "") -> Check:
    """``value >= low``."""
    return in_range(low, note=note)


def greater_than(low: float, note: str = "") -> Check:
    """``value > low``."""
    return in_range(low, low_open=True, note=note)


positive: Check = greater_than(0.0)
non_negative: Check = at_least(0.0)
probability: Check = in_range(0.0, 1.0)


def finite(value) -> Optional[str]:
    """A number that is neither NaN nor infinite (``read_number`` checks this for every number)."""
    return None if isinstance(value, (int, float)) and math.isfinite(value) else "must be finite"


def one_of(choices, text: str = "") -> Check:
    """``value in choices``; the message lists them (or says ``text``)."""
    options = tuple(choices)
    message = text or f"must be one of {list(options)}"
    return lambda value: None if value in options else message


def all_of(*checks: Check) -> Check:
    """The first problem any of ``checks`` finds."""
    def check(value) -> Optional[str]:
        for c in checks:
            problem = c(value)
            if problem:
                return problem
        return None
    return check


def run_checks(instance, checks: Mapping[str, Check], prefix: str = "") -> None:
    """Apply ``checks`` (field name -> check) to a dataclass instance; ConfigError naming the
    first bad field, with its value."""
    for name, check in checks.items():
        value = getattr(instance, name)
        problem = check(value)
        if problem:
            raise ConfigError(prefix + name, f"{problem}, got {value!r}")


def reject_moved(source: Mapping[str, Any], moved: Mapping[str, str], prefix: str = "") -> None:
    """A parameter that was removed because its value lives elsewhere now: a clear error that
    says where (``moved`` maps its name to that place), not a silently ignored value."""
    for name in sorted(moved):
        if name in source:
            raise ConfigError(prefix + name, f"is no longer a parameter: {moved[name]}")


def read_pose2d(value, name: str) -> "Pose2D":
    """A pose stored as the list ``[x, y, yaw]`` (m, m, rad) in a parameter ``name``;
    ConfigError naming it for anything else (a missing value, a wrong length, a NaN)."""
    from .geometry import Pose2D
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise ConfigError(name, f"must be [x, y, yaw], got {value!r}")
    for v in value:
        if isinstance(v, bool) or finite(v):
            raise ConfigError(name, f"must be [x, y, yaw] of finite numbers, got {value!r}")
    return Pose2D(float(value[0]), float(value[1]), float(value[2]))
