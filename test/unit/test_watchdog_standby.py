"""The standby for a dead or hung command watchdog (CommandStandby): silent while another node
speaks on cmd_vel or the watchdog's heartbeat comes, zero after silence_timeout, silent again at
once when one is heard; its own messages never count; its parameters and
config/cmd_vel_standby.yaml. Time is an input (s of wall time)."""
import math
import os

import pytest
from hypothesis import given, settings, strategies as st

from leela_docking.core.config import dataclass_from_params
from leela_docking.core.errors import ConfigError
from leela_docking.safety.watchdog import (LATE_TICKS, NOT_HEARD_YET, STANDBY_CHECKS, STOOD_DOWN, STOOD_IN,
                                           STOP_DEADLINE, CommandStandby, StandbyParams, check_standby_params)

CONFIG = os.path.join(os.path.dirname(__file__), "..", "..", "config", "cmd_vel_standby.yaml")
P = StandbyParams(silence_timeout=0.25, rate=20.0)
PERIOD = 1.0 / P.rate
WATCHDOG = "/cmd_vel_watchdog"
ME = "/cmd_vel_standby"


def run(standby, t0, t1, heard=None, own=False):
    """Ticks every PERIOD in [t0, t1); ``heard(t)`` true: a cmd_vel message of the watchdog (or
    with ``own``, of the standby itself) just before that tick. The ticks' outputs, with times."""
    out = []
    n = 0
    while t0 + n * PERIOD < t1 - 1e-9:
        t = t0 + n * PERIOD
        if heard is not None and heard(t):
            standby.cmd_vel(t - 1e-3, own, ME if own else WATCHDOG)
        out.append((t, standby.tick(t)))
        n += 1
    return out


def zeros(outs):
    return [t for t, o in outs if o.zero]


def fed(standby, t0=0.0, t1=2.0):
    """The watchdog alive: its zeros or forwarded commands at 20 Hz."""
    return run(standby, t0, t1, heard=lambda t: True)


def test_silent_while_the_watchdog_publishes():
    s = CommandStandby(P)
    assert zeros(fed(s, 0.0, 10.0)) == [] and s.counts.heard == 200 and s.counts.stand_ins == 0


def test_silent_on_the_heartbeat_alone_while_cmd_vel_is_quiet():
    """A slow sender forwarded: cmd_vel every 0.4 s of wall time, the heartbeat at 20 Hz."""
    s = CommandStandby(P)
    outs = []
    for n in range(200):
        t = n * PERIOD
        s.heartbeat(t - 1e-3, WATCHDOG)
        if n % 8 == 0:
            s.cmd_vel(t - 2e-3, False, WATCHDOG)
        outs.append((t, s.tick(t)))
    assert zeros(outs) == [] and s.counts.heartbeats == 200


def test_zero_after_silence_timeout_repeated_at_every_tick():
    s = CommandStandby(P)
    fed(s, 0.0, 2.0)
    last = 2.0 - PERIOD - 1e-3             # the watchdog's last message
    outs = run(s, 2.0, 4.0)
    got = zeros(outs)
    assert got[0] - last > P.silence_timeout
    assert got[0] - last <= P.silence_timeout + PERIOD + 1e-9
    assert got == [t for t, _ in outs if t >= got[0]]      # every tick from then on
    first = next(o for _, o in outs if o.zero)
    assert first.event == STOOD_IN and WATCHDOG in first.message
    assert s.standing_in and s.counts.stand_ins == 1 and s.counts.zeros == len(got)


def test_silent_again_at_once_when_the_watchdog_returns():
    s = CommandStandby(P)
    fed(s, 0.0, 1.0)
    run(s, 1.0, 2.0)
    assert s.standing_in
    back = s.cmd_vel(2.001, False, WATCHDOG)
    assert back.event == STOOD_DOWN and not back.zero and WATCHDOG in back.message
    assert zeros(fed(s, 2.0 + PERIOD, 4.0)) == []
    # The heartbeat alone brings it back too, and it stands in again on the next silence.
    run(s, 4.0, 5.0)
    assert s.standing_in
    assert s.heartbeat(5.001, WATCHDOG).event == STOOD_DOWN
    assert not s.tick(5.01).zero and s.counts.stand_ins == 2


def test_its_own_messages_never_count_as_the_watchdogs():
    s = CommandStandby(P)
    fed(s, 0.0, 1.0)
    # Its own zeros heard back at every tick: still silent for the watchdog.
    outs = run(s, 1.0, 3.0, heard=lambda t: True, own=True)
    assert zeros(outs) and all(o.zero for t, o in outs if t >= zeros(outs)[0])
    assert s.counts.own == len(outs) and s.standing_in
    # Before a stand-in too: only its own messages is silence.
    s = CommandStandby(P)
    fed(s, 0.0, 1.0)
    assert zeros(run(s, 1.0, 2.0, heard=lambda t: True, own=True))


