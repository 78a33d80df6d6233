"""The launch files, loaded with roslaunch's own XML loader (nothing is started): the robot
bring-up's nodes, parameters and remaps, the shared include, the simulation and the clients."""
import os

import pytest

roslaunch = pytest.importorskip("roslaunch")
from roslaunch.config import ROSLaunchConfig  # noqa: E402
from roslaunch.xmlloader import XmlLoader  # noqa: E402

LAUNCH = os.path.join(os.path.dirname(__file__), "..", "..", "launch")


def load(name, *args):
    """(config, {node name: node}) of launch/NAME with roslaunch-style ``arg:=value`` args."""
    config = ROSLaunchConfig()
    path = os.path.normpath(os.path.join(LAUNCH, name))
    XmlLoader().load(path, config, argv=["roslaunch", path] + list(args), verbose=False)
    return config, {n.name: n for n in config.nodes}


def param(config, name):
    return config.params[name].value


def test_robot_bringup_starts_every_node_of_thesis_7_3_2():
    config, nodes = load("leela_docking_301.launch")
    expected = {
        "leela_docking_core": ("leela_docking", "leela_docking_core"),
        "lidarSafety": ("leela_docking", "lidarSubscriber"),
        "dock_connector": ("leela_docking", "dock_connector"),
        "mux_cmdvel": ("topic_tools", "mux"),
        "cmd_vel_watchdog": ("leela_docking", "cmd_vel_watchdog"),
        "cmd_vel_standby": ("leela_docking", "cmd_vel_standby"),
        "joint_state_publisher": ("joint_state_publisher", "joint_state_publisher"),
        "robot_state_publisher": ("robot_state_publisher", "robot_state_publisher"),
        "leela_USB": ("leela_driver", "leela_USB"),
        "odometry": ("leela_driver", "odometry"),
        "rplidarNode": ("rplidar_ros", "rplidarNode"),
        "map_view": ("map_server", "map_server"),
        "amcl": ("amcl", "amcl"),
        "move_base": ("move_base", "move_base"),
        "cv_camera": ("cv_camera", "cv_camera_node"),
        "marker_detector": ("leela_docking", "marker_detector"),
        "station_manager": ("leela_docking", "station_manager"),
    }
    assert {name: (n.package, n.type) for name, n in nodes.items()} == expected
    assert param(config, "/use_sim_time") is False


@pytest.mark.parametrize("name, args", [("leela_docking_301.launch", ()),
                                        ("leela_docking_301.launch", ("robot:=leela2", "map:=false")),
                                        ("leela_docking_site.launch", ())])
def test_robot_graphs_set_wall_clock_time(name, args):
    """A roscore that ran a simulation keeps /use_sim_time true, and with no /clock ROS
    time stands still on the robot. What starts a robot's graph sets it false, once for the whole
    master (not in the robot's namespace)."""
    config, _ = load(name, *args)
    assert param(config, "/use_sim_time") is False
    assert not [k for k in config.params if k.endswith("/use_sim_time") and k != "/use_sim_time"]


@pytest.mark.parametrize("name", ["leela_Dock.launch", "leela_Undock.launch", "leela_Docking_testing.launch",
                                  "station_manager.launch"]
                         + ["include/" + f for f in sorted(os.listdir(os.path.join(LAUNCH, "include")))
                            if f.endswith(".launch")])
def test_clients_and_includes_leave_use_sim_time_to_the_graph(name):
    """The clients join a running graph, the robot's or the simulation's (README: testing:=false),
    and the includes serve both: none of them may set use_sim_time. The false is only in the
    top-level robot launch files, so the simulation's true (it includes station_manager.launch and
    include/ files) stays true."""
    config, _ = load(name, "headless:=true") if "simulation" in name else load(name)
    assert not [k for k in config.params if k.endswith("use_sim_time")]


@pytest.mark.parametrize("args", [(), ("robots:=2",), ("camera:=rendered", "robot:=leela2")])
def test_the_simulation_keeps_simulated_time(args):
    config, _ = load("leela_docking_simulation.launch", "headless:=true", *args)
    assert param(config, "/use_sim_time") is True


