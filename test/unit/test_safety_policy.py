"""lidarSafety's policies (leela_docking.safety.policy): which map -> lidar transform the station
mask uses and what the diagnostics say about it (the warning throttle: test_throttle.py)."""
import pytest

from leela_docking.core.geometry import Transform3D
from leela_docking.safety.policy import MaskTransform, StationMaskStatus, choose_mask_transform

LINK = "map -> laser"
MAX_AGE = 0.2
AT_STAMP = Transform3D.identity()
LATEST = Transform3D.identity().compose(Transform3D.identity())


def found(transform, stamp):
    return lambda: (transform, stamp)


def missing(why):
    def lookup():
        raise LookupError(why)
    return lookup


def refused():
    raise AssertionError("an unstamped scan is never looked up at its stamp")


def choose(scan_stamp, at_stamp, latest, now=100.0):
    return choose_mask_transform(scan_stamp, now, at_stamp, latest, MAX_AGE, LINK)


# -- the transform -------------------------------------------------------------------------------
def test_the_transform_at_the_scans_stamp_comes_first():
    choice = choose(10.0, found(AT_STAMP, 10.0), missing("never asked"))
    assert choice == MaskTransform(AT_STAMP, "at the scan's stamp")


@pytest.mark.parametrize("latest_stamp, age", [(9.85, "0.15"), (10.2, "0.20"), (10.0, "0.00")])
def test_else_the_latest_within_mask_tf_max_age_of_the_scan(latest_stamp, age):
    choice = choose(10.0, missing("extrapolation into the future"), found(LATEST, latest_stamp))
    assert choice.transform is LATEST
    assert choice.how == f"latest, {age} s from the scan"


@pytest.mark.parametrize("latest_stamp", [9.7, 10.25])
def test_a_latest_transform_too_far_from_the_scan_is_none(latest_stamp):
    choice = choose(10.0, missing("extrapolation"), found(LATEST, latest_stamp))
    assert choice.transform is None
    assert choice.how == (f"latest transform {LINK} is {abs(10.0 - latest_stamp):.2f} s from the "
                          f"scan (mask_tf_max_age {MAX_AGE} s)")


def test_no_transform_at_all_names_the_first_lookups_error():
    choice = choose(10.0, missing("frame laser does not exist"), missing("no map either"))
    assert choice == MaskTransform(None, f"no transform {LINK} (frame laser does not exist)")


def test_an_unstamped_scan_takes_the_latest_judged_against_now():
    # tf's time 0 would be its latest transform, of any age: the scan's stamp is not used.
    fresh = choose(0.0, refused, found(LATEST, 99.9), now=100.0)
    assert fresh.transform is LATEST and fresh.how == "latest, 0.10 s from the scan"
    stale = choose(0.0, refused, found(LATEST, 99.0), now=100.0)
    assert stale.transform is None and "is 1.00 s from the scan" in stale.how
    none = choose(0.0, refused, missing("no map"), now=100.0)
    assert none == MaskTransform(None, f"no transform {LINK} (the scan has no stamp)")


# -- what the diagnostics say -------------------------------------------------------------------
def test_the_mask_status_before_any_scan():
    assert StationMaskStatus(True, 5.0).state == "no scan yet"
    assert StationMaskStatus(False, 5.0).state == "off (mask_stations false)"
    assert not StationMaskStatus(True, 5.0).active


def test_the_mask_status_counts_scans_and_logs_on_changes():
    status = StationMaskStatus(True, 5.0)
    on = MaskTransform(AT_STAMP, "at the scan's stamp")
    off = MaskTransform(None, "no transform map -> laser (gone)")
    assert status.note(on, 0.0)                      # came on: worth a line
    assert not status.note(on, 0.1)                  # still on: nothing to say
    assert status.active and status.state == "on: at the scan's stamp"
    status.masked_last = 7
    assert status.note(off, 0.2)                     # off: warned at once ...
    assert not status.note(off, 0.3)                 # ... not again within the period ...
    assert status.note(off, 5.2)                     # ... but after it
    assert not status.active and status.state == "off: no transform map -> laser (gone)"
    assert status.masked_last == 0                   # nothing masked while off
    assert status.note(on, 5.3)                      # back on: worth a line again
    assert (status.masked_scans, status.unmasked_scans) == (3, 3)


def test_the_mask_off_warning_is_throttled_whatever_the_reason():
    status = StationMaskStatus(True, 5.0)
    assert status.note(MaskTransform(None, "latest transform map -> laser is 0.30 s from the scan"), 0.0)
    assert not status.note(MaskTransform(None, "no transform map -> laser (unknown frame)"), 1.0)
