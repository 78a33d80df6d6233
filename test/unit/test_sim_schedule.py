"""The simulations' sampling schedule and their pacing against the wall clock."""
import pytest

from leela_docking.sim.schedule import Periodic, RealTimePacer


def due_steps(rate, steps=20, dt=0.02, phase=0.0):
    clock = Periodic(rate, phase)
    return [k for k in range(1, steps + 1) if clock.due(k * dt)]


def test_a_rate_of_the_step_is_due_every_step_and_a_fifth_of_it_every_fifth():
    assert due_steps(50.0) == list(range(1, 21))
    assert due_steps(10.0) == [1, 5, 10, 15, 20]     # first at once, then on the 0.1 s marks


def test_rate_zero_is_never_due():
    assert due_steps(0.0) == []


def test_far_behind_it_skips_instead_of_bursting():
    clock = Periodic(10.0)
    assert clock.due(0.0)
    assert clock.due(1.0)              # ten periods late: one sample ...
    assert not clock.due(1.02)         # ... and the next one a period later, not nine at once
    assert clock.due(1.1)


class FakeWall:
    def __init__(self):
        self.t = 0.0
        self.slept = []

    def clock(self):
        return self.t

    def sleep(self, s):
        self.slept.append(s)
        self.t += s


def test_the_pacer_holds_the_real_time_factor():
    wall = FakeWall()
    pacer = RealTimePacer(0.02, 4.0, clock=wall.clock, sleep=wall.sleep)
    for _ in range(100):
        wall.t += 0.001                # the step itself takes 1 ms of wall time
        pacer.wait()
    assert wall.t == pytest.approx(100 * 0.02 / 4.0)
    assert pacer.lagged == 0


def test_after_a_stall_the_pacer_slows_down_instead_of_bursting():
    """A 1 s stall at factor 4 would be 4 s of simulated time at full speed; the pacer catches
    up at most max_catch_up (0.1 s sim, 5 steps) and then runs on at the factor again."""
    wall = FakeWall()
    pacer = RealTimePacer(0.02, 4.0, max_catch_up=0.1, clock=wall.clock, sleep=wall.sleep)
    pacer.wait()
    wall.t += 1.0                      # the machine was busy
    wall.slept.clear()
    pacer.wait()
    assert pacer.lagged == 1 and wall.slept == []
    for _ in range(3):
        pacer.wait()
    assert len(wall.slept) == 3 and all(s == pytest.approx(0.005) for s in wall.slept)


def test_a_small_lag_is_caught_up_without_counting():
    wall = FakeWall()
    pacer = RealTimePacer(0.02, 4.0, max_catch_up=0.1, clock=wall.clock, sleep=wall.sleep)
    wall.t += 0.012                    # 0.048 s of sim time behind: less than max_catch_up
    pacer.wait()
    pacer.wait()
    pacer.wait()
    assert pacer.lagged == 0 and wall.t == pytest.approx(0.015)


def test_bad_pacer_parameters_are_named():
    with pytest.raises(ValueError, match="real_time_factor > 0"):
        RealTimePacer(0.02, 0.0)
