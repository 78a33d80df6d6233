"""The launch files restate no default: every node parameter they set (an arg forwarded with
<param>, or a YAML file they load) equals the parameter dataclass's default, but for the few
they set on purpose (named below with why). So a default changed in its dataclass cannot be
overridden unseen by an arg's old default in a launch file."""
import os
import sys
import types

import pytest

from leela_docking.params.config_files import PARAM_FILES
from leela_docking.params.param_yaml import default_of, defaults_of

launch_files = pytest.importorskip("test_ros_launch_files")
NODES = os.path.join(os.path.dirname(__file__), "..", "..", "nodes")


def _node_script_defaults(script: str, dataclass_name: str):
    """The defaults of a parameter dataclass that lives in a node script (no YAML file of its own).
    The script is compiled here, not imported, so no __pycache__ lands in nodes/."""
    path = os.path.join(NODES, script)
    module = types.ModuleType(f"{script}_node")
    sys.modules[module.__name__] = module      # dataclasses look their module up there
    with open(path) as f:
        exec(compile(f.read(), path, "exec"), module.__dict__)
    cls = getattr(module, dataclass_name)
    return {f.name: default_of(f) for f in cls.__dataclass_fields__.values()}


FILES = {spec.name: defaults_of(spec) for spec in PARAM_FILES}
SIMULATION = FILES["simulation.yaml"]
NODE_DEFAULTS = {     # node name -> its private parameters' defaults
    "leela_docking_core": FILES["docking.yaml"],
    "cmd_vel_watchdog": FILES["cmd_vel_watchdog.yaml"],
    "cmd_vel_standby": FILES["cmd_vel_standby.yaml"],
    "lidarSafety": FILES["lidar_safety.yaml"],
    "dock_connector": FILES["dock_connector.yaml"],
    "marker_detector": FILES["marker_detector.yaml"],
    "station_manager": FILES["station_manager.yaml"],
    "leela_docking_testing": FILES["testing.yaml"],
    "leela_simulator": SIMULATION["leela_simulator"],
    "fake_marker": SIMULATION["fake_marker"],
    "fake_move_base": SIMULATION["fake_move_base"],
    "camera_renderer": FILES["camera_renderer.yaml"]["camera_renderer"],
    "leela_dock": _node_script_defaults("leela_dock", "DockParams"),
    "apriltag_relay": FILES["detector_relays.yaml"]["apriltag_relay"],
    "fiducial_relay": FILES["detector_relays.yaml"]["fiducial_relay"],
}
ON_PURPOSE = {
    "stations_file", "map_file",              # package paths, known only to roslaunch ($(find))
    "initial_station", "robots", "far_points", "station", "station_manager",   # the scenario
    "seed", "mount_seed", "render/seed",       # each simulated node its own random stream
    "results_file", "record_source", "record_group",                          # the run record
    "save_state",                              # a simulation keeps no reservations on disk
    "real_time_factor",                        # the rendered camera runs at 1x
}
LAUNCHES = [("leela_docking_301.launch",), ("leela_docking_simulation.launch", "headless:=true"),
            ("leela_docking_simulation.launch", "headless:=true", "camera:=rendered"),
            ("leela_docking_simulation.launch", "headless:=true", "robots:=2"),
            ("leela_docking_site.launch",), ("leela_Dock.launch",),
            ("leela_docking_301.launch", "detector:=apriltag_ros"), ("leela_docking_301.launch", "detector:=aruco_detect")]
# Of the checked parameters, at least this many per launch are set by a <param> tag from an arg
# (guidance, lease_timeout, cycles, charge_time, attempts, ...; the YAML-loaded ones equal their
# defaults by construction): the test must keep seeing them.
FORWARDED_MIN = dict(zip(LAUNCHES, (4, 9, 9, 16, 6, 2, 4, 4)))


class _SourcedConfig(launch_files.ROSLaunchConfig):
    """roslaunch's config, also naming the parameters a <rosparam> (a YAML file or block) set last."""

    def __init__(self):
        super().__init__()
        self.from_yaml, self.loading_yaml = set(), False

    def add_param(self, p, filename=None, verbose=True):
        super().add_param(p, filename=filename, verbose=verbose)
        (self.from_yaml.add if self.loading_yaml else self.from_yaml.discard)(p.key)


class _SourcedLoader(launch_files.XmlLoader):
    def load_rosparam(self, context, ros_config, *args, **kwargs):
        ros_config.loading_yaml = True
        try:
            return super().load_rosparam(context, ros_config, *args, **kwargs)
        finally:
            ros_config.loading_yaml = False


def _load(name, *args):
    """launch/NAME loaded as test_ros_launch_files.load does, into a _SourcedConfig."""
    config = _SourcedConfig()
    path = os.path.normpath(os.path.join(launch_files.LAUNCH, name))
    _SourcedLoader().load(path, config, argv=["roslaunch", path] + list(args), verbose=False)
    return config


def _flat(values, prefix=""):
    for key, value in values.items():
        if isinstance(value, dict):
            yield from _flat(value, prefix + key + "/")
        else:
            yield prefix + key, value


@pytest.mark.parametrize("launch", LAUNCHES, ids=" ".join)
def test_launch_files_set_no_parameter_to_other_than_its_default_unless_on_purpose(launch):
    config = _load(*launch)
    forwarded, drifted = 0, []
    for node in config.nodes:
        if node.name not in NODE_DEFAULTS:
            continue
        defaults = dict(_flat(NODE_DEFAULTS[node.name]))
        private = node.namespace + node.name + "/"
        for name, param in config.params.items():
            key = name[len(private):] if name.startswith(private) else None
            if key in defaults and key not in ON_PURPOSE:
                forwarded += name not in config.from_yaml
                if param.value != defaults[key]:
                    drifted.append(f"{name} = {param.value!r} (default {defaults[key]!r})")
    assert forwarded >= FORWARDED_MIN[launch], (f"{forwarded} checked parameter(s) set by <param> (not "
                                                f"from a YAML file), expected {FORWARDED_MIN[launch]}+")
    assert not drifted, "launch file values that differ from the dataclass defaults: " + "; ".join(drifted)
