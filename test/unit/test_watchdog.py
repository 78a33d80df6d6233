"""The command watchdog core: forwarding, the stale zero and its repetition, non-finite commands,
time going backwards, the two clocks (ROS time stopped or racing, the wall-clock backstop, the
check pacing), its parameters and config/cmd_vel_watchdog.yaml, the mux supervisor. Time is an
input (s)."""
import math
import os

import pytest
from hypothesis import given, settings, strategies as st

from leela_docking.core.config import dataclass_from_params
from leela_docking.core.errors import ConfigError
from leela_docking.safety.watchdog import (CLOCK_JUMPED, CLOCK_RESUMED, CLOCK_STOPPED, COMPONENTS, REJECTED,
                                           ROS_TIME_STALL, STOP_DEADLINE, TIMED_OUT, WATCHDOG_CHECKS,
                                           WENT_IDLE, ZERO, CheckPacer, CommandWatchdog,
                                           NonFiniteCommandError, WatchdogParams, check_watchdog_params)

CONFIG = os.path.join(os.path.dirname(__file__), "..", "..", "config", "cmd_vel_watchdog.yaml")
P = WatchdogParams(timeout=0.3, check_rate=20.0, wall_timeout=0.4)
PERIOD = 1.0 / P.check_rate
DRIVE = (0.1, 0.0, 0.0, 0.0, 0.0, 0.2)


def ticks(wd, t0, t1, period=PERIOD):
    """Outputs of ticks at t0, t0 + period, ... up to t1 (inclusive), with their times."""
    out = []
    n = 0
    while t0 + n * period <= t1 + 1e-9:
        t = t0 + n * period
        out.append((t, wd.tick(t)))
        n += 1
    return out


# -- forwarding and the stale zero --------------------------------------------------------------
def test_a_fresh_command_is_forwarded_at_once_and_unchanged():
    wd = CommandWatchdog(P)
    out = wd.command(10.0, DRIVE)
    assert out.command == DRIVE and out.event is None
    assert wd.counts.forwarded == 1 and wd.counts.zeros == 0


def test_no_command_yet_means_zero_at_every_check():
    """A watchdog just started (or respawned) stops a motor board that kept an old command."""
    wd = CommandWatchdog(P)
    outs = ticks(wd, 0.0, 1.0)
    assert all(o.command == ZERO for _, o in outs)
    assert wd.counts.timeouts == 0 and wd.counts.zeros == len(outs)
    assert wd.age(1.0) == math.inf


def test_ticks_publish_nothing_while_the_command_is_fresh():
    wd = CommandWatchdog(P)
    wd.command(10.0, DRIVE)
    assert [o.command for _, o in ticks(wd, 10.0, 10.29)] == [None] * 6
    assert wd.age(10.25) == pytest.approx(0.25)


def test_stale_command_gives_zero_after_timeout_repeated_at_every_check():
    wd = CommandWatchdog(P)
    wd.command(10.0, DRIVE)
    outs = ticks(wd, 10.0, 11.0)
    first = next(t for t, o in outs if o.command is not None)
    assert 10.0 + P.timeout - 1e-9 <= first <= 10.0 + P.timeout + PERIOD + 1e-9
    after = [o for t, o in outs if t >= first]
    assert all(o.command == ZERO for o in after), "the zero must be repeated while stale"
    assert after[0].event == TIMED_OUT and "no command for" in after[0].message
    assert all(o.event is None for o in after[1:])
    assert wd.counts.timeouts == 1 and wd.counts.zeros == len(after)


def test_a_command_after_the_timeout_is_forwarded_and_ends_the_zeros():
    wd = CommandWatchdog(P)
    wd.command(10.0, DRIVE)
    ticks(wd, 10.0, 11.0)
    assert wd.command(11.02, DRIVE).command == DRIVE
    assert wd.tick(11.05).command is None
    assert wd.tick(11.4).command == ZERO
    assert wd.counts.timeouts == 2


