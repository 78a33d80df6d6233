"""camera.activity: when nodes/marker_detector searches its frames (time passed in)."""
import dataclasses
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from leela_docking.camera.activity import (ABORTED, ACTIVE, DETECT_MODES, DETECTION_ACTIVITY_CHECKS, LOST,
                                           PENDING, PREEMPTED, PREEMPTING, RECALLED, RECALLING, REJECTED,
                                           SUCCEEDED, DetectionActivity, DetectionActivityParams)
from leela_docking.core.config import dataclass_from_params
from leela_docking.core.errors import ConfigError

HOLD, TIMEOUT = 5.0, 2.0
TERMINAL = (PREEMPTED, SUCCEEDED, ABORTED, REJECTED, RECALLED, LOST, RECALLING)


def activity(**changes) -> DetectionActivity:
    params = dataclasses.replace(DetectionActivityParams(hold_time=HOLD, status_timeout=TIMEOUT), **changes)
    return DetectionActivity(params, "/leela2/leela_docking/status", "/leela2/leela_docking/goal")


def statuses(a: DetectionActivity, t0: float, t1: float, codes, period: float = 0.2) -> float:
    """actionlib's 5 Hz status from t0 to t1 (inclusive); returns the last time sent."""
    t = t0
    while t <= t1 + 1e-9:
        a.on_status(t, codes)
        last = t
        t = round(t + period, 6)
    return last


# -- the parameters ----------------------------------------------------------------------------
def test_the_default_is_while_docking_on_the_core_s_relative_action():
    p = DetectionActivityParams()
    assert p.detect == "while_docking"
    assert p.docking_action == "leela_docking"     # relative: /leela2/leela_docking under a namespace
    assert p.hold_time > 0 and p.status_timeout >= 5 * 0.2   # several of actionlib's 5 Hz periods


@pytest.mark.parametrize("name, value", [("detect", "sometimes"), ("hold_time", -1.0),
                                         ("status_timeout", 0.0), ("docking_action", " ")])
def test_bad_parameters_are_refused_by_name(name, value):
    with pytest.raises(ConfigError, match=name):
        dataclass_from_params(DetectionActivityParams, {name: value}, "~", DETECTION_ACTIVITY_CHECKS)
    assert set(DETECT_MODES) == {"always", "while_docking"}


# -- the modes ---------------------------------------------------------------------------------
def test_always_searches_every_frame_whatever_the_inputs():
    a = activity(detect="always")
    for t in (0.0, 1.0, 100.0):
        assert a.decide(t) == (True, "mode always")
    a.set_forced(2.0, False)
    a.on_status(3.0, [SUCCEEDED])
    assert all(a.frame(t).process for t in (4.0, 50.0, 1000.0))
    assert a.skipped == 0 and a.fresh_starts == 0


def test_idle_without_any_status_and_says_why():
    a = activity()
    d = a.decide(10.0)
    assert not d.enabled
    assert d.reason.startswith("idle: no docking goal active (mode while_docking")
    assert "/leela2/leela_docking/status" in d.reason
    assert a.status_age(10.0) == math.inf


def test_idle_with_a_live_status_and_no_goal():
    a = activity()
    statuses(a, 0.0, 10.0, [])
    assert a.decide(10.1) == (False, "idle: no docking goal active (mode while_docking)")


@pytest.mark.parametrize("code, name", [(ACTIVE, "ACTIVE"), (PREEMPTING, "PREEMPTING"), (PENDING, "PENDING")])
def test_a_goal_that_needs_frames_enables(code, name):
    a = activity()
    a.on_status(1.0, [SUCCEEDED, code])    # finished goals stay listed a few seconds beside it
    d = a.decide(1.1)
    assert d.enabled and d.reason == f"docking goal {name}"


def test_active_wins_over_the_others_in_one_status():
    a = activity()
    a.on_status(1.0, [PENDING, PREEMPTING, ACTIVE])
    assert a.decide(1.0).reason == "docking goal ACTIVE"


