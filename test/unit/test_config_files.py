"""config/*.yaml are what the parameter dataclasses write: every default has one home."""
import os
from dataclasses import fields

import pytest
import yaml

from leela_docking.params import config_files
from leela_docking.params.config_files import PARAM_FILES, config_path, main, stale_files, write_files
from leela_docking.params.param_yaml import default_of, defaults_of, field_comments, render_file

SPECS = {spec.name: spec for spec in PARAM_FILES}


@pytest.mark.parametrize("name", sorted(SPECS))
def test_each_file_is_what_its_dataclasses_write(name):
    spec = SPECS[name]
    with open(config_path(spec)) as f:
        text = f.read()
    assert text == render_file(spec), (
        f"config/{name} differs from its dataclasses: change the default in the dataclass "
        "(leela_docking/params/config_files.py names it), then run python3 -m leela_docking.params.config_files --write")
    assert yaml.safe_load(text) == defaults_of(spec)


def _written_fields(block):
    for f in fields(block.cls):
        if f.name not in block.skip:
            yield block, f
    for child in block.children:
        yield from _written_fields(child)


@pytest.mark.parametrize("name", sorted(SPECS))
def test_every_number_in_the_files_says_what_it_is(name):
    """Numbers carry their unit (or "1") in the comment on their line: the reader of the YAML
    file needs no Python to know what 0.3 means."""
    bare, numbers = [], 0
    for block in SPECS[name].blocks:
        for owner, f in _written_fields(block):
            value = default_of(f)
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                numbers += 1
                comment = field_comments(owner.cls).get(f.name)
                if not comment or not comment.trailing:
                    bare.append(f"{owner.cls.__name__}.{f.name}")
    assert numbers >= 1, f"config/{name}: no number found in the file (nothing was checked)"
    assert not bare, f"config/{name}: numbers without a comment: {bare}"


def test_every_parameter_file_loaded_by_a_launch_file_is_generated_or_data():
    """The YAML files of config/ are generated defaults, or data (stations, rooms, the camera's
    calibration) and overrides (the thesis' behaviour) that no dataclass holds."""
    folder = os.path.dirname(config_path(PARAM_FILES[0]))
    data = {"stations.yaml", "rooms.yaml", "camera_info.yaml", "docking_thesis.yaml"}
    present = {n for n in os.listdir(folder) if n.endswith(".yaml")}
    assert present == set(SPECS) | data


def test_a_stale_or_missing_file_is_found_and_rewritten(tmp_path, monkeypatch):
    monkeypatch.setattr(config_files, "config_path", lambda spec: str(tmp_path / spec.name))
    assert [s.name for s in stale_files()] == [s.name for s in PARAM_FILES]      # all missing
    assert len(write_files()) == len(PARAM_FILES) and stale_files() == []
    path = tmp_path / "cmd_vel_watchdog.yaml"
    path.write_text(path.read_text().replace("timeout: 0.3", "timeout: 0.4"))
    assert [s.name for s in stale_files()] == ["cmd_vel_watchdog.yaml"]
    assert main(["--check"]) == 1
    assert main(["--write", "cmd_vel_watchdog.yaml"]) == 0 and main(["--check"]) == 0
    assert "timeout: 0.3 " in path.read_text()


def test_the_command_line(capsys):
    assert main(["--check"]) == 0
    assert main(["--print", "cmd_vel_watchdog.yaml"]) == 0
    assert capsys.readouterr().out == render_file(SPECS["cmd_vel_watchdog.yaml"])
    with pytest.raises(SystemExit):
        main(["--check", "nope.yaml"])
    assert "unknown parameter file 'nope.yaml'" in capsys.readouterr().err