def test_zero_commands_are_forwarded_like_any_other():
    wd = CommandWatchdog(P)
    assert wd.command(1.0, ZERO).command == ZERO
    assert wd.tick(1.1).command is None and wd.counts.zeros == 0


def test_going_stale_after_a_zero_command_is_idle_not_a_timeout():
    """move_base ends a goal with a zero and stops publishing: zero as usual, but no alarm."""
    wd = CommandWatchdog(P)
    wd.command(1.0, DRIVE)
    wd.command(1.1, (-0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    out = wd.tick(1.45)
    assert out.command == ZERO and out.event == WENT_IDLE
    assert (wd.counts.idle, wd.counts.timeouts) == (1, 0)
    wd.command(2.0, DRIVE)
    assert wd.tick(2.35).event == TIMED_OUT
    assert (wd.counts.idle, wd.counts.timeouts) == (1, 1) and wd.last_timeout_time == 2.35


def test_a_ten_hz_sender_never_trips_it():
    """The docking core and move_base (controller_frequency) send at 10 Hz: 3 periods of margin."""
    wd = CommandWatchdog(P)
    published = []
    t_cmd = [1.0 + 0.1 * i for i in range(100)]
    t_tick = [1.0 + PERIOD * i + 0.013 for i in range(200)]
    for t, kind in sorted([(t, "c") for t in t_cmd] + [(t, "t") for t in t_tick]):
        out = wd.command(t, DRIVE) if kind == "c" else wd.tick(t)
        if out.command is not None:
            published.append((t, out.command))
        if t > t_cmd[-1]:
            break
    assert [c for _, c in published] == [DRIVE] * len(t_cmd)
    assert wd.counts.timeouts == 0


def test_a_sender_two_messages_late_does_not_trip_but_three_do():
    wd = CommandWatchdog(P)
    wd.command(0.0, DRIVE)
    assert wd.tick(0.3).command is None           # two 10 Hz messages missing
    wd.command(0.3, DRIVE)
    assert wd.tick(0.6 + 1e-6).command == ZERO    # a little later than three periods


# -- non-finite commands ---------------------------------------------------------------------------
@pytest.mark.parametrize("index, value", [(0, math.nan), (5, math.inf), (1, -math.inf), (3, math.nan)])
def test_a_non_finite_command_is_rejected_by_name_and_stops(index, value):
    wd = CommandWatchdog(P)
    wd.command(1.0, DRIVE)
    bad = list(DRIVE)
    bad[index] = value
    out = wd.command(1.05, bad)
    assert out.command == ZERO and out.event == REJECTED
    assert COMPONENTS[index] in out.message and "1 rejected so far" in out.message
    assert isinstance(wd.last_rejection, NonFiniteCommandError)
    assert wd.last_rejection.component == COMPONENTS[index]
    assert wd.counts.rejected == 1 and wd.counts.forwarded == 1
    assert wd.age(1.1) == math.inf and wd.message_age(1.1) == pytest.approx(0.05)
    # Treated as "stop", not as a late command: zero at every check, at once.
    assert all(o.command == ZERO for _, o in ticks(wd, 1.1, 1.5))
    assert wd.counts.timeouts == 0
    assert wd.command(1.6, DRIVE).command == DRIVE


def test_the_error_names_every_bad_component():
    error = NonFiniteCommandError((math.nan, 0.0, 0.0, 0.0, 0.0, math.inf))
    assert "linear.x=nan" in str(error) and "angular.z=inf" in str(error)
    assert error.component == "linear.x"


def test_a_command_of_the_wrong_length_is_a_bug():
    with pytest.raises(ValueError):
        CommandWatchdog(P).command(0.0, (0.1, 0.2))


# -- time going backwards --------------------------------------------------------------------------
def test_time_going_backwards_forgets_the_last_command():
    """A simulation restarting its clock at 0: the command of t=100 must not count as fresh for
    100 s."""
    wd = CommandWatchdog(P)
    wd.command(100.0, DRIVE)
    out = wd.tick(0.5)
    assert out.command == ZERO and out.event == CLOCK_JUMPED and "went back" in out.message
    assert wd.counts.clock_jumps == 1
    assert wd.tick(0.55).command == ZERO and wd.age(0.55) == math.inf == wd.message_age(0.55)
    assert wd.command(0.6, DRIVE).command == DRIVE
    assert wd.tick(0.65).command is None


def test_a_command_after_a_jump_back_is_forwarded():
    wd = CommandWatchdog(P)
    wd.command(100.0, DRIVE)
    out = wd.command(1.0, DRIVE)
    assert out.command == DRIVE and out.event == CLOCK_JUMPED
    assert wd.tick(1.05).command is None
    assert wd.tick(1.4).command == ZERO


def test_a_jump_forward_is_a_timeout():
    wd = CommandWatchdog(P)
    wd.command(1.0, DRIVE)
    out = wd.tick(50.0)
    assert out.command == ZERO and out.event == TIMED_OUT and wd.counts.clock_jumps == 0


def test_time_must_be_finite():
    with pytest.raises(ValueError):
        CommandWatchdog(P).tick(math.nan)


# -- properties ------------------------------------------------------------------------------------
components = st.floats(allow_nan=True, allow_infinity=True, width=64)
finite = st.floats(min_value=-10.0, max_value=10.0, allow_nan=False)
events = st.lists(
    st.tuples(st.floats(min_value=0.0, max_value=0.6),       # s since the previous event
              st.one_of(st.none(),                            # a tick
                        st.tuples(*[finite] * 6),             # a finite command
                        st.tuples(*[components] * 6))),       # anything
    min_size=1, max_size=60)


def run(wd, sequence, period):
    """Feed a sequence of (delay, command or None for a command-free stretch) with ticks every
    ``period``; (time, input or None, output) for every call in time order."""
    log = []
    t = 0.0
    next_tick = 0.0
    for delay, cmd in sequence:
        t += delay
        while next_tick <= t:
            log.append((next_tick, None, wd.tick(next_tick)))
            next_tick += period
        if cmd is not None:
            log.append((t, cmd, wd.command(t, cmd)))
    end = t + wd.p.timeout + 2 * period
    while next_tick <= end:
        log.append((next_tick, None, wd.tick(next_tick)))
        next_tick += period
    return log


@settings(max_examples=300, deadline=None)
@given(events, st.sampled_from([0.3, 0.25, 0.4]), st.sampled_from([20.0, 50.0, 10.0]))
def test_property_the_motors_get_zero_by_timeout_plus_one_check(sequence, timeout, rate):
    """Whatever arrives: at every moment later than timeout + one check period after the last
    fresh (finite) command, the last command published (what the motor board repeats) is zero;
    every fresh finite command is forwarded at once, unchanged."""
    wd = CommandWatchdog(WatchdogParams(timeout=timeout, check_rate=rate))
    period = 1.0 / rate
    log = run(wd, sequence, period)
    last_fresh = None      # time of the last finite command
    last_out = None        # the last command published: what the motor board executes
    for t, cmd, out in log:
        if cmd is not None and all(math.isfinite(v) for v in cmd):
            assert out.command == tuple(cmd), "a fresh finite command not forwarded unchanged"
            last_fresh = t
        elif cmd is not None:
            assert out.command == ZERO, "a non-finite command not turned into zero"
            last_fresh = None
        if out.command is not None:
            last_out = out.command
        if last_fresh is None or t > last_fresh + timeout + period + 1e-9:
            assert last_out == ZERO, f"{last_out} still commanded at {t}, last fresh {last_fresh}"
            if cmd is None:
                assert out.command == ZERO, f"stale at {t} but the check published nothing"


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(min_value=0.001, max_value=0.3), min_size=1, max_size=80),
       st.floats(min_value=0.0, max_value=0.05))
