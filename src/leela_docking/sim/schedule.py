"""When a simulation samples its sensors and how it keeps pace with the wall clock.

Both simulations use these: the lockstep world (sim/lockstep.py) and leela_simulator, so a
sensor's schedule is the same in both, and no simulation ever runs faster than it was asked to.
"""
from __future__ import annotations

import math
import time
from typing import Callable


class Periodic:
    """A sensor's sampling schedule on the simulated clock: first sample at ``phase``, then every
    1/rate s (rate <= 0: never). More than a period behind, it skips instead of bursting."""

    def __init__(self, rate: float, phase: float = 0.0):
        self.period = 1.0 / rate if rate > 0 else math.inf
        self.next = phase if rate > 0 else math.inf

    def due(self, now: float) -> bool:
        # A tiny slack so that float sums of the step do not skip a period.
        if now + 1e-9 < self.next:
            return False
        self.next += self.period
        if self.next <= now:
            self.next = now + self.period
        return True


class RealTimePacer:
    """Holds a simulation at ``real_time_factor`` simulated seconds per wall second: ``wait``
    after each step sleeps until the step's wall time is due.

    A simulation that fell behind (a busy machine) catches up by at most ``max_catch_up``
    simulated seconds at full speed, then goes on from where it is, slower than asked. It never
    bursts further: every subscriber would have to read a burst at many times the real-time
    factor, and a stalled subscriber thread would then miss its inputs' freshness limits by the
    burst's length (odometry_timeout 1 s is only 0.25 s of wall time at factor 4).
    ``lagged`` counts how often it gave up the lost time.
    """

    def __init__(self, sim_step: float, real_time_factor: float, max_catch_up: float = 0.1,
                 clock: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep):
        if not (sim_step > 0 and real_time_factor > 0 and max_catch_up >= 0):
            raise ValueError(f"RealTimePacer needs sim_step > 0, real_time_factor > 0 and "
                             f"max_catch_up >= 0 (got {sim_step}, {real_time_factor}, {max_catch_up})")
        self.wall_step = sim_step / real_time_factor
        self.max_lag = max_catch_up / real_time_factor    # wall s
        self._clock, self._sleep = clock, sleep
        self._due = clock()
        self.lagged = 0

    def wait(self) -> None:
        """Call after each step: sleeps until the next step is due, or notes the lag."""
        self._due += self.wall_step
        delay = self._due - self._clock()
        if delay > 0.0:
            self._sleep(delay)
        elif delay < -self.max_lag:
            self._due = self._clock()
            self.lagged += 1
