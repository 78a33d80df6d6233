#!/usr/bin/env python3
"""rostest node (leela_dock_retry.test): with fake_move_base aborting its first goal, the
leela_dock client (run here as a child process) retries the attempt, moves to the approach point
with a second move_base goal and ends docked, exit code 0. Then leela_undock with
return_to_start undocks and move_base brings the robot back to where leela_dock started."""
import math
import os
import subprocess
import sys

import rospy
import roslib.packages
from actionlib_msgs.msg import GoalStatus
from move_base_msgs.msg import MoveBaseActionResult

from scenario import Recorder, Scenario, run_scenarios
from leela_docking.core.geometry import Pose2D
from leela_docking.msg import leela_dockingActionResult


class LeelaDockRetry(Scenario):

    def run_client(self, name, *args):
        node = roslib.packages.find_node("leela_docking", name)
        self.assertTrue(node, f"{name} executable not found")
        # Wall-time guard only (the client's own limits are in sim time).
        process = subprocess.run([node[0], f"__name:={name}", *args], env=os.environ.copy(),
                                 stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=150.0)
        print(process.stdout)
        return process

    def test_leela_dock_retries_after_move_base_failure_and_leela_undock_returns_to_the_start(self):
        w = self.world
        self.assertEqual(rospy.get_param("/fake_move_base/fail_first_goals"), 1)
        move_base_results = Recorder("/move_base/result", MoveBaseActionResult, lambda m: m.status.status)
        # The server's results, not the clients' goals: a client node is new, and its first
        # message can go out before this recorder is connected to it; the server's publisher
        # has been connected since the start.
        docking_results = Recorder("/leela_docking/result", leela_dockingActionResult,
                                   lambda m: (m.result.docking_result, m.result.message))
        start = Pose2D(1.5, -0.2, 0.5)          # 1 m off the approach point, facing away
        self.start_at(start)
        # The thesis' way: the approach point given (without it leela_dock asks a station manager).
        a = w.approach_pose()
        process = self.run_client("leela_dock", "_attempts:=3", f"_x:={a.x}", f"_y:={a.y}", f"_a:={a.yaw}")
        self.assertEqual(process.returncode, 0, "leela_dock did not dock:\n" + process.stdout[-3000:])
        # leela_dock has exited, seconds after it sent its last goal: wait for the messages to
        # be here (not for time to pass), then check that there were no more than these.
        self.assertTrue(w.delivered(lambda: len(move_base_results.since()) >= 2
                                    and len(docking_results.since()) >= 1),
                        "move_base's or the docking core's results did not arrive")
        self.assertEqual([s for _, s in move_base_results.since()], [GoalStatus.ABORTED, GoalStatus.SUCCEEDED],
                         "move_base did not end exactly 2 goals, the first aborted")
        results = [r for _, r in docking_results.since()]
        self.assertEqual(len(results), 1, f"expected exactly one dock goal, got the results {results}")
        self.assertEqual(results[0][0], 0, results)
        self.assertTrue(results[0][1].startswith("docked"), results)
        self.assert_docked()
        self.assert_still()
        self.assert_mux_released()
        saved = rospy.get_param("/leela_docking/dock_start_pose")
        self.assertLess(math.hypot(saved[0] - start.x, saved[1] - start.y), 0.01, f"saved {saved}")

        process = self.run_client("leela_undock", "_return_to_start:=true")
        self.assertEqual(process.returncode, 0, "leela_undock did not return:\n" + process.stdout[-3000:])
        self.assertTrue(w.delivered(lambda: len(move_base_results.since()) >= 3), "no move_base goal to the start")
        self.assertEqual(move_base_results.since()[-1][1], GoalStatus.SUCCEEDED)
        self.assertTrue(w.delivered(lambda: len(docking_results.since()) >= 2), "no result of the undock goal")
        results = [r for _, r in docking_results.since()]
        self.assertEqual(len(results), 2, f"expected a dock and an undock goal, got the results {results}")
        self.assertEqual(results[1][0], 0, results)
        self.assertTrue(results[1][1].startswith("undocked"), results)
        self.assert_still()
        end = w.pose()
        # fake_move_base aims off its goal like move_base (4 cm, 2 deg sigma per axis).
        self.assertLess(math.hypot(end.x - start.x, end.y - start.y), 0.2, f"ended at {end}, not at {start}")
        self.assertLess(abs(math.remainder(end.yaw - start.yaw, 2 * math.pi)), 0.2, f"ended at {end}")
        self.assertFalse(w.endstop.latest)
        self.assert_mux_released()

    def test_leela_undock_refuses_a_bad_start_pose_by_name(self):
        rospy.set_param("/leela_docking/dock_start_pose", [1.0, "x"])
        try:
            self.start_at(self.world.mating_pose())
            process = self.run_client("leela_undock", "_return_to_start:=true")
        finally:
            rospy.delete_param("/leela_docking/dock_start_pose")
        self.assertEqual(process.returncode, 1)
        self.assertIn("dock_start_pose", process.stdout)


if __name__ == "__main__":
    run_scenarios("test_leela_dock_retry", "leela_dock_retry", LeelaDockRetry, sys.argv)
