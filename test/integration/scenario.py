"""Shared helpers of the integration test nodes (rostest, real roscore, simulated world).

``World`` connects once to the running simulation: ground truth, the commands on /cmd_vel and
cmd_vel_docking, the mux's selected input, the endstop, the core's state, the docking action and
the simulator's teleport topic. ``Scenario`` is a unittest.TestCase base class whose helpers
teleport the robot, wait for conditions on the simulated clock, send goals and assert the
robot's final state. Waits that bound how long the robot or the core may take are measured in sim
time (rospy time follows /clock), with a wall-time guard that fails the test instead of hanging
when the clock stops; waits for messages about something that has already happened (the mux
handed back before the result, the endstop at contact) have only a wall-time limit, long enough
for any delivery on a loaded machine, because at real_time_factor 4 a fixed number of sim
seconds is a quarter as much wall time for the messages to arrive. Durations the tests assert
are taken from the stamps of the messages (the core's control steps from its action feedback,
one per control period) or counted in control periods, not from when this node got to read them.

Every test method must be independent (unittest runs them in alphabetical order): start it with
``self.start_at(pose)``, which cancels whatever is left, teleports and waits for the core to idle.
"""
from __future__ import annotations

import contextlib
import math
import threading
import time
import unittest
import xmlrpc.client
from typing import Callable, List, NamedTuple, Optional, Tuple

import actionlib
import rosgraph
import rosnode
import rospy
from geometry_msgs.msg import Pose2D as Pose2DMsg
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from std_msgs.msg import Bool, Int32, String, UInt8
from std_srvs.srv import SetBool

from leela_docking.core.errors import DockingCommand, DockingResult, DockingState
from leela_docking.core.geometry import Pose2D, wrap_angle
from leela_docking.core.goal_status import goal_status_name
from leela_docking.msg import ArMarkers, leela_dockingAction, leela_dockingActionFeedback, leela_dockingGoal
from leela_docking.ros.conversions import pose2d_from_pose
from leela_docking.ros.params import default_stations_file, load_robot_geometry_param
from leela_docking.core.station import ConnectorAlignment, connector_alignment
from leela_docking.core.station import StationDatabase

NAV_INPUT = "cmd_vel_nav"
# Wall seconds a message about something that already happened may take to arrive: a limit for
# never-arriving messages, not a measurement (they take milliseconds on an idle machine).
DELIVERY_TIMEOUT = 20.0
FRESH_FRAMES = 3        # camera frames after a teleport before a test starts (14 Hz: 0.2 s sim)


class Recorder:
    """(time, message) list of one topic, plus its latest message. The time is the message's
    header stamp (sim time of the measurement) with ``stamped``, else rospy time on arrival."""

    def __init__(self, topic: str, msg_type, transform: Callable = lambda m: m, stamped: bool = False,
                 queue_size: int = 50):
        self.lock = threading.Lock()
        self.items: List[Tuple[float, object]] = []
        self.latest = None
        self.latest_time = -math.inf
        self.transform = transform
        self.stamped = stamped
        self.sub = rospy.Subscriber(topic, msg_type, self._on_msg, queue_size=queue_size)

    def _on_msg(self, msg) -> None:
        now = msg.header.stamp.to_sec() if self.stamped else rospy.get_time()
        value = self.transform(msg)
        with self.lock:
            self.latest = value
            self.latest_time = now
            self.items.append((now, value))
            if len(self.items) > 100000:
                del self.items[:50000]

    def clear(self) -> None:
        with self.lock:
            self.items = []

    def since(self, t0: float = -math.inf, t1: float = math.inf) -> List[Tuple[float, object]]:
        with self.lock:
            return [(t, v) for t, v in self.items if t0 <= t <= t1]


def _twist(msg: Twist) -> Tuple[float, float]:
    return (msg.linear.x, msg.angular.z)


