"""Action-client steps shared by leela_dock, leela_undock and leela_docking_testing.

Each step returns an ``Outcome``: ``ok`` and a text for the operator, plus the docking result
code for docking goals. Nothing here retries: the callers decide (thesis 7.3.1).
"""
from __future__ import annotations

from typing import NamedTuple, Optional

import actionlib
import rospy
from actionlib_msgs.msg import GoalStatus
from move_base_msgs.msg import MoveBaseAction, MoveBaseGoal

from ..core.errors import DockingCommand, DockingResult
from ..core.geometry import Pose2D
from ..core.goal_status import goal_status_name
from .clock import ros_time_advancing, wait_until
from .conversions import pose2d_from_transform, pose_from_pose2d


class Outcome(NamedTuple):
    ok: bool
    text: str
    docking_result: Optional[int] = None   # leela_docking result code for docking goals


class SimpleActionClient(actionlib.SimpleActionClient):
    """actionlib's SimpleActionClient without the race in its send_goal.

    A status update that arrives while send_goal has sent the goal but not yet stored its handle
    is dropped there with "Got a transition callback on a goal handle that we're not tracking";
    here it is kept and replayed once the handle is stored, so no transition is lost.
    """

    def send_goal(self, goal, done_cb=None, active_cb=None, feedback_cb=None):
        self._early_transitions = []
        self._sending = True
        try:
            super().send_goal(goal, done_cb, active_cb, feedback_cb)
        finally:
            self._sending = False
        for gh in self._early_transitions:
            if gh == self.gh:
                super()._handle_transition(gh)

    def _handle_transition(self, gh):
        if getattr(self, "_sending", False) and gh != self.gh:
            self._early_transitions.append(gh)
            return
        super()._handle_transition(gh)


def connect(name: str, action, timeout: float) -> actionlib.SimpleActionClient:
    """A client of the action server ``name``; raises RuntimeError if it does not appear in time."""
    stopped = ros_time_advancing()
    if stopped:
        raise RuntimeError(f"cannot wait for the action server '{name}': {stopped}")
    client = SimpleActionClient(name, action)
    rospy.loginfo("waiting for the %s action server", name)
    if not client.wait_for_server(rospy.Duration(timeout)):
        raise RuntimeError(f"action server '{name}' not available after {timeout:g} s")
    return client


def move_base_to(client: actionlib.SimpleActionClient, pose: Pose2D, timeout: float,
                 frame: str = "map") -> Outcome:
    """Send one move_base goal and wait for it; cancels it on timeout."""
    goal = MoveBaseGoal()
    goal.target_pose.header.frame_id = frame
    goal.target_pose.header.stamp = rospy.Time.now()
    goal.target_pose.pose = pose_from_pose2d(pose)
    client.send_goal(goal)
    ended = wait_until(lambda: goal_done(client), timeout)
    if ended:
        client.cancel_goal()
        why = f"in {timeout:g} s" if ended == "timeout" else f"({ended})"
        return Outcome(False, f"move_base did not reach ({pose.x:.2f}, {pose.y:.2f}) {why}")
    state = client.get_state()
    if state != GoalStatus.SUCCEEDED:
        return Outcome(False, f"move_base to ({pose.x:.2f}, {pose.y:.2f}) ended {goal_status_name(state)}")
    return Outcome(True, f"move_base reached ({pose.x:.2f}, {pose.y:.2f})")


def wait_while_server_alive(client: actionlib.SimpleActionClient, timeout: float,
                            silence_timeout: float) -> str:
    """Wait for the current goal's result: "" when it came, "timeout" after ``timeout`` s,
    "silent" when the server's status (published at 5 Hz by actionlib) stopped for
    ``silence_timeout`` s: the server died or hung and no result will ever come; or, when ROS
    time stopped advancing (on the wall clock), why."""
    heard = {"msg": None, "at": rospy.get_time()}

    def server_silent() -> str:
        now = rospy.get_time()
        status = client.action_client.last_status_msg
        if status is not heard["msg"]:
            heard["msg"], heard["at"] = status, now
        return "silent" if now - heard["at"] > silence_timeout else ""
    return wait_until(lambda: goal_done(client), timeout, tick=server_silent)


