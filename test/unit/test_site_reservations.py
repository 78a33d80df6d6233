"""The station manager's leases (leela_docking.site.reservations): every request and its error
codes, expiry, disabled stations, the saved state across a restart, and concurrent callers."""
import json
import math
import random
import sys
import threading

import pytest

from leela_docking.core.errors import ConfigError
from leela_docking.site.reservations import Lease, ReservationCode, ReservationError, StationReservations

STATIONS = ("dock_a", "dock_b", "dock_c")
ROBOTS = ("leela", "bender", "fry")
TIMEOUT = 30.0
NEAR_A = {"dock_a": 1.0, "dock_b": 2.0, "dock_c": 3.0}


def fresh(**kwargs):
    args = dict(stations=STATIONS, robots=ROBOTS, lease_timeout=TIMEOUT)
    args.update(kwargs)
    return StationReservations(**args)


def code_of(call, *args, **kwargs):
    """The ReservationCode ``call`` raises (fails the test if it raises none)."""
    with pytest.raises(ReservationError) as err:
        call(*args, **kwargs)
    return err.value.code


def test_codes_are_the_srv_constants():
    assert {c.name: int(c) for c in ReservationCode} == {
        "SUCCESS": 0, "UNKNOWN_ROBOT": 1, "UNKNOWN_STATION": 2, "STATION_DISABLED": 3,
        "STATION_TAKEN": 4, "NO_FREE_STATION": 5, "NOT_HOLDER": 6, "INVALID_REQUEST": 7}


def test_error_text_starts_with_the_code_name():
    err = ReservationError(ReservationCode.STATION_TAKEN, "station 'dock_a' is held by robot 'fry'")
    assert str(err) == "STATION_TAKEN: station 'dock_a' is held by robot 'fry'"
    assert err.code is ReservationCode.STATION_TAKEN and "fry" in err.message


@pytest.mark.parametrize("kwargs, name", [
    (dict(robots=()), "robots"),
    (dict(robots=("leela", "leela")), "robots"),
    (dict(robots="leela"), "robots"),                  # a string is not a list of names
    (dict(robots=("leela", "")), "robots"),
    (dict(robots=("leela", 7)), "robots"),
    (dict(stations=()), "stations"),
    (dict(stations=("dock_a", "dock_a")), "stations"),
    (dict(stations=("dock_a", None)), "stations"),
    (dict(lease_timeout=0.0), "lease_timeout"),
    (dict(lease_timeout=-5.0), "lease_timeout"),
    (dict(lease_timeout=math.inf), "lease_timeout"),
    (dict(lease_timeout=math.nan), "lease_timeout"),
    (dict(lease_timeout="30"), "lease_timeout"),
    (dict(lease_timeout=True), "lease_timeout"),
])
def test_bad_construction_names_the_parameter(kwargs, name):
    with pytest.raises(ConfigError) as err:
        fresh(**kwargs)
    assert err.value.name == name


def test_reserve_grants_the_nearest_free_station():
    r = fresh()
    lease = r.reserve("leela", 100.0, {"dock_a": 4.0, "dock_b": 2.5, "dock_c": 9.0})
    assert lease == Lease("leela", "dock_b", 100.0 + TIMEOUT, 100.0)
    assert r.holder("dock_b") == "leela" and r.lease_of("leela") == lease
    # The next robot gets the nearest of those left.
    assert r.reserve("bender", 101.0, {"dock_a": 4.0, "dock_b": 0.1, "dock_c": 3.0}).station == "dock_c"


def test_ties_go_to_the_earlier_station_and_inf_or_absent_is_unreachable():
    r = fresh()
    assert r.reserve("leela", 0.0, {"dock_c": 2.0, "dock_b": 2.0, "dock_a": math.inf}).station == "dock_b"
    assert r.reserve("bender", 0.0, {"dock_c": 5.0}).station == "dock_c"      # dock_a absent
    with pytest.raises(ReservationError) as err:
        r.reserve("fry", 0.0, {"dock_a": math.inf, "dock_b": 1.0, "dock_c": 1.0})
    assert err.value.code is ReservationCode.NO_FREE_STATION
    assert "'dock_a' unreachable" in str(err.value)
    assert "'dock_b' held by robot 'leela'" in str(err.value)
    assert "'dock_c' held by robot 'bender'" in str(err.value)


