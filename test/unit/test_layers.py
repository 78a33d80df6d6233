"""The package's layers, one folder each, and who may import whom.

The robot's code (core, safety, hardware, camera, site, cycles, tools) never imports the
simulation, the verifier, the analysis or ROS; the core imports only itself. Imports inside
functions count too: a lazy import is still a dependency.
"""
import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[2] / "src" / "leela_docking"

ROBOT = {"core", "safety", "hardware", "camera", "site", "cycles", "tools"}
ALLOWED = {
    "core": set(),
    "safety": {"core"},
    "hardware": {"core"},
    "camera": {"core"},
    "site": {"core"},
    "cycles": {"core", "hardware"},
    "tools": {"core", "safety", "hardware", "camera", "cycles"},
    "sim": ROBOT,                          # the simulation runs the robot's code, never the verifier's
    "params": ROBOT | {"sim"},             # the parameter files of every node, the simulated ones too
    "verification": ROBOT | {"sim"},
    "analysis": ROBOT | {"sim", "verification"},
    "ros": ROBOT | {"sim", "msg", "srv"},  # the nodes' glue, and the generated messages
}
ROS_PACKAGES = {"rospy", "rosgraph", "roslib", "rosbag", "rostest", "roslaunch", "rosservice", "actionlib",
                "tf", "tf2_ros", "tf2_py", "genpy", "diagnostic_updater", "message_filters", "dynamic_reconfigure"}


def is_ros(module: str) -> bool:
    top = module.split(".")[0]
    return (top in ROS_PACKAGES or top.endswith("_msgs") or top.endswith("_srvs")
            or module.startswith(("leela_docking.msg", "leela_docking.srv")))


def imports_of(source: str, module: str, is_package: bool = False):
    """Every module ``source`` (the text of ``module``) imports, relative imports resolved."""
    package = module.split(".") if is_package else module.split(".")[:-1]
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[:len(package) - (node.level - 1)]
                name = ".".join(base + ([node.module] if node.module else []))
            else:
                name = node.module or ""
            if node.module is None:         # from . import a, b: each is a module of its own
                yield from (f"{name}.{alias.name}" for alias in node.names)
            else:
                yield name


def violations(layer: str, module: str, imported):
    """What ``module`` of ``layer`` may not import, among ``imported``."""
    found = []
    for name in imported:
        if is_ros(name) and layer != "ros":
            found.append(f"{module} imports {name} (ROS: only ros/ and nodes/ may)")
        elif name.startswith("leela_docking."):
            target = name.split(".")[1]
            if target != layer and target not in ALLOWED[layer]:
                found.append(f"{module} ({layer}/) imports {name} ({target}/ is not below {layer}/)")
    return found


def modules():
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE.parent).with_suffix("")
        parts = list(rel.parts)
        is_package = parts[-1] == "__init__"
        if is_package:
            parts = parts[:-1]
        yield path, ".".join(parts), is_package


def test_every_module_lives_in_a_layer_folder():
    loose = [m for path, m, is_package in modules() if m.count(".") == 1 and not is_package]
    assert loose == [], f"modules at the top of src/leela_docking, in no layer: {loose}"
    layers = {p.name for p in PACKAGE.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    assert layers - {"msg", "srv"} == set(ALLOWED), "a layer folder without a rule in ALLOWED (or a rule without its folder)"


@pytest.mark.parametrize("layer", sorted(ALLOWED))
def test_a_layer_imports_only_what_lies_below_it(layer):
    found = []
    for path, module, is_package in modules():
        if module.split(".")[1:2] == [layer]:
            found += violations(layer, module, imports_of(path.read_text(), module, is_package))
    assert found == []


def test_the_check_finds_a_core_module_that_imports_the_simulation_or_rospy():
    source = ("from ..sim.world import endstop_closed\nimport rospy\n"
              "def f():\n    from leela_docking.verification import runner\n"
              "from .geometry import Pose2D\nfrom sensor_msgs.msg import LaserScan\n")
    found = violations("core", "leela_docking.core.x", imports_of(source, "leela_docking.core.x"))
    assert len(found) == 4
    assert any("leela_docking.sim.world" in f for f in found) and any("rospy" in f for f in found)
    assert any("verification" in f for f in found) and any("sensor_msgs" in f for f in found)
    assert violations("ros", "leela_docking.ros.x", imports_of(source, "leela_docking.ros.x")) == [
        "leela_docking.ros.x (ros/) imports leela_docking.verification (verification/ is not below ros/)"]


def test_package_files_are_found_in_the_source_tree_from_a_layer_folder():
    """config.package_file climbs from core/ to the repository, without asking rospkg."""
    from leela_docking.core.config import package_file
    assert package_file("package.xml") == str(PACKAGE.parents[1] / "package.xml")
    assert package_file("config", "stations.yaml") == str(PACKAGE.parents[1] / "config" / "stations.yaml")


NODES = PACKAGE.parents[1] / "nodes"
SIMULATION_NODES = {"camera_renderer", "dock_connector_emulator", "fake_marker", "fake_move_base", "leela_simulator"}


def node_violations(name: str, source: str):
    """What the node ``name`` may not import: a robot's node never the simulation, the verifier or
    the analysis (the simulation's own nodes, SIMULATION_NODES, may import sim/)."""
    allowed = ROBOT | {"ros", "msg", "srv"} | ({"sim"} if name in SIMULATION_NODES else set())
    return [f"nodes/{name} imports {module} ({module.split('.')[1]}/ is not the robot's)"
            for module in imports_of(source, f"nodes.{name}")
            if module.startswith("leela_docking.") and module.split(".")[1] not in allowed]


def test_the_robots_nodes_import_only_the_robots_layers():
    nodes = sorted(p for p in NODES.iterdir() if p.is_file())
    assert SIMULATION_NODES <= {p.name for p in nodes}
    found = [v for path in nodes for v in node_violations(path.name, path.read_text())]
    assert found == []
    assert node_violations("leela_docking_testing", "from leela_docking.sim.world import connector_alignment\n") == [
        "nodes/leela_docking_testing imports leela_docking.sim.world (sim/ is not the robot's)"]
    assert node_violations("fake_marker", "from leela_docking.sim.world import connector_alignment\n") == []