def test_robot_bringup_uses_the_udev_names_and_the_mux():
    config, nodes = load("leela_docking_301.launch")
    assert param(config, "/rplidarNode/serial_port") == "/dev/usbLidar"
    assert param(config, "/leela_USB/port") == "/dev/usbLeela"
    assert param(config, "/dock_connector/port") == "/dev/usbDock"
    assert ["cmd_vel", "cmd_vel_nav"] in [list(r) for r in nodes["move_base"].remap_args]
    assert nodes["mux_cmdvel"].args.split()[:3] == ["cmd_vel_mux", "cmd_vel_nav", "cmd_vel_docking"]
    assert param(config, "/cv_camera/image_width") == 1280 and param(config, "/cv_camera/image_height") == 720
    assert param(config, "/cv_camera/camera_info_url").endswith("config/camera_info.yaml")
    assert param(config, "/marker_detector/image_topic") == "cv_camera/image_raw"   # relative: the robot's
    assert param(config, "/leela_docking_core/station") == "room301"


@pytest.mark.parametrize("name", ["leela_docking_301.launch", "leela_docking_simulation.launch",
                                  "leela_Dock.launch", "leela_Undock.launch", "leela_Docking_testing.launch"])
def test_robot_arg_namespaces_every_node_and_sets_the_tf_prefix(name):
    config, nodes = load(name, "robot:=leela2", "headless:=true") if "simulation" in name else load(name, "robot:=leela2")
    robot_nodes = {k: n for k, n in nodes.items() if k != "station_manager"}   # the site's, shared
    assert robot_nodes and all(n.namespace == "/leela2/" for n in robot_nodes.values()), \
        {n.name: n.namespace for n in robot_nodes.values() if n.namespace != "/leela2/"}
    assert param(config, "/leela2/tf_prefix") == "leela2"
    if "station_manager" in nodes:
        assert nodes["station_manager"].namespace == "/"
        assert param(config, "/station_manager/robots") == ["leela2"]
    _, plain = load(name, "headless:=true") if "simulation" in name else load(name)
    assert all(n.namespace == "/" for n in plain.values())


def test_robot_bringup_under_a_namespace_prefixes_the_drivers_frames_and_shares_the_map():
    config, nodes = load("leela_docking_301.launch", "robot:=leela2")
    assert param(config, "/leela2/rplidarNode/frame_id") == "leela2/laser"
    assert param(config, "/leela2/cv_camera/frame_id") == "leela2/camera_optical_frame"
    assert param(config, "/leela2/amcl/base_frame_id") == "leela2/base_link"
    assert param(config, "/leela2/amcl/odom_frame_id") == "leela2/odom"
    assert param(config, "/leela2/amcl/global_frame_id") == "map"
    assert param(config, "/leela2/move_base/local_costmap/global_frame") == "leela2/odom"
    assert param(config, "/leela2/move_base/global_costmap/robot_base_frame") == "leela2/base_link"
    for node in ("amcl", "move_base", "map_view"):
        assert ["map", "/map"] in [list(r) for r in nodes[node].remap_args], node
    _, without_map = load("leela_docking_301.launch", "robot:=leela2", "map:=false")
    assert "map_view" not in without_map


def test_robot_starts_docked_where_the_station_says():
    from leela_docking.core.robot_model import robot_geometry_from_urdf
    from leela_docking.core.station import StationDatabase
    config, _ = load("leela_docking_301.launch")
    station = StationDatabase.from_yaml_file(param(config, "/leela_docking_core/stations_file")).get("room301")
    # The robot's plates from the URDF the launch file loads as robot_description.
    robot = robot_geometry_from_urdf(param(config, "/robot_description"))
    docked = station.pose.compose(station.mating_pose(robot.connector_x))
    assert param(config, "/amcl/initial_pose_x") == pytest.approx(docked.x, abs=1e-3)
    assert param(config, "/amcl/initial_pose_y") == pytest.approx(docked.y, abs=1e-3)
    assert abs(param(config, "/amcl/initial_pose_a")) == pytest.approx(abs(docked.yaw), abs=1e-3)


