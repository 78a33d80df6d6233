"""The constants of action/leela_docking.action equal the enums of leela_docking.core.errors.

Pure test (no rospy, no generated messages): the .action file is parsed as text, so it also runs
under Python 3.8 without ROS.
"""
import re
from pathlib import Path

import pytest

from leela_docking.core.errors import DockingCommand, DockingResult, DockingState

ACTION_FILE = Path(__file__).resolve().parents[2] / "action" / "leela_docking.action"

_CONSTANT = re.compile(r"^(\w+)\s+([A-Z][A-Z0-9_]*)\s*=\s*(-?\d+)$")
_FIELD = re.compile(r"^([\w/]+(?:\[\d*\])?)\s+([a-z_][a-z0-9_]*)$")


def _parse_action(text):
    """Return three dicts (goal, result, feedback): constants {name: (type, value)}, fields [(type, name)]."""
    parts = [[]]
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].strip()
        if line == "---":
            parts.append([])
        elif line:
            parts[-1].append(line)
    assert len(parts) == 3, "an .action file has goal, result and feedback separated by ---"
    parsed = []
    for lines in parts:
        constants, fields = {}, []
        for line in lines:
            constant = _CONSTANT.match(line)
            field = _FIELD.match(line)
            if constant:
                constants[constant.group(2)] = (constant.group(1), int(constant.group(3)))
            elif field:
                fields.append((field.group(1), field.group(2)))
            else:
                raise AssertionError("unparsable line in %s: %r" % (ACTION_FILE.name, line))
        parsed.append({"constants": constants, "fields": fields})
    return parsed


@pytest.fixture(scope="module")
def action():
    goal, result, feedback = _parse_action(ACTION_FILE.read_text())
    return {"goal": goal, "result": result, "feedback": feedback}


@pytest.mark.parametrize("part, enum", [
    ("goal", DockingCommand),
    ("result", DockingResult),
    ("feedback", DockingState),
])
def test_constants_equal_enum(action, part, enum):
    constants = action[part]["constants"]
    assert {name: value for name, (_, value) in constants.items()} == \
        {member.name: member.value for member in enum}
    assert {kind for kind, _ in constants.values()} == {"int32"}


@pytest.mark.parametrize("part, field", [
    ("goal", "docking_command"),
    ("result", "docking_result"),
    ("feedback", "docking_state"),
])
def test_first_field_keeps_thesis_name(action, part, field):
    assert action[part]["fields"], "%s has no fields" % part
    assert action[part]["fields"][0] == ("int32", field)


def test_parser_rejects_garbage():
    with pytest.raises(AssertionError):
        _parse_action("int32 x\n---\nthis is not a field line!\n---\n")
