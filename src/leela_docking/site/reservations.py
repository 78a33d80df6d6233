"""Leases of a site's charging stations for its robots: which robot may dock where.

A robot reserves a station (the nearest free one, or one it names) and gets a ``Lease`` for
``lease_timeout`` seconds; it renews the lease while it drives there, docks and charges, and
releases it when it leaves. A lease not renewed in time expires, so a robot that dies or loses its
link does not keep its station. Time is the caller's clock (s, e.g. rospy time), an argument of
every call that needs one: nothing here reads a clock.

Every public method holds one lock, so a node serving concurrent service calls can share one
``StationReservations``. Failures raise ``ReservationError``; its ``code`` is what the service
returns.
"""
from __future__ import annotations

import math
import numbers
import threading
from dataclasses import asdict, dataclass
from enum import IntEnum
from typing import Any, Dict, Iterable, List, Mapping, Optional, Tuple

from ..core.config import Check, read_number
from ..core.errors import ConfigError


class ReservationCode(IntEnum):
    """Result codes of the station manager's services (constants of its .srv: keep the numbers)."""

    SUCCESS = 0
    UNKNOWN_ROBOT = 1        # the robot is not one of the site's robots
    UNKNOWN_STATION = 2      # the station is not one of the site's stations
    STATION_DISABLED = 3     # the station is disabled (maintenance, fault): it is never granted
    STATION_TAKEN = 4        # another robot holds the station asked for
    NO_FREE_STATION = 5      # every station is held, disabled or unreachable
    NOT_HOLDER = 6           # renew or release of a station the robot does not hold
    INVALID_REQUEST = 7      # a non-finite time, a bad distance, a second station for one robot


class ReservationError(Exception):
    """A refused request: ``code`` for the service's result, ``message`` names robot and station;
    ``str()`` gives ``"CODE_NAME: message"``."""

    def __init__(self, code: ReservationCode, message: str):
        super().__init__(f"{code.name}: {message}")
        self.code = code
        self.message = message


@dataclass(frozen=True)
class Lease:
    """``robot`` holds ``station`` until ``expires`` (s, the caller's clock); ``granted`` (s): when
    it got the station (renewals keep it)."""

    robot: str
    station: str
    expires: float
    granted: float


def name_list(allow_empty: bool) -> Check:
    """Check: a list (or tuple) of unique, non-empty names (at least one unless ``allow_empty``)."""
    def check(value) -> Optional[str]:
        if not isinstance(value, (list, tuple)) or not all(isinstance(v, str) and v for v in value):
            return "must be a list of names"
        if not value and not allow_empty:
            return "must list at least one name"
        if len(set(value)) != len(value):
            return "lists a name twice"
        return None
    return check


def _names(names: Iterable[str], what: str) -> Tuple[str, ...]:
    """``names`` as a tuple checked by ``name_list(False)``; ConfigError naming ``what`` otherwise."""
    names = names if isinstance(names, (str, bytes)) else tuple(names)
    error = name_list(False)(names)
    if error:
        raise ConfigError(what, f"{error}, got {names!r}")
    return names


