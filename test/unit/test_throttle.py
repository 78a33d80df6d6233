"""How often a warning repeats (leela_docking.core.throttle.WarningThrottle), time passed in."""
from leela_docking.core.throttle import WarningThrottle


def test_one_warning_per_kind_and_period():
    throttle = WarningThrottle(5.0)
    assert throttle.due("scan has 300 beams but ... imply 361.0", 0.0)
    assert not throttle.due("scan has 299 beams but ... imply 360.0", 4.9)   # same kind
    assert throttle.due("scan has zero beams", 4.9)                           # another kind
    assert throttle.due("scan has 300 beams but ... imply 361.0", 5.0)       # the period is over
    assert not throttle.due("scan has 300 beams but ... imply 361.0", 9.9)


def test_numbers_of_every_form_are_left_out_of_the_kind():
    throttle = WarningThrottle(5.0)
    assert throttle.due("range_min -1.5 / range_max 1e+3 inconsistent", 0.0)
    assert not throttle.due("range_min 0.15 / range_max 12.0 inconsistent", 1.0)
    assert not throttle.due("range_min -2 / range_max 3.5e-2 inconsistent", 2.0)


def test_a_clock_gone_back_starts_afresh():
    throttle = WarningThrottle(5.0)
    assert throttle.due("station mask off", 100.0)
    assert not throttle.due("station mask off", 101.0)
    assert throttle.due("station mask off", 1.0)     # the simulation restarted its clock
    assert not throttle.due("station mask off", 2.0)