class Step(NamedTuple):
    """One control step of the core, from its action feedback (one per control period, stamped
    with the core's sim time when it was published): the goal's status at that step (ACTIVE, or
    PREEMPTING once the cancel has reached the core) and the feedback fields."""

    status: int
    docking_state: int
    waiting_for_obstacle: bool
    markers_visible: int


def _step(msg) -> Step:
    f = msg.feedback
    return Step(msg.status.status, f.docking_state, f.waiting_for_obstacle, f.markers_visible)


class World:
    """One connection to the simulation, shared by all test methods of a test node."""

    def __init__(self, action_timeout: float = 60.0):
        stations_file = rospy.get_param("~stations_file", "") or default_stations_file()
        self.stations = StationDatabase.from_yaml_file(stations_file)
        self.station = self.stations.get(rospy.get_param("leela_docking_core/station", "room301"))
        self.connector_x = load_robot_geometry_param().connector_x   # the URDF, as the core
        self.undock_distance = float(rospy.get_param("leela_docking_core/undock_distance", 0.5))
        self.rtf = float(rospy.get_param("leela_simulator/real_time_factor", 1.0))
        self.truth = Recorder("base_pose_ground_truth", Odometry, lambda m: pose2d_from_pose(m.pose.pose),
                              stamped=True)
        self.odom = Recorder("odom", Odometry, lambda m: pose2d_from_pose(m.pose.pose), stamped=True)
        self.markers = Recorder("ar_pose_marker", ArMarkers, lambda m: len(m.markers), stamped=True)
        # Every control step of the current goal (cleared by send_goal); large queue: counted.
        self.steps = Recorder("leela_docking/feedback", leela_dockingActionFeedback, _step, stamped=True,
                              queue_size=1000)
        self.cmd_vel = Recorder("cmd_vel", Twist, _twist)
        self.cmd_docking = Recorder("cmd_vel_docking", Twist, _twist)
        self.selected = Recorder("mux_cmdvel/selected", String, lambda m: m.data)
        self.nav_input = rospy.resolve_name(NAV_INPUT)   # as the mux names it in `selected`
        self.endstop = Recorder("dock_endstop", Bool, lambda m: m.data)
        self.state = Recorder("docking_state", Int32, lambda m: m.data)
        self.set_pose_pub = rospy.Publisher("simulator/set_pose", Pose2DMsg, queue_size=5)
        self.obstacle = 0
        self.obstacle_pub = rospy.Publisher("obstacle_detected", UInt8, queue_size=5)
        # The tests stand in for lidarSafety, unless the launch runs it (~publish_obstacle false).
        self.obstacle_timer = (rospy.Timer(rospy.Duration(0.05), self._publish_obstacle)
                               if rospy.get_param("~publish_obstacle", True) else None)
        self.feedback: List[Tuple[float, object]] = []
        self.client = actionlib.SimpleActionClient("leela_docking", leela_dockingAction)
        deadline = time.monotonic() + action_timeout
        while not rospy.is_shutdown() and time.monotonic() < deadline:
            if self.client.wait_for_server(rospy.Duration(1.0)):
                break
        else:
            raise RuntimeError("leela_docking action server not available")
        self.wait(lambda: self.truth.latest is not None and self.selected.latest is not None,
                  30.0, "no ground truth or no mux_cmdvel/selected")

    # -- waiting ---------------------------------------------------------------------------
    def wall_guard(self, sim_timeout: float) -> float:
        """Wall seconds after which a wait of ``sim_timeout`` sim seconds has surely failed."""
        return 30.0 + 3.0 * sim_timeout / max(self.rtf, 0.1)

    def wait(self, predicate: Callable[[], bool], timeout: float, what: str = "",
             period: float = 0.02) -> bool:
        """Poll ``predicate`` until true; False after ``timeout`` sim seconds (or the wall guard)."""
        start = rospy.get_time()
        wall_end = time.monotonic() + self.wall_guard(timeout)
        while not rospy.is_shutdown():
            if predicate():
                return True
            if rospy.get_time() - start > timeout or time.monotonic() > wall_end:
                return False
            time.sleep(min(period / max(self.rtf, 1.0), 0.01))
        return False

    def sleep(self, duration: float) -> None:
        """Sleep ``duration`` sim seconds."""
        self.wait(lambda: False, duration)

    def delivered(self, predicate: Callable[[], bool], timeout: float = DELIVERY_TIMEOUT) -> bool:
        """Poll ``predicate`` until true; False after ``timeout`` wall seconds. For messages about
        something that has already happened, whose arrival is not part of what is tested."""
        wall_end = time.monotonic() + timeout
        while not rospy.is_shutdown():
            if predicate():
                return True
            if time.monotonic() > wall_end:
                return False
            time.sleep(0.01)
        return False

    @contextlib.contextmanager
    def detections_wanted(self):
        """Camera frames while the test waits for them outside a goal. The rendered camera's
        marker_detector searches none without a goal (detect: while_docking): it is asked for
        detections (enable_detections) and handed back to automatic afterwards, so each goal
        still starts with the detector idle, as on the robot. fake_marker (no such service)
        publishes anyway."""
        name = rospy.resolve_name("marker_detector/enable_detections")
        try:
            rosgraph.Master(rospy.get_name()).lookupService(name)
        except (rosgraph.MasterException, OSError):   # not found, or no answer
            yield
            return
        enable = rospy.ServiceProxy(name, SetBool)
        enable(True)
        try:
            yield
        finally:
            enable(False)

    # -- robot --------------------------------------------------------------------------
    def pose(self) -> Pose2D:
        return self.truth.latest

    def alignment(self, pose: Optional[Pose2D] = None) -> ConnectorAlignment:
        return connector_alignment(self.station, pose or self.pose(), self.connector_x)

    def station_pose(self, distance: float, lateral: float = 0.0, turned: float = 0.0) -> Pose2D:
        """Map pose of base_link ``distance`` m from the face on the normal (+ ``lateral`` to the
        station's left), facing the station, turned by ``turned`` rad."""
        return self.station.pose.compose(Pose2D(distance, lateral, wrap_angle(math.pi + turned)))

    def approach_pose(self, turned: float = 0.0) -> Pose2D:
        return self.station_pose(self.station.approach_distance, 0.0, turned)

    def mating_pose(self) -> Pose2D:
        """Docked: the plates touching the station's plates (endstop closed)."""
        return self.station.pose.compose(self.station.mating_pose(self.connector_x))

    def teleport(self, pose: Pose2D) -> bool:
        def there():
            p = self.pose()
            return (math.hypot(p.x - pose.x, p.y - pose.y) < 1e-3
                    and abs(wrap_angle(p.yaw - pose.yaw)) < 1e-3)
        for _ in range(5):
            self.set_pose_pub.publish(Pose2DMsg(pose.x, pose.y, pose.yaw))
            if self.wait(there, 2.0):
                return True
        return False

    def _publish_obstacle(self, _event) -> None:
        self.obstacle_pub.publish(UInt8(self.obstacle))

    # -- goals --------------------------------------------------------------------------
    def _on_feedback(self, feedback) -> None:
        self.feedback.append((rospy.get_time(), feedback))

    def send_goal(self, command: int) -> None:
        self.feedback = []
        self.steps.clear()
        self.client.send_goal(leela_dockingGoal(docking_command=command), feedback_cb=self._on_feedback)

    def goal_active(self) -> bool:
        return self.client.simple_state != actionlib.SimpleGoalState.DONE

    def wait_result(self, timeout: float) -> Tuple[Optional[int], Optional[int]]:
        """(GoalStatus, docking_result) of the current goal; (None, None) after ``timeout``."""
        if not self.wait(lambda: not self.goal_active(), timeout, period=0.05):
            return None, None
        result = self.client.get_result()
        return self.client.get_state(), (result.docking_result if result is not None else None)

    def goal_steps(self) -> List[Tuple[float, Step]]:
        """(stamp, Step) of every control step of the goal that has just ended, once the last
        one (it reports IDLE: the goal ended in it) has arrived; [] if it never does."""
        if not self.delivered(lambda: any(step.docking_state == DockingState.IDLE for _, step in self.steps.since())):
            return []
        return self.steps.since()

    def feedback_states(self) -> List[int]:
        return [f.docking_state for _, f in self.feedback]

    def first_feedback(self, predicate) -> Optional[Tuple[float, object]]:
        for t, f in list(self.feedback):
            if predicate(f):
                return t, f
        return None


