"""The command watchdog between the cmd_vel mux and the motor driver (issue 7).

Leela's motor board, like the simulator's motor model, repeats the last command it got forever,
and nothing downstream of the mux stops on its own: when the docking core, the mux or a client
(move_base, teleop) dies or hangs, the robot would keep its last speed. The watchdog is the last
node before the motors:

- every finite command is forwarded at once and unchanged;
- once the last one is older than ``timeout``, zero is commanded, and repeated at every check
  (``check_rate``) for as long as no fresh command arrives, so a dropped message or a motor
  driver that restarts meanwhile still gets it; a watchdog that has had no command yet (just
  started or respawned) commands zero too. Going stale after a non-zero command is a timeout
  (a sender died or hung mid-motion: counted, the node warns); after a zero command it is the
  normal end of a motion (counted as idle);
- a command with a NaN or infinite component is rejected (``NonFiniteCommandError``, counted)
  and treated as "stop": zero at once and at every check until a finite command arrives;
- time going backwards (a simulation restarting its /clock) forgets the last command, so its
  old time stamp cannot keep it fresh for the length of the jump: zero at once.

A zero therefore reaches the motors at most ``timeout`` + 1/``check_rate`` after the last fresh
command (plus the message latency); ``check_watchdog_params`` keeps that within
``STOP_DEADLINE``. Time is an input (s, ROS time: the simulated clock in simulation); a command
is the six components of a geometry_msgs/Twist, ``COMPONENTS`` in order.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Sequence, Tuple

from .config import at_least, in_range, non_negative, positive

Command = Tuple[float, float, float, float, float, float]
COMPONENTS = ("linear.x", "linear.y", "linear.z", "angular.x", "angular.y", "angular.z")
ZERO: Command = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)

# s, from the last command to the zero at the motors: diff_drive_controller's cmd_vel_timeout
# and twist_mux's input timeouts default to 0.5 s.
STOP_DEADLINE = 0.5

# Output events (``Output.event``): what a call changed, for the node's log.
TIMED_OUT = "timed out"          # the input became stale after a non-zero command: zero from now on
WENT_IDLE = "went idle"          # the input became stale after a zero command (a sender that
                                 #   stopped cleanly, e.g. move_base at its goal): zero, no alarm
REJECTED = "rejected"            # a non-finite command: zero
CLOCK_JUMPED = "clock jumped"    # time went backwards: last command forgotten, zero


class NonFiniteCommandError(ValueError):
    """A command with a NaN or infinite component; the message names the first one."""

    def __init__(self, command: Sequence[float]):
        bad = [(name, value) for name, value in zip(COMPONENTS, command) if not math.isfinite(value)]
        super().__init__("non-finite command " + ", ".join(f"{n}={v!r}" for n, v in bad)
                         + ": commanding zero")
        self.component = bad[0][0] if bad else ""


@dataclass(frozen=True)
class WatchdogParams:
    """Parameters of the cmd_vel_watchdog node. The defaults, with their units, are written to
    config/cmd_vel_watchdog.yaml from here (leela_docking.config_files)."""

    timeout: float = 0.3        # s, a command older than this is stale: zero is commanded
    check_rate: float = 20.0    # Hz, staleness checks; while stale the zero is repeated at this rate
                                #   (a dropped message or a restarted motor driver still gets it)
    warn_throttle: float = 5.0  # s, at most one warning of a kind (timeouts, rejected commands) per
                                #   period
    # A dead or hung docking core keeps the mux on its input and would mask teleop and move_base:
    # when the mux output has been silent this long while it selects release_input, the watchdog
    # selects fallback_input (the core, if it comes back, ends its goal MUX_UNAVAILABLE).
    release_after: float = 2.0  # s of silence on the mux output (the core publishes at 10 Hz while
                                #   it holds the mux); 0 = never
    release_input: str = "cmd_vel_docking"  # the mux input taken over by the docking core
    fallback_input: str = "cmd_vel_nav"     # the mux input handed back to
    mux_service: str = "mux_cmdvel/select"  # topic_tools mux's select service


WATCHDOG_CHECKS = {
    "timeout": positive,
    "release_after": at_least(0, "(0 = never)"),
    "check_rate": in_range(0, 1000, low_open=True, note="Hz"),
    "warn_throttle": non_negative,
}


def check_watchdog_params(p: WatchdogParams) -> Optional[Tuple[str, str]]:
    """Checks across parameters: (name, problem) or None."""
    worst = p.timeout + 1.0 / p.check_rate
    if worst > STOP_DEADLINE + 1e-9:
        return ("timeout", f"timeout + 1/check_rate must be <= {STOP_DEADLINE:g} s (the latest "
                f"zero after the last command), got {p.timeout:g} + {1.0 / p.check_rate:g} = "
                f"{worst:g} s")
    return None


@dataclass
class WatchdogCounts:
    forwarded: int = 0      # finite commands forwarded
    timeouts: int = 0       # times the input went stale after a non-zero command
    idle: int = 0           # times the input went stale after a zero command
    rejected: int = 0       # non-finite commands (NonFiniteCommandError)
    zeros: int = 0          # zero commands the watchdog itself sent
    clock_jumps: int = 0    # time went backwards


@dataclass(frozen=True)
class Output:
    """The result of one call: ``command`` to publish now (None: nothing), and what changed."""

    command: Optional[Command] = None
    event: Optional[str] = None
    message: str = ""


class CommandWatchdog:
    """Forwards fresh commands, commands zero for stale, missing or non-finite ones.

    Call ``command(now, values)`` for every input message and ``tick(now)`` at ``check_rate``;
    publish every ``Output.command`` that is not None, in call order.
    """

    def __init__(self, params: WatchdogParams = WatchdogParams()):
        self.p = params
        self.last_input: Optional[float] = None   # time of the last fresh command; None: none
        self.last_message: Optional[float] = None  # time of the last input, finite or not
        self.moving = False                        # the last fresh command was not zero
        self.latest_time = -math.inf              # latest time seen, to catch it going back
        self.stopped = True                        # commanding zero (stale, rejected, none yet)
        self.counts = WatchdogCounts()
        self.last_rejection: Optional[NonFiniteCommandError] = None
        self.last_rejection_time = -math.inf
        self.last_timeout_time = -math.inf

    # -- state -------------------------------------------------------------------------
    def age(self, now: float) -> float:
        """Seconds since the last fresh command (inf: none since start, a rejection or a jump)."""
        return math.inf if self.last_input is None else max(0.0, now - self.last_input)

    def message_age(self, now: float) -> float:
        """Seconds since the last input message of any kind (inf: none since start or a jump)."""
        return math.inf if self.last_message is None else max(0.0, now - self.last_message)

    def fresh(self, now: float) -> bool:
        return self.last_input is not None and now - self.last_input <= self.p.timeout

    # -- inputs ------------------------------------------------------------------------
    def command(self, now: float, values: Sequence[float]) -> Output:
        """An input command (the six ``COMPONENTS``) received at ``now`` (s)."""
        jump = self._clock(now)
        values = tuple(float(v) for v in values)
        if len(values) != len(COMPONENTS):
            raise ValueError(f"a command has {len(COMPONENTS)} components, got {len(values)}")
        self.last_message = now
        if not all(math.isfinite(v) for v in values):
            error = NonFiniteCommandError(values)
            self.counts.rejected += 1
            self.last_rejection, self.last_rejection_time = error, now
            self.last_input = None
            self.stopped = True
            return self._zero(REJECTED, f"{error} ({self.counts.rejected} rejected so far)")
        self.last_input = now
        self.moving = values != ZERO
        self.stopped = False
        self.counts.forwarded += 1
        return Output(values, jump.event, jump.message)

    def tick(self, now: float) -> Output:
        """A periodic check at ``now`` (s): zero while stale, else nothing."""
        jump = self._clock(now)
        if jump.event:
            return self._zero(jump.event, jump.message)
        if self.fresh(now):
            return Output()
        if not self.stopped:
            self.stopped = True
            age = now - self.last_input
            if not self.moving:
                self.counts.idle += 1
                return self._zero(WENT_IDLE, f"no command for {age:.2f} s after a zero command")
            self.counts.timeouts += 1
            self.last_timeout_time = now
            return self._zero(TIMED_OUT, f"no command for {age:.2f} s after a non-zero one (timeout "
                                         f"{self.p.timeout:g} s): commanding zero "
                                         f"({self.counts.timeouts} timeouts so far)")
        return self._zero()

    # -- helpers -----------------------------------------------------------------------
    def _zero(self, event: Optional[str] = None, message: str = "") -> Output:
        self.counts.zeros += 1
        return Output(ZERO, event, message)

    def _clock(self, now: float) -> Output:
        """Note ``now``; when time went backwards, forget the last command (stale from now on)."""
        if not math.isfinite(now):
            raise ValueError(f"time must be finite, got {now!r}")
        if now < self.latest_time:
            back = self.latest_time - now
            self.counts.clock_jumps += 1
            self.latest_time = now
            self.last_input = self.last_message = None
            self.stopped = True
            return Output(None, CLOCK_JUMPED, f"time went back {back:.3f} s (from "
                          f"{now + back:.3f} to {now:.3f} s): last command forgotten, commanding zero")
        self.latest_time = now
        return Output()


class MuxSupervisor:
    """Hands the mux back to ``fallback_input`` when the input it selects has gone silent.

    The docking core publishes on its mux input at its control rate for as long as it holds the
    mux (zeros when standing still), so a mux output silent for ``release_after`` while that
    input is selected means the core died or hung: the watchdog has stopped the robot, and now
    the mux is handed back so the live inputs (teleop, move_base) work again. A core that
    resumes sees the switch and ends its goal MUX_UNAVAILABLE. Time is an input (s).
    """

    def __init__(self, release_input: str, fallback_input: str, release_after: float):
        self.release_input, self.fallback_input = release_input, fallback_input
        self.release_after = release_after
        self.selected = ""                         # the mux's input as it last announced it
        self.selected_at = -math.inf               # when it announced it
        self.requested_at: Optional[float] = None   # when we last asked for the fallback
        self.releases = 0                           # times we asked

    def on_selected(self, now: float, topic: str) -> None:
        if topic != self.selected:
            self.requested_at = None
            self.selected_at = now
        self.selected = topic

    def check(self, now: float, command_age: float) -> Optional[str]:
        """The input to select now (the fallback), or None. ``command_age``: s since the last
        command on the mux output (inf: none). Silence counts from the later of that command
        and the selection: a core that has just taken the mux has not published yet."""
        if self.release_after <= 0 or self.selected != self.release_input:
            return None
        if min(command_age, now - self.selected_at) <= self.release_after:
            return None
        if self.requested_at is not None and now - self.requested_at < self.release_after:
            return None  # asked already; ask again only if the mux did not switch meanwhile
        self.requested_at = now
        self.releases += 1
        return self.fallback_input
