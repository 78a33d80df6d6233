"""The one set of parameter checks (leela_docking.core.config) and the readers that name a parameter."""
import math
import os
import re
from dataclasses import dataclass

import pytest

from leela_docking.core.config import (all_of, at_least, dataclass_from_params, finite, greater_than,
                                       in_range, non_negative, one_of, positive, probability, read_pose2d,
                                       reject_moved)
from leela_docking.core.errors import ConfigError
from leela_docking.core.geometry import Pose2D

SRC = os.path.join(os.path.dirname(__file__), "..", "..", "src", "leela_docking")


@pytest.mark.parametrize("check, good, bad, text", [
    (positive, [1e-9, 3], [0, -1], "must be > 0"),
    (non_negative, [0, 2.5], [-1e-9], "must be >= 0"),
    (probability, [0, 0.5, 1], [-0.1, 1.01], "must be in [0, 1]"),
    (in_range(0, 0.1, low_open=True), [0.1, 0.05], [0, 0.11], "must be in (0, 0.1]"),
    (in_range(0, 1, high_open=True), [0, 0.99], [1, -0.1], "must be in [0, 1)"),
    (in_range(0, 200, low_open=True, note="Hz"), [200], [0, 201], "must be in (0, 200] Hz"),
    (at_least(2), [2, 3], [1.9], "must be >= 2"),
    (at_least(0, "(0 = never)"), [0], [-1], "must be >= 0 (0 = never)"),
    (greater_than(1), [1.5], [1], "must be > 1"),
    (in_range(high=5), [5, -10], [5.1], "must be <= 5"),
    (one_of(("a", "b")), ["a"], ["c"], "must be one of ['a', 'b']"),
    (one_of((1, 2), "must be 1 or 2"), [2], [3], "must be 1 or 2"),
    (all_of(positive, in_range(high=1)), [0.5], [0, 2], None),
    (finite, [0.0, -3], [math.inf, math.nan, "x"], "must be finite"),
])
def test_each_check_accepts_its_range_and_says_what_is_wrong(check, good, bad, text):
    for value in good:
        assert check(value) is None, value
    for value in bad:
        problem = check(value)
        assert problem, value
        if text is not None:
            assert problem == text


def test_in_range_needs_a_limit():
    with pytest.raises(ValueError):
        in_range()


@dataclass
class Example:
    speed: float = 1.0
    connector_x: float = 0.18


def test_a_moved_parameter_is_refused_with_where_it_lives_now():
    moved = {"connector_x": "connector_joint's x in the URDF"}
    assert dataclass_from_params(Example, {"speed": 2.0}, "ns/", {"speed": positive}, moved) == \
        Example(2.0, 0.18)
    with pytest.raises(ConfigError, match=r"ns/connector_x.*no longer a parameter.*URDF"):
        dataclass_from_params(Example, {"connector_x": 0.2}, "ns/", moved=moved)
    with pytest.raises(ConfigError, match="'ns/speed': must be > 0, got -1"):
        dataclass_from_params(Example, {"speed": -1.0}, "ns/", {"speed": positive}, moved)
    reject_moved({"other": 1}, moved)          # nothing moved in it: no error


def test_no_module_writes_its_own_copy_of_a_check():
    """Every range check is built from config's helpers: no private _positive, no
    ``lambda v: None if v > 0 else "must be > 0"``."""
    copies = re.compile(r"def _(positive|non_negative|nonneg|pos|probability|unit|rate)\b"
                        r"|lambda v: None if .* else \"must be (>|<|in) ")
    found = []
    nodes = os.path.join(SRC, "..", "..", "nodes")
    tree = list(os.walk(SRC)) + [(nodes, [], os.listdir(nodes))]
    for folder, _dirs, files in tree:
        for name in files:
            if (name.endswith(".py") or folder == nodes) and name != "config.py":
                path = os.path.join(folder, name)
                with open(path) as f:
                    for number, line in enumerate(f, 1):
                        if copies.search(line):
                            found.append(f"{os.path.relpath(path, SRC)}:{number}: {line.strip()}")
    assert not found, "\n".join(found)


@pytest.mark.parametrize("value", [None, [1.0, 2.0], [1.0, 2.0, 3.0, 4.0], [1.0, "x", 0.0],
                                   [1.0, float("nan"), 0.0], [True, 0.0, 0.0], "1 2 3"])
def test_a_stored_pose_that_is_not_three_finite_numbers_is_refused_by_name(value):
    with pytest.raises(ConfigError, match="dock_start_pose"):
        read_pose2d(value, "/leela_docking/dock_start_pose")


def test_a_stored_pose_reads_as_x_y_yaw():
    assert read_pose2d([1, -0.5, 3.0], "p") == Pose2D(1.0, -0.5, 3.0)