def test_shared_include_options():
    _, nodes = load("include/leela_docking_nodes.launch")
    assert set(nodes) == {"mux_cmdvel", "cmd_vel_watchdog", "cmd_vel_standby", "leela_docking_core",
                          "lidarSafety", "dock_connector"}
    _, nodes = load("include/leela_docking_nodes.launch", "lidar:=false", "connector:=false")
    assert set(nodes) == {"mux_cmdvel", "cmd_vel_watchdog", "cmd_vel_standby", "leela_docking_core"}


def test_the_standby_watches_the_watchdog_with_its_shipped_parameters():
    """cmd_vel_standby beside the watchdog: it respawns, publishes on the watchdog's cmd_vel and
    listens to its heartbeat (both relative names, no remaps), with the defaults."""
    from leela_docking.core.config import dataclass_from_params
    from leela_docking.safety.watchdog import STANDBY_CHECKS, StandbyParams, check_standby_params
    config, nodes = load("include/leela_docking_nodes.launch")
    standby = nodes["cmd_vel_standby"]
    assert standby.respawn and not standby.remap_args and not nodes["cmd_vel_watchdog"].remap_args
    private = {k.split("/")[-1]: v.value for k, v in config.params.items()
               if k.startswith("/cmd_vel_standby/")}
    p = dataclass_from_params(StandbyParams, private, checks=STANDBY_CHECKS)
    assert check_standby_params(p) is None and p == StandbyParams()
    assert p.heartbeat_topic == "cmd_vel_watchdog/heartbeat"   # the watchdog's ~heartbeat


def test_the_watchdog_is_the_only_way_from_the_mux_to_the_motors():
    """mux_cmdvel -> cmd_vel_mux -> cmd_vel_watchdog -> cmd_vel (the motor driver); both respawn;
    the mux keeps its name, inputs and services."""
    from leela_docking.core.config import dataclass_from_params
    from leela_docking.safety.watchdog import WATCHDOG_CHECKS, WatchdogParams, check_watchdog_params
    config, nodes = load("include/leela_docking_nodes.launch")
    mux, watchdog = nodes["mux_cmdvel"], nodes["cmd_vel_watchdog"]
    assert mux.args.split() == ["cmd_vel_mux", "cmd_vel_nav", "cmd_vel_docking", "mux:=mux_cmdvel"]
    assert not mux.remap_args and not watchdog.remap_args   # the node's own names: cmd_vel_mux -> cmd_vel
    assert mux.respawn and watchdog.respawn
    private = {k.split("/")[-1]: v.value for k, v in config.params.items()
               if k.startswith("/cmd_vel_watchdog/")}
    p = dataclass_from_params(WatchdogParams, private, checks=WATCHDOG_CHECKS)
    assert check_watchdog_params(p) is None and p == WatchdogParams()
    for launch in ("leela_docking_301.launch", "leela_docking_simulation.launch"):
        args = ("headless:=true",) if "simulation" in launch else ()
        _, nodes = load(launch, *args)
        assert {"cmd_vel_watchdog", "cmd_vel_standby"} <= set(nodes), launch
        onto_cmd_vel = [n.name for n in nodes.values() for _, to in n.remap_args if to in ("cmd_vel", "/cmd_vel")]
        assert onto_cmd_vel == [], f"{launch}: remapped onto cmd_vel, past the watchdog"


@pytest.mark.parametrize("camera, detector_nodes", [("fake", {"fake_marker"}),
                                                    ("rendered", {"camera_renderer", "marker_detector"})])
def test_simulation_runs_the_real_core_with_either_camera(camera, detector_nodes):
    config, nodes = load("leela_docking_simulation.launch", "headless:=true", f"camera:={camera}")
    assert param(config, "/use_sim_time") is True
    assert {"leela_simulator", "fake_move_base", "leela_docking_core", "mux_cmdvel", "cmd_vel_watchdog",
            "lidarSafety", "leela_docking_testing"} | detector_nodes <= set(nodes)
    assert "dock_connector" not in nodes   # the simulator publishes dock_endstop itself
    assert not ({"fake_marker", "camera_renderer", "marker_detector"} - detector_nodes) & set(nodes)
    assert "rviz" not in nodes and nodes["leela_docking_testing"].required


