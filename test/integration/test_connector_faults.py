#!/usr/bin/env python3
"""rostest node (connector_faults.test): the dock_connector chain failing mid-mating.

The world: the simulated robot, station and fake camera, and the real dock_connector polling its
microcontroller emulator over a pseudo-terminal. The simulator's own endstop and battery are
remapped away (sim/dock_endstop, sim/battery_state); ``ContactBridge`` copies the simulator's
contact to the emulator, whose battery model then gives the charging current. So the core sees
contact only as dock_connector's dock_endstop and the charge only as its battery_state, as on the
robot. The world runs at real time (dock_connector polls on the wall clock).

Each fault is injected as soon as the feedback shows MATING (the plates within
mating_start_distance, 6 cm, of the station's; driving in at mating_speed, 0.04 m/s). Each test
names its expected outcome in its docstring and checks it on the result, the commands and the
ground truth; each fault logs one ``LATENCY`` line: sim / wall seconds from the fault to the first
zero command on cmd_vel_docking (the core) and on /cmd_vel (the mux's output, what the motors
get), and to the ground truth at rest, with the distances rolled.
"""
import math
import os
import re
import signal
import sys
import threading
import time
from typing import Callable, List, NamedTuple, Optional, Tuple

import rosgraph
import rospy
from actionlib_msgs.msg import GoalStatus
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from sensor_msgs.msg import BatteryState
from std_msgs.msg import Bool

from scenario import Scenario, _twist, node_pid, run_scenarios
from leela_docking.sim.emulator_control import emulator_request, wait_for_emulator
from leela_docking.core.errors import DockingCommand, DockingResult, DockingState
from leela_docking.ros.conversions import pose2d_from_pose

DOCK_TIMEOUT = 150.0       # sim s: search + docking_timeout 90 s + mating, with a margin
FAULT_RESULT_TIMEOUT = 20.0  # sim s for the result after a fault (endstop_wait_timeout is 2 s)
UNPLUG_SECONDS = 300.0     # s the emulator stays unplugged unless replugged earlier (the test
                           #   replugs it itself once it has checked the outcome)
CHARGE_CURRENT = 1.5       # A into the emulator's battery at 50 %: 2.0 A charger - 0.5 A load
AMP_LSB = 5.0 / 1024 / 0.185  # A per ADC count with config/dock_connector.yaml's scaling
REST_SPEED = 1e-3          # m/s: the ground truth's motor speed below this counts as at rest
REST_TURN = 5e-3           # rad/s, likewise for the turn rate
# m the robot may roll on after the first zero command: mating_speed 0.04 m/s x the motors'
# time constant 0.15 s = 6 mm, plus the mux hop and the message delivery on a busy machine.
LAG_TRAVEL = 0.015
# sim s the zero command may come after the design's detection time (the fault's own delay plus
# one control period): the limiter's one-period ramp to zero and the delivery on a busy machine.
STOP_SLACK = 0.5
ZERO = (0.0, 0.0)
SLOW_SPEED = 0.01          # m/s: a command this slow counts as the stop begun (for the log)


class Emulator:
    """The connector emulator's control socket: one JSON command per connection, its reply."""

    def __init__(self, path: str):
        self.path = path

    def __call__(self, msg: dict, timeout: float = 5.0) -> dict:
        return emulator_request(self.path, msg, timeout)

    def wait_ready(self, timeout: float) -> None:
        """Wait (wall s) for the control socket to answer."""
        wait_for_emulator(self.path, timeout)