def test_no_free_station_names_the_disabled_ones_with_their_reason():
    r = fresh(stations=("dock_a", "dock_b"))
    r.disable("dock_a", "contacts worn")
    r.reserve("leela", 0.0, {"dock_b": 1.0})
    message = str(pytest.raises(ReservationError, r.reserve, "fry", 0.0, {"dock_a": 1.0, "dock_b": 2.0}).value)
    assert message.startswith("NO_FREE_STATION: no free station for robot 'fry'")
    assert "'dock_a' disabled (contacts worn)" in message and "'dock_b' held by robot 'leela'" in message


def test_two_robots_never_get_the_same_station():
    r = fresh()
    granted = [r.reserve(robot, 0.0, NEAR_A).station for robot in ROBOTS]
    assert granted == ["dock_a", "dock_b", "dock_c"]
    extra = StationReservations(STATIONS, ROBOTS + ("zoidberg",), TIMEOUT)
    for robot in ROBOTS:
        extra.reserve(robot, 0.0, NEAR_A)
    assert code_of(extra.reserve, "zoidberg", 0.0, NEAR_A) == ReservationCode.NO_FREE_STATION
    assert sorted(lease.robot for lease in extra.leases) == sorted(ROBOTS)


def test_reserve_a_named_station():
    r = fresh()
    assert r.reserve("leela", 5.0, NEAR_A, station="dock_c").station == "dock_c"   # not the nearest
    assert r.reserve("bender", 5.0, {}, station="dock_b").station == "dock_b"      # no distance needed
    assert code_of(r.reserve, "fry", 5.0, NEAR_A, station="dock_c") == ReservationCode.STATION_TAKEN
    assert code_of(r.reserve, "fry", 5.0, NEAR_A, station="dock_z") == ReservationCode.UNKNOWN_STATION
    r.disable("dock_a")
    assert code_of(r.reserve, "fry", 5.0, NEAR_A, station="dock_a") == ReservationCode.STATION_DISABLED
    assert r.lease_of("fry") is None


def test_a_robot_holds_one_station_and_reserve_renews_it():
    r = fresh()
    first = r.reserve("leela", 10.0, NEAR_A)
    again = r.reserve("leela", 20.0, {"dock_a": 9.0, "dock_b": 1.0, "dock_c": 1.0})
    assert (again.station, again.granted, again.expires) == ("dock_a", first.granted, 20.0 + TIMEOUT)
    assert r.reserve("leela", 25.0, {}, station="dock_a").expires == 25.0 + TIMEOUT
    with pytest.raises(ReservationError) as err:
        r.reserve("leela", 26.0, {}, station="dock_b")
    assert err.value.code is ReservationCode.INVALID_REQUEST
    assert "holds station 'dock_a'" in err.value.message and "dock_b" in err.value.message
    assert [lease.station for lease in r.leases] == ["dock_a"]


@pytest.mark.parametrize("now, distances", [
    (math.nan, NEAR_A), (math.inf, NEAR_A), ("10", NEAR_A), (None, NEAR_A),
    (0.0, {"dock_a": math.nan}), (0.0, {"dock_a": -1.0}), (0.0, {"dock_a": "far"}),
    (0.0, {"dock_a": True}), (0.0, {"dock_z": 1.0}), (0.0, [("dock_a", 1.0)]),
])
def test_invalid_requests(now, distances):
    r = fresh()
    assert code_of(r.reserve, "leela", now, distances) == ReservationCode.INVALID_REQUEST
    assert r.leases == ()