def test_dock_client_parameters():
    config, nodes = load("leela_Dock.launch", "x:=1.0", "y:=2.0", "a:=0.5")
    assert (param(config, "/leela_dock/x"), param(config, "/leela_dock/y"), param(config, "/leela_dock/a")) == (1.0, 2.0, 0.5)
    assert param(config, "/leela_dock/attempts") == 5
    # Without an approach point leela_dock asks the station manager: no x, y, a are set.
    config, _ = load("leela_Dock.launch", "station:=room301_middle")
    assert not {"/leela_dock/x", "/leela_dock/y", "/leela_dock/a"} & set(config.params)
    assert param(config, "/leela_dock/station") == "room301_middle"
    _, nodes = load("leela_Undock.launch")
    assert set(nodes) == {"leela_undock"}


def test_simulation_without_the_test_loop():
    _, nodes = load("leela_docking_simulation.launch", "headless:=true", "testing:=false")
    assert "leela_docking_testing" not in nodes and "leela_docking_core" in nodes


def loop_params(config, node="/leela_docking_testing"):
    """The test loop's parameters as its node reads them (checked as at its start)."""
    from leela_docking.core.config import dataclass_from_params
    from leela_docking.cycles.testing_loop import TESTING_CHECKS, TestingParams
    private = {k[len(node) + 1:]: v.value for k, v in config.params.items() if k.startswith(node + "/")}
    return dataclass_from_params(TestingParams, private, prefix=node + "/", checks=TESTING_CHECKS)


def far_points(p):
    """The far points the loop would choose from (its own rule: far_points, else the room's)."""
    from leela_docking.core.room import load_room
    from leela_docking.cycles.testing_loop import far_points_for
    return [[round(v, 6) for v in pose] for pose in far_points_for(p, load_room())]


def thesis_far_points():
    from leela_docking.verification.suites import load_suite
    return {g["name"]: g["far_points"] for g in load_suite("thesis")["groups"]}


def test_robot_testing_launch_runs_only_the_loop_with_the_thesis_protocol():
    """SPEC 4: leela_Docking_testing.launch, single far point or triple:=true. On the robot:
    no simulated time, the bring-up (leela_docking_301.launch) already running."""
    config, nodes = load("leela_Docking_testing.launch")
    assert set(nodes) == {"leela_docking_testing"} and nodes["leela_docking_testing"].required
    assert "/use_sim_time" not in config.params
    p = loop_params(config)
    assert far_points(p) == thesis_far_points()["station1_B"] == [[1.6, 0.4, 0.0]]
    assert (p.cycles, p.charge_time, p.charge_until) == (50, 90.0, "time")
    assert p.results_jsonl == "leela_docking_testing_runs.jsonl" and p.results_file == ""
    assert (p.record_source, p.record_suite, p.record_group) == ("robot", "thesis", "station1_B")
    assert p.station == "room301"
    assert param(config, "/leela_docking_testing/station") == param(
        load("leela_docking_301.launch")[0], "/leela_docking_core/station")


def test_robot_testing_launch_args():
    config, _ = load("leela_Docking_testing.launch", "station:=room301_middle")
    p = loop_params(config)
    assert far_points(p) == thesis_far_points()["station2_DEF"] and len(far_points(p)) == 3
    assert p.record_group == "station2_DEF" and p.station == "room301_middle"
    config, _ = load("leela_Docking_testing.launch", "triple:=true", "far_points:=[[1.0, 2.0, 0.5]]",
                     "cycles:=0", "charge_time:=30", "seed:=7", "results_file:=/tmp/r.jsonl",
                     "summary_file:=/tmp/s.json", "station:=room301", "group:=setA", "charge_until:=full")
    p = loop_params(config)
    assert far_points(p) == [[1.0, 2.0, 0.5]]
    assert (p.cycles, p.charge_time, p.seed, p.charge_until) == (0, 30.0, 7, "full")
    assert (p.results_jsonl, p.results_file, p.record_group) == ("/tmp/r.jsonl", "/tmp/s.json", "setA")