def test_property_no_zero_between_commands_closer_than_the_timeout(gaps, phase):
    """A live sender (gaps <= timeout) is never interrupted by a zero."""
    wd = CommandWatchdog(P)
    t = 1.0
    wd.command(t, DRIVE)
    next_tick = 1.0 + phase
    for gap in gaps:
        while next_tick < t + gap:
            assert wd.tick(next_tick).command is None
            next_tick += PERIOD
        t += gap
        assert wd.command(t, DRIVE).command == DRIVE
    assert wd.counts.timeouts == 0 and wd.counts.zeros == 0


@given(st.lists(st.floats(min_value=-1e6, max_value=1e6, allow_nan=False), min_size=1, max_size=40))
def test_property_time_in_any_order_never_keeps_an_old_command_alive(times):
    """However time jumps, a tick more than the timeout after the last command, or earlier than
    it, publishes zero."""
    wd = CommandWatchdog(P)
    wd.command(times[0], DRIVE)
    for t in times[1:]:
        out = wd.tick(t)
        if t < times[0] or t > times[0] + P.timeout:
            assert out.command == ZERO
            break


# -- two clocks: ROS time stopped or racing, the wall-clock backstop ------------------------
def clock_ticks(wd, ros0, wall0, wall1, rate, period=PERIOD):
    """Ticks every ``period`` of wall time from wall0 to wall1, ROS time running at ``rate`` x
    wall time from ros0 (0: stopped); (ROS, wall, output) of each."""
    out = []
    n = 0
    while wall0 + n * period <= wall1 + 1e-9:
        wall = wall0 + n * period
        now = ros0 + rate * (wall - wall0)
        out.append((now, wall, wd.tick(now, wall)))
        n += 1
    return out