def test_unknown_robot_and_station_in_every_request():
    r = fresh()
    assert code_of(r.reserve, "zoidberg", 0.0, NEAR_A) == ReservationCode.UNKNOWN_ROBOT
    assert code_of(r.renew, "zoidberg", "dock_a", 0.0) == ReservationCode.UNKNOWN_ROBOT
    assert code_of(r.release, "zoidberg", "dock_a", 0.0) == ReservationCode.UNKNOWN_ROBOT
    assert code_of(r.lease_of, "zoidberg") == ReservationCode.UNKNOWN_ROBOT
    assert code_of(r.renew, "leela", "dock_z", 0.0) == ReservationCode.UNKNOWN_STATION
    assert code_of(r.release, "leela", "dock_z", 0.0) == ReservationCode.UNKNOWN_STATION
    assert code_of(r.holder, "dock_z") == ReservationCode.UNKNOWN_STATION
    assert code_of(r.disable, "dock_z") == ReservationCode.UNKNOWN_STATION
    assert code_of(r.enable, "dock_z") == ReservationCode.UNKNOWN_STATION
    assert code_of(r.renew, "leela", "dock_a", math.nan) == ReservationCode.INVALID_REQUEST
    assert code_of(r.release, "leela", "dock_a", math.inf) == ReservationCode.INVALID_REQUEST
    assert code_of(r.expire, math.nan) == ReservationCode.INVALID_REQUEST
    message = str(pytest.raises(ReservationError, r.reserve, "zoidberg", 0.0, NEAR_A).value)
    assert "'zoidberg'" in message and "leela" in message


def test_renew_extends_the_lease_and_keeps_its_grant_time():
    r = fresh()
    r.reserve("leela", 0.0, NEAR_A)
    lease = r.renew("leela", "dock_a", 25.0)
    assert lease == Lease("leela", "dock_a", 25.0 + TIMEOUT, 0.0)
    assert r.expire(50.0) == []                    # expired at 30 without the renewal
    assert r.lease_of("leela") == lease


def test_renew_of_someone_elses_or_another_station_is_not_holder():
    r = fresh()
    r.reserve("leela", 0.0, NEAR_A)
    r.reserve("bender", 0.0, NEAR_A)
    with pytest.raises(ReservationError) as err:
        r.renew("fry", "dock_a", 1.0)
    assert err.value.code is ReservationCode.NOT_HOLDER and "held by robot 'leela'" in err.value.message
    with pytest.raises(ReservationError) as err:
        r.renew("leela", "dock_c", 1.0)            # free, but leela holds dock_a
    assert err.value.code is ReservationCode.NOT_HOLDER and "holds station 'dock_a'" in err.value.message
    assert r.holder("dock_c") is None and r.holder("dock_a") == "leela"


def test_renew_of_a_free_station_re_announces_the_lease_unless_disabled():
    r = fresh()                                       # e.g. a manager restarted without its state
    assert r.renew("fry", "dock_b", 40.0) == Lease("fry", "dock_b", 40.0 + TIMEOUT, 40.0)
    assert r.holder("dock_b") == "fry"
    r.disable("dock_c", "flooded")
    with pytest.raises(ReservationError) as err:
        r.renew("leela", "dock_c", 40.0)
    assert err.value.code is ReservationCode.STATION_DISABLED and "flooded" in err.value.message
    assert r.holder("dock_c") is None


def test_release_frees_the_station():
    r = fresh(stations=("dock_a",))
    r.reserve("leela", 0.0, {"dock_a": 1.0})
    assert code_of(r.release, "bender", "dock_a", 1.0) == ReservationCode.NOT_HOLDER
    assert r.release("leela", "dock_a", 1.0) is None
    assert r.holder("dock_a") is None and r.lease_of("leela") is None
    assert code_of(r.release, "leela", "dock_a", 2.0) == ReservationCode.NOT_HOLDER   # twice
    assert r.reserve("bender", 2.0, {"dock_a": 1.0}).station == "dock_a"