class Scenario(unittest.TestCase):
    """Base class of the integration tests; ``world`` is set once by ``run_scenarios``."""

    world: World = None
    pose_tolerance_still = 0.003    # m a standing robot may move in the still window
    yaw_tolerance_still = 0.005     # rad

    def setUp(self) -> None:
        self.world.obstacle = 0

    def tearDown(self) -> None:
        self.world.obstacle = 0
        if self.world.goal_active():
            self.world.client.cancel_all_goals()
            self.world.wait(lambda: not self.world.goal_active(), 5.0)

    # -- set-up -------------------------------------------------------------------------
    def start_at(self, pose: Pose2D) -> None:
        """Cancel any goal, teleport to ``pose``, wait for the core to idle and the mux to be
        back on the navigation input, and for sensor data of the new pose."""
        w = self.world
        if w.goal_active():
            w.client.cancel_all_goals()
        self.assertTrue(w.wait(lambda: not w.goal_active() and w.state.latest == DockingState.IDLE, 10.0),
                        "the core did not become idle before the test")
        self.assertTrue(w.teleport(pose), f"teleport to {pose} did not happen")
        # Odometry and camera frames measured after the jump (stamped after the first ground
        # truth at the new pose). The core subscribes to the same topics: by the time the third
        # frame is here it has had the first, whose station markers (if in view) reset its
        # tracker's estimate from before the jump (tracker_reset_distance).
        jumped = w.truth.latest_time
        with w.detections_wanted():
            self.assertTrue(w.delivered(lambda: len(w.odom.since(jumped)) >= 1
                                        and len(w.markers.since(jumped)) >= FRESH_FRAMES),
                            f"no odometry or fewer than {FRESH_FRAMES} camera frames after the teleport")
        self.assert_mux_released()
        for recorder in (w.truth, w.cmd_vel, w.cmd_docking, w.endstop, w.state, w.selected):
            recorder.clear()

    # -- outcome ------------------------------------------------------------------------
    def run_goal(self, command: int, timeout: float, expected_status: int,
                 expected_result: int) -> None:
        self.world.send_goal(command)
        self.assert_result(timeout, expected_status, expected_result)

    def assert_result(self, timeout: float, expected_status: int, expected_result: int) -> None:
        status, result = self.world.wait_result(timeout)
        self.assertIsNotNone(status, f"no result within {timeout} s (sim); feedback states "
                             f"{sorted(set(self.world.feedback_states()))}")
        message = self.world.client.get_result().message if self.world.client.get_result() else ""
        self.assertEqual((goal_status_name(status), DockingResult(result).name),
                         (goal_status_name(expected_status), DockingResult(expected_result).name),
                         f"goal ended with '{message}'")

    # -- final state --------------------------------------------------------------------
    def assert_still(self, duration: float = 1.0, settle: float = 0.5) -> None:
        """The ground truth does not move over ``duration`` sim s after ``settle`` s, and the
        last command on /cmd_vel is zero."""
        w = self.world
        w.sleep(settle)
        t0 = rospy.get_time()
        w.sleep(duration)
        poses = [p for _, p in w.truth.since(t0)]
        self.assertGreater(len(poses), 5, "no ground truth while checking that the robot stands still")
        moved = max(math.hypot(p.x - poses[0].x, p.y - poses[0].y) for p in poses)
        turned = max(abs(wrap_angle(p.yaw - poses[0].yaw)) for p in poses)
        self.assertLess(moved, self.pose_tolerance_still, f"robot still moving: {moved:.4f} m in {duration} s")
        self.assertLess(turned, self.yaw_tolerance_still, f"robot still turning: {turned:.4f} rad in {duration} s")
        self.assertIsNotNone(w.cmd_vel.latest, "nothing was ever commanded on /cmd_vel")
        self.assertEqual(w.cmd_vel.latest, (0.0, 0.0), "the last /cmd_vel command is not zero")

    def assert_docked(self) -> None:
        """Endstop closed and the plates aligned with the station's within its contact tolerances."""
        w = self.world
        self.assertTrue(w.delivered(lambda: w.endstop.latest is True), "/dock_endstop is not true")
        a = w.alignment()
        self.assertLess(abs(a.distance_m), 0.01, f"plates not at the face: {a}")
        self.assertLess(abs(a.lateral_m), w.station.contact_lateral_tolerance, f"lateral offset: {a}")
        self.assertLess(abs(a.yaw_error_rad), w.station.contact_yaw_tolerance, f"yaw error: {a}")

    def assert_mux_released(self) -> None:
        """The mux is back on the navigation input (the core hands it back before it sends the
        goal's result: only the message has to arrive)."""
        w = self.world
        self.assertTrue(w.delivered(lambda: w.selected.latest == w.nav_input),
                        f"mux_cmdvel selects {w.selected.latest!r}, not {w.nav_input}")

    # -- during the goal ----------------------------------------------------------------
    def wait_for_state(self, state: int, timeout: float, min_distance: float = math.inf) -> None:
        """Wait until the feedback is ``state`` (and, if given, the distance to the mating point
        is below ``min_distance``)."""
        w = self.world

        def reached():
            if not w.feedback:
                return False
            f = w.feedback[-1][1]
            return f.docking_state == state and not f.distance_to_mating_point >= min_distance
        self.assertTrue(w.wait(reached, timeout),
                        f"feedback never reached state {DockingState(state).name}"
                        f"{'' if math.isinf(min_distance) else f' within {min_distance} m'}; states "
                        f"{sorted(set(w.feedback_states()))}, goal active: {w.goal_active()}")

    def start_approach(self) -> None:
        """Dock from the approach point; return once the robot drives toward the station."""
        w = self.world
        self.start_at(w.approach_pose())
        w.send_goal(DockingCommand.DOCK)
        self.wait_for_state(DockingState.DOCKING_STATION, 60.0, min_distance=0.45)
        self.assertTrue(w.wait(lambda: w.cmd_docking.latest is not None and w.cmd_docking.latest[0] > 0.02, 5.0),
                        "the robot is not driving toward the station")