def _number(value: Any) -> Optional[float]:
    """``value`` as a float when it is a real number (not a bool), else None."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        return None
    return float(value)


class StationReservations:
    """The leases of ``stations`` (names, in the order that breaks distance ties) for ``robots``
    (names). A robot holds at most one station, a station at most one robot; a lease lasts
    ``lease_timeout`` (s) from its grant or last renewal.

    A disabled station is never granted. Disabling a held station does not revoke its lease: the
    robot in it may renew it and stays until it releases it or the lease expires.

    Leases with ``expires < now`` are removed by every call given ``now`` (they never block a
    station) and reported once by the next ``expire``. The queries without ``now`` (``holder``,
    ``lease_of``, ``leases``, ``to_dict``) show the state as of the last such call.
    """

    def __init__(self, stations: Iterable[str], robots: Iterable[str], lease_timeout: float):
        self.stations: Tuple[str, ...] = _names(stations, "stations")
        self.robots: Tuple[str, ...] = _names(robots, "robots")
        self.lease_timeout: float = read_number({"lease_timeout": lease_timeout}, "lease_timeout",
                                                minimum=0.0, strict_minimum=True)
        self._robot_set = frozenset(self.robots)
        self._station_set = frozenset(self.stations)
        self._leases: Dict[str, Lease] = {}        # station -> its lease
        self._disabled: Dict[str, str] = {}        # station -> reason
        self._expired: List[Lease] = []            # removed, not yet reported by expire()
        self._lock = threading.Lock()

    # -- requests ----------------------------------------------------------------------------------
    def reserve(self, robot: str, now: float, distances: Mapping[str, float],
                station: str = "") -> Lease:
        """A lease for ``robot`` at time ``now`` (s).

        With ``station`` "" the best free station: of those enabled and not held by another robot,
        the nearest by ``distances`` (station name -> m from the robot; inf or absent: unreachable),
        ties to the earlier station; NO_FREE_STATION (saying why for each station) when none is.
        With ``station`` named: that one, or UNKNOWN_STATION, STATION_DISABLED, STATION_TAKEN
        (``distances`` are checked but not needed). A robot that already holds a station gets that
        lease renewed when ``station`` is "" or the same; asking for another is INVALID_REQUEST
        (release first).
        """
        station = station or ""
        with self._lock:
            now = self._time(now)
            self._check_robot(robot)
            if station:
                self._check_station(station)
            distances = self._distances(distances)
            self._sweep(now)
            held = self._lease_of(robot)
            if held is not None:
                if station in ("", held.station):
                    return self._grant(robot, held.station, now, held.granted)
                raise ReservationError(
                    ReservationCode.INVALID_REQUEST,
                    f"robot '{robot}' holds station '{held.station}': it releases it before it "
                    f"reserves station '{station}'")
            if station:
                self._check_grantable(robot, station)
            else:
                station = self._nearest_free(robot, distances)
            return self._grant(robot, station, now, now)

    def renew(self, robot: str, station: str, now: float) -> Lease:
        """Extend ``robot``'s lease of ``station`` to ``now + lease_timeout`` (s); also while the
        station is disabled. A station nobody holds (the lease expired, or a manager restarted
        without its state) is leased to the robot again, its re-announcement, unless it is
        disabled (STATION_DISABLED). NOT_HOLDER when another robot holds it or this robot holds
        another station."""
        with self._lock:
            now = self._checked(robot, station, now)
            lease = self._leases.get(station)
            if lease is not None and lease.robot == robot:
                return self._grant(robot, station, now, lease.granted)
            held = self._lease_of(robot)
            if held is not None:
                raise ReservationError(ReservationCode.NOT_HOLDER,
                                       f"robot '{robot}' holds station '{held.station}', not '{station}'")
            if lease is not None:
                raise ReservationError(ReservationCode.NOT_HOLDER,
                                       f"station '{station}' is held by robot '{lease.robot}', not '{robot}'")
            if station in self._disabled:
                raise ReservationError(ReservationCode.STATION_DISABLED,
                                       f"robot '{robot}' holds no lease and station '{station}' is "
                                       f"disabled{self._reason(station)}: not leased again")
            return self._grant(robot, station, now, now)

    def release(self, robot: str, station: str, now: float) -> None:
        """``robot`` gives ``station`` back; NOT_HOLDER when it does not hold it (any more)."""
        with self._lock:
            now = self._checked(robot, station, now)
            lease = self._leases.get(station)
            if lease is None or lease.robot != robot:
                state = "free" if lease is None else f"held by robot '{lease.robot}'"
                raise ReservationError(ReservationCode.NOT_HOLDER,
                                       f"robot '{robot}' does not hold station '{station}' (it is {state})")
            del self._leases[station]

    def expire(self, now: float) -> List[Lease]:
        """The leases that expired (``expires < now``) since the last call, now removed."""
        with self._lock:
            self._sweep(self._time(now))
            expired, self._expired = self._expired, []
            return expired

    # -- administration ----------------------------------------------------------------------------
    def disable(self, station: str, reason: str = "") -> None:
        """Never grant ``station`` until ``enable``; a lease on it stays (see the class)."""
        with self._lock:
            self._check_station(station)
            self._disabled[station] = str(reason)

    def enable(self, station: str) -> None:
        with self._lock:
            self._check_station(station)
            self._disabled.pop(station, None)

    @property
    def disabled(self) -> Dict[str, str]:
        """The disabled stations: name -> reason (a copy)."""
        with self._lock:
            return dict(self._disabled)

    # -- queries -----------------------------------------------------------------------------------
    def holder(self, station: str) -> Optional[str]:
        """The robot holding ``station``, or None."""
        with self._lock:
            self._check_station(station)
            lease = self._leases.get(station)
            return None if lease is None else lease.robot

    def lease_of(self, robot: str) -> Optional[Lease]:
        """``robot``'s lease, or None."""
        with self._lock:
            self._check_robot(robot)
            return self._lease_of(robot)

    @property
    def leases(self) -> Tuple[Lease, ...]:
        """Every lease, in station order."""
        with self._lock:
            return tuple(self._leases[s] for s in self.stations if s in self._leases)

    # -- saved state -------------------------------------------------------------------------------
    def to_dict(self) -> Dict[str, Any]:
        """The leases and disabled stations as plain JSON-able data (for ``restore``)."""
        with self._lock:
            return {"leases": [asdict(self._leases[s]) for s in self.stations if s in self._leases],
                    "disabled": dict(self._disabled)}

    def restore(self, data: Mapping[str, Any], now: float) -> List[str]:
        """Replace the leases and disabled stations with those of ``data`` (``to_dict``'s form).

        Each lease restored gets ``granted = now`` and ``expires = now + lease_timeout``: the
        saved times are of a previous run's clock, not trusted, so each holder has one
        ``lease_timeout`` to renew. Entries of unknown robots or stations, and a second lease of
        one robot or one station, are left out: the returned list says what was. ValueError,
        and nothing changed, when ``data`` is not of that form.
        """
        leases, disabled = _parse_state(data)
        with self._lock:
            now = self._time(now)
            ignored: List[str] = []
            restored: Dict[str, Lease] = {}
            for robot, station in leases:
                holder = restored.get(station)
                if robot not in self._robot_set:
                    ignored.append(f"lease of unknown robot '{robot}' on station '{station}'")
                elif station not in self._station_set:
                    ignored.append(f"lease of robot '{robot}' on unknown station '{station}'")
                elif holder is not None:
                    ignored.append(f"lease of robot '{robot}' on station '{station}': "
                                   f"already restored for robot '{holder.robot}'")
                elif any(lease.robot == robot for lease in restored.values()):
                    ignored.append(f"lease of robot '{robot}' on station '{station}': the robot "
                                   f"already has a restored lease")
                else:
                    restored[station] = Lease(robot, station, now + self.lease_timeout, now)
            for station in disabled:
                if station not in self._station_set:
                    ignored.append(f"disabled unknown station '{station}'")
            self._leases = restored
            self._disabled = {s: r for s, r in disabled.items() if s in self._station_set}
            self._expired = []
            return ignored

    # -- inside the lock ---------------------------------------------------------------------------
    def _grant(self, robot: str, station: str, now: float, granted: float) -> Lease:
        lease = self._leases[station] = Lease(robot, station, now + self.lease_timeout, granted)
        return lease

    def _lease_of(self, robot: str) -> Optional[Lease]:
        for lease in self._leases.values():
            if lease.robot == robot:
                return lease
        return None

    def _checked(self, robot: str, station: str, now: float) -> float:
        """``now`` as a time, after checking robot and station and removing expired leases
        (the start of renew and release; the lock is held)."""
        now = self._time(now)
        self._check_robot(robot)
        self._check_station(station)
        self._sweep(now)
        return now

    def _sweep(self, now: float) -> None:
        for station, lease in list(self._leases.items()):
            if lease.expires < now:
                del self._leases[station]
                self._expired.append(lease)

    def _reason(self, station: str) -> str:
        reason = self._disabled.get(station, "")
        return f" ({reason})" if reason else ""

    def _check_grantable(self, robot: str, station: str) -> None:
        if station in self._disabled:
            raise ReservationError(ReservationCode.STATION_DISABLED,
                                   f"station '{station}' is disabled{self._reason(station)}: "
                                   f"not granted to robot '{robot}'")
        lease = self._leases.get(station)
        if lease is not None:
            raise ReservationError(ReservationCode.STATION_TAKEN,
                                   f"station '{station}' is held by robot '{lease.robot}': not "
                                   f"granted to robot '{robot}'")

    def _nearest_free(self, robot: str, distances: Mapping[str, float]) -> str:
        best: Optional[Tuple[float, str]] = None
        why: List[str] = []
        for station in self.stations:
            lease = self._leases.get(station)
            distance = distances.get(station, math.inf)
            if lease is not None:
                why.append(f"'{station}' held by robot '{lease.robot}'")
            elif station in self._disabled:
                why.append(f"'{station}' disabled{self._reason(station)}")
            elif math.isinf(distance):
                why.append(f"'{station}' unreachable")
            elif best is None or distance < best[0]:
                best = (distance, station)
        if best is None:
            raise ReservationError(ReservationCode.NO_FREE_STATION,
                                   f"no free station for robot '{robot}': {', '.join(why)}")
        return best[1]

    def _check_robot(self, robot: str) -> None:
        if not isinstance(robot, str) or robot not in self._robot_set:
            raise ReservationError(ReservationCode.UNKNOWN_ROBOT,
                                   f"robot {robot!r} is not one of the site's robots {list(self.robots)}")

    def _check_station(self, station: str) -> None:
        if not isinstance(station, str) or station not in self._station_set:
            raise ReservationError(ReservationCode.UNKNOWN_STATION,
                                   f"station {station!r} is not one of the site's stations {list(self.stations)}")

    def _distances(self, distances: Mapping[str, float]) -> Dict[str, float]:
        if not isinstance(distances, Mapping):
            raise ReservationError(ReservationCode.INVALID_REQUEST,
                                   f"distances must map station names to m, got {distances!r}")
        checked: Dict[str, float] = {}
        for station, value in distances.items():
            if not isinstance(station, str) or station not in self._station_set:
                raise ReservationError(ReservationCode.INVALID_REQUEST,
                                       f"distances name station {station!r}, not one of {list(self.stations)}")
            distance = _number(value)
            if distance is None or not distance >= 0.0:         # NaN fails too
                raise ReservationError(ReservationCode.INVALID_REQUEST,
                                       f"distance to station '{station}' must be >= 0 m "
                                       f"(inf: unreachable), got {value!r}")
            checked[station] = distance
        return checked

    @staticmethod
    def _time(now: float) -> float:
        value = _number(now)
        if value is None or not math.isfinite(value):
            raise ReservationError(ReservationCode.INVALID_REQUEST,
                                   f"time must be a finite number of s, got {now!r}")
        return value