@pytest.mark.parametrize("code", TERMINAL)
def test_finished_goals_alone_do_not_enable(code):
    a = activity()
    a.on_status(1.0, [code])
    assert not a.decide(1.0).enabled


# -- the hold after a goal ---------------------------------------------------------------------
def test_it_holds_hold_time_after_the_last_goal_then_idles():
    a = activity()
    last = statuses(a, 0.0, 20.0, [ACTIVE])
    t, seen = last, []
    while t < last + HOLD + 1.0:             # the core lives on (5 Hz), no goal; frames at 14 Hz
        t = round(t + 0.2, 6)
        a.on_status(t, [SUCCEEDED])
        seen.append((t, a.frame(t + 0.01)))
    on = [t for t, v in seen if v.process]
    off = [t for t, v in seen if not v.process]
    assert on and off and max(on) < min(off)
    assert max(on) + 0.01 <= last + HOLD < min(off) + 0.01
    assert a.skipped == len(off) and a.clock_steps == 0


def test_the_hold_says_how_long_it_still_holds():
    a = activity()
    a.on_status(10.0, [ACTIVE])
    a.on_status(10.2, [SUCCEEDED])
    d = a.decide(10.2 + 1.0)                 # within status_timeout of the last status
    assert d == (True, "holding 3.8 s more after the last docking goal (hold_time 5 s)")
    a.on_status(14.8, [SUCCEEDED])
    assert a.decide(15.0).enabled            # the boundary counts in
    d = a.decide(15.05)
    assert d == (False, "idle: no docking goal active (mode while_docking)")


def test_a_next_goal_within_the_hold_sees_no_gap():
    a = activity()
    t, frames = 0.0, []
    while t < 70.0:                          # a goal, 3 s without one (a retry), another goal
        codes = [ACTIVE] if t < 30.0 or t >= 33.0 else [SUCCEEDED]
        a.on_status(t, codes)
        frames += [a.frame(t + k / 14.0) for k in range(3)]
        t = round(t + 0.2, 6)
    assert all(v.process for v in frames)
    assert a.skipped == 0 and a.fresh_starts == 0


def test_hold_time_zero_idles_at_the_first_status_without_a_goal():
    a = activity(hold_time=0.0)
    a.on_status(1.0, [ACTIVE])
    assert a.decide(1.0).enabled
    a.on_status(1.2, [SUCCEEDED])
    assert not a.decide(1.2).enabled


# -- a silent status topic (the core dead or hung) ---------------------------------------------
def test_a_silent_status_topic_disables_after_status_timeout_even_mid_goal():
    a = activity(hold_time=30.0)             # a hold longer than the timeout does not keep it on
    last = statuses(a, 0.0, 5.0, [ACTIVE])
    assert a.decide(last + TIMEOUT).enabled
    d = a.decide(last + TIMEOUT + 0.01)
    assert not d.enabled
    assert d.reason == ("idle: /leela2/leela_docking/status silent for 2.0 s (status_timeout 2 s: "
                        "docking core gone?)")


def test_the_status_coming_back_enables_again():
    a = activity()
    last = statuses(a, 0.0, 5.0, [ACTIVE])
    assert not a.decide(last + 10.0).enabled
    a.on_status(last + 10.0, [ACTIVE])       # the core respawned and runs a goal
    assert a.decide(last + 10.0).enabled


# -- the goal topic: at once -------------------------------------------------------------------
def test_a_goal_message_enables_at_once_before_any_status():
    a = activity()
    assert not a.frame(9.9).process
    a.on_goal(10.0)
    v = a.frame(10.0)
    assert v.process and v.reason.startswith("docking goal sent 0.0 s ago on /leela2/leela_docking/goal")
    assert v.fresh_start
    assert a.decide(10.0 + HOLD).enabled
    assert not a.decide(10.0 + HOLD + 0.01).enabled


