"""config/simulation.yaml against the simulation nodes' parameter dataclasses."""
import math
import os
import re
from dataclasses import asdict, fields

import pytest

yaml = pytest.importorskip("yaml")

from leela_docking.core.config import dataclass_from_params  # noqa: E402
from leela_docking.core.errors import ConfigError  # noqa: E402
from leela_docking.sim.node_params import MOVED, NODES  # noqa: E402

PATH = os.path.join(os.path.dirname(__file__), "..", "..", "config", "simulation.yaml")


@pytest.fixture(scope="module")
def config():
    with open(PATH) as f:
        return yaml.safe_load(f)


def test_the_file_has_exactly_the_three_nodes(config):
    assert sorted(config) == sorted(NODES)


@pytest.mark.parametrize("node", sorted(NODES))
def test_every_value_is_valid_and_equals_the_code_default(config, node):
    cls, checks, subs, _external = NODES[node]
    section = config[node]
    top = {k: v for k, v in section.items() if k not in subs}
    params = dataclass_from_params(cls, top, prefix=node + "/", checks=checks)
    for name, value in asdict(params).items():
        default = getattr(cls(), name)
        if isinstance(default, float) and math.isnan(default):
            continue
        assert value == default, f"{node}/{name}"
    for sub, (sub_cls, sub_checks) in subs.items():
        moved = MOVED.get(f"{node}/{sub}", {})
        sub_params = dataclass_from_params(sub_cls, section[sub], prefix=f"{node}/{sub}/",
                                           checks=sub_checks, moved=moved)
        assert sub_params == sub_cls(), f"{node}/{sub} differs from the code defaults"
        assert sorted(section[sub]) == sorted(f.name for f in fields(sub_cls) if f.name not in moved), \
            f"{node}/{sub} must list every parameter"


@pytest.mark.parametrize("namespace", sorted(MOVED))
def test_a_former_parameter_is_refused_saying_where_it_lives_now(config, namespace):
    node, sub = namespace.split("/")
    sub_cls, sub_checks = NODES[node][2][sub]
    for name, home in MOVED[namespace].items():
        bad = dict(config[node][sub], **{name: 0.3})
        with pytest.raises(ConfigError, match=f"{namespace}/{name}': is no longer a parameter"):
            dataclass_from_params(sub_cls, bad, prefix=namespace + "/", checks=sub_checks,
                                  moved=MOVED[namespace])


def test_numeric_parameters_have_a_comment_with_units():
    with open(PATH) as f:
        for number, line in enumerate(f, 1):
            m = re.match(r"\s*(\w+):\s*(-?[0-9.]+)\s*(#.*)?$", line)
            if m:
                assert m.group(3), f"simulation.yaml:{number}: '{m.group(1)}' has no comment"


def test_a_bad_value_is_reported_with_its_name(config):
    cls, checks, subs, _ = NODES["leela_simulator"]
    motor_cls, motor_checks = subs["motor"]
    bad = dict(config["leela_simulator"]["motor"], time_constant=-0.1)
    with pytest.raises(ConfigError, match="leela_simulator/motor/time_constant"):
        dataclass_from_params(motor_cls, bad, prefix="leela_simulator/motor/", checks=motor_checks)


def test_the_motor_section_passes_the_checks_across_its_fields(config):
    from leela_docking.sim.diff_drive import MOTOR_CHECKS, MotorParams, check_motor_params
    section = config["leela_simulator"]["motor"]
    params = dataclass_from_params(MotorParams, section, prefix="leela_simulator/motor/",
                                   checks=MOTOR_CHECKS)
    check_motor_params(params, "leela_simulator/motor/")
    assert params.deadband > 0.0 and params.gain_asymmetry > 0.0    # the default is a weak robot


@pytest.mark.parametrize("name, value", [("deadband", -0.001), ("breakaway_ratio", 0.99),
                                         ("gain_asymmetry", -0.01), ("command_resolution", -1e-3),
                                         ("deadband", float("inf")), ("gain_asymmetry", float("nan"))])