def test_simulation_runs_the_same_loop_with_ros_records():
    robot, _ = load("leela_Docking_testing.launch", "triple:=true")
    sim, _ = load("leela_docking_simulation.launch", "headless:=true", "triple:=true",
                  "results_jsonl:=/tmp/x.jsonl")
    r, s = loop_params(robot), loop_params(sim)
    assert far_points(s) == far_points(r) and len(far_points(s)) == 3 and s.record_group == r.record_group
    assert (s.record_source, s.results_jsonl) == ("ros", "/tmp/x.jsonl")
    assert s.cycles == 3 and s.charge_time == 5.0      # the simulation's own defaults
    sim, _ = load("leela_docking_simulation.launch", "headless:=true")
    assert loop_params(sim).results_jsonl == "" and far_points(loop_params(sim)) == [[1.6, 0.4, 0.0]]


@pytest.mark.parametrize("name", sorted(
    [f for f in os.listdir(LAUNCH) if f.endswith(".launch")]
    + ["include/" + f for f in os.listdir(os.path.join(LAUNCH, "include")) if f.endswith(".launch")]))
def test_every_launch_file_loads(name):
    """With its defaults (the simulation headless): every substitution and condition resolves."""
    args = ("headless:=true",) if "simulation" in name else ()
    _, nodes = load(name, *args)
    assert nodes


def test_the_site_runs_each_robot_on_its_machine_in_its_namespace():
    config, _ = load("leela_docking_site.launch", "robot1_address:=10.0.0.11", "robot2_address:=10.0.0.12")
    where = {(n.namespace, n.name): n.machine_name for n in config.nodes}
    assert where[("/", "map_server")] == where[("/", "station_manager")] == "site"
    for robot in ("leela1", "leela2"):
        mine = {name for (ns, name), machine in where.items() if ns == f"/{robot}/"}
        assert {"leela_docking_core", "amcl", "move_base", "marker_detector", "dock_connector"} <= mine
        assert all(machine == robot for (ns, _), machine in where.items() if ns == f"/{robot}/")
        assert param(config, f"/{robot}/tf_prefix") == robot
        assert param(config, f"/{robot}/amcl/base_frame_id") == f"{robot}/base_link"
    assert config.machines["leela1"].address == "10.0.0.11" and config.machines["leela2"].address == "10.0.0.12"
    assert not any(ns == "/" and name == "map_view" for ns, name in where)      # one map_server, the site's
    assert param(config, "/station_manager/robots") == ["leela1", "leela2"]
    assert param(config, "/leela2/leela_docking_core/station") == "room301_middle"


def test_two_robot_simulation_is_the_site_layout_on_localhost():
    config, nodes = load("leela_docking_simulation.launch", "robots:=2", "headless:=true")
    where = {(n.namespace, n.name): n.machine_name for n in config.nodes}
    assert where[("/", "leela_simulator")] == "site" and where[("/", "station_manager")] == "site"
    for robot in ("leela1", "leela2"):
        assert where[(f"/{robot}/", "leela_docking_core")] == robot
        assert config.machines[robot].address == "localhost"
        assert param(config, f"/{robot}/leela_docking_testing/station_manager") == "/station_manager"
        assert nodes_named(config, robot, "leela_docking_testing").required is False
    assert [r["name"] for r in param(config, "/leela_simulator/robots")] == ["leela1", "leela2"]
    assert param(config, "/leela_docking_fleet_report/robots") == ["leela1", "leela2"]


def nodes_named(config, robot, name):
    return next(n for n in config.nodes if n.namespace == f"/{robot}/" and n.name == name)


