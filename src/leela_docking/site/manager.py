"""The station manager of a site (nodes/station_manager): the stations, the map, the leases.

``SiteManager`` answers "reserve the best free station for robot R at pose P": best is nearest
by the length of the robot's path on the map to the station's approach point (``paths``), or by
the straight distance while no map is loaded. The leases (``reservations``) can be saved to a
file after every change and restored at start, so a restarted manager keeps every lease that is
still renewed (each restored lease runs for one ``lease_timeout`` from the restart).
"""
from __future__ import annotations

import json
import math
import os
import tempfile
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Tuple

from ..core.config import non_negative, positive
from ..core.geometry import Pose2D, is_finite
from ..core.station import Station, StationDatabase
from .paths import OccupancyGrid, path_lengths, straight_distances
from .reservations import Lease, ReservationCode, ReservationError, StationReservations, name_list


@dataclass
class StationManagerParams:
    """nodes/station_manager's parameters (private). The defaults and these comments are written to
    config/station_manager.yaml from here (config_files)."""

    stations_file: str = ""               # set by the launch file; default: config/stations.yaml of this
                                          #   package
    robots: List[str] = field(default_factory=lambda: ["leela"])   # the site's robots: their names
                                          #   (namespaces, e.g. [leela1, leela2]); a single robot in
                                          #   the root namespace is "leela"
    lease_timeout: float = 15.0           # s a reservation lasts without a renew (the docking core renews
                                          #   every 2 s): after it a silent (dead) robot's station is free
    disabled: List[str] = field(default_factory=list)              # stations out of service at start
                                          #   (under repair); at run time: the ~set_enabled service
    save_state: bool = True               # save the leases in state_file on every change and restore
                                          #   them at start (false: a restart forgets them; the holders'
                                          #   renewals re-create them)
    state_file: str = "station_reservations.json"  # where (relative: to ROS_HOME, ~/.ros)
    map_file: str = ""                    # a map_server YAML (+ its pgm) loaded at start; "" = only the
                                          #   map topic (map_server's /map; either way a map on the
                                          #   topic replaces it)
    robot_radius: float = 0.0             # m, the robots' turning circle for the path search (0: from
                                          #   /robot_description, else this package's URDF)
    planning_resolution: float = 0.10     # m, cell of the path search on /map (path lengths to the
                                          #   approach points)
    unknown_is_free: bool = False         # unknown map cells count as free in the path search
    update_period: float = 0.5            # s between checks for expired leases
    map_frame: str = "map"                # frame of the stations' poses (the rviz markers)


STATION_MANAGER_CHECKS = {"lease_timeout": positive, "robot_radius": non_negative,
                          "planning_resolution": positive, "update_period": positive,
                          "robots": name_list(False), "disabled": name_list(True)}


@dataclass(frozen=True)
class Reservation:
    """A granted lease, its station and the robot's distance to its approach point (m)."""

    lease: Lease
    station: Station
    distance: float


class SiteManager:
    """Stations, robots and leases of one site; time (s) is an argument. Safe to call from
    several threads: the leases hold their own lock, the path search reads only the map (which
    is replaced, never changed), so requests do not wait for each other's searches."""

    def __init__(self, stations: StationDatabase, params: StationManagerParams, robot_radius: float):
        self.stations = stations
        self.params = params
        self.robot_radius = robot_radius
        self.reservations = StationReservations([s.name for s in stations], params.robots,
                                                params.lease_timeout)
        for name in params.disabled:
            self.reservations.disable(name, "disabled at start (parameter disabled)")
        self.grid: Optional[OccupancyGrid] = None

    def distances(self, pose: Pose2D) -> Dict[str, float]:
        """m from ``pose`` (map) to each station's approach point: by path on the map when one is
        loaded (inf: no path), else straight."""
        goals = [(s.approach_pose().x, s.approach_pose().y) for s in self.stations]
        if self.grid is None:
            lengths = straight_distances((pose.x, pose.y), goals)
        else:
            p = self.params
            lengths = path_lengths(self.grid, (pose.x, pose.y), goals, self.robot_radius,
                                   unknown_free=p.unknown_is_free, planning_resolution=p.planning_resolution)
        return {s.name: d for s, d in zip(self.stations, lengths)}

    def reserve(self, robot: str, pose: Pose2D, now: float, station: str = "") -> Reservation:
        """The best free station for ``robot`` at ``pose``, or ``station``; ReservationError."""
        self.reservations.lease_of(robot)          # UNKNOWN_ROBOT before any path search
        if not is_finite(pose.x, pose.y, pose.yaw):
            raise ReservationError(ReservationCode.INVALID_REQUEST, f"robot '{robot}': pose {tuple(pose)} is not finite")
        distances = self.distances(pose)
        lease = self.reservations.reserve(robot, now, distances, station)
        return Reservation(lease, self.stations.get(lease.station), distances.get(lease.station, math.inf))

    def snapshot(self) -> List[Tuple[Station, Optional[Lease], Optional[str]]]:
        """(station, its lease or None, why it is disabled or None) for every station, in order."""
        leases = {lease.station: lease for lease in self.reservations.leases}
        disabled = self.reservations.disabled
        return [(s, leases.get(s.name), disabled.get(s.name)) for s in self.stations]

    # -- the saved state -----------------------------------------------------------------------
    def save(self, path: str) -> None:
        """Write the leases and disabled stations to ``path`` atomically (a reader never sees half)."""
        folder = os.path.dirname(os.path.abspath(path))
        os.makedirs(folder, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".station_reservations.", dir=folder)
        try:
            with os.fdopen(fd, "w") as f:
                json.dump(self.reservations.to_dict(), f, indent=1)
            os.replace(tmp, path)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise

    def load(self, path: str, now: float) -> List[str]:
        """Restore the state saved in ``path`` (nothing when it does not exist); what was ignored
        (leases of robots or stations this site no longer has). ValueError for a broken file.
        Stations disabled by parameter stay disabled."""
        if not os.path.exists(path):
            return []
        with open(path) as f:
            try:
                data = json.load(f)
            except ValueError as error:
                raise ValueError(f"{path}: not a saved station state ({error})") from None
        ignored = self.reservations.restore(data, now)
        for name in self.params.disabled:
            self.reservations.disable(name, "disabled at start (parameter disabled)")
        return ignored