def goal_done(client: actionlib.SimpleActionClient) -> bool:
    """The client's current goal has its result (no wait: actionlib's own waits use ROS time)."""
    return client.simple_state == actionlib.SimpleGoalState.DONE


def docking_goal(client: actionlib.SimpleActionClient, command: int, timeout: float,
                 silence_timeout: float = 3.0, station: str = "") -> Outcome:
    """Send one leela_docking goal (for ``station``, "" = the core's current one) and wait for its
    result code (or the server's death)."""
    from ..msg import leela_dockingGoal  # generated at build time
    client.send_goal(leela_dockingGoal(docking_command=command, station=station))
    ended = wait_while_server_alive(client, timeout, silence_timeout)
    if ended:
        client.cancel_goal()
        if ended in ("timeout", "silent"):
            client.wait_for_result(rospy.Duration(2.0))
            why = (f"no docking result in {timeout:g} s (cancelled)" if ended == "timeout" else
                   f"the leela_docking server went silent for {silence_timeout:g} s (died or hung): no result")
            return Outcome(False, why, int(DockingResult.PREEMPTED))
        return Outcome(False, f"docking goal cancelled: {ended}", int(DockingResult.TIME_STOPPED))
    return judge_docking_result(command, client.get_state(), client.get_result())


def judge_docking_result(command: int, status: int, result) -> Outcome:
    """A docking goal succeeded only if its status is SUCCEEDED *and* its code is SUCCESS.

    A goal cancelled before it ran ends RECALLED; a result without a code, or a SUCCESS code
    under any other status, is a failure (PREEMPTED when there is no code).
    """
    status_name = goal_status_name(status)
    if result is None:
        return Outcome(False, f"docking goal ended {status_name} without a result", int(DockingResult.PREEMPTED))
    code = result.docking_result
    try:
        name = DockingResult(code).name
    except ValueError:
        name = f"unknown code {code}"
    verb = "dock" if command == DockingCommand.DOCK else "undock" if command == DockingCommand.UNDOCK else str(command)
    ok = status == GoalStatus.SUCCEEDED and code == DockingResult.SUCCESS
    if code == DockingResult.SUCCESS and not ok:
        return Outcome(False, f"{verb}: goal ended {status_name} with code SUCCESS: not a success "
                       f"({result.message})", int(DockingResult.PREEMPTED))
    return Outcome(ok, f"{verb}: {name} ({code}) {result.message}", code)


def dock_attempt(move_base: actionlib.SimpleActionClient, docking: actionlib.SimpleActionClient,
                 approach: Pose2D, move_base_timeout: float, docking_timeout: float,
                 station: str = "", frame: str = "map") -> Outcome:
    """One attempt of leela_dock: move_base to the approach point, then the dock goal."""
    reached = move_base_to(move_base, approach, move_base_timeout, frame=frame)
    if not reached.ok:
        return reached
    return docking_goal(docking, DockingCommand.DOCK, docking_timeout, station=station)


# Where leela_dock found the robot before its first goal (map frame, [x, y, yaw]): leela_undock
# ~return_to_start drives back there (the thesis' proposal). Relative: each robot's namespace
# has its own (/leela2/leela_docking/dock_start_pose).
DOCK_START_PARAM = "leela_docking/dock_start_pose"


def robot_map_pose(buffer, frame: str = "map", base_frame: str = "base_link", timeout: float = 2.0) -> Pose2D:
    """The robot's pose in ``frame`` from tf (a tf2_ros.Buffer); raises tf2_ros exceptions."""
    transform = buffer.lookup_transform(frame, base_frame, rospy.Time(0), rospy.Duration(timeout))
    return pose2d_from_transform(transform.transform)


def move_base_client(timeout: float) -> actionlib.SimpleActionClient:
    return connect("move_base", MoveBaseAction, timeout)


def docking_client(timeout: float) -> actionlib.SimpleActionClient:
    from ..msg import leela_dockingAction
    return connect("leela_docking", leela_dockingAction, timeout)