def first_zero(outs):
    return next((now, wall, o) for now, wall, o in outs if o.command is not None)


def test_ros_time_stopped_a_command_goes_stale_by_wall_time():
    """/use_sim_time true and no /clock: rospy.get_time() stays 0. One non-zero command must not
    stay fresh for ever: zero after wall_timeout of wall time, and repeated."""
    wd = CommandWatchdog(P)
    assert wd.tick(0.0, 100.0).command == ZERO         # no command yet
    assert wd.command(0.0, DRIVE, 100.02).command == DRIVE
    outs = clock_ticks(wd, 0.0, 100.05, 102.5, rate=0.0)
    _, wall, out = first_zero(outs)
    assert 100.02 + P.wall_timeout - 1e-9 <= wall <= 100.02 + P.wall_timeout + PERIOD + 1e-9
    assert wall - 100.02 + PERIOD <= STOP_DEADLINE
    assert out.event == TIMED_OUT and "wall time" in out.message and "wall_timeout" in out.message
    assert all(o.command == ZERO for _, w, o in outs if w >= wall), "the zero must be repeated"
    assert wd.counts.timeouts == 1 and wd.age(0.0) == 0.0 and wd.wall_age(101.0) == pytest.approx(0.98)


def test_ros_time_stopped_a_live_sender_is_not_interrupted():
    """teleop publishing at 10 Hz of wall time while ROS time stands still: forwarded, no zero."""
    wd = CommandWatchdog(P)
    events = sorted([(100.0 + 0.1 * i, "c") for i in range(30)] + [(100.013 + PERIOD * i, "t") for i in range(60)])
    for wall, kind in events:
        out = wd.command(0.0, DRIVE, wall) if kind == "c" else wd.tick(0.0, wall)
        assert out.command == (DRIVE if kind == "c" else None), (wall, kind, out)
    assert wd.counts.timeouts == 0 and wd.counts.zeros == 0


def test_ros_time_racing_ahead_the_ros_rule_binds():
    """A simulation at real_time_factor 4: the ROS-time timeout comes after a quarter of it in wall
    time, long before wall_timeout; the checks come four times as often (CheckPacer)."""
    wd = CommandWatchdog(P)
    wd.command(10.0, DRIVE, 100.0)
    now, wall, out = first_zero(clock_ticks(wd, 10.0, 100.0, 101.0, rate=4.0, period=PERIOD / 4))
    assert 10.0 + P.timeout - 1e-9 <= now <= 10.0 + P.timeout + PERIOD + 1e-9
    assert wall < 100.0 + P.wall_timeout / 2
    assert out.event == TIMED_OUT and "wall" not in out.message and "timeout 0.3 s" in out.message


