"""Robot frame names under a tf prefix, for several robots on one /tf.

ROS 1's convention (robot_state_publisher's ``tf_prefix``): a robot's frames are named
``<prefix>/<frame>`` (``leela2/base_link``), the shared ones (``map``, the stations) are not. The
nodes read the prefix from the ``tf_prefix`` parameter found up their namespace (a launch file's
``robot:=leela2`` sets ``/leela2/tf_prefix``) and keep their frame parameters as the unprefixed
link names of the URDF.
"""
from __future__ import annotations


def prefixed_frame(prefix: str, frame: str) -> str:
    """``frame`` under ``prefix`` (no leading slash, as tf2 wants); ``frame`` as it is when the
    prefix is empty, the frame is empty or already carries the prefix."""
    prefix = prefix.strip("/")
    frame = frame.lstrip("/")
    if not prefix or not frame or frame.startswith(prefix + "/"):
        return frame
    return f"{prefix}/{frame}"

