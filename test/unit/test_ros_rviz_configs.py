"""The rviz configs (config/*.rviz) against the simulation that starts them, loaded with roslaunch's
own XML loader (nothing is started): each parses as YAML, is the one the launch gives rviz, and
every topic a display subscribes to is published by a node of that launch with the display's
message type (read from the node's source), every robot description a parameter it sets."""
import os
import re

import pytest
import yaml

roslaunch = pytest.importorskip("roslaunch")
from roslaunch.config import ROSLaunchConfig  # noqa: E402
from roslaunch.xmlloader import XmlLoader  # noqa: E402

REPO = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", ".."))
SIMULATION = os.path.join(REPO, "launch", "leela_docking_simulation.launch")
# The message type each display class subscribes to (its topic keys: TOPIC_KEYS).
MESSAGE_TYPES = {"rviz/LaserScan": "LaserScan", "rviz/MarkerArray": "MarkerArray",
                 "rviz/Marker": "Marker", "rviz/Odometry": "Odometry"}
TOPIC_KEYS = ("Topic", "Marker Topic")
# rviz/Grid, TF, RobotModel and Group read no topic of their own (TF: /tf, /tf_static).
NO_TOPIC = {"rviz/Grid", "rviz/TF", "rviz/RobotModel", "rviz/Group"}
# rospy.Publisher("name", Type, ...), and the simulator's per-robot rospy.Publisher(ns + "name", Type, ...).
PUBLISHER = re.compile(r'rospy\.Publisher\(\s*(ns \+ )?"([^"]+)",\s*(\w+)')

CONFIGS = {
    "leela_docking.rviz": ("headless:=false",),
    "leela_docking_fleet.rviz": ("headless:=false", "robots:=2"),
}


def load_launch(*args):
    config = ROSLaunchConfig()
    XmlLoader().load(SIMULATION, config, argv=["roslaunch", SIMULATION] + list(args), verbose=False)
    return config


def load_rviz(name):
    with open(os.path.join(REPO, "config", name)) as f:
        return yaml.safe_load(f)


def displays(tree, group=None):
    """(group name or None, display) of every display, groups' members included."""
    for display in tree:
        if display["Class"] == "rviz/Group":
            yield from displays(display["Displays"], display["Name"])
        yield group, display


def resolve(name, namespace, node_name=None):
    """ROS name resolution: global, private (~, of node_name) or relative to namespace."""
    if name.startswith("/"):
        return name
    if name.startswith("~"):
        return f"{namespace}{node_name}/{name[1:]}"
    return namespace + name


def published(config):
    """{topic: message type} published by the launch's own nodes (nodes/*), remaps applied."""
    topics = {}
    for node in config.nodes:
        source = os.path.join(REPO, "nodes", node.type)
        if node.package != "leela_docking" or not os.path.exists(source):
            continue
        with open(source) as f:
            text = f.read()
        remaps = {resolve(a, node.namespace): resolve(b, node.namespace) for a, b in node.remap_args}
        robots = config.params.get(f"{node.namespace}{node.name}/robots")
        # The simulator of several robots publishes each robot's topics under <name>/.
        prefixes = ([f"{r['name']}/" for r in robots.value] if node.type == "leela_simulator" and robots
                    and robots.value else [""])
        for per_robot, name, msg_type in PUBLISHER.findall(text):
            for prefix in (prefixes if per_robot else [""]):
                topic = resolve(prefix + name, node.namespace, node.name)
                topics[remaps.get(topic, topic)] = msg_type
    return topics


@pytest.mark.parametrize("name", sorted(CONFIGS))
def test_rviz_config_is_the_launchs_and_parses(name):
    config = load_launch(*CONFIGS[name])
    rviz = [n for n in config.nodes if n.package == "rviz"]
    assert len(rviz) == 1, [n.name for n in rviz]
    path = rviz[0].args.split("-d", 1)[1].strip()
    assert os.path.samefile(path, os.path.join(REPO, "config", name))
    tree = load_rviz(name)
    assert tree["Visualization Manager"]["Global Options"]["Fixed Frame"] == "map"
    assert [p["Class"] for p in tree["Panels"]] == ["rviz/Displays"]     # no stray panels
    classes = {d["Class"] for _, d in displays(tree["Visualization Manager"]["Displays"])}
    assert classes <= NO_TOPIC | set(MESSAGE_TYPES), classes


@pytest.mark.parametrize("name", sorted(CONFIGS))
def test_every_rviz_topic_is_published_by_the_launch_with_the_displays_type(name):
    config = load_launch(*CONFIGS[name])
    topics = published(config)
    tree = load_rviz(name)["Visualization Manager"]
    checked = 0
    for _, display in displays(tree["Displays"]):
        for key in TOPIC_KEYS:
            if key in display:
                topic = display[key]
                assert topic in topics, f"{display['Name']}: {topic} (published: {sorted(topics)})"
                assert topics[topic] == MESSAGE_TYPES[display["Class"]], (display["Name"], topic)
                checked += 1
    assert checked
    subscribed = {resolve(n, "/") for n in subscriptions(config)}
    for tool in tree["Tools"]:
        if "Topic" in tool:           # what rviz publishes (2D Nav Goal) someone must read
            assert tool["Topic"] in subscribed, tool