@pytest.mark.parametrize("rate, zeros", [(1.0, False), (0.3, False), (0.25, False), (0.2, True)])
def test_a_ten_hz_ros_sender_slower_than_real_time(rate, zeros):
    """The docking core sends at 10 Hz of ROS time: at a real time factor below 1 its messages
    come 0.1/rate apart in wall time. wall_timeout 0.4 s lets them through down to a quarter of
    real time; slower than that the wall rule puts zeros between them (fail safe)."""
    wd = CommandWatchdog(P)
    published = []
    events = sorted([(0.1 * i, "c") for i in range(40)] + [(0.007 + PERIOD * rate * i, "t") for i in range(int(80 / rate))])
    for now, kind in events:
        if now > 3.95:
            break
        wall = 100.0 + now / rate
        out = wd.command(now, DRIVE, wall) if kind == "c" else wd.tick(now, wall)
        if out.command is not None:
            published.append(out.command)
    assert (ZERO in published) == zeros
    assert published.count(DRIVE) == 40 if not zeros else published.count(DRIVE) > 30


def test_one_clock_callers_leave_wall_time_out():
    """The lockstep simulation has only simulated time: ``wall`` left out is ``now``, and the
    ROS-time rule (the shorter) is the one that binds, as before the second clock."""
    wd = CommandWatchdog(P)
    wd.command(10.0, DRIVE)
    assert wd.wall_age(10.2) == pytest.approx(0.2) and wd.fresh(10.2) and not wd.fresh(10.31)
    assert wd.tick(10.25).command is None and wd.tick(10.31).event == TIMED_OUT


def test_wall_time_going_back_forgets_the_last_command():
    wd = CommandWatchdog(P)
    wd.command(1.0, DRIVE, 100.0)
    out = wd.tick(1.05, 50.0)
    assert out.command == ZERO and out.event == CLOCK_JUMPED and "wall time went back" in out.message


def test_ros_time_stopped_while_commands_arrive_is_reported_once():
    wd = CommandWatchdog(P)
    wd.tick(0.0, 100.0)
    wd.command(0.0, DRIVE, 100.1)
    outs = clock_ticks(wd, 0.0, 100.15, 103.0, rate=0.0)
    stops = [(wall, o) for _, wall, o in outs if o.clock_event]
    assert len(stops) == 1 and stops[0][1].clock_event == CLOCK_STOPPED
    assert 100.0 + ROS_TIME_STALL - 1e-9 <= stops[0][0] <= 100.0 + ROS_TIME_STALL + PERIOD + 1e-9
    assert "use_sim_time" in stops[0][1].clock_message and "/clock" in stops[0][1].clock_message
    assert wd.ros_time_stalled and wd.counts.clock_stops == 1
    assert wd.ros_time_stopped(103.0) == pytest.approx(3.0)
    # /clock comes: reported once, and a later stop is a new one.
    out = wd.tick(0.02, 103.05)
    assert out.clock_event == CLOCK_RESUMED and not wd.ros_time_stalled and wd.ros_time_stopped(103.05) == 0.0
    assert wd.tick(0.04, 103.1).clock_event is None
    wd.command(0.04, DRIVE, 103.2)
    assert [o.clock_event for _, _, o in clock_ticks(wd, 0.04, 103.25, 105.0, rate=0.0)].count(CLOCK_STOPPED) == 1
    assert wd.counts.clock_stops == 2