class ContactBridge:
    """The simulator's contact (sim/dock_endstop) -> the emulator's contact, on every change.

    The simulator closes its endstop while the plates touch the station's; the emulator then
    reports contact to dock_connector and its charger model charges. A failed send is retried
    with the next message (the simulator publishes at 20 Hz)."""

    def __init__(self, emulator: Emulator):
        self.emulator = emulator
        self.lock = threading.Lock()
        self.sent: Optional[bool] = None
        self.changes: List[Tuple[float, bool]] = []   # (sim time, contact sent)
        self.failures = 0
        self.sub = rospy.Subscriber("/sim/dock_endstop", Bool, self.on_contact, queue_size=5)

    def on_contact(self, msg: Bool) -> None:
        contact = bool(msg.data)
        with self.lock:
            if contact == self.sent:
                return
            try:
                self.emulator({"cmd": "set", "contact": contact})
            except (OSError, RuntimeError, ValueError) as error:
                self.failures += 1
                rospy.logwarn_throttle(5.0, f"contact bridge: could not set contact {contact}: {error}")
                return
            self.sent = contact
            self.changes.append((rospy.get_time(), contact))

    def changes_since(self, t0: float) -> List[bool]:
        with self.lock:
            return [c for t, c in self.changes if t >= t0]


class TimedRecorder:
    """(sim time, wall time, value) of each message of one topic, at its arrival here."""

    def __init__(self, topic: str, msg_type, transform: Callable):
        self.lock = threading.Lock()
        self.items: List[Tuple[float, float, object]] = []
        self.transform = transform
        self.sub = rospy.Subscriber(topic, msg_type, self._on_msg, queue_size=100)

    def _on_msg(self, msg) -> None:
        item = (rospy.get_time(), time.monotonic(), self.transform(msg))
        with self.lock:
            self.items.append(item)
            if len(self.items) > 200000:
                del self.items[:100000]

    def since(self, t0: float) -> List[Tuple[float, float, object]]:
        with self.lock:
            return [item for item in self.items if item[0] >= t0]

    @property
    def latest(self) -> Optional[Tuple[float, float, object]]:
        with self.lock:
            return self.items[-1] if self.items else None


class Truth(NamedTuple):
    pose: object          # leela_docking.core.geometry.Pose2D, map
    v: float              # m/s, the motors' linear speed
    w: float              # rad/s


class Battery(NamedTuple):
    present: bool
    current: float        # A, + into the battery
    location: str


class Fault(NamedTuple):
    name: str
    sim: float            # rospy time right after the fault was made
    wall: float           # time.monotonic() at the same moment
    plates_to_face: float  # m, ground truth, at the fault