def test_a_bad_weak_motor_value_is_reported_with_its_name(config, name, value):
    from leela_docking.sim.diff_drive import MOTOR_CHECKS, MotorParams
    bad = dict(config["leela_simulator"]["motor"], **{name: value})
    with pytest.raises(ConfigError, match=f"leela_simulator/motor/{name}"):
        dataclass_from_params(MotorParams, bad, prefix="leela_simulator/motor/", checks=MOTOR_CHECKS)


def test_a_deadband_above_the_top_speed_is_reported_with_its_name(config):
    from leela_docking.sim.diff_drive import MOTOR_CHECKS, MotorParams, check_motor_params
    section = dict(config["leela_simulator"]["motor"], deadband=0.7, max_linear_speed=0.6)
    params = dataclass_from_params(MotorParams, section, prefix="leela_simulator/motor/",
                                   checks=MOTOR_CHECKS)
    with pytest.raises(ConfigError, match="leela_simulator/motor/deadband"):
        check_motor_params(params, "leela_simulator/motor/")


def test_the_lidar_section_passes_the_checks_across_its_fields(config):
    from leela_docking.sim.lidar import LIDAR_CHECKS, LidarParams, check_lidar_params
    section = config["leela_simulator"]["lidar"]
    params = dataclass_from_params(LidarParams, section, prefix="leela_simulator/lidar/",
                                   checks=LIDAR_CHECKS)
    check_lidar_params(params, "leela_simulator/lidar/")


def test_the_battery_section_passes_the_checks_across_its_fields(config):
    from leela_docking.sim.battery import BATTERY_CHECKS, BatteryParams, check_battery_params
    section = config["leela_simulator"]["battery"]
    params = dataclass_from_params(BatteryParams, section, prefix="leela_simulator/battery/",
                                   checks=BATTERY_CHECKS)
    assert check_battery_params(params) is None


def test_robot_starts_of_several_robots():
    import math
    import os
    from leela_docking.core.geometry import Pose2D
    from leela_docking.sim.node_params import robot_starts
    from leela_docking.core.station import StationDatabase
    stations = StationDatabase.from_yaml_file(os.path.join(os.path.dirname(__file__), "..", "..", "config",
                                                           "stations.yaml"))
    starts = robot_starts([{"name": "leela1", "station": "room301"},
                           {"name": "leela2", "station": "room301_middle", "x": 3.0, "yaw": 0.5}], stations)
    assert list(starts) == ["leela1", "leela2"]
    assert starts["leela1"] == stations.get("room301").approach_pose()
    c = stations.get("room301_middle").approach_pose()
    assert starts["leela2"] == Pose2D(3.0, c.y, 0.5)
    assert list(robot_starts([{"name": "a"}], stations)["a"]) == list(stations.stations[0].approach_pose())
    for bad, where in (([{"name": "a"}, {"name": "a"}], "robots[1].name"), ([{"name": ""}], "robots[0].name"),
                       ([{"name": "a", "station": "nope"}], "robots[0].station"),
                       ([{"name": "a", "x": math.nan}], "robots[0].x"), ([{"name": "a", "z": 1}], "robots[0]"),
                       ("leela1", "robots"), ([["a"]], "robots[0]")):
        with pytest.raises(ConfigError) as raised:
            robot_starts(bad, stations)
        assert where in str(raised.value)


def test_start_pose_is_the_approach_point_with_the_given_overrides():
    import os
    from leela_docking.core.geometry import Pose2D
    from leela_docking.sim.node_params import start_pose
    from leela_docking.core.station import StationDatabase
    stations = StationDatabase.from_yaml_file(os.path.join(os.path.dirname(__file__), "..", "..", "config",
                                                           "stations.yaml"))
    c = stations.get("room301_middle").approach_pose()
    assert start_pose(stations, "room301_middle", (None, None, None), "s") == c
    assert start_pose(stations, "room301_middle", (3.0, None, 0.5), "s") == Pose2D(3.0, c.y, 0.5)
    assert start_pose(stations, "", (None, 2, None), "s") == Pose2D(
        stations.stations[0].approach_pose().x, 2.0, stations.stations[0].approach_pose().yaw)
    for bad, why in (("nope", "no station named 'nope'"), (5, "must be a station name, got 5")):
        with pytest.raises(ConfigError) as raised:
            start_pose(stations, bad, (None, None, None), "/sim/initial_station")
        assert "/sim/initial_station" in str(raised.value) and why in str(raised.value)