def test_ros_time_stopped_with_nobody_commanding_is_not_reported():
    """A paused simulation nobody drives is no problem; nor is ROS time that keeps moving."""
    wd = CommandWatchdog(P)
    assert not any(o.clock_event for _, _, o in clock_ticks(wd, 5.0, 100.0, 103.0, rate=0.0))
    wd.command(5.0, DRIVE, 103.0)      # ROS time moved at the command: not stopped since
    wd = CommandWatchdog(P)
    wd.command(0.0, DRIVE, 100.0)
    assert not any(o.clock_event for _, _, o in clock_ticks(wd, 0.0, 100.0, 105.0, rate=0.25))
    assert wd.counts.clock_stops == 0


def test_a_watchdog_that_was_not_running_itself_does_not_report_ros_time_stopped():
    """SIGSTOP of the watchdog for 3 s: on SIGCONT its queued commands may come before /clock
    does. Its own gap is not ROS time standing still."""
    wd = CommandWatchdog(P)
    for _, _, o in clock_ticks(wd, 10.0, 100.0, 101.0, rate=1.0):
        pass
    wd.command(11.0, DRIVE, 104.0)         # 3 s later, ROS time as it was
    out = wd.tick(11.0, 104.05)
    assert out.clock_event is None and out.command is None and wd.ros_time_stopped(104.05) < 0.1
    wd.command(11.0, DRIVE, 104.1)
    # Still standing still a second later, with the process running: reported.
    events = [o.clock_event for _, _, o in clock_ticks(wd, 11.0, 104.15, 105.5, rate=0.0)]
    assert events.count(CLOCK_STOPPED) == 1


@settings(max_examples=300, deadline=None)
@given(events, st.sampled_from([0.0, 0.1, 0.5, 1.0, 4.0]), st.sampled_from([0.3, 0.25]),
       st.sampled_from([0.4, 0.3, 0.45]))
def test_property_zero_by_wall_timeout_plus_one_check_whatever_ros_time_does(sequence, rate, timeout,
                                                                              wall_timeout):
    """ROS time stopped, slow, real or fast: at every moment later than wall_timeout + one
    check period (of wall time) after the last fresh command, the motors have zero."""
    wd = CommandWatchdog(WatchdogParams(timeout=timeout, wall_timeout=wall_timeout, check_rate=20.0))
    log = []
    wall, next_tick = 0.0, 0.0
    for delay, cmd in list(sequence) + [(wall_timeout + 2 * PERIOD, None)]:
        wall += delay
        while next_tick <= wall:
            log.append((next_tick, None, wd.tick(rate * next_tick, next_tick)))
            next_tick += PERIOD
        if cmd is not None:
            log.append((wall, cmd, wd.command(rate * wall, cmd, wall)))
    last_fresh, last_out = None, None
    for t, cmd, out in log:
        if cmd is not None:
            last_fresh = t if all(math.isfinite(v) for v in cmd) else None
        if out.command is not None:
            last_out = out.command
        if last_fresh is None or t > last_fresh + wall_timeout + PERIOD + 1e-9:
            assert last_out == ZERO, f"{last_out} still commanded at wall {t}, last fresh {last_fresh}"


# -- the check pacing -----------------------------------------------------------------------------
def pace(pacer, rate, wall1, ros0=0.0):
    """Run a pacer with ROS time at ``rate`` x wall time up to wall1; the last wait."""
    wall, wait = 0.0, None
    while wall <= wall1:
        wait = pacer.wait(ros0 + rate * wall, wall)
        wall += wait
    return wait


@pytest.mark.parametrize("rate, wait", [(0.0, PERIOD), (0.5, PERIOD), (1.0, PERIOD), (4.0, PERIOD / 4),
                                        (100.0, PERIOD / CheckPacer.MAX_RATE)])
def test_checks_come_at_check_rate_of_the_faster_clock(rate, wait):
    assert pace(CheckPacer(P.check_rate), rate, 2.0) == pytest.approx(wait, rel=1e-6)


def test_the_pacer_starts_afresh_when_ros_time_goes_back():
    pacer = CheckPacer(P.check_rate)
    pace(pacer, 4.0, 1.0, ros0=50.0)
    assert pacer.rate == pytest.approx(4.0)
    assert pacer.wait(0.0, 1.1) == pytest.approx(PERIOD) and pacer.rate == 1.0


