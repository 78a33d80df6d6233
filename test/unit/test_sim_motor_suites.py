"""The weak motors in the verification suites: config/verification/*.yaml's ``motor:`` sections
reach the lockstep world's DiffDrive, and each run draws its wheels' gain errors from its seed."""
import dataclasses
import os

import pytest
import yaml

from leela_docking.core.errors import ConfigError
from leela_docking.sim.diff_drive import MotorParams
from leela_docking.verification import runner, suites

STATIONS = runner.package_files()["stations"]
WEAK = ("deadband", "breakaway_ratio", "gain_asymmetry", "command_resolution")
SIMULATION = os.path.join(os.path.dirname(__file__), "..", "..", "config", "simulation.yaml")


def configs(name="thesis", runs=3):
    return suites.draw_runs(suites.load_suite(name, STATIONS), runs, STATIONS)


@pytest.mark.parametrize("name", ["thesis", "wide", "faults"])
def test_each_suite_restates_the_simulations_weak_motors(name):
    with open(SIMULATION) as f:
        simulation = yaml.safe_load(f)["leela_simulator"]["motor"]
    motor = suites.load_suite(name, STATIONS)["noise"]["motor"]
    default = MotorParams()
    for field in WEAK:
        assert motor[field] == simulation[field] == getattr(default, field), field


def test_a_suites_motor_section_reaches_the_drive_of_the_lockstep_world():
    config = configs()[0]
    world, _, _ = runner.build_world(config)
    drive = world.sim.drive
    expected = dataclasses.replace(MotorParams(), **config["noise"]["motor"])
    assert drive.params == expected
    config["noise"]["motor"] = dict(config["noise"]["motor"], deadband=0.03, breakaway_ratio=1.1)
    world, _, _ = runner.build_world(config)
    drive = world.sim.drive
    assert (drive.params.deadband, drive.params.breakaway_ratio) == (0.03, 1.1)


def _gains(config):
    world, _, _ = runner.build_world(config)
    drive = world.sim.drive
    return drive.wheel_gains


def test_each_run_draws_its_own_wheel_gains_from_its_seed():
    runs = configs(runs=3)
    gains = [_gains(c) for c in runs]
    assert len(set(gains)) == 3 and all(g != (1.0, 1.0) for g in gains)
    assert [_gains(c) for c in runs] == gains        # replayed: the same motors


@pytest.mark.parametrize("name, value", [("deadband", -0.01), ("breakaway_ratio", 0.5),
                                         ("gain_asymmetry", -0.1), ("command_resolution", -0.001),
                                         ("deadband", 0.9)])
def test_a_bad_motor_value_in_a_suite_is_refused_with_its_name(name, value):
    config = configs(runs=1)[0]
    config["noise"]["motor"] = dict(config["noise"]["motor"], **{name: value})
    with pytest.raises(ConfigError, match=f"motor/{name}"):
        runner.build_world(config)