# -- the detector (launch/include/marker_detection.launch, docs/detectors.md) -----------------
DETECTOR_NODES = {
    "marker_detector": {("", "marker_detector"): ("leela_docking", "marker_detector")},
    "apriltag_ros": {("cv_camera/", "image_proc"): ("image_proc", "image_proc"),
                     ("", "apriltag_ros_continuous_node"): ("apriltag_ros", "apriltag_ros_continuous_node"),
                     ("", "apriltag_relay"): ("leela_docking", "apriltag_relay")},
    "aruco_detect": {("", "aruco_detect"): ("aruco_detect", "aruco_detect"),
                     ("", "fiducial_relay"): ("leela_docking", "fiducial_relay")},
}
ALL_DETECTOR_NODES = {name for nodes in DETECTOR_NODES.values() for _, name in nodes}


@pytest.mark.parametrize("robot", ["", "leela2"])
@pytest.mark.parametrize("detector", sorted(DETECTOR_NODES))
def test_the_detector_arg_starts_one_detector_in_the_robots_namespace(detector, robot):
    args = [f"detector:={detector}"] + ([f"robot:={robot}"] if robot else [])
    config, _ = load("leela_docking_301.launch", *args)
    ns = f"/{robot}/" if robot else "/"
    started = {(n.namespace[len(ns):], n.name): (n.package, n.type) for n in config.nodes
               if n.name in ALL_DETECTOR_NODES}
    assert started == DETECTOR_NODES[detector]
    # The rest of the robot is the same whatever reads the camera.
    others = {n.name for n in config.nodes if n.name not in ALL_DETECTOR_NODES}
    assert {"leela_docking_core", "cv_camera", "amcl", "move_base"} <= others


def test_the_default_detector_is_the_packages_own():
    default, _ = load("leela_docking_301.launch")
    explicit, _ = load("leela_docking_301.launch", "detector:=marker_detector")
    assert [(n.namespace, n.name) for n in default.nodes] == [(n.namespace, n.name) for n in explicit.nodes]
    assert not [k for k in default.params if "_relay/" in k or "/apriltag_ros" in k or "/aruco_detect/" in k]


def test_an_unknown_detector_stops_roslaunch_naming_the_choices():
    from roslaunch.xmlloader import XmlParseException
    with pytest.raises(XmlParseException, match="marker_detector_or_apriltag_ros_or_aruco_detect"):
        load("leela_docking_301.launch", "detector:=ar_track_alvar")


def _stations(config, node):
    from leela_docking.core.station import StationDatabase
    return StationDatabase.from_yaml_file(param(config, f"{node}/stations_file"))


def test_apriltag_ros_knows_every_station_marker_at_its_size_and_feeds_the_relay():
    config, nodes = load("leela_docking_301.launch", "detector:=apriltag_ros", "robot:=leela2")
    stations = _stations(config, "/leela2/apriltag_relay")
    node = "/leela2/apriltag_ros_continuous_node"
    tags = {t["id"]: t["size"] for t in param(config, f"{node}/standalone_tags")}
    assert tags == {m.id: s.marker_size for s in stations for m in s.markers}
    assert all(isinstance(size, float) for size in tags.values())     # apriltag_ros asserts a double
    assert param(config, f"{node}/tag_bundles") == []                   # the relay ignores bundles
    assert {s.dictionary for s in stations} == {"DICT_APRILTAG_36h11"}
    assert param(config, f"{node}/tag_family") == "tag36h11"
    remaps = dict(nodes["apriltag_ros_continuous_node"].remap_args)
    assert remaps["image_rect"] == "cv_camera/image_rect"                # image_proc's, in cv_camera/
    # apriltag_ros publishes tag_detections in its namespace: the relay reads it there.
    assert param(config, "/leela2/apriltag_relay/input_topic") == "tag_detections"
    assert param(config, "/leela2/apriltag_relay/output_topic") == "ar_pose_marker"
    # The marker sheet's prints: OpenCV's pictures, turned against apriltag_ros's.
    assert param(config, "/leela2/apriltag_relay/official_apriltag_images") is False


