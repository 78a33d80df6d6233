"""RosClockMonitor: ROS time that stops is noticed on the wall clock."""
import pytest

from leela_docking.core.clock import RosClockMonitor


def test_advancing_ros_time_is_never_stopped():
    m = RosClockMonitor(1.0, wall_now=0.0)
    for k in range(100):
        assert m.update(0.05 * k, 0.1 * k) == ""      # half real time: still advancing


def test_ros_time_standing_still_is_stopped_after_the_timeout():
    m = RosClockMonitor(1.0, wall_now=0.0)
    for k in range(20):
        assert m.update(5.0 + 0.05 * k, 0.05 * k) == ""
    for k in range(20, 39):                            # the simulator hung at 5.95 s
        assert m.update(5.95, 0.05 * k) == ""
    assert m.update(5.95, 1.95) == ""
    problem = m.update(5.95, 2.05)
    assert "not advanced for 1.1 s" in problem and "/clock" in problem
    assert m.update(6.0, 2.1) == "" and m.stalls == 1  # it moves again


def test_no_clock_at_all_is_stopped_after_the_first_clock_timeout():
    """use_sim_time true and ROS time still 0: a /clock subscription still connecting at
    start-up, for up to first_clock_timeout; then no /clock at all."""
    m = RosClockMonitor(1.0, wall_now=0.0, first_clock_timeout=5.0)
    for k in range(100):
        assert m.update(0.0, 0.05 * k) == ""
    assert m.update(0.0, 5.0) == ""
    assert "not advanced for 5.1 s" in m.update(0.0, 5.1)


def test_a_clock_going_back_is_not_a_stall():
    m = RosClockMonitor(1.0, wall_now=0.0)
    m.update(100.0, 0.0)
    assert m.update(5.0, 0.2) == "" and m.update(5.0, 0.4) == ""


def test_the_timeout_must_be_positive():
    with pytest.raises(ValueError):
        RosClockMonitor(0.0)


def test_a_gap_in_the_monitors_own_updates_is_not_a_stall():
    """The watching process was stopped (SIGSTOP) for 3.5 s: the /clock it missed is not read
    yet at its first look after, which must not count as ROS time stopped."""
    m = RosClockMonitor(1.0, wall_now=0.0)
    for k in range(10):
        assert m.update(0.05 * k, 0.05 * k) == ""
    assert m.update(0.45, 3.95) == ""          # first look after the gap: the old ROS time
    assert m.update(0.45, 4.0) == ""
    assert m.update(4.0, 4.05) == ""           # /clock caught up
    for k in range(30):                        # ... and a real stop is still found afterwards
        problem = m.update(4.0, 4.1 + 0.05 * k)
    assert "not advanced" in problem
