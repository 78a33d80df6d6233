"""Checked node parameters from the ROS parameter server.

``load_dataclass`` reads a namespace (default the node's private one) into a dataclass with
``config.dataclass_from_params``; on a ``ConfigError`` (a missing, mistyped, out-of-range or
misspelt parameter) the node logs the message, which names the parameter by its full ROS name,
and stops with exit code 1 instead of running on a wrong value.
"""
from __future__ import annotations

import dataclasses
import sys
from typing import Any, Callable, Dict, Iterable, Mapping, Optional

import rospy

from ..core.config import dataclass_from_params, package_file
from ..core.errors import ConfigError
from ..core.frames import prefixed_frame


def param_dict(namespace: str = "~") -> Dict[str, Any]:
    """All parameters under ``namespace`` as a dict ({} when there are none)."""
    name = rospy.resolve_name(namespace)
    if not rospy.has_param(name):
        return {}
    value = rospy.get_param(name)
    if not isinstance(value, dict):
        raise ConfigError(name, f"must be a namespace of parameters, got {value!r}")
    return value


def stop_node(error: Exception) -> None:
    """Log a start-up error and end the node with exit code 1."""
    rospy.logfatal(str(error))
    rospy.signal_shutdown(str(error))
    sys.exit(1)


def tf_prefix() -> str:
    """The robot's tf prefix: the ``tf_prefix`` parameter found up the node's namespace (as
    robot_state_publisher reads it), "" when there is none."""
    name = rospy.search_param("tf_prefix")
    value = rospy.get_param(name, "") if name else ""
    if not isinstance(value, str):
        stop_node(ConfigError(name, f"must be a string (the robot's frame prefix), got {value!r}"))
    return value.strip("/")


def robot_frame(frame: str) -> str:
    """``frame`` (a robot frame: base_link, odom, a sensor's) under this node's tf prefix."""
    return prefixed_frame(tf_prefix(), frame)


def robot_name(given: str = "") -> str:
    """The robot's name at the station manager: ``given``, else its tf prefix, else "leela"."""
    from .station_manager_client import DEFAULT_ROBOT_NAME
    return given or tf_prefix() or DEFAULT_ROBOT_NAME


def load_dataclass(cls, namespace: str = "~",
                   checks: Optional[Mapping[str, Callable[[Any], Optional[str]]]] = None,
                   exclude: Iterable[str] = (), moved: Optional[Mapping[str, str]] = None,
                   robot_frames: Iterable[str] = ()):
    """Build ``cls`` from the parameters under ``namespace``; keys in ``exclude`` (other
    sub-namespaces or parameters read elsewhere) are skipped, every other unknown key is an
    error, and so is a key of ``moved`` (a former parameter: the error says where its value lives
    now). The fields named in ``robot_frames`` (the robot's own frames, not map's) are put under
    the tf prefix (``tf_prefix``). Stops the node on a ConfigError."""
    try:
        source = {k: v for k, v in param_dict(namespace).items() if k not in set(exclude)}
        prefix = rospy.resolve_name(namespace).rstrip("/") + "/"
        params = dataclass_from_params(cls, source, prefix=prefix, checks=checks, moved=moved)
    except ConfigError as error:
        stop_node(error)
    frames = {f: robot_frame(getattr(params, f)) for f in robot_frames}
    return dataclasses.replace(params, **frames) if frames else params


def run_or_stop(function: Callable[[], Any]) -> Any:
    """Call ``function`` (e.g. loading the stations file); stop the node on a ConfigError, or
    on an unreadable file or YAML syntax error (start-up input, never a bug to hide)."""
    errors = (ConfigError, OSError)
    try:
        import yaml
        errors = errors + (yaml.YAMLError,)
    except ImportError:
        pass
    try:
        return function()
    except errors as error:
        stop_node(error)


def default_stations_file() -> str:
    """config/stations.yaml of the leela_docking package."""
    return package_file("config", "stations.yaml")


def load_robot_geometry_param(param: str = "robot_description"):
    """The robot's geometry (robot_model.RobotGeometry) from the URDF text in ``param`` when it
    is set, else from the package's config/leela.urdf. Stops the node when the URDF lacks what
    the geometry needs (the connector, the body box, the camera or the laser frame)."""
    from ..core.robot_model import default_urdf_file, load_robot_geometry, robot_geometry_from_urdf
    name = rospy.resolve_name(param)
    text = rospy.get_param(name, "")
    try:
        if text:
            return robot_geometry_from_urdf(text)
        return load_robot_geometry()
    except (ValueError, OSError) as error:
        stop_node(ConfigError(name if text else default_urdf_file(), str(error)))


def load_room_param(stations, rooms_file_param: str = "~rooms_file", room_param: str = "~room"):
    """The simulated room (room.Room) named by ``room_param`` ("" = the first) in the file named
    by ``rooms_file_param`` ("" = the package's config/rooms.yaml), checked against ``stations``
    (room.check_room). Stops the node when the file is unreadable, the room unknown or the room
    and the stations disagree."""
    from ..core.room import check_room, default_rooms_file, load_room
    path = rospy.get_param(rospy.resolve_name(rooms_file_param), "") or default_rooms_file()
    name = rospy.get_param(rospy.resolve_name(room_param), "")
    try:
        room = load_room(name, path)
        check_room(room, stations)
        return room
    except ConfigError as error:
        stop_node(ConfigError(rospy.resolve_name(room_param), f"{path}: {error}"))
    except Exception as error:  # unreadable file or YAML syntax
        stop_node(ConfigError(rospy.resolve_name(rooms_file_param), f"cannot load rooms from {path}: {error}"))


def load_stations(param: str = "~stations_file"):
    """The StationDatabase from the YAML file named by ``param`` (default: the package's
    config/stations.yaml). Stops the node when the file is missing or invalid."""
    from ..core.station import StationDatabase
    name = rospy.resolve_name(param)
    path = rospy.get_param(name, "") or default_stations_file()
    try:
        return StationDatabase.from_yaml_file(path)
    except ConfigError as error:
        stop_node(ConfigError(name, f"{path}: {error}"))
    except Exception as error:  # unreadable file or YAML syntax
        stop_node(ConfigError(name, f"cannot load stations from {path}: {error}"))