def test_a_goal_message_counts_even_with_the_status_silent():
    a = activity()
    statuses(a, 0.0, 1.0, [])
    a.on_goal(50.0)                          # the status stream stale: still on, for hold_time
    assert a.decide(50.5).enabled
    assert not a.decide(50.0 + HOLD + 0.1).enabled


def test_a_goal_the_server_rejects_ends_with_the_hold():
    a = activity()
    statuses(a, 0.0, 10.0, [])
    a.on_goal(10.05)
    statuses(a, 10.2, 30.0, [REJECTED])
    assert a.decide(10.05 + HOLD).enabled
    assert not a.decide(10.05 + HOLD + 0.1).enabled


def test_status_then_goal_order_does_not_matter_at_a_goal_start():
    """The server's status may say "no goal" just after the goal went out: the goal decides."""
    a = activity()
    statuses(a, 0.0, 10.0, [SUCCEEDED])
    a.on_goal(10.1)
    a.on_status(10.15, [SUCCEEDED])          # published before the server took the goal
    assert a.decide(10.15).enabled
    a.on_status(10.3, [ACTIVE, SUCCEEDED])
    assert a.decide(10.3).reason == "docking goal ACTIVE"


# -- enable_detections -------------------------------------------------------------------------
def test_enable_detections_forces_on_then_off_is_automatic():
    a = activity()
    statuses(a, 0.0, 2.0, [])
    d = a.set_forced(2.1, True)
    assert d.enabled and d.reason.startswith("enable_detections on")
    assert a.decide(1000.0).enabled          # whatever the status (even silent)
    d = a.set_forced(1000.0, False)
    assert not d.enabled and d.reason.startswith("idle:")


def test_enable_detections_off_never_blinds_a_goal():
    a = activity()
    a.set_forced(0.0, True)
    a.on_status(1.0, [ACTIVE])
    d = a.set_forced(1.1, False)
    assert d == (True, "docking goal ACTIVE")


def test_enable_detections_changes_nothing_in_mode_always():
    a = activity(detect="always")
    assert a.set_forced(1.0, False) == (True, "mode always")
    assert a.set_forced(2.0, True) == (True, "mode always")


# -- frames: counted, and a fresh start after idle ones ----------------------------------------
def test_frames_are_counted_and_the_first_after_idle_starts_afresh():
    a = activity()
    first = a.frame(0.0)
    assert not first.process and not first.fresh_start
    for k in range(1, 10):
        assert not a.frame(k / 14.0).process
    assert a.skipped == 10
    a.on_status(1.0, [ACTIVE])
    verdicts = [a.frame(1.0 + k / 14.0) for k in range(5)]
    assert [v.process for v in verdicts] == [True] * 5
    assert [v.fresh_start for v in verdicts] == [True, False, False, False, False]
    assert a.fresh_starts == 1 and a.skipped == 10


def test_the_very_first_frame_searched_is_no_fresh_start():
    """Nothing was tracked yet: the detector starts empty anyway (no reset needed)."""
    a = activity()
    a.on_status(0.0, [ACTIVE])
    assert a.frame(0.0) == (True, "docking goal ACTIVE", False)


def test_each_pause_gives_one_fresh_start():
    a = activity(hold_time=1.0)
    t = 0.0
    for goal in range(3):
        statuses(a, t, t + 5.0, [ACTIVE])
        assert a.frame(t + 5.0).process
        assert not a.frame(t + 8.0).process      # after status_timeout + the hold: the core stopped
        t += 20.0
    assert a.fresh_starts == 2


# -- the clock stepping back -------------------------------------------------------------------
def test_a_clock_step_back_keeps_a_running_goal_searched():
    a = activity()
    statuses(a, 100.0, 110.0, [ACTIVE])
    assert a.decide(5.0).enabled              # a simulation restarted: stored times moved to now
    assert a.clock_steps == 1
    statuses(a, 5.2, 8.0, [ACTIVE])           # its statuses go on in the new time
    assert a.decide(8.1).reason == "docking goal ACTIVE"
    assert a.clock_steps == 1


