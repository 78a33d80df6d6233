"""The package's parameter files under config/, generated from the parameter dataclasses.

The dataclasses are the one home of every default, its unit and its meaning (``param_yaml``).
The YAML files launch files load are written from them, so they cannot disagree: a test checks
that each file is what its dataclasses write. After changing a default or its comment::

    python3 -m leela_docking.params.config_files --write     # rewrite config/*.yaml
    python3 -m leela_docking.params.config_files --check     # exit 1 naming any file that differs

A robot's own values belong in a file of its own, not in these: the launch files' ``*_params``
args load it in place of the shipped file (the keys it leaves out keep their dataclass defaults).
"""
from __future__ import annotations

import sys
from typing import List, Mapping, Tuple

from ..camera.activity import DetectionActivityParams
from ..camera.detector import DetectorParams, MarkerDetectorNodeParams
from ..camera.relay_conventions import AprilTagRelayParams, FiducialRelayParams
from ..core.config import package_file
from ..hardware.connector import ConnectorParams
from ..core.docking import MOVED_PARAMETERS, DockingParams
from .generated import GeneratedFile, main as generated_main, stale, write
from .param_yaml import Block, ParamFile, render_file
from ..tools.preflight import PreflightParams
from ..safety.zones import LidarSafetyParams
from ..core.session import CoreNodeParams, SessionParams
from ..sim.battery import BatteryParams
from ..sim.fake_marker import CameraParams
from ..sim.diff_drive import MotorParams
from ..sim.lidar import LIDAR_MOVED, LidarParams
from ..sim.navigation_standin import NavigationParams
from ..sim.node_params import FakeMarkerNodeParams, FakeMoveBaseNodeParams, SimulatorNodeParams
from ..sim.render.params import RENDER_MOVED, CameraRendererNodeParams, RenderParams
from ..sim.world import WORLD_MOVED, WorldParams
from ..site.manager import StationManagerParams
from ..tools.teach import STATION_FIELDS, TeachParams
from ..cycles.testing_loop import TESTING_MOVED, TestingParams
from ..safety.watchdog import StandbyParams, WatchdogParams

GENERATED_NOTE = """

Generated from the parameter dataclasses by `python3 -m leela_docking.params.config_files --write`:
change a default there, not here (leela_docking/params/config_files.py names the classes)."""


def _fields_of(cls, names: Mapping[str, str]) -> Tuple[str, ...]:
    """The names of ``names`` (former parameters, now elsewhere) that are still fields of ``cls``."""
    return tuple(name for name in names if name in cls.__dataclass_fields__)