def _parse_state(data: Mapping[str, Any]) -> Tuple[List[Tuple[str, str]], Dict[str, str]]:
    """(robot, station) of each saved lease and the disabled stations of ``to_dict``'s data."""
    where = "station reservations state"
    if not isinstance(data, Mapping):
        raise ValueError(f"{where}: must be a mapping {{leases, disabled}}, got {data!r}")
    unknown = sorted(set(data) - {"leases", "disabled"})
    if unknown:
        raise ValueError(f"{where}: unknown key {unknown[0]!r} (known: ['disabled', 'leases'])")
    leases = data.get("leases", [])
    if not isinstance(leases, (list, tuple)):
        raise ValueError(f"{where}: 'leases' must be a list, got {leases!r}")
    pairs = []
    for i, entry in enumerate(leases):
        if (not isinstance(entry, Mapping) or not isinstance(entry.get("robot"), str)
                or not isinstance(entry.get("station"), str)):
            raise ValueError(f"{where}: leases[{i}] must be a mapping with the strings 'robot' "
                             f"and 'station', got {entry!r}")
        pairs.append((entry["robot"], entry["station"]))
    disabled = data.get("disabled", {})
    if (not isinstance(disabled, Mapping)
            or not all(isinstance(k, str) and isinstance(v, str) for k, v in disabled.items())):
        raise ValueError(f"{where}: 'disabled' must map station names to reasons (strings), "
                         f"got {disabled!r}")
    return pairs, dict(disabled)