# -- parameters ------------------------------------------------------------------------------------
def test_defaults_keep_the_stop_deadline_and_three_ten_hz_periods():
    p = WatchdogParams()
    assert check_watchdog_params(p) is None
    assert p.timeout + 1.0 / p.check_rate <= STOP_DEADLINE
    assert p.timeout >= 3 * 0.1 - 1e-9      # the docking core and move_base send at 10 Hz


def test_cross_check_names_the_timeout():
    problem = check_watchdog_params(WatchdogParams(timeout=0.5, check_rate=10.0))
    assert problem[0] == "timeout" and "0.6" in problem[1]


def test_the_default_wall_timeout_keeps_the_stop_deadline_and_the_robot_behaviour():
    """Within STOP_DEADLINE with room for the message latency; not shorter than timeout (on a
    robot ROS time is wall time: timeout binds); a 10 Hz sender at a quarter of real time (0.4 s
    of wall time between its messages) not interrupted."""
    p = WatchdogParams()
    assert p.wall_timeout + 1.0 / p.check_rate <= STOP_DEADLINE - 0.04
    assert p.timeout <= p.wall_timeout
    assert 0.1 / 0.25 <= p.wall_timeout + 1e-9


@pytest.mark.parametrize("params, text", [({"wall_timeout": 0.5}, "0.55"),
                                          ({"wall_timeout": 0.46}, "0.51"),
                                          ({"wall_timeout": 0.2}, ">= timeout")])
def test_cross_check_names_the_wall_timeout(params, text):
    problem = check_watchdog_params(WatchdogParams(**params))
    assert problem[0] == "wall_timeout" and text in problem[1]
    assert check_watchdog_params(WatchdogParams(wall_timeout=0.45)) is None


@pytest.mark.parametrize("params, name", [({"timeout": -0.1}, "timeout"), ({"timeout": 0}, "timeout"),
                                          ({"wall_timeout": 0.0}, "wall_timeout"),
                                          ({"wall_timeout": -1.0}, "wall_timeout"),
                                          ({"wall_timeout": "0.4"}, "wall_timeout"),
                                          ({"check_rate": 0.0}, "check_rate"),
                                          ({"check_rate": "fast"}, "check_rate"),
                                          ({"timout": 0.3}, "timout")])
def test_wrong_parameters_are_named(params, name):
    with pytest.raises(ConfigError, match=f"'~/{name}'"):
        dataclass_from_params(WatchdogParams, params, prefix="~/", checks=WATCHDOG_CHECKS)


def test_the_config_file_matches_the_dataclass():
    yaml = pytest.importorskip("yaml")
    with open(CONFIG) as f:
        values = yaml.safe_load(f)
    p = dataclass_from_params(WatchdogParams, values, checks=WATCHDOG_CHECKS)
    assert check_watchdog_params(p) is None
    assert p == WatchdogParams(), "config/cmd_vel_watchdog.yaml and the defaults disagree"


# -- the mux supervisor ------------------------------------------------------------------------

from leela_docking.safety.watchdog import MuxSupervisor  # noqa: E402


def supervisor(release_after=2.0):
    m = MuxSupervisor("/cmd_vel_docking", "/cmd_vel_nav", release_after)
    m.on_selected(0.0, "/cmd_vel_docking")
    return m


def test_silent_docking_input_is_handed_back_after_release_after():
    m = supervisor()
    assert m.check(10.0, 2.0) is None
    assert m.check(10.0, 2.01) == "/cmd_vel_nav" and m.releases == 1


def test_a_release_is_asked_again_only_after_release_after_without_a_switch():
    m = supervisor()
    assert m.check(10.0, 3.0) == "/cmd_vel_nav"
    assert m.check(11.0, 4.0) is None          # asked already
    assert m.check(12.0, 5.0) == "/cmd_vel_nav"  # the mux did not switch: ask again
    m.on_selected(12.5, "/cmd_vel_nav")
    assert m.check(20.0, 100.0) is None and m.releases == 2


