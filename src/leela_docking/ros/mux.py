"""The topic_tools mux hand-over of a goal: take the robot for our input, hand it back after.

Every call of the mux's select service is bounded by ``timeout`` s of wall time, on a thread of
its own: a hung mux must not hang a goal or the node's shutdown.
"""
from __future__ import annotations

import threading
from typing import Optional

import rospy
from topic_tools.srv import MuxSelect

from ..core.errors import MuxUnavailableError


class MuxHandover:
    """Selects ``own_topic`` on the mux behind ``service`` and hands the mux back to the input it
    had (``fallback_input`` if that was ours already, e.g. after a restart of this node)."""

    def __init__(self, service: str, own_topic: str, fallback_input: str, timeout: float):
        self.service, self.own_topic, self.timeout = service, own_topic, timeout
        self.fallback_input = rospy.resolve_name(fallback_input)
        self._select = rospy.ServiceProxy(service, MuxSelect)

    def select(self, topic: str) -> str:
        """Select ``topic``; the previously selected one. rospy.ROSException on a timeout,
        rospy.ServiceException on a refusal."""
        answer = {}

        def call():
            try:
                answer["prev"] = self._select(topic).prev_topic
            except Exception as error:  # handed to the caller's thread
                answer["error"] = error
        thread = threading.Thread(target=call, name="mux_select", daemon=True)
        thread.start()
        thread.join(self.timeout)
        if thread.is_alive():
            raise rospy.ROSException(f"{self.service} did not answer within {self.timeout:g} s")
        if "error" in answer:
            raise answer["error"]
        return answer["prev"]

    def take(self) -> str:
        """Select our input; the input to hand back later. MuxUnavailableError when the mux is
        missing or does not answer within the timeout."""
        try:
            self._select.wait_for_service(timeout=self.timeout)
            previous = self.select(self.own_topic)
        except (rospy.ROSException, rospy.ServiceException) as error:
            raise MuxUnavailableError(f"cannot select {self.own_topic} on {self.service}: {error}")
        return previous if previous and previous != self.own_topic else self.fallback_input

    def hand_back(self, previous: Optional[str], quiet: bool = False) -> None:
        """Select ``previous`` again (None: nothing to do); a failure is logged, as a warning
        when ``quiet`` (a whole-system shutdown, the mux may already be gone), else an error."""
        if previous is None:
            return
        try:
            self.select(previous)
            rospy.loginfo("mux: handed back to %s", previous)
        except (rospy.ROSException, rospy.ServiceException) as error:
            (rospy.logwarn if quiet else rospy.logerr)(f"could not hand the mux back to {previous}: {error}")
