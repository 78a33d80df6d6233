#!/usr/bin/env python3
"""rostest node (docking_scenarios.test): docking scenarios with the default docking parameters in
the simulated world. Each test teleports the robot, runs one goal and checks the result code and
the robot's final state from the ground truth and the topics; the mux must be back on
/cmd_vel_nav after every goal."""
import math
import sys

import rospy
from actionlib_msgs.msg import GoalStatus

from scenario import Scenario, run_scenarios, yaw_travel
from leela_docking.core.errors import DockingCommand, DockingResult, DockingState

DOCK_TIMEOUT = 150.0     # sim s: search + docking_timeout 90 s + mating, with a margin
DOCKING_INPUT = "/cmd_vel_docking"
GRAPH_LATENCY = 0.5      # sim s the core's stop may reach the simulator late (0.125 s of wall time)


class DockingScenarios(Scenario):
    # The core's floor under each wheel's speed and the wheels' separation (its parameters).
    # The control period and the simulated motors' lag bound how far a turn runs on after the
    # core commands a stop.
    min_wheel_speed = 0.0
    wheel_separation = 1.0
    control_period = 0.1
    motor_lag = 0.0

    @classmethod
    def setUpClass(cls):
        cls.min_wheel_speed = float(rospy.get_param("leela_docking_core/min_wheel_speed"))
        cls.wheel_separation = float(rospy.get_param("leela_docking_core/wheel_separation"))
        cls.control_period = 1.0 / float(rospy.get_param("leela_docking_core/control_rate"))
        cls.motor_lag = float(rospy.get_param("leela_simulator/motor/time_constant"))

    def test_dock_from_approach_point(self):
        w = self.world
        self.start_at(w.approach_pose())
        self.run_goal(DockingCommand.DOCK, DOCK_TIMEOUT, GoalStatus.SUCCEEDED, DockingResult.SUCCESS)
        states = w.feedback_states()
        self.assertIn(DockingState.DOCKING_STATION, states)
        self.assertIn(DockingState.MATING, states)
        self.assertIn(DOCKING_INPUT, [s for _, s in w.selected.since()],
                      "the core never selected its input on the mux")
        self.assert_docked()
        self.assert_still()
        self.assert_docked()
        self.assert_mux_released()

    def test_dock_station_out_of_view(self):
        # Turned 100 deg clockwise away from the station (the camera sees +-30 deg): the search
        # turns counter-clockwise, so the centre marker comes into view after ~70 deg.
        w = self.world
        start = w.approach_pose(turned=-math.radians(100.0))
        self.start_at(start)
        t0 = rospy.get_time()
        self.run_goal(DockingCommand.DOCK, DOCK_TIMEOUT, GoalStatus.SUCCEEDED, DockingResult.SUCCESS)
        states = w.feedback_states()
        self.assertTrue(states, "no feedback")
        self.assertEqual(states[0], DockingState.SEARCHING_STATION)
        found = w.first_feedback(lambda f: f.docking_state == DockingState.DOCKING_STATION)
        self.assertIsNotNone(found, f"never approached: states {sorted(set(states))}")
        searching = [p for _, p in w.truth.since(t0, found[0])]
        self.assertGreater(len(searching), 10)
        self.assertGreater(yaw_travel(searching), math.radians(45.0),
                           "the robot did not rotate before it approached")
        moved = max(math.hypot(p.x - start.x, p.y - start.y) for p in searching)
        self.assertLess(moved, 0.02, "the robot did not rotate in place while searching")
        self.assert_docked()
        self.assert_still()
        self.assert_mux_released()

    def test_no_station_in_range(self):
        # 4 m from the face, facing it: beyond the 2.5 m range of the 50 mm markers.
        w = self.world
        start = w.station_pose(4.0)
        self.start_at(start)
        t0 = rospy.get_time()
        self.run_goal(DockingCommand.DOCK, 150.0, GoalStatus.ABORTED, DockingResult.STATION_NOT_FOUND)
        t1 = rospy.get_time()
        self.assertEqual(set(w.feedback_states()) - {DockingState.IDLE}, {DockingState.SEARCHING_STATION})
        self.assert_still()
        # The search turns in bursts the weak motors can do (each wheel at min_wheel_speed at
        # least), stopping to look between them.
        burst = max(0.15, 2.0 * self.min_wheel_speed / self.wheel_separation)
        # The core counts two turns in its odometry and stops in that period; the robot runs on
        # for up to one period, coasts through the motors' lag, and the graph's latency adds up
        # to GRAPH_LATENCY of sim time (real_time_factor 4 on a loaded machine).
        run_on = burst * (self.control_period + self.motor_lag + GRAPH_LATENCY)
        turned = yaw_travel([p for _, p in w.truth.since(t0)])
        self.assertLessEqual(turned, 2 * 2 * math.pi + run_on,
                             f"searched more than two full turns (+{run_on:.2f} rad to stop)")
        self.assertGreater(turned, 1.5 * 2 * math.pi, "gave up long before two full turns")
        for name, recorder in (("cmd_vel_docking", w.cmd_docking), ("/cmd_vel", w.cmd_vel)):
            commands = [c for _, c in recorder.since(t0, t1)]
            self.assertTrue(commands, f"no command on {name} during the search")
            self.assertLessEqual(max(abs(c[1]) for c in commands), burst + 1e-6,
                                 f"{name}: searched faster than {burst:.3f} rad/s")
            self.assertTrue(any(c == (0.0, 0.0) for c in commands), f"{name}: never stopped to look")
            self.assertLessEqual(max(abs(c[0]) for c in commands), 1e-6,
                                 f"{name}: drove while searching")
        end = w.pose()
        self.assertLess(math.hypot(end.x - start.x, end.y - start.y), 0.02, "did not turn in place")
        self.assert_mux_released()

    def test_undock_from_station(self):
        w = self.world
        self.start_at(w.mating_pose())
        self.assertTrue(w.delivered(lambda: w.endstop.latest is True), "not docked after the teleport")
        self.run_goal(DockingCommand.UNDOCK, 40.0, GoalStatus.SUCCEEDED, DockingResult.SUCCESS)
        self.assertIn(DockingState.UNDOCKING, w.feedback_states())
        self.assert_still()
        a = w.alignment()
        # Stops once odometry says undock_distance: the motor lag and the control period
        # (0.1 m/s * ~0.3 s) carry it a few cm further, never short of it.
        self.assertGreaterEqual(a.distance_m, w.undock_distance - 0.02,
                                f"undocked only {a.distance_m:.3f} m from the face")
        self.assertLessEqual(a.distance_m, w.undock_distance + 0.06,
                             f"undocked {a.distance_m:.3f} m from the face")
        self.assertLess(abs(a.lateral_m), 0.03, f"did not drive straight back: {a}")
        self.assertLess(abs(a.yaw_error_rad), 0.1, f"did not drive straight back: {a}")
        self.assertFalse(w.endstop.latest)
        self.assert_mux_released()

    def test_cancel_mid_approach(self):
        w = self.world
        self.start_approach()
        t_cancel = rospy.get_time()
        w.client.cancel_goal()
        self.assert_result(5.0, GoalStatus.PREEMPTED, DockingResult.PREEMPTED)
        # Measured in control periods, from the core's own messages, not in seconds: how long the
        # cancel takes to reach the core depends on the machine's load (at real_time_factor 4 a
        # control period is 25 ms of wall time). Each control step publishes one command on
        # cmd_vel_docking and one feedback, whose goal status is ACTIVE until the cancel has reached
        # the core and PREEMPTING after; the core also commands zero the moment the cancel arrives.
        # Wait for the end of both streams: a PREEMPTING step, and the zeros the core sends when it
        # stops and when it hands the mux back.
        def ended():
            commands = [c for _, c in w.cmd_docking.since(t_cancel)]
            return (any(step.status == GoalStatus.PREEMPTING for _, step in w.steps.since())
                    and len(commands) >= 2 and commands[-2:] == [(0.0, 0.0)] * 2)
        self.assertTrue(w.delivered(ended), "no PREEMPTING control step, or cmd_vel_docking does not end in zeros")
        statuses = [step.status for _, step in w.steps.since()]
        self.assertIn(GoalStatus.ACTIVE, statuses, "the goal was not active before the cancel")
        self.assertLessEqual(statuses.count(GoalStatus.PREEMPTING), 2,
                             f"{statuses.count(GoalStatus.PREEMPTING)} control steps after the cancel reached the "
                             "core: it must end the goal in the step after (or the one under way when it came)")
        after = [c for _, c in w.cmd_docking.since(t_cancel)]
        first_zero = after.index((0.0, 0.0))
        driving = [c for c in after[first_zero:] if c != (0.0, 0.0)]
        rospy.loginfo("cancel: %d commands drove before the first zero (sent before the cancel reached "
                      "the core), %d after it", first_zero, len(driving))
        # Once the core has the cancel it commands zero; only the step that was already under way
        # when the cancel came may still send its (non-zero) command after that zero: at most one
        # control period of driving, then zeros to the end.
        self.assertLessEqual(len(driving), 1, f"non-zero commands after the core stopped for the cancel: {after}")
        self.assert_still()
        self.assertFalse(w.endstop.latest)
        self.assert_mux_released()

    def test_unknown_command_rejected(self):
        w = self.world
        start = w.approach_pose()
        self.start_at(start)
        t0 = rospy.get_time()
        for command in (1, 7, -1):
            self.run_goal(command, 10.0, GoalStatus.ABORTED, DockingResult.INVALID_COMMAND)
        w.sleep(1.0)
        poses = [p for _, p in w.truth.since(t0)]
        self.assertGreater(len(poses), 10)
        self.assertLess(max(math.hypot(p.x - start.x, p.y - start.y) for p in poses), 1e-3, "the robot moved")
        self.assertLess(max(abs(p.yaw - start.yaw) for p in poses), 1e-3, "the robot turned")
        self.assertEqual([c for _, c in w.cmd_vel.since(t0) + w.cmd_docking.since(t0) if c != (0.0, 0.0)],
                         [], "a non-zero command was sent")
        self.assertEqual({s for _, s in w.selected.since(t0)} - {w.nav_input}, set(),
                         "the mux was switched")
        self.assert_mux_released()


if __name__ == "__main__":
    run_scenarios("test_docking_scenarios", "docking_scenarios", DockingScenarios, sys.argv)