def test_other_inputs_and_a_disabled_supervisor_are_left_alone():
    m = supervisor()
    m.on_selected(1.0, "/cmd_vel_nav")         # teleop going quiet is not the core dying
    assert m.check(10.0, 100.0) is None
    assert supervisor(release_after=0.0).check(10.0, math.inf) is None


def test_silence_counts_from_the_selection_too():
    """The core has just taken the mux: the output was quiet for long, but not since then."""
    m = MuxSupervisor("/cmd_vel_docking", "/cmd_vel_nav", 2.0)
    m.on_selected(100.0, "/cmd_vel_docking")
    assert m.check(101.0, math.inf) is None
    assert m.check(102.1, math.inf) == "/cmd_vel_nav"


def test_silence_counts_from_a_selection_announced_again():
    """A new goal's docking core selects the input the mux already selects: topic_tools mux
    announces it again, and that is a new selection, not more of the old silence."""
    m = supervisor()
    m.on_selected(10.0, "/cmd_vel_docking")
    assert m.check(11.0, math.inf) is None
    assert m.check(12.1, math.inf) == "/cmd_vel_nav"


def test_a_hand_back_decided_is_withdrawn_when_a_new_goal_takes_the_mux_meanwhile():
    """The release thread waits for the service before it calls it: a docking goal that
    took the mux in that time must keep it (no spurious MUX_UNAVAILABLE)."""
    m = supervisor()
    assert m.check(10.0, 5.0) == "/cmd_vel_nav"
    assert m.still_due(10.5, 5.5)                  # nothing happened: call
    m.on_selected(10.6, "/cmd_vel_docking")        # take_mux of a new goal
    assert not m.still_due(10.9, 5.9) and m.withdrawn == 1
    m = supervisor()
    assert m.check(10.0, 5.0) == "/cmd_vel_nav"
    assert not m.still_due(10.5, 0.05)             # the core speaks again
    m = supervisor()
    assert m.check(10.0, 5.0) == "/cmd_vel_nav"
    m.on_selected(10.2, "/cmd_vel_nav")            # someone else handed it back already
    assert not m.still_due(10.5, 5.5) and m.withdrawn == 1
    # Withdrawn, then silent again for release_after: asked again.
    m = supervisor()
    m.check(10.0, 5.0)
    m.on_selected(10.6, "/cmd_vel_docking")
    assert not m.still_due(10.9, 5.9)
    assert m.check(12.0, math.inf) is None and m.check(12.7, math.inf) == "/cmd_vel_nav"


def test_with_wall_time_the_silence_must_last_release_after_of_both_clocks():
    """A simulation at 4x real time: 2.4 s of ROS time without a command is 0.6 s of wall time, a
    scheduling stall of a loaded machine, not a dead core; 2.1 s of wall time is."""
    m = MuxSupervisor("/cmd_vel_docking", "/cmd_vel_nav", 2.0)
    m.on_selected(100.0, "/cmd_vel_docking", wall=1000.0)
    assert m.check(110.0, 2.4, wall=1002.5, wall_age=0.6) is None
    assert not m.still_due(110.0, 2.4, wall=1002.5, wall_age=0.6)
    assert m.check(110.0, 8.4, wall=1002.5, wall_age=2.1) == "/cmd_vel_nav"
    assert m.still_due(110.0, 8.4, wall=1002.5, wall_age=2.1)


def test_with_wall_time_silence_also_counts_from_the_selection_by_the_wall_clock():
    m = MuxSupervisor("/cmd_vel_docking", "/cmd_vel_nav", 2.0)
    m.on_selected(100.0, "/cmd_vel_docking", wall=1000.0)
    assert m.check(108.0, math.inf, wall=1001.0, wall_age=math.inf) is None   # 1 s of wall since
    assert m.check(108.0, math.inf, wall=1002.1, wall_age=math.inf) == "/cmd_vel_nav"