PARAM_FILES: Tuple[ParamFile, ...] = (
    ParamFile("docking.yaml", """
Parameters of leela_docking_core (private namespace). Units: m, s, rad, m/s, rad/s.
Every name is checked at start-up: a misspelt or out-of-range one stops the node with its name.""" + GENERATED_NOTE,
        (Block(CoreNodeParams, skip=("stations_file",)), Block(SessionParams),
         Block(DockingParams, skip=_fields_of(DockingParams, MOVED_PARAMETERS)))),
    ParamFile("cmd_vel_watchdog.yaml", """
Parameters of cmd_vel_watchdog (private namespace): the last node before the motor driver,
between the mux output cmd_vel_mux and cmd_vel. Units in the comments; timeout is ROS time (the
simulated clock in simulation), wall_timeout the monotonic wall clock: a command is fresh only
while it is fresh on both, so ROS time that stops (use_sim_time true, no /clock) stops the robot
too. Every name is checked at start-up: a misspelt or out-of-range one stops the node with its
name. (diagnostic_period, s, is diagnostic_updater's own private parameter and is accepted too.)

A zero reaches cmd_vel at most timeout + 1/check_rate of ROS time (0.35 s here) and
wall_timeout + 1/check_rate of wall time (0.45 s) after the last command, plus the message
latency; the node refuses values that make either more than 0.5 s (the
convention of diff_drive_controller's cmd_vel_timeout and twist_mux's timeouts). The docking
core and move_base (controller_frequency) send at 10 Hz: a timeout of 0.3 s trips only when
two messages in a row are missing. A teleop node must publish continuously (e.g.
teleop_twist_keyboard _repeat_rate:=10, teleop_twist_joy's autorepeat), not only on key events.""" + GENERATED_NOTE,
        (Block(WatchdogParams),)),
    ParamFile("cmd_vel_standby.yaml", """
Parameters of cmd_vel_standby (private namespace): the fail-safe for a cmd_vel_watchdog that is
killed (until roslaunch respawns it) or hung (SIGSTOP). It publishes nothing while another node
speaks on cmd_vel or the watchdog's heartbeat comes; after silence_timeout of wall time with
neither it publishes a zero Twist on cmd_vel at rate, and falls silent again as soon as another
node is heard. Both are wall time (monotonic): ROS time may stop. A zero reaches cmd_vel at
most silence_timeout + 1/rate (0.3 s here) after the watchdog's last sign of life, plus the
message latency; the node refuses values that make it more than 0.5 s. Every name is checked
at start-up: a misspelt or out-of-range one stops the node with its name. (diagnostic_period,
s, is diagnostic_updater's own private parameter and is accepted too.)""" + GENERATED_NOTE, (Block(StandbyParams),)),
    ParamFile("dock_connector.yaml", """
Parameters of dock_connector (private namespace). Units in the comments.
Every name is checked at start-up: a misspelt or out-of-range one stops the node with its name.
(diagnostic_period, s, is diagnostic_updater's own private parameter and is accepted too.)
The protocol itself (thesis 7.3.1) is fixed: request [0x05, 2, Cmd, CS], response
[0x05, 6, DockStatus, Uhigh, Ulow, Ihigh, Ilow, CS], CS = (~sum of the other bytes) & 0xFF.""" + GENERATED_NOTE,
        (Block(ConnectorParams),)),
    ParamFile("lidar_safety.yaml", """
Parameters of lidarSafety (nodes/lidarSubscriber, private namespace), thesis 7.3.1 Fig 7.4.
Units: m, s, Hz, rad. Every name is checked at start-up: a misspelt or out-of-range one stops
the node with its name.

Two rectangles around the lidar, sides along base_link's axes (x forward, y left), whatever
way the lidar is turned on its mount: a = front side ahead of the lidar, b = left and right
sides, c = back side behind it. An obstacle inside sets /obstacle_detected: 1 dock zone,
2 undock zone, 3 both (thesis table 7.1). leela_docking_core stops for the dock zone while it
searches, approaches and mates, for the undock zone while it backs out.

Leela (config/leela.urdf): body 36 x 28 cm (0.18 m ahead of/behind the lidar, 0.14 m to each
side), lidar at its centre on top (z 0.21 m, above the 0.19 m body: the body itself is out of
the scan plane; any mast or cable nearer than the lidar's range_min, 0.15 m, reads as invalid
and is ignored).

Station mask: the charging station is a known obstacle right in front of the docked robot (at
contact its face touches the plates at 0.18 m, the URDF's connector_joint). Before the zone
test, every return within station_mask_margin of a station's body (config/stations.yaml:
face_width x depth behind the face) is taken as no return, placed by tf map -> lidar and the
station's pose. This is what lets the front be watched while docking, and the face's edges
stay out of the sides when the robot docks turned (up to contact_yaw_tolerance, 8 deg).
Without localisation (no map -> lidar transform) nothing is masked: the station counts as an
obstacle (fail safe), so docking stops when the face comes within aD, undocking when it is
within aU or bU.

Stopping distance at 0.10 m/s (cruise_speed, undock_speed; config/docking.yaml): ~0.3 s from
the reading to the stop (a scan at 5.5-10 Hz, the core's 10 Hz loop) = 3 cm, plus braking
v^2 / 2 / 0.4 m/s^2 (max_linear_accel) = 1.3 cm: ~4.5 cm beyond the body in the direction of
travel.""" + GENERATED_NOTE, (Block(LidarSafetyParams),)),
    ParamFile("preflight.yaml", """
Parameters of nodes/preflight (private namespace; launch/leela_preflight.launch), the check of a
running bring-up before docking (docs/preflight.md). Units: s, Hz, A; rates on ROS time (the
simulated clock in simulation). Every name is checked at start-up: a misspelt or out-of-range
one stops the node with its name (exit code 1). The expected rates are the robot's where this
package configures its drivers, else the simulator's: set the ones of your drivers here.""" + GENERATED_NOTE,
        (Block(PreflightParams),)),
    ParamFile("teach_station.yaml", """
Parameters of nodes/teach_station (private namespace; launch/leela_teach_station.launch), which
measures a new station's map pose and marker layout (docs/teach_station.md). Units: s, m, rad.
The station's own description (name, marker ids, sizes, files) is given by the launch file's
args, not here. Every name is checked at start-up: a misspelt or out-of-range one stops the node
with its name (exit code 1).""" + GENERATED_NOTE, (Block(TeachParams, skip=STATION_FIELDS),)),
    ParamFile("marker_detector.yaml", """
Parameters of nodes/marker_detector (the camera detector that replaces ar_track_alvar; SPEC 3, 6).
Loaded into the node's private namespace. Marker ids, positions and size come from stations_file
(default: this package's config/stations.yaml) and are not repeated here. Every parameter is
checked at start-up; a wrong or misspelt one stops the node with its name.""" + GENERATED_NOTE,
        (Block(MarkerDetectorNodeParams), Block(DetectionActivityParams), Block(DetectorParams, "detector"))),
    ParamFile("detector_relays.yaml", """
Parameters of the relays from other marker detectors to ar_pose_marker (docs/detectors.md):
nodes/apriltag_relay (apriltag_ros) and nodes/fiducial_relay (aruco_detect). Load at the
namespace of the robot (the top-level key is the node's private namespace), like
config/simulation.yaml. Marker ids and sizes come from stations_file (default: this package's
config/stations.yaml). Every parameter is checked at start-up; a wrong or misspelt one stops the
node with its name.""" + GENERATED_NOTE,
        (Block(AprilTagRelayParams, "apriltag_relay"), Block(FiducialRelayParams, "fiducial_relay"))),
    ParamFile("station_manager.yaml", """
Parameters of station_manager (private namespace), one node per site (docs/several_robots.md).
Units: s, m. Every name is checked at start-up: a misspelt or out-of-range one stops the node.
stations_file: set by the launch file (default: this package's config/stations.yaml); two
  stations whose bodies overlap or share a marker id are refused there.""" + GENERATED_NOTE,
        (Block(StationManagerParams, skip=("stations_file",)),)),
    ParamFile("testing.yaml", """
Parameters of leela_docking_testing (private namespace). Units: m, rad, s, V, A.""" + GENERATED_NOTE,
        (Block(TestingParams, skip=("results_file", "stations_file") + _fields_of(TestingParams, TESTING_MOVED)),)),
    ParamFile("simulation.yaml", """
Parameters of the simulation stand-ins (SPEC 6): leela_simulator, fake_marker, fake_move_base.
Loaded by launch/include/simulation_world.launch into each node's private namespace. Every
parameter is checked at start-up; a wrong or misspelt one stops the node with its name.
Units are given on each line; "sim s" is simulated time (the /clock the simulator publishes).""" + GENERATED_NOTE,
        (Block(SimulatorNodeParams, "leela_simulator", skip=("initial_x", "initial_y", "initial_yaw"), children=(
        Block(MotorParams, "motor"), Block(BatteryParams, "battery"),
        Block(WorldParams, "world", skip=_fields_of(WorldParams, WORLD_MOVED)),
        Block(LidarParams, "lidar", skip=_fields_of(LidarParams, LIDAR_MOVED)))),
    Block(FakeMarkerNodeParams, "fake_marker", children=(Block(CameraParams, "camera"),)),
    Block(FakeMoveBaseNodeParams, "fake_move_base", children=(Block(NavigationParams, "navigation"),)))),
    ParamFile("camera_renderer.yaml", """
Parameters of nodes/camera_renderer, the simulator's webcam (SPEC 6): it renders the station's
markers so the real marker detector runs in the loop. Load at the root namespace (the top-level
key is the node's private namespace), like config/simulation.yaml. Every parameter is checked
at start-up; a wrong or misspelt one stops the node with its name. "sim s" is simulated time.
Grey levels are of the 8-bit output image; reflectances are linear (0 black .. 1 white).""" + GENERATED_NOTE,
        (Block(CameraRendererNodeParams, "camera_renderer", children=(
        Block(RenderParams, "render", skip=_fields_of(RenderParams, RENDER_MOVED)),)),)),
)


