"""lidarSafety's policies around ``safety.LidarSafetyCore``, tf lookups and time passed in.

The station mask's transform (``choose_mask_transform``): tf ``map -> lidar`` at the scan's
stamp, else the latest one if at most ``mask_tf_max_age`` from it, else none (nothing is masked:
more obstacles, never fewer), always with the reason; what the diagnostics say about the mask
(``StationMaskStatus``, its warning repeated at most once a period: ``throttle.WarningThrottle``).
No rospy here.
"""
from __future__ import annotations

from typing import Callable, NamedTuple, Optional, Tuple

from ..core.geometry import Transform3D
from ..core.throttle import WarningThrottle

# One tf lookup of map_T_lidar: the transform and its stamp (s); LookupError (why) without one.
Lookup = Callable[[], Tuple[Transform3D, float]]


class MaskTransform(NamedTuple):
    """map_T_lidar for the station mask (None: nothing masked), and how it was found or why
    there is none."""

    transform: Optional[Transform3D]
    how: str


def choose_mask_transform(scan_stamp: float, now: float, at_stamp: Lookup, latest: Lookup,
                          max_age: float, link: str) -> MaskTransform:
    """The station mask's map_T_lidar for a scan stamped ``scan_stamp`` (s) at ``now`` (s):
    ``at_stamp()``, else ``latest()`` if its stamp is at most ``max_age`` (s) from the scan's
    (from ``now`` for an unstamped scan, 0, which is never looked up at its stamp: tf's time 0
    is its latest, of any age). ``link`` names the transform in the reasons ("map -> laser")."""
    if scan_stamp == 0.0:
        missing = "the scan has no stamp"
    else:
        try:
            return MaskTransform(at_stamp()[0], "at the scan's stamp")
        except LookupError as error:
            missing = str(error)
    try:
        transform, stamp = latest()
    except LookupError:
        return MaskTransform(None, f"no transform {link} ({missing})")
    age = abs((scan_stamp if scan_stamp != 0.0 else now) - stamp)
    if age > max_age:
        return MaskTransform(None, f"latest transform {link} is {age:.2f} s from the scan "
                                   f"(mask_tf_max_age {max_age} s)")
    return MaskTransform(transform, f"latest, {age:.2f} s from the scan")


class StationMaskStatus:
    """The station mask as the diagnostics report it, scan by scan; ``warn_period`` (s) between
    repeats of the warning that it is off."""

    def __init__(self, mask_stations: bool, warn_period: float):
        self.active = False
        self.state = "no scan yet" if mask_stations else "off (mask_stations false)"
        self.masked_last = 0          # returns masked in the last scan
        self.masked_scans = 0         # scans with the mask applied
        self.unmasked_scans = 0       # scans without (no usable map transform)
        self._warnings = WarningThrottle(warn_period)

    def note(self, choice: MaskTransform, now: float) -> bool:
        """Count one scan's ``choice`` at ``now`` (s); True when worth a log line: the mask has
        just come on, or it is off and its warning is due."""
        if choice.transform is None:
            self.active, self.state, self.masked_last = False, "off: " + choice.how, 0
            self.unmasked_scans += 1
            return self._warnings.due("off", now)
        came_on = not self.active
        self.active, self.state = True, "on: " + choice.how
        self.masked_scans += 1
        return came_on
