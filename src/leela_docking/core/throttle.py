"""How often a warning repeats (``WarningThrottle``), time passed in: for any node that logs the
same problem every scan or frame. No rospy here."""
from __future__ import annotations

import math
import re
from typing import Dict

_NUMBER = re.compile(r"-?[0-9][0-9.e+-]*")


class WarningThrottle:
    """At most one warning of each kind per ``period`` (s), time passed in. A kind is the text
    with its numbers left out, so one kind cannot hide another and changing numbers do not
    make a new kind. A clock gone back (a simulation restarted) starts afresh."""

    def __init__(self, period: float):
        self.period = period
        self._last: Dict[str, float] = {}

    def due(self, text: str, now: float) -> bool:
        """Should a warning ``text`` be logged at ``now``? (If so, it counts as logged.)"""
        kind = _NUMBER.sub("#", text)
        last = self._last.get(kind, -math.inf)
        if last <= now < last + self.period:
            return False
        self._last[kind] = now
        return True