def test_leases_expire_after_the_timeout():
    r = fresh()
    a = r.reserve("leela", 0.0, NEAR_A)
    b = r.reserve("bender", 10.0, NEAR_A)
    assert r.expire(TIMEOUT) == []                     # expires == now: still valid
    assert r.expire(TIMEOUT + 0.5) == [a]
    assert r.lease_of("leela") is None and r.holder("dock_b") == "bender"
    assert r.expire(TIMEOUT + 0.5) == []               # reported once
    assert r.expire(100.0) == [b] and r.leases == ()


def test_an_expired_lease_never_blocks_and_is_still_reported():
    r = fresh(stations=("dock_a",))
    old = r.reserve("leela", 0.0, {"dock_a": 1.0})
    # No expire() call in between: the request itself drops the stale lease.
    assert r.reserve("bender", 31.0, {"dock_a": 1.0}).robot == "bender"
    assert r.expire(31.0) == [old]
    assert code_of(r.release, "leela", "dock_a", 32.0) == ReservationCode.NOT_HOLDER
    # A holder that renews too late gets its station back if nobody took it.
    late = r.renew("bender", "dock_a", 70.0)
    assert late.granted == 70.0 and r.expire(70.0)[0].robot == "bender"


def test_a_disabled_station_is_skipped_but_its_lease_stays():
    r = fresh()
    r.disable("dock_a", "firmware update")
    assert r.disabled == {"dock_a": "firmware update"}
    assert r.reserve("leela", 0.0, NEAR_A).station == "dock_b"       # the nearest is skipped
    r.disable("dock_b")                                             # held: the lease stays
    assert r.holder("dock_b") == "leela"
    assert r.renew("leela", "dock_b", 5.0).expires == 5.0 + TIMEOUT
    assert r.reserve("leela", 6.0, NEAR_A).station == "dock_b"     # renewal through reserve
    r.release("leela", "dock_b", 7.0)
    assert r.reserve("bender", 8.0, NEAR_A).station == "dock_c"
    r.enable("dock_a")
    r.enable("dock_a")                                               # enabling twice is harmless
    assert r.disabled == {"dock_b": ""}
    assert r.reserve("fry", 9.0, NEAR_A).station == "dock_a"
    d = r.disabled
    d.clear()                                                        # a copy
    assert r.disabled == {"dock_b": ""}


def test_leases_in_station_order():
    r = fresh()
    r.reserve("leela", 0.0, {}, station="dock_c")
    r.reserve("bender", 0.0, {}, station="dock_a")
    assert [(lease.station, lease.robot) for lease in r.leases] == [("dock_a", "bender"), ("dock_c", "leela")]


def test_state_survives_a_restart():
    before = fresh()
    before.reserve("leela", 1000.0, NEAR_A)
    before.reserve("bender", 1001.0, {}, station="dock_c")
    before.disable("dock_b", "no power")
    saved = json.loads(json.dumps(before.to_dict()))        # through JSON, as a node saves it
    assert saved == {"leases": [{"robot": "leela", "station": "dock_a", "expires": 1030.0, "granted": 1000.0},
                                {"robot": "bender", "station": "dock_c", "expires": 1031.0, "granted": 1001.0}],
                     "disabled": {"dock_b": "no power"}}
    after = fresh()
    after.reserve("fry", 3.0, NEAR_A)                       # replaced by the restored state
    assert after.restore(saved, 5.0) == []                  # a new clock: times are not kept
    assert after.leases == (Lease("leela", "dock_a", 5.0 + TIMEOUT, 5.0),
                            Lease("bender", "dock_c", 5.0 + TIMEOUT, 5.0))
    assert after.disabled == {"dock_b": "no power"} and after.lease_of("fry") is None
    assert code_of(after.reserve, "fry", 6.0, NEAR_A) == ReservationCode.NO_FREE_STATION
    assert after.renew("leela", "dock_a", 30.0).expires == 30.0 + TIMEOUT
    assert after.expire(5.0 + TIMEOUT + 1.0) == [Lease("bender", "dock_c", 5.0 + TIMEOUT, 5.0)]