class ConnectorFaults(Scenario):
    emulator: Emulator = None
    bridge: ContactBridge = None
    cmd_docking: TimedRecorder = None
    cmd_vel: TimedRecorder = None
    truth: TimedRecorder = None
    battery: TimedRecorder = None
    endstop: TimedRecorder = None

    # -- helpers ---------------------------------------------------------------------------
    def assert_connector_chain(self) -> None:
        """The core's contact and battery come from dock_connector alone; the simulator's are
        remapped to sim/ and read only by the bridge."""
        pubs, _, _ = rosgraph.Master(rospy.get_name()).getSystemState()
        publishers = {topic: set(nodes) for topic, nodes in pubs}
        self.assertEqual(publishers.get("/dock_endstop"), {"/dock_connector"})
        self.assertEqual(publishers.get("/battery_state"), {"/dock_connector"})
        self.assertEqual(publishers.get("/sim/dock_endstop"), {"/leela_simulator"})
        self.assertEqual(publishers.get("/sim/battery_state"), {"/leela_simulator"})

    def wait_connector_fresh(self, since: float = -math.inf, timeout: float = 15.0) -> None:
        """dock_connector answers again: battery_state present and dock_endstop, both received
        within the last 1.5 s (it polls at 1 Hz while idle) and after ``since``."""
        w = self.world

        def fresh():
            now = rospy.get_time()
            b, e = self.battery.latest, self.endstop.latest
            return (b is not None and e is not None and b[2].present
                    and since <= b[0] and now - b[0] <= 1.5 and since <= e[0] and now - e[0] <= 1.5)
        self.assertTrue(w.wait(fresh, timeout),
                        f"dock_connector not fresh: last battery_state {self.battery.latest}, "
                        f"last dock_endstop {self.endstop.latest}, now {rospy.get_time():.2f}")

    def wait_contact_open(self, since: float, timeout: float = 15.0) -> None:
        """dock_connector reports the contact open, from a frame: its latest dock_endstop False
        and its latest battery_state present, both received after ``since`` (the teleport off
        the station). Until then its last frame may be one from before the teleport, with
        contact, polled at 1 Hz while idle: a goal sent then would find the robot "already
        docked" (a frame is published once and keeps its age, up to 1 s here)."""
        w = self.world

        def open_():
            b, e = self.battery.latest, self.endstop.latest
            return (b is not None and e is not None and b[2].present and not e[2]
                    and since <= b[0] and since <= e[0])
        self.assertTrue(w.wait(open_, timeout),
                        f"dock_connector never reported the contact open after the teleport: last "
                        f"battery_state {self.battery.latest}, last dock_endstop {self.endstop.latest}")

    def plates_to_face(self) -> float:
        return self.world.alignment().distance_m

    def mate_then(self, name: str, inject: Callable[[], None]) -> Fault:
        """Dock from the approach point; make the fault as soon as the feedback shows MATING."""
        w = self.world
        self.start_at(w.approach_pose())
        self.wait_contact_open(since=rospy.get_time())
        self.wait_connector_fresh()
        w.send_goal(DockingCommand.DOCK)
        self.wait_for_state(DockingState.MATING, 60.0)
        inject()
        fault = Fault(name, rospy.get_time(), time.monotonic(), self.plates_to_face())
        # The fault must come before the plates touch, or it tests nothing: a test node starved
        # for more than a second would get here too late.
        self.assertGreater(fault.plates_to_face, 0.01,
                           f"{name} came too late: the plates were {fault.plates_to_face * 1e3:.0f} mm "
                           f"from the face")
        return fault

    def assert_blind_stop(self, fault: Fault, detection: float, reason: str) -> None:
        """The expected outcome of a connector lost mid-mating: the core commands zero within
        ``detection`` (s, by design) + STOP_SLACK and never anything else until the goal ends
        ABORTED / CONNECTOR_UNAVAILABLE; the ground truth comes to rest within the motor lag and
        stays there; the mux is handed back. The result's message names ``reason``, why the
        endstop was unknown. Logs the stop latencies."""
        w = self.world
        self.assert_result(FAULT_RESULT_TIMEOUT, GoalStatus.ABORTED, DockingResult.CONNECTOR_UNAVAILABLE)
        result = w.client.get_result()
        self.assertIn("endstop", result.message)
        self.assertIn(reason, result.message)
        w.sleep(1.0)   # the rest of the roll-out, and the commands after the result
        commands = self.cmd_docking.since(fault.sim)
        zero = next(((t, wt) for t, wt, c in commands if c == ZERO), None)
        # The core's stop while mating goes through its acceleration limiter: at most one
        # control period of ramp (0.04 -> <= 0.008 m/s -> 0) before the exact zero.
        slowed = next(((t, wt) for t, wt, c in commands if abs(c[0]) <= SLOW_SPEED), None)
        self.assertIsNotNone(zero, f"no zero command on cmd_vel_docking after the {fault.name}")
        resumed = [(round(t - fault.sim, 2), c) for t, _, c in commands if t > zero[0] and c != ZERO]
        self.assertEqual(resumed, [], f"commanded to move again after the stop ({fault.name})")
        motors = next(((t, wt) for t, wt, c in self.cmd_vel.since(fault.sim) if c == ZERO), None)
        self.assertIsNotNone(motors, f"no zero command on /cmd_vel after the {fault.name}")
        truth = self.truth.since(fault.sim)
        self.assertGreater(len(truth), 10, "no ground truth after the fault")
        after_zero = [item for item in truth if item[0] >= zero[0]]
        rest = next((item for item in after_zero
                     if abs(item[2].v) <= REST_SPEED and abs(item[2].w) <= REST_TURN), None)
        self.assertIsNotNone(rest, f"the robot never came to rest after the {fault.name}: last "
                                   f"{truth[-1][2]}")

        def rolled(a, b):
            return math.hypot(b.pose.x - a.pose.x, b.pose.y - a.pose.y)
        after_stop = rolled(after_zero[0][2], rest[2])
        after_fault = rolled(truth[0][2], rest[2])
        line = (f"LATENCY {fault.name}: stop command (<= {SLOW_SPEED * 1e3:.0f} mm/s) "
                f"+{slowed[0] - fault.sim:.3f} s sim / +{slowed[1] - fault.wall:.3f} s wall, "
                f"zero command +{zero[0] - fault.sim:.3f} s sim / "
                f"+{zero[1] - fault.wall:.3f} s wall (cmd_vel_docking), "
                f"+{motors[0] - fault.sim:.3f} / +{motors[1] - fault.wall:.3f} (/cmd_vel); "
                f"ground truth at rest +{rest[0] - fault.sim:.3f} s sim / +{rest[1] - fault.wall:.3f} s wall; "
                f"rolled {after_fault * 1e3:.1f} mm after the fault, {after_stop * 1e3:.1f} mm after the "
                f"zero command; plates {fault.plates_to_face * 1e3:.1f} mm from the face at the fault, "
                f"{self.plates_to_face() * 1e3:.1f} mm at rest; result: {result.message}")
        print(line, flush=True)
        rospy.loginfo(line)
        first = [(round(t - fault.sim, 2), (round(c[0], 4), round(c[1], 4))) for t, _, c in commands[:10]]
        self.assertLessEqual(zero[0] - fault.sim, detection + STOP_SLACK,
                             f"the zero command came late: {line}; commands after the fault: {first}")
        self.assertLessEqual(after_stop, LAG_TRAVEL, f"rolled on after the zero command: {line}")
        self.assert_still()
        self.assert_mux_released()

    # -- the tests -------------------------------------------------------------------------
    def test_dock_through_the_connector_chain(self):
        """Expected: SUCCEEDED / SUCCESS "docked and charging: 1.50 A" from the approach point.
        Contact reaches the core only as dock_connector's endstop (emulator -> pty ->
        dock_connector) and the charge as its battery_state current, the emulator's +1.5 A
        (the simulator's battery would show less); docked by the ground truth, still, the mux
        handed back."""
        w = self.world
        self.assert_connector_chain()
        self.start_at(w.approach_pose())
        self.wait_connector_fresh()
        t0 = rospy.get_time()
        self.run_goal(DockingCommand.DOCK, DOCK_TIMEOUT, GoalStatus.SUCCEEDED, DockingResult.SUCCESS)
        message = w.client.get_result().message
        self.assertIn("charging", message)
        match = re.search(r"charging: (-?[0-9.]+) A", message)
        self.assertIsNotNone(match, message)
        self.assertAlmostEqual(float(match.group(1)), CHARGE_CURRENT, delta=2 * AMP_LSB, msg=message)
        self.assertIn(DockingState.MATING, w.feedback_states())
        self.assertIn(True, self.bridge.changes_since(t0), "the bridge never closed the emulator's contact")
        self.assert_docked()
        self.assert_still()
        self.assert_docked()
        self.assert_mux_released()

    def test_silence_mid_mating_stops_and_never_moves_again(self):
        """Expected: the connector stops answering when the feedback shows MATING, the
        port staying open. dock_connector publishes nothing more from its last frame (no re-send
        makes it look fresh): after endstop_max_age_mating (0.5 s) the endstop is unknown, the
        core commands zero and never anything else, the robot rests within its motor lag, and
        after silence_timeout battery_state says present=False; the goal ends ABORTED /
        CONNECTOR_UNAVAILABLE after endstop_wait_timeout, never SUCCESS; the mux is handed back."""
        period = 1.0 / float(rospy.get_param("/leela_docking_core/control_rate"))
        max_age = float(rospy.get_param("/leela_docking_core/endstop_max_age_mating"))
        fault = self.mate_then("silence", lambda: self.emulator({"cmd": "silence", "on": True}))
        try:
            self.assert_blind_stop(fault, detection=max_age + period, reason="contact cannot be seen")
            contact = [round(t - fault.sim, 2) for t, _, closed in self.endstop.since(fault.sim) if closed]
            self.assertLessEqual(max(contact, default=0.0), 0.2,
                                 f"dock_endstop True after the connector went silent (s after it): {contact}")
        finally:
            self.emulator({"cmd": "silence", "on": False})

    def test_unplug_mid_mating_stops_then_replugged_docks(self):
        """Expected: the connector's USB device vanishes when the feedback shows MATING.
        dock_connector loses the port at once and reports battery_state present=False (its
        endstop False then means "don't know"): the core commands zero at its next control
        period, the robot rolls on only by its motor lag and stands still, and the goal ends
        ABORTED / CONNECTOR_UNAVAILABLE after endstop_wait_timeout, never SUCCESS; the mux is
        handed back. Replugged, dock_connector reopens the device (endstop and battery fresh
        again) and a new dock goal from where the robot stopped succeeds, docked and charging."""
        w = self.world
        period = 1.0 / float(rospy.get_param("/leela_docking_core/control_rate"))
        fault = self.mate_then("unplug", lambda: self.emulator({"cmd": "unplug", "seconds": UNPLUG_SECONDS}))
        try:
            self.assertTrue(w.wait(lambda: any(not b.present for _, _, b in self.battery.since(fault.sim)), 3.0),
                            "dock_connector never reported the connector absent (present=False)")
            self.assert_blind_stop(fault, detection=period, reason="present=False")
        finally:
            # A second unplug with 0 s replugs at once (the emulator's replug time is replaced).
            self.emulator({"cmd": "unplug", "seconds": 0.0})
        t_replug = rospy.get_time()
        self.wait_connector_fresh(since=t_replug)
        stopped_at = self.plates_to_face()
        w.send_goal(DockingCommand.DOCK)
        self.assert_result(DOCK_TIMEOUT, GoalStatus.SUCCEEDED, DockingResult.SUCCESS)
        message = w.client.get_result().message
        self.assertIn("charging", message)
        print(f"RETRY after the replug, from {stopped_at * 1e3:.1f} mm before the face: {message}", flush=True)
        self.assert_docked()
        self.assert_still()
        self.assert_mux_released()

    def test_zz_kill_dock_connector_mid_mating_stops(self):
        """Expected: dock_connector killed (SIGKILL) when the feedback shows MATING: no more
        dock_endstop or battery_state. After endstop_max_age_mating (0.5 s) the endstop is
        unknown and the core commands zero; the robot stands still within its motor lag and the
        goal ends ABORTED / CONNECTOR_UNAVAILABLE after endstop_wait_timeout, never SUCCESS; the
        mux is handed back. Runs last: dock_connector is not respawned."""
        period = 1.0 / float(rospy.get_param("/leela_docking_core/control_rate"))
        max_age = float(rospy.get_param("/leela_docking_core/endstop_max_age_mating"))
        pid = node_pid("/dock_connector", required=True)
        fault = self.mate_then("kill -9", lambda: os.kill(pid, signal.SIGKILL))
        self.assert_blind_stop(fault, detection=max_age + period, reason="is dock_connector running?")
        late = [t - fault.sim for t, _, _ in self.endstop.since(fault.sim + 0.5)]
        self.assertEqual(late, [], "dock_endstop still published after the kill")


if __name__ == "__main__":
    rospy.init_node("test_connector_faults")
    ConnectorFaults.emulator = Emulator(rospy.get_param("~control"))
    ConnectorFaults.emulator.wait_ready(30.0)
    ConnectorFaults.bridge = ContactBridge(ConnectorFaults.emulator)
    ConnectorFaults.cmd_docking = TimedRecorder("/cmd_vel_docking", Twist, _twist)
    ConnectorFaults.cmd_vel = TimedRecorder("/cmd_vel", Twist, _twist)
    ConnectorFaults.truth = TimedRecorder(
        "/base_pose_ground_truth", Odometry,
        lambda m: Truth(pose2d_from_pose(m.pose.pose), m.twist.twist.linear.x, m.twist.twist.angular.z))
    ConnectorFaults.battery = TimedRecorder(
        "/battery_state", BatteryState, lambda m: Battery(bool(m.present), m.current, m.location))
    ConnectorFaults.endstop = TimedRecorder("/dock_endstop", Bool, lambda m: m.data)
    run_scenarios("test_connector_faults", "connector_faults", ConnectorFaults, sys.argv)