def test_nobody_heard_since_start_stands_in_after_the_timeout():
    """The watchdog not started yet (or never): silence counts from the first tick."""
    s = CommandStandby(P)
    outs = run(s, 100.0, 101.0)
    got = zeros(outs)
    assert 100.0 + P.silence_timeout < got[0] <= 100.0 + P.silence_timeout + PERIOD + 1e-9
    assert next(o for _, o in outs if o.zero).event == NOT_HEARD_YET
    assert s.cmd_vel(101.0, False, WATCHDOG).event == STOOD_DOWN


def test_a_late_tick_does_not_stand_in_alone():
    """This process did not run for a while (its ticks and its callbacks alike): messages may
    wait unread. That tick holds; the next one decides."""
    s = CommandStandby(P)
    fed(s, 0.0, 1.0)
    late = 1.0 + LATE_TICKS * PERIOD + 0.4
    assert not s.tick(late).zero and s.counts.late_ticks == 1
    s.cmd_vel(late + 0.001, False, WATCHDOG)        # the queued messages arrive
    assert not s.tick(late + PERIOD).zero
    # Nothing arrives: the next tick stands in, late or not; every tick late: every other one.
    late2 = late + PERIOD + 1.0
    assert not s.tick(late2).zero
    assert s.tick(late2 + 1.0).zero


def test_a_tick_that_is_late_while_standing_in_goes_on_commanding_zero():
    s = CommandStandby(P)
    run(s, 0.0, 1.0)
    assert s.standing_in and s.tick(5.0).zero


def test_non_finite_time_is_refused():
    s = CommandStandby(P)
    for call in (lambda: s.tick(math.nan), lambda: s.cmd_vel(math.inf, False),
                 lambda: s.heartbeat(-math.inf)):
        with pytest.raises(ValueError):
            call()


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(st.floats(0.0, 0.6), st.booleans()), max_size=40))
def test_property_zero_exactly_while_silent_longer_than_the_timeout(sequence):
    """Regular ticks, messages of the watchdog (or of itself) at random gaps: a tick commands
    zero exactly when nobody else was heard for more than silence_timeout."""
    s = CommandStandby(P)
    s.cmd_vel(0.0, False, WATCHDOG)
    wall, next_tick, last_other = 0.0, 0.0, 0.0
    for gap, own in sequence + [(1.0, False)]:
        wall += gap
        while next_tick < wall:
            assert s.tick(next_tick).zero == (next_tick - last_other > P.silence_timeout), next_tick
            next_tick += PERIOD
        s.cmd_vel(wall, own, ME if own else WATCHDOG)
        if not own:
            last_other = wall


# -- parameters ------------------------------------------------------------------------------------
def test_the_defaults_keep_the_stop_deadline_with_room_for_latency():
    p = StandbyParams()
    assert check_standby_params(p) is None
    assert p.silence_timeout + 1.0 / p.rate <= STOP_DEADLINE - 0.15
    assert p.silence_timeout >= 4 / 20.0       # four of the watchdog's 20 Hz heartbeats


@pytest.mark.parametrize("params, ok", [({"silence_timeout": 0.45}, True), ({"silence_timeout": 0.46}, False),
                                        ({"silence_timeout": 0.25, "rate": 2.0}, False),
                                        ({"silence_timeout": 0.4, "rate": 10.0}, True)])
def test_the_cross_check_names_the_silence_timeout(params, ok):
    problem = check_standby_params(StandbyParams(**params))
    assert (problem is None) == ok
    if not ok:
        assert problem[0] == "silence_timeout" and "<= 0.5 s" in problem[1]


@pytest.mark.parametrize("params, name", [({"silence_timeout": -0.25}, "silence_timeout"),
                                          ({"silence_timeout": 0.0}, "silence_timeout"),
                                          ({"silence_timeout": 0.05}, "silence_timeout"),
                                          ({"silence_timeout": math.nan}, "silence_timeout"),
                                          ({"silence_timeout": math.inf}, "silence_timeout"),
                                          ({"silence_timeout": "0.25"}, "silence_timeout"),
                                          ({"rate": 0.0}, "rate"), ({"rate": -20.0}, "rate"),
                                          ({"rate": math.inf}, "rate"), ({"rate": 5000.0}, "rate"),
                                          ({"heartbeat_topic": ""}, "heartbeat_topic"),
                                          ({"heartbeat_topic": 3}, "heartbeat_topic"),
                                          ({"silence": 0.25}, "silence")])
def test_wrong_parameters_are_named(params, name):
    with pytest.raises(ConfigError, match=f"'~/{name}'"):
        dataclass_from_params(StandbyParams, params, prefix="~/", checks=STANDBY_CHECKS)


def test_the_config_file_matches_the_dataclass():
    yaml = pytest.importorskip("yaml")
    with open(CONFIG) as f:
        values = yaml.safe_load(f)
    p = dataclass_from_params(StandbyParams, values, checks=STANDBY_CHECKS)
    assert check_standby_params(p) is None
    assert p == StandbyParams(), "config/cmd_vel_standby.yaml and the defaults disagree"
