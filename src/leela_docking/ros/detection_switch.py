"""Asking an idle marker detector to search outside a docking goal, and back to automatic.

marker_detector searches camera frames only while a docking goal needs them (``~detect``
while_docking); a tool that needs detections without a goal (preflight, teach_station) calls each
publisher's ``<node>/enable_detections`` (std_srvs/SetBool): True while it listens, False after
(back to automatic, never blind to a goal). A publisher without the service (fake_marker, a
relay) always publishes and is left alone.
"""
from __future__ import annotations

import threading
from typing import Iterable, List, Optional

import rospy
import rosgraph
from std_srvs.srv import SetBool


def detection_services(topic: str, master: Optional[rosgraph.Master] = None) -> List[str]:
    """``<node>/enable_detections`` of every publisher of ``topic`` (resolved) that offers it."""
    master = master or rosgraph.Master(rospy.get_name())
    pubs, _, services = master.getSystemState()
    names = {s for s, _ in services}
    resolved = rospy.resolve_name(topic)
    return [f"{n}/enable_detections" for t, nodes in pubs if t == resolved for n in nodes
            if f"{n}/enable_detections" in names]


def switch_detections(services: Iterable[str], on: bool, timeout: float, who: str) -> List[str]:
    """Call each service with ``on``, each on a thread of its own (a hung detector must not hang
    the caller) for at most ``timeout`` s; the services that answered (a warning for the rest)."""
    answered = []
    for service in services:
        outcome = {}

        def call(service=service, outcome=outcome):
            try:
                outcome["reply"] = rospy.ServiceProxy(service, SetBool)(on)
            except (rospy.ServiceException, rospy.ROSException, OSError) as error:
                outcome["error"] = error
        thread = threading.Thread(target=call, daemon=True)
        thread.start()
        thread.join(timeout)
        if "reply" in outcome:
            answered.append(service)
        else:
            rospy.logwarn(f"{who}: {service} {'on' if on else 'off'} failed: {outcome.get('error', 'no answer')}")
    return answered