def config_path(spec: ParamFile) -> str:
    return package_file("config", spec.name)


def select(names=()) -> Tuple[ParamFile, ...]:
    """The specs of the files named (e.g. "docking.yaml"; none: all); ValueError for an unknown one."""
    known = {spec.name: spec for spec in PARAM_FILES}
    unknown = [name for name in names if name not in known]
    if unknown:
        raise ValueError(f"unknown parameter file {unknown[0]!r} (known: {sorted(known)})")
    return tuple(known[name] for name in names) if names else PARAM_FILES


def generated(specs: Tuple[ParamFile, ...] = PARAM_FILES) -> List[GeneratedFile]:
    return [GeneratedFile(config_path(spec), lambda spec=spec: render_file(spec)) for spec in specs]


def stale_files(specs: Tuple[ParamFile, ...] = PARAM_FILES) -> List[ParamFile]:
    """The specs whose file on disk is not what their dataclasses write."""
    paths = {file.path for file in stale(generated(specs))}
    return [spec for spec in specs if config_path(spec) in paths]


def write_files(specs: Tuple[ParamFile, ...] = PARAM_FILES) -> List[str]:
    """Rewrite the files of ``specs`` that differ; return their paths."""
    return write(generated(specs))


def main(argv=None) -> int:
    return generated_main(argv, __doc__.split("\n")[0], "leela_docking.params.config_files", "its dataclasses",
                          lambda names: generated(select(names)),
                          names_help="file names, e.g. docking.yaml (default: all)")


if __name__ == "__main__":
    sys.exit(main())