def subscriptions(config):
    """Topics the launch's own nodes subscribe to (literal names, resolved in their namespaces)."""
    names = set()
    for node in config.nodes:
        source = os.path.join(REPO, "nodes", node.type)
        if node.package == "leela_docking" and os.path.exists(source):
            with open(source) as f:
                for name in re.findall(r'rospy\.Subscriber\(\s*"([^"]+)"', f.read()):
                    names.add(resolve(name, node.namespace, node.name))
    return names


@pytest.mark.parametrize("name", sorted(CONFIGS))
def test_robot_models_read_a_description_the_launch_sets_with_its_tf_prefix(name):
    config = load_launch(*CONFIGS[name])
    models = [d for _, d in displays(load_rviz(name)["Visualization Manager"]["Displays"])
              if d["Class"] == "rviz/RobotModel"]
    assert models
    for model in models:
        assert resolve(model["Robot Description"], "/") in config.params, model
        prefix = model.get("TF Prefix", "")
        if prefix:
            assert config.params[f"/{prefix}/tf_prefix"].value == prefix


def test_fleet_config_groups_each_robots_displays_in_its_colour():
    config = load_launch(*CONFIGS["leela_docking_fleet.rviz"])
    robots = [r["name"] for r in config.params["/leela_simulator/robots"].value]
    tree = load_rviz("leela_docking_fleet.rviz")["Visualization Manager"]
    groups = {d["Name"]: d for d in tree["Displays"] if d["Class"] == "rviz/Group"}
    assert sorted(groups) == sorted(robots) == ["leela1", "leela2"]
    expected = {"rviz/RobotModel", "rviz/LaserScan", "rviz/Odometry", "rviz/Marker", "rviz/MarkerArray"}
    colours = set()
    for robot, group in groups.items():
        members = group["Displays"]
        assert {d["Class"] for d in members} == expected
        for display in members:
            topic = next((display[k] for k in TOPIC_KEYS if k in display), None)
            assert topic is None or topic.startswith(f"/{robot}/"), (robot, display["Name"], topic)
        topics = {display.get("Topic") or display.get("Marker Topic") for display in members}
        assert {f"/{robot}/scan", f"/{robot}/leela_docking_core/visualization",
                f"/{robot}/lidarSafety/zones", f"/{robot}/fake_marker/visualization"} <= topics
        scan = next(d for d in members if d["Class"] == "rviz/LaserScan")
        trail = next(d for d in members if d["Class"] == "rviz/Odometry")
        assert scan["Color Transformer"] == "FlatColor" and trail["Shape"]["Color"] == scan["Color"]
        colours.add(scan["Color"])
    assert len(colours) == len(groups)                  # one colour per robot
    site = [d for d in tree["Displays"] if d["Class"] == "rviz/MarkerArray"]
    assert [d["Marker Topic"] for d in site] == ["/station_manager/visualization"]


def test_fleet_config_shows_both_robots_frames_and_frames_the_room():
    tree = load_rviz("leela_docking_fleet.rviz")
    manager = tree["Visualization Manager"]
    tf = next(d for d in manager["Displays"] if d["Class"] == "rviz/TF")
    with open(os.path.join(REPO, "config", "leela.urdf")) as f:
        links = set(re.findall(r'<link name="([^"]+)"', f.read()))
    known = {"map"} | {f"{r}/{f}" for r in ("leela1", "leela2") for f in links | {"odom", "station_estimate"}}
    frames = {k for k in tf["Frames"] if k != "All Enabled"}
    assert frames <= known, frames - known
    for robot in ("leela1", "leela2"):
        assert tf["Frames"][f"{robot}/base_link"]["Value"] is True
    with open(os.path.join(REPO, "config", "rooms.yaml")) as f:
        walls = yaml.safe_load(f)["rooms"][0]["walls"]
    view = manager["Views"]["Current"]
    assert view["Class"] == "rviz/TopDownOrtho"
    centre = ((walls["min_x"] + walls["max_x"]) / 2, (walls["min_y"] + walls["max_y"]) / 2)
    assert (view["X"], view["Y"]) == pytest.approx(centre, abs=0.05)
    size = max(walls["max_x"] - walls["min_x"], walls["max_y"] - walls["min_y"])
    # The 3D view is the window less the toolbar, status bar and (beside it) the Displays panel.
    window = tree["Window Geometry"]
    assert size * view["Scale"] <= min(window["Height"] - 120, window["Width"] - 360)
    assert size * view["Scale"] >= 0.75 * (window["Height"] - 120)       # and fills most of it
