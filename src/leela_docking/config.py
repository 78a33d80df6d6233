"""Checked reading of parameters from plain dicts (YAML or the ROS parameter server).

Every reader names the parameter in the ``ConfigError`` it raises, so a node stops at start-up
with a message such as ``parameter 'docking/cruise_speed': must be > 0, got -0.1``.
"""
from __future__ import annotations

import math
from dataclasses import fields
from typing import Any, Callable, Mapping, Optional

from .errors import ConfigError

_MISSING = object()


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
                          checks: Mapping[str, Callable[[Any], Optional[str]]] = None):
    """Build the dataclass ``cls`` from ``source``: defaults from the class, unknown keys rejected.

    Numeric fields must be numbers; ``checks`` maps a field to a function returning an error text
    (or None) for its value.
    """
    checks = checks or {}
    names = [f.name for f in fields(cls)]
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
    for name, check in checks.items():
        problem = check(getattr(instance, name))
        if problem:
            raise ConfigError(prefix + name, f"{problem}, got {getattr(instance, name)!r}")
    return instance


def positive(value) -> Optional[str]:
    return None if value > 0 else "must be > 0"


def non_negative(value) -> Optional[str]:
    return None if value >= 0 else "must be >= 0"
