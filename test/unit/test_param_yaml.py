"""param_yaml: YAML parameter files written from dataclasses (their defaults and comments)."""
from dataclasses import dataclass, field
from typing import List

import pytest
import yaml

from leela_docking.params.param_yaml import (Block, FieldComments, ParamFile, defaults_of, field_comments,
                                             render_file, yaml_value)


@dataclass
class Motor:
    """A docstring, not a comment."""

    # Section title above the first field.
    speed: float = 0.5            # m/s, top speed
    accel: float = 1.0            # m/s^2, how fast it gets there ...
                                  #   ... continued here
    name: str = "wheel"

    # After a blank line: a heading of two lines,
    # the second one here.
    gains: List[float] = field(default_factory=lambda: [1.0, 2.0])  # 1, P and I
    hidden: float = float("nan")  # not a parameter of the file
    enabled: bool = True

    def method(self):  # a method's comment belongs to no field
        return self.speed


@dataclass
class Inner:
    limit: int = 3  # 1, the inner block's only field,
                    #   continued below the class's last statement


def test_comments_are_read_per_field():
    c = field_comments(Motor)
    assert c["speed"] == FieldComments(heading=(" Section title above the first field.",),
                                       trailing=(" m/s, top speed",), blank_before=False)
    assert c["accel"].trailing == (" m/s^2, how fast it gets there ...", "   ... continued here")
    assert c["name"] == FieldComments()
    assert c["gains"].heading == (" After a blank line: a heading of two lines,", " the second one here.")
    assert c["gains"].blank_before and c["gains"].trailing == (" 1, P and I",)
    assert c["enabled"] == FieldComments()


def test_a_file_states_the_defaults_with_their_comments():
    spec = ParamFile("motor.yaml", "Parameters of a motor.\n\nUnits in the comments.",
                     (Block(Motor, skip=("hidden",), column=19, children=(Block(Inner, "inner", column=19),)),))
    text = render_file(spec)
    assert text == (
        "# Parameters of a motor.\n"
        "#\n"
        "# Units in the comments.\n"
        "\n"
        "# Section title above the first field.\n"
        "speed: 0.5         # m/s, top speed\n"
        "accel: 1.0         # m/s^2, how fast it gets there ...\n"
        "                   #   ... continued here\n"
        "name: wheel\n"
        "\n"
        "# After a blank line: a heading of two lines,\n"
        "# the second one here.\n"
        "gains: [1.0, 2.0]  # 1, P and I\n"
        "enabled: true\n"
        "inner:\n"
        "  limit: 3           # 1, the inner block's only field,\n"
        "                     #   continued below the class's last statement\n")
    assert yaml.safe_load(text) == defaults_of(spec) == {
        "speed": 0.5, "accel": 1.0, "name": "wheel", "gains": [1.0, 2.0], "enabled": True,
        "inner": {"limit": 3}}


def test_a_line_longer_than_the_column_gets_one_space():
    text = render_file(ParamFile("m.yaml", "x", (Block(Motor, skip=("hidden",), column=8),)))
    assert "speed: 0.5 # m/s, top speed\n" in text
    assert "accel: 1.0 # m/s^2, how fast it gets there ...\n           #   ... continued here\n" in text


@pytest.mark.parametrize("value, text", [
    (0.1, "0.1"), (28800.0, "28800.0"), (1e-06, "1.0e-06"), (2, "2"), (False, "false"),
    ("cmd_vel_nav", "cmd_vel_nav"), ("", '""'), ("yes", '"yes"'), ("0.5", '"0.5"'),
    ("a: b", '"a: b"'), ("#tag", '"#tag"'), ("/dev/usbDock", "/dev/usbDock"),
    (["leela1", "leela2"], "[leela1, leela2]"), ((1.0, "on"), '[1.0, "on"]'), ([], "[]"),
])
def test_values_read_back_as_themselves(value, text):
    assert yaml_value(value) == text
    expected = list(value) if isinstance(value, tuple) else value
    assert yaml.safe_load(text) == expected and type(yaml.safe_load(text)) is type(expected)


@pytest.mark.parametrize("value, message", [(float("nan"), "a default must be finite"),
                                            (float("inf"), "a default must be finite"),
                                            ({"a": 1}, "cannot write a default of type dict"),
                                            (None, "cannot write a default of type NoneType")])
def test_a_default_that_cannot_be_written_is_named(value, message):
    with pytest.raises(ValueError, match=f"initial_x: {message}"):
        yaml_value(value, "initial_x")


def test_unwritable_fields_must_be_skipped_and_skips_must_exist():
    with pytest.raises(ValueError, match="hidden: a default must be finite"):
        render_file(ParamFile("m.yaml", "x", (Block(Motor),)))
    with pytest.raises(ValueError, match=r"Motor: skip names fields it does not have: \['hiden'\]"):
        render_file(ParamFile("m.yaml", "x", (Block(Motor, skip=("hidden", "hiden")),)))