def test_restore_leaves_out_unknown_robots_stations_and_double_leases():
    r = fresh()
    ignored = r.restore({"leases": [
        {"robot": "leela", "station": "dock_a"},
        {"robot": "zoidberg", "station": "dock_b"},
        {"robot": "fry", "station": "dock_gone"},
        {"robot": "bender", "station": "dock_a"},
        {"robot": "leela", "station": "dock_c"},
    ], "disabled": {"dock_c": "", "dock_gone": "removed"}}, 0.0)
    assert len(ignored) == 5
    assert "zoidberg" in ignored[0] and "dock_gone" in ignored[1] and "bender" in ignored[2]
    assert "leela" in ignored[3] and "dock_c" in ignored[3] and "dock_gone" in ignored[4]
    assert [(lease.robot, lease.station) for lease in r.leases] == [("leela", "dock_a")]
    assert r.disabled == {"dock_c": ""}


@pytest.mark.parametrize("data", [
    None, [], {"leases": {}}, {"leases": [["leela", "dock_a"]]}, {"leases": [{"robot": "leela"}]},
    {"leases": [{"robot": 1, "station": "dock_a"}]}, {"disabled": ["dock_a"]},
    {"disabled": {"dock_a": None}}, {"lease": []},
])
def test_restore_refuses_a_bad_structure_and_changes_nothing(data):
    r = fresh()
    r.reserve("leela", 0.0, NEAR_A)
    with pytest.raises(ValueError, match="station reservations state"):
        r.restore(data, 1.0)
    assert r.holder("dock_a") == "leela" and len(r.leases) == 1


def test_concurrent_reserve_and_release_keep_one_holder_per_station():
    robots = tuple(f"robot{i}" for i in range(8))
    stations = ("dock_a", "dock_b")
    r = StationReservations(stations, robots, lease_timeout=1e6)
    # One robot calls one service at a time (its own lock); different robots race.
    robot_locks = {robot: threading.Lock() for robot in robots}
    believed = {robot: None for robot in robots}       # what each robot was granted
    problems, counts = [], {"granted": 0, "released": 0}
    count_lock = threading.Lock()
    start = threading.Barrier(100)

    def worker(seed):
        rng = random.Random(seed)
        start.wait()
        for _ in range(60):
            robot = rng.choice(robots)
            with robot_locks[robot]:
                try:
                    if believed[robot] is None:
                        named = rng.choice(("",) + stations)
                        distances = {s: rng.uniform(0.0, 5.0) for s in stations}
                        lease = r.reserve(robot, 0.0, distances, station=named)
                        others = [o for o, s in list(believed.items()) if o != robot and s == lease.station]
                        if others:
                            problems.append(f"{lease.station} granted to {robot}, held by {others}")
                        believed[robot] = lease.station
                        with count_lock:
                            counts["granted"] += 1
                    else:
                        station, believed[robot] = believed[robot], None   # let go before the call
                        r.release(robot, station, 0.0)
                        with count_lock:
                            counts["released"] += 1
                except ReservationError as err:
                    if err.code not in (ReservationCode.NO_FREE_STATION, ReservationCode.STATION_TAKEN):
                        problems.append(str(err))       # NOT_HOLDER here: a lost lease
                except Exception as err:                    # a thread must report it
                    problems.append(repr(err))

    interval = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)                         # switch threads as often as possible
    try:
        threads = [threading.Thread(target=worker, args=(i,)) for i in range(100)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    finally:
        sys.setswitchinterval(interval)
    assert problems == []
    assert counts["granted"] > 100 and counts["released"] > 100
    held = {lease.station: lease.robot for lease in r.leases}
    assert held == {s: robot for robot, s in believed.items() if s is not None}
    assert all((r.lease_of(robot) or Lease("", None, 0, 0)).station == believed[robot] for robot in robots)
    assert len(set(held.values())) == len(held)        # no robot holds two stations
    assert counts["granted"] - counts["released"] == len(held)