def yaw_travel(poses: List[Pose2D]) -> float:
    """Total |yaw| turned along a sequence of poses (rad)."""
    return sum(abs(wrap_angle(b.yaw - a.yaw)) for a, b in zip(poses, poses[1:]))


class _TimeoutTransport(xmlrpc.client.Transport):
    """XML-RPC with a socket timeout: a stopped node must not hang the test."""

    def make_connection(self, host):
        connection = super().make_connection(host)
        connection.timeout = 5.0
        return connection


def node_pid(name: str, required: bool = False) -> Optional[int]:
    """pid of the node ``name``, from its own XML-RPC server (None when it is not registered or
    does not answer; AssertionError then if ``required``)."""
    caller = rospy.get_name()
    pid = None
    try:
        uri = rosnode.get_api_uri(rosgraph.Master(caller), name, skip_cache=True)
        if uri:
            code, _, answer = xmlrpc.client.ServerProxy(uri, transport=_TimeoutTransport()).getPid(caller)
            pid = answer if code == 1 else None
    except (OSError, xmlrpc.client.Error, rosgraph.MasterError):
        pid = None
    if required and pid is None:
        raise AssertionError(f"no pid for {name}")
    return pid


def run_scenarios(node_name: str, test_name: str, case, argv) -> None:
    import rostest
    if not rospy.core.is_initialized():
        rospy.init_node(node_name)
    case.world = World()
    rostest.rosrun("leela_docking", test_name, case, argv)
