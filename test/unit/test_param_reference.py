"""docs/parameters.md is what the parameter dataclasses write, as config/*.yaml are."""
import pytest

from leela_docking.params import param_reference
from leela_docking.params.config_files import PARAM_FILES
from leela_docking.params.param_reference import NODE_OF_FILE, main, node_tables, render, split_unit
from leela_docking.params.param_yaml import defaults_of


def test_the_reference_is_what_the_dataclasses_write():
    with open(param_reference.reference_path()) as f:
        text = f.read()
    assert text == render(), (
        "docs/parameters.md differs from the parameter dataclasses: change the default or its "
        "comment in the dataclass, then run python3 -m leela_docking.params.param_reference --write")


def test_every_parameter_file_names_its_nodes():
    assert set(NODE_OF_FILE) == {spec.name for spec in PARAM_FILES}


def _flatten(values, prefix=""):
    for key, value in values.items():
        if isinstance(value, dict):
            yield from _flatten(value, f"{prefix}{key}/")
        else:
            yield prefix + key


@pytest.mark.parametrize("spec", PARAM_FILES, ids=lambda spec: spec.name)
def test_each_table_lists_what_its_yaml_file_holds(spec):
    """The same names as the YAML file, node by node (the file's top-level key is the node where
    the file is loaded at the robot's namespace)."""
    tables = node_tables(spec)
    listed = [name for _, rows in tables for name, _, _, _ in rows]
    expected = list(_flatten(defaults_of(spec)))
    if NODE_OF_FILE[spec.name] is None:
        listed = [f"{node}/{name}" for node, rows in tables for name, _, _, _ in rows]
    assert listed == expected
    for node, _ in tables:
        assert f"\n## {node}\n" in render()


@pytest.mark.parametrize("comment, expected", [
    ("s, a command older than this is stale", ("s", "a command older than this is stale")),
    ("rad/s, rotation rate", ("rad/s", "rotation rate")),
    ("m/s^2, |dv/dt|", ("m/s^2", "|dv/dt|")),
    ("rad (10 deg), for fits", ("rad", "(10 deg), for fits")),
    ("s of wall time (monotonic)", ("s", "s of wall time (monotonic)")),
    ("m", ("m", "")),
    ("which station to dock to", ("", "which station to dock to")),
    ("stations to mask", ("", "stations to mask")),
    ("serial device: the port", ("", "serial device: the port")),
])
def test_the_unit_is_the_comments_first_word_when_it_is_one(comment, expected):
    assert split_unit(comment) == expected


def test_numbers_have_units():
    """Every number's row has a unit (or 1), as its YAML line has a comment."""
    bare = [f"{node}/{name}" for spec in PARAM_FILES for node, rows in node_tables(spec)
            for name, unit, default, meaning in rows
            if default.replace(".", "", 1).replace("-", "", 1).isdigit() and not (unit or meaning)]
    assert not bare


def test_pipes_in_comments_do_not_break_the_tables():
    for line in render().splitlines():
        if line.startswith("| `"):
            assert line.replace("\\|", "").count("|") == 5, line


def test_check_and_write(tmp_path, monkeypatch, capsys):
    path = tmp_path / "parameters.md"
    monkeypatch.setattr(param_reference, "reference_path", lambda: str(path))
    assert main(["--check"]) == 1 and "param_reference --write" in capsys.readouterr().err
    assert main(["--write"]) == 0 and main(["--check"]) == 0
    assert path.read_text() == render()
    capsys.readouterr()
    assert main(["--print"]) == 0 and capsys.readouterr().out == render()