def test_after_a_step_back_silence_and_the_hold_count_from_the_step():
    a = activity()
    statuses(a, 100.0, 110.0, [ACTIVE])
    assert a.decide(5.0).enabled
    assert a.decide(5.0 + TIMEOUT).enabled
    assert not a.decide(5.0 + TIMEOUT + 0.01).enabled     # not until 110 s: silent after the step


def test_a_goal_before_a_step_back_holds_hold_time_from_the_step():
    a = activity()
    a.on_goal(500.0)
    assert a.decide(3.0).enabled
    assert a.decide(3.0 + HOLD).enabled
    assert not a.decide(3.0 + HOLD + 0.01).enabled


def test_a_step_back_while_idle_stays_idle():
    a = activity()
    statuses(a, 100.0, 110.0, [SUCCEEDED])
    assert not a.frame(200.0).process         # silent for 90 s
    assert not a.frame(50.0).process          # back: the stale status is "just arrived", no goal
    assert a.clock_steps == 1


# -- properties over random input sequences ----------------------------------------------------
EVENT = st.tuples(st.sampled_from(["status", "goal", "frame", "force", "release"]),
                  st.floats(0.0, 3.0), st.lists(st.integers(0, 9), max_size=3))


@settings(max_examples=200, deadline=None)
@given(st.lists(EVENT, max_size=40), st.floats(0.0, 10.0), st.floats(0.01, 10.0))
def test_properties_of_any_sequence(events, hold, timeout):
    """A fresh status listing a goal that needs frames always enables; with nothing at all for
    longer than the hold and the timeout, and not forced, it is always idle."""
    a = activity(hold_time=hold, status_timeout=timeout)
    t = 0.0
    for kind, dt, codes in events:
        t += dt
        if kind == "status":
            a.on_status(t, codes)
            if set(codes) & {ACTIVE, PREEMPTING, PENDING}:
                assert a.decide(t).enabled
        elif kind == "goal":
            a.on_goal(t)
            assert a.decide(t).enabled
        elif kind == "frame":
            v = a.frame(t)
            assert v.process == a.decide(t).enabled
        else:
            a.set_forced(t, kind == "force")
    quiet = t + max(hold, timeout) + 0.01
    d = a.decide(quiet)
    assert d.enabled == a.forced
    if not d.enabled:
        assert d.reason.startswith("idle: ")


# -- the image subscription (unsubscribe_idle) -------------------------------------------------
def test_idle_drops_the_image_subscription_by_default():
    a = activity()
    assert DetectionActivityParams().unsubscribe_idle
    assert not a.wants_images(0.0)
    a.on_goal(1.0)
    assert a.wants_images(1.0)               # at once, in the goal's own callback
    assert not a.wants_images(1.0 + HOLD + 0.01)


def test_the_subscription_stays_without_unsubscribe_idle_and_in_mode_always():
    assert activity(unsubscribe_idle=False).wants_images(0.0)
    assert activity(detect="always").wants_images(0.0)


def test_an_idle_time_without_any_frame_still_starts_the_next_search_afresh():
    """Unsubscribed, no frame arrives while idle: the idle moment the node observed counts."""
    a = activity()
    a.on_status(0.0, [ACTIVE])
    assert a.frame(0.1).process
    a.on_status(0.2, [ACTIVE])
    assert a.frame(0.3) == (True, "docking goal ACTIVE", False)
    a.on_status(0.4, [SUCCEEDED])
    assert not a.wants_images(0.4 + HOLD + 0.1)          # the node's timer: idle, unsubscribed
    a.on_status(0.4 + HOLD + 0.2, [ACTIVE])
    v = a.frame(0.4 + HOLD + 0.3)
    assert v.process and v.fresh_start and a.skipped == 0