def test_aruco_detect_uses_the_stations_size_and_dictionary_and_feeds_the_relay():
    config, nodes = load("leela_docking_301.launch", "detector:=aruco_detect", "robot:=leela2")
    stations = _stations(config, "/leela2/fiducial_relay")
    node = "/leela2/aruco_detect"
    assert {s.marker_size for s in stations} == {param(config, f"{node}/fiducial_len")}
    cv2 = pytest.importorskip("cv2")
    assert {getattr(cv2.aruco, s.dictionary) for s in stations} == {param(config, f"{node}/dictionary")}
    assert param(config, f"{node}/vis_msgs") is False and param(config, f"{node}/do_pose_estimation") is True
    remaps = dict(nodes["aruco_detect"].remap_args)
    assert remaps == {"camera": "cv_camera/image_raw", "camera_info": "cv_camera/camera_info"}
    # The relay checks aruco_detect's own fiducial_len (relative: the robot's aruco_detect).
    assert "/leela2/" + param(config, "/leela2/fiducial_relay/fiducial_len_param") == f"{node}/fiducial_len"
    assert param(config, "/leela2/fiducial_relay/input_topic") == "fiducial_transforms"


def test_the_site_passes_the_detector_to_both_robots():
    config, _ = load("leela_docking_site.launch", "detector:=aruco_detect")
    relays = {n.namespace for n in config.nodes if n.name == "fiducial_relay"}
    assert relays == {"/leela1/", "/leela2/"}
    assert not [n for n in config.nodes if n.name == "marker_detector"]


def test_preflight_joins_a_running_graph_with_the_shipped_parameters():
    """leela_preflight.launch: one node, config/preflight.yaml loaded, use_sim_time left to the
    graph; the simulation's args turn the camera and connector checks off; robot:= namespaces it."""
    config, nodes = load("leela_preflight.launch")
    assert {name: (n.package, n.type) for name, n in nodes.items()} == {"preflight": ("leela_docking", "preflight")}
    assert nodes["preflight"].required
    assert not [k for k in config.params if k.endswith("use_sim_time")]
    assert param(config, "/preflight/window") == 3.0 and param(config, "/preflight/rate_fraction") == 0.5
    assert param(config, "/preflight/camera") is True and param(config, "/preflight/connector") is True
    config, _ = load("leela_preflight.launch", "camera:=false", "connector:=false", "window:=1.5", "robot:=leela2")
    assert param(config, "/leela2/preflight/camera") is False and param(config, "/leela2/preflight/connector") is False
    assert param(config, "/leela2/preflight/window") == 1.5 and param(config, "/leela2/tf_prefix") == "leela2"


def test_the_bringup_loads_a_camera_mount_calibration_and_a_session_log(tmp_path):
    from leela_docking.tools import mount_calibration as mc
    from leela_docking.core.robot_model import default_urdf_file, robot_geometry_from_urdf
    with open(default_urdf_file()) as f:
        urdf = f.read()
    calibration = {"version": 1, "joint": "camera_joint", "xyz": [0.1499, 0.0051, 0.17], "rpy": [0.0, 0.0, 0.0349],
                   "nominal": {"xyz": [0.15, 0.0, 0.17], "rpy": [0.0, 0.0, 0.0]}}
    path = str(tmp_path / "camera_mount.yaml")
    mc.write_calibration(path, calibration)
    config, _ = load("leela_docking_301.launch", f"camera_calibration:={path}", "session_log:=/tmp/x.jsonl")
    camera = robot_geometry_from_urdf(param(config, "/robot_description")).base_T_camera
    assert camera.translation[:2] == pytest.approx([0.1499, 0.0051])
    assert param(config, "/leela_docking_core/session_log") == "/tmp/x.jsonl"
    config, _ = load("leela_docking_301.launch")
    shipped = robot_geometry_from_urdf(urdf).base_T_camera
    plain = robot_geometry_from_urdf(param(config, "/robot_description")).base_T_camera
    assert plain.translation == pytest.approx(shipped.translation)
    assert plain.rotation == pytest.approx(shipped.rotation)
    assert param(config, "/leela_docking_core/session_log") == ""
