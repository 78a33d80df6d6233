"""Waiting on the wall clock in the integration tests that have no simulated world (or wait for
messages about things that already happened): a limit for what never comes, not a measurement."""
import time

import rospy


def wait_until(predicate, what: str, timeout: float, period: float = 0.02) -> None:
    """Poll ``predicate`` until it is true; AssertionError naming ``what`` after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not rospy.is_shutdown():
        if predicate():
            return
        time.sleep(period)
    raise AssertionError(f"timed out waiting for {what}")
