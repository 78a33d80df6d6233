"""The command watchdog between the cmd_vel mux and the motor driver: whatever dies upstream, the motors get a zero.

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

Two clocks: every call gets ROS time ``now`` (the simulated clock in simulation) and
monotonic wall time ``wall`` (time.monotonic()), and a command is fresh only while it is fresh
on both: not older than ``timeout`` of ROS time, nor than ``wall_timeout`` of wall time. ROS time
can stop - /use_sim_time left true on a roscore by an earlier simulation and no /clock, a
stalled simulator - and then a command would stay fresh forever by ROS time alone; the wall rule
stops it anyway. ROS time that has stood still for ``ROS_TIME_STALL`` s of wall time while
commands came in is reported (``CLOCK_STOPPED``, once; ``CLOCK_RESUMED`` when it moves again).
A caller with one clock (the lockstep simulation, where simulated time is all there is) leaves
``wall`` out: it is then ``now``.

A zero therefore reaches the motors at most ``timeout`` + 1/``check_rate`` after the last fresh
command by ROS time, and at most ``wall_timeout`` + 1/``check_rate`` by wall time, whatever ROS
time does (plus the message latency); ``check_watchdog_params`` keeps both within
``STOP_DEADLINE``. The checks are due at ``check_rate`` on whichever clock runs faster
(``CheckPacer``). Time is an input (s); a command is the six components of a
geometry_msgs/Twist, ``COMPONENTS`` in order.

A watchdog that is itself killed or hung commands nothing: ``CommandStandby`` (the
cmd_vel_standby node) commands zero once neither a cmd_vel message of another node nor the
watchdog's heartbeat has come for ``silence_timeout`` of wall time, and falls silent as soon as
one does.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Optional, Sequence, Tuple

from ..core.clock import STALL_TIMEOUT
from ..core.config import at_least, in_range, non_negative, positive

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
# Clock events (``Output.clock_event``, from ``tick``): beside the output event of the same call.
CLOCK_STOPPED = "ROS time stopped"   # ROS time stood still ROS_TIME_STALL s of wall time while
                                     #   commands came in: only the wall rule stops them now
CLOCK_RESUMED = "ROS time resumed"   # ROS time moves again after CLOCK_STOPPED

# s of wall time ROS time may stand still while commands come in before it is reported: the
# docking core's and the clients' limit too (clock.STALL_TIMEOUT).
ROS_TIME_STALL = STALL_TIMEOUT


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
    config/cmd_vel_watchdog.yaml from here (leela_docking.params.config_files)."""

    timeout: float = 0.3        # s, a command older than this is stale: zero is commanded
    # The backstop for a ROS time that stops (/use_sim_time true and no /clock, a stalled
    # simulator): a command older than this by the monotonic wall clock is stale too, whatever ROS
    # time says. timeout binds first whenever ROS time runs at least 0.75 (timeout/wall_timeout)
    # of real time: always on a robot (ROS time is wall time), and at real_time_factor 4. Slower,
    # the 10 Hz (ROS time) of the docking core and move_base still get no zero between their
    # messages down to 0.25 of real time (one missing message tolerated down to 0.5).
    # wall_timeout + 1/check_rate must be <= 0.5 s: 0.4 s leaves 50 ms for the message latency.
    wall_timeout: float = 0.4   # s of wall time (monotonic), >= timeout
    check_rate: float = 20.0    # Hz, staleness checks; while stale the zero is repeated at this rate
                                #   (a dropped message or a restarted motor driver still gets it)
    warn_throttle: float = 5.0  # s of wall time, at most one warning of a kind (timeouts, rejected
                                #   commands) per period
    # A dead or hung docking core keeps the mux on its input and would mask teleop and move_base:
    # when the mux output has been silent this long while it selects release_input, the watchdog
    # selects fallback_input (the core, if it comes back, ends its goal MUX_UNAVAILABLE).
    release_after: float = 2.0  # s of silence on the mux output, of ROS and of wall time (the core
                                #   publishes at 10 Hz while it holds the mux); 0 = never
    release_input: str = "cmd_vel_docking"  # the mux input taken over by the docking core
    fallback_input: str = "cmd_vel_nav"     # the mux input handed back to
    mux_service: str = "mux_cmdvel/select"  # topic_tools mux's select service


WATCHDOG_CHECKS = {
    "timeout": positive,
    "wall_timeout": positive,
    "release_after": at_least(0, "(0 = never)"),
    "check_rate": in_range(0, 1000, low_open=True, note="Hz"),
    "warn_throttle": non_negative,
}


def _past_stop_deadline(name: str, timeout: float, rate_name: str, rate: float,
                        after: str) -> Optional[Tuple[str, str]]:
    """(name, problem) when a silence of ``timeout`` s noticed within one check at ``rate`` Hz
    could zero the motors later than STOP_DEADLINE after ``after``; else None."""
    worst = timeout + 1.0 / rate
    if worst > STOP_DEADLINE + 1e-9:
        return (name, f"{name} + 1/{rate_name} must be <= {STOP_DEADLINE:g} s (the latest zero after "
                      f"{after}), got {timeout:g} + {1.0 / rate:g} = {worst:g} s")
    return None


def check_watchdog_params(p: WatchdogParams) -> Optional[Tuple[str, str]]:
    """Checks across parameters: (name, problem) or None."""
    problem = (_past_stop_deadline("timeout", p.timeout, "check_rate", p.check_rate, "the last command")
               or _past_stop_deadline("wall_timeout", p.wall_timeout, "check_rate", p.check_rate,
                                      "the last command by wall time, whatever ROS time does"))
    if problem:
        return problem
    if p.wall_timeout < p.timeout:
        return ("wall_timeout", f"wall_timeout must be >= timeout ({p.timeout:g} s): on a robot ROS "
                f"time is wall time, and the wall-clock backstop would replace the timeout, got "
                f"{p.wall_timeout:g} s")
    return None


@dataclass
class WatchdogCounts:
    forwarded: int = 0      # finite commands forwarded
    timeouts: int = 0       # times the input went stale after a non-zero command
    idle: int = 0           # times the input went stale after a zero command
    rejected: int = 0       # non-finite commands (NonFiniteCommandError)
    zeros: int = 0          # zero commands the watchdog itself sent
    clock_jumps: int = 0    # time went backwards
    clock_stops: int = 0    # times ROS time stood still while commands came in (CLOCK_STOPPED)


@dataclass(frozen=True)
class Output:
    """The result of one call: ``command`` to publish now (None: nothing), and what changed."""

    command: Optional[Command] = None
    event: Optional[str] = None
    message: str = ""
    clock_event: Optional[str] = None   # CLOCK_STOPPED or CLOCK_RESUMED (ticks only)
    clock_message: str = ""


class CommandWatchdog:
    """Forwards fresh commands, commands zero for stale, missing or non-finite ones.

    Call ``command(now, values, wall)`` for every input message and ``tick(now, wall)`` at
    ``check_rate`` (``now``: ROS time, ``wall``: monotonic wall time, s); publish every
    ``Output.command`` that is not None, in call order. ``wall`` left out is ``now``.
    """

    def __init__(self, params: WatchdogParams = WatchdogParams()):
        self.p = params
        self.last_input: Optional[float] = None   # ROS time of the last fresh command; None: none
        self.last_input_wall: Optional[float] = None  # its wall time
        self.last_message: Optional[float] = None  # ROS time of the last input, finite or not
        self.last_message_wall: Optional[float] = None  # its wall time
        self.moving = False                        # the last fresh command was not zero
        self.latest_time = -math.inf              # latest ROS time seen, to catch it going back
        self.latest_wall = -math.inf              # latest wall time seen
        self.ros_advanced_wall: Optional[float] = None  # wall time ROS time last moved at
        self.ros_time_stalled = False              # CLOCK_STOPPED reported, not yet resumed
        self.stopped = True                        # commanding zero (stale, rejected, none yet)
        self.counts = WatchdogCounts()
        self.last_rejection: Optional[NonFiniteCommandError] = None
        self.last_rejection_time = -math.inf
        self.last_rejection_wall = -math.inf
        self.last_timeout_time = -math.inf
        self.last_timeout_wall = -math.inf

    # -- state -------------------------------------------------------------------------
    def age(self, now: float) -> float:
        """ROS seconds since the last fresh command (inf: none since start, a rejection or a jump)."""
        return math.inf if self.last_input is None else max(0.0, now - self.last_input)

    def wall_age(self, wall: float) -> float:
        """Wall seconds since the last fresh command (inf: none since start, a rejection or a jump)."""
        return math.inf if self.last_input_wall is None else max(0.0, wall - self.last_input_wall)

    def message_age(self, now: float) -> float:
        """Seconds since the last input message of any kind (inf: none since start or a jump)."""
        return math.inf if self.last_message is None else max(0.0, now - self.last_message)

    def fresh(self, now: float, wall: Optional[float] = None) -> bool:
        """Fresh on both clocks: at most ``timeout`` old by ROS time, ``wall_timeout`` by wall time."""
        wall = now if wall is None else wall
        return (self.last_input is not None and now - self.last_input <= self.p.timeout
                and self.last_input_wall is not None
                and wall - self.last_input_wall <= self.p.wall_timeout)

    def ros_time_stopped(self, wall: float) -> float:
        """Wall seconds ROS time has stood still with input arriving meanwhile (0: it moves, or
        nothing came since it stopped: a paused simulation nobody commands is not a problem)."""
        if (self.ros_advanced_wall is None or self.last_message_wall is None
                or self.last_message_wall <= self.ros_advanced_wall):
            return 0.0
        return max(0.0, wall - self.ros_advanced_wall)

    # -- inputs ------------------------------------------------------------------------
    def command(self, now: float, values: Sequence[float], wall: Optional[float] = None) -> Output:
        """An input command (the six ``COMPONENTS``) received at ``now`` (s)."""
        wall = now if wall is None else wall
        jump = self._clock(now, wall)
        values = tuple(float(v) for v in values)
        if len(values) != len(COMPONENTS):
            raise ValueError(f"a command has {len(COMPONENTS)} components, got {len(values)}")
        self.last_message, self.last_message_wall = now, wall
        if not all(math.isfinite(v) for v in values):
            error = NonFiniteCommandError(values)
            self.counts.rejected += 1
            self.last_rejection, self.last_rejection_time, self.last_rejection_wall = error, now, wall
            self.last_input = self.last_input_wall = None
            self.stopped = True
            return self._zero(REJECTED, f"{error} ({self.counts.rejected} rejected so far)")
        self.last_input, self.last_input_wall = now, wall
        self.moving = values != ZERO
        self.stopped = False
        self.counts.forwarded += 1
        return Output(values, jump.event, jump.message)

    def tick(self, now: float, wall: Optional[float] = None) -> Output:
        """A periodic check at ``now`` (s): zero while stale, else nothing."""
        wall = now if wall is None else wall
        out = self._tick(now, wall)
        clock_event, clock_message = self._ros_time_watch(now, wall)
        if clock_event:
            out = replace(out, clock_event=clock_event, clock_message=clock_message)
        return out

    def _tick(self, now: float, wall: float) -> Output:
        jump = self._clock(now, wall)
        if jump.event:
            return self._zero(jump.event, jump.message)
        if self.fresh(now, wall):
            return Output()
        if not self.stopped:
            self.stopped = True
            age, wall_age = now - self.last_input, wall - self.last_input_wall
            if age > self.p.timeout:
                how = f"{age:.2f} s"
                limit = f"timeout {self.p.timeout:g} s"
            else:
                how = f"{wall_age:.2f} s of wall time ({age:.2f} s of ROS time)"
                limit = f"wall_timeout {self.p.wall_timeout:g} s: is ROS time stopped?"
            if not self.moving:
                self.counts.idle += 1
                return self._zero(WENT_IDLE, f"no command for {how} after a zero command")
            self.counts.timeouts += 1
            self.last_timeout_time, self.last_timeout_wall = now, wall
            return self._zero(TIMED_OUT, f"no command for {how} after a non-zero one ({limit}): "
                                         f"commanding zero ({self.counts.timeouts} timeouts so far)")
        return self._zero()

    # -- helpers -----------------------------------------------------------------------
    def _zero(self, event: Optional[str] = None, message: str = "") -> Output:
        self.counts.zeros += 1
        return Output(ZERO, event, message)

    def _ros_time_watch(self, now: float, wall: float) -> Tuple[Optional[str], str]:
        """CLOCK_STOPPED once ROS time has stood still ROS_TIME_STALL s of wall time with input
        arriving; CLOCK_RESUMED when it moves again."""
        stopped_for = self.ros_time_stopped(wall)
        if stopped_for >= ROS_TIME_STALL and not self.ros_time_stalled:
            self.ros_time_stalled = True
            self.counts.clock_stops += 1
            return CLOCK_STOPPED, (f"ROS time has not advanced for {stopped_for:.1f} s of wall time "
                                   f"(stuck at {now:.3f} s) while commands arrive (use_sim_time true "
                                   f"and no /clock?): commands go stale by wall time "
                                   f"(wall_timeout {self.p.wall_timeout:g} s)")
        if self.ros_time_stalled and stopped_for < ROS_TIME_STALL:
            self.ros_time_stalled = False
            return CLOCK_RESUMED, f"ROS time advances again ({now:.3f} s)"
        return None, ""

    def _clock(self, now: float, wall: float) -> Output:
        """Note ``now`` and ``wall``; when either went backwards, forget the last command (stale
        from now on)."""
        if not math.isfinite(now) or not math.isfinite(wall):
            raise ValueError(f"time must be finite, got {now!r} (ROS), {wall!r} (wall)")
        if now != self.latest_time or wall - self.latest_wall > ROS_TIME_STALL / 2:
            # A clock that jumps is not a stopped one; nor is one this process did not look at
            # for long (it was hung or stopped itself: /clock may be queued behind the commands).
            self.ros_advanced_wall = wall
        if now < self.latest_time or wall < self.latest_wall:
            which, back, was, to = (("time", self.latest_time - now, self.latest_time, now)
                                    if now < self.latest_time else
                                    ("wall time", self.latest_wall - wall, self.latest_wall, wall))
            self.counts.clock_jumps += 1
            self.latest_time, self.latest_wall = now, wall
            self.last_input = self.last_input_wall = None
            self.last_message = self.last_message_wall = None
            self.stopped = True
            return Output(None, CLOCK_JUMPED, f"{which} went back {back:.3f} s (from "
                          f"{was:.3f} to {to:.3f} s): last command forgotten, commanding zero")
        self.latest_time, self.latest_wall = now, wall
        return Output()


class CheckPacer:
    """Wall seconds to wait before the next check, so that checks come at ``check_rate`` of
    whichever clock runs faster: of wall time while ROS time is wall time, slower or stopped, of
    ROS time in a simulation faster than real time (real_time_factor 4: four times as often),
    which keeps the zero within timeout + 1/check_rate of ROS time there. ROS time's rate is
    measured over ``WINDOW`` s of wall time and counted up to ``MAX_RATE``. Times are inputs (s)."""

    WINDOW = 0.25     # s of wall time; leela_simulator's /clock comes every 5 ms of wall time at 4x
    MAX_RATE = 10.0   # ROS s per wall s counted at most (a jump forward is not a rate)

    def __init__(self, check_rate: float):
        self.period = 1.0 / check_rate
        self.rate = 1.0                              # ROS s per wall s, at least 1
        self._anchor: Optional[Tuple[float, float]] = None   # (ROS, wall) at the window's start

    def wait(self, now: float, wall: float) -> float:
        """After a check at ``now`` (ROS) and ``wall``: the wall seconds until the next one."""
        anchor = self._anchor
        if anchor is None or now < anchor[0] or wall < anchor[1]:
            self._anchor, self.rate = (now, wall), 1.0   # start, or a clock went back: afresh
        elif wall - anchor[1] >= self.WINDOW:
            self.rate = min(self.MAX_RATE, max(1.0, (now - anchor[0]) / (wall - anchor[1])))
            self._anchor = (now, wall)
        return self.period / self.rate


class MuxSupervisor:
    """Hands the mux back to ``fallback_input`` when the input it selects has gone silent.

    The docking core publishes on its mux input at its control rate for as long as it holds the
    mux (zeros when standing still), so a mux output silent for ``release_after`` while that
    input is selected means the core died or hung: the watchdog has stopped the robot, and now
    the mux is handed back so the live inputs (teleop, move_base) work again. A core that
    resumes sees the switch and ends its goal MUX_UNAVAILABLE. Time is an input (s, ROS time;
    and wall time where the node gives it). A hang is a stall of processes, so with wall time
    given the silence must last ``release_after`` of both: a simulation running faster than real
    time (ROS time 4x the wall's) does not take a 0.5 s scheduling stall of a loaded machine for
    a dead core. On the robot the two clocks run together, and the rule is the same.

    The hand-over is a service call, made some time after ``check`` decided it (the node waits
    for the service first): ``still_due`` just before the call tells whether it is still right,
    so a new goal that took the mux meanwhile does not lose it.
    """

    def __init__(self, release_input: str, fallback_input: str, release_after: float):
        self.release_input, self.fallback_input = release_input, fallback_input
        self.release_after = release_after
        self.selected = ""                         # the mux's input as it last announced it
        self.selected_at = -math.inf               # when it last announced a selection
        self.selected_wall = -math.inf             # ... its wall time (-inf: not given)
        self.requested_at: Optional[float] = None   # when we last asked for the fallback
        self.releases = 0                           # times we asked
        self.withdrawn = 0                          # decided, but the mux was taken before the call

    def on_selected(self, now: float, topic: str, wall: Optional[float] = None) -> None:
        """The mux announced ``topic``. topic_tools mux announces every successful select, so the
        same input announced again is a new selection too (a docking core taking the input it
        already selected for a new goal): silence counts from it."""
        self.requested_at = None
        self.selected_at = now
        self.selected_wall = -math.inf if wall is None else wall
        self.selected = topic

    def silent(self, now: float, command_age: float, wall: Optional[float] = None,
               wall_age: float = math.inf) -> bool:
        """Does the mux select ``release_input`` with its output silent for more than
        ``release_after``? ``command_age``: s since the last command on the mux output (inf:
        none). Silence counts from the later of that command and the selection: a core that has
        just taken the mux has not published yet. With ``wall`` (the wall time now) and
        ``wall_age`` (wall s since that command) the silence must be as long by the wall clock."""
        if self.release_after <= 0 or self.selected != self.release_input:
            return False
        if min(command_age, now - self.selected_at) <= self.release_after:
            return False
        return wall is None or min(wall_age, wall - self.selected_wall) > self.release_after

    def check(self, now: float, command_age: float, wall: Optional[float] = None,
              wall_age: float = math.inf) -> Optional[str]:
        """The input to select now (the fallback), or None (see ``silent``)."""
        if not self.silent(now, command_age, wall, wall_age):
            return None
        if self.requested_at is not None and now - self.requested_at < self.release_after:
            return None  # asked already; ask again only if the mux did not switch meanwhile
        self.requested_at = now
        self.releases += 1
        return self.fallback_input

    def still_due(self, now: float, command_age: float, wall: Optional[float] = None,
                  wall_age: float = math.inf) -> bool:
        """Just before the select call that ``check`` asked for: still silent? If not (the mux
        was taken or the input spoke meanwhile), the call is withdrawn and counted."""
        if self.silent(now, command_age, wall, wall_age):
            return True
        self.withdrawn += 1
        return False


# -- the standby for a dead or hung watchdog ------------------------------------------------------
# Standby events (``StandbyOutput.event``), for the node's log.
STOOD_IN = "stood in"          # the watchdog went silent: zero from now on
NOT_HEARD_YET = "not heard"    # nobody heard since start (the watchdog not up yet): zero from now on
STOOD_DOWN = "stood down"      # another node is heard again: silent from now on

# s of wall time, the shortest silence_timeout: two periods of the watchdog's 20 Hz heartbeat.
STANDBY_MIN_SILENCE = 0.1
# A tick this many periods after the one before decides nothing on its own (see CommandStandby).
LATE_TICKS = 3.0


@dataclass(frozen=True)
class StandbyParams:
    """Parameters of the cmd_vel_standby node. The defaults, with their units, are written to
    config/cmd_vel_standby.yaml from here (leela_docking.params.config_files)."""

    # cmd_vel alone is no sign of life: while the watchdog forwards a slow sender (10 Hz of ROS
    # time at a quarter of real time) it publishes only every 0.4 s of wall time. Its heartbeat
    # comes at every check (20 Hz of wall time, or faster), whatever it forwards.
    # silence_timeout + 1/rate must be <= 0.5 s: 0.3 s leaves 0.2 s for latency and scheduling.
    silence_timeout: float = 0.25  # s of wall time with neither a cmd_vel message of another node
                                   #   nor a watchdog heartbeat: zero is commanded (>= 0.1)
    rate: float = 20.0             # Hz of wall time, the checks; while standing in, the zero is
                                   #   repeated at this rate
    heartbeat_topic: str = "cmd_vel_watchdog/heartbeat"  # std_msgs/Empty, one per watchdog check


STANDBY_CHECKS = {
    "silence_timeout": at_least(STANDBY_MIN_SILENCE, "s (two watchdog heartbeats at 20 Hz)"),
    "rate": in_range(0, 1000, low_open=True, note="Hz"),
}


def check_standby_params(p: StandbyParams) -> Optional[Tuple[str, str]]:
    """Checks across parameters: (name, problem) or None."""
    return _past_stop_deadline("silence_timeout", p.silence_timeout, "rate", p.rate, "the watchdog fell silent")


@dataclass
class StandbyCounts:
    heard: int = 0          # cmd_vel messages of other nodes
    heartbeats: int = 0     # watchdog heartbeats
    own: int = 0            # its own cmd_vel messages, heard back (never a sign of life)
    stand_ins: int = 0      # times it started commanding zero
    zeros: int = 0          # zeros it commanded
    late_ticks: int = 0     # ticks that decided nothing (LATE_TICKS)


@dataclass(frozen=True)
class StandbyOutput:
    """The result of one call: ``zero``: publish a zero Twist now; what changed."""

    zero: bool = False
    event: Optional[str] = None
    message: str = ""


class CommandStandby:
    """Commands zero while nobody else speaks on cmd_vel: the fail-safe for a cmd_vel_watchdog
    that is killed (until it respawns) or hung, whose last command the motor board would repeat.

    Call ``cmd_vel(wall, own, caller)`` for every cmd_vel message (``own``: this node published
    it), ``heartbeat(wall, caller)`` for every watchdog heartbeat and ``tick(wall)`` at ``rate``;
    publish a zero whenever an output's ``zero`` is true. ``wall``: monotonic wall time (s).
    Silence counts from the last message of another node (before any: from the first tick); once
    it exceeds ``silence_timeout``, every tick is a zero until another node is heard, then
    nothing, at once. A tick more than LATE_TICKS periods after the previous one (this process
    was not running: messages may wait unread) does not start a stand-in; the next one may.
    """

    def __init__(self, params: StandbyParams = StandbyParams()):
        self.p = params
        self.period = 1.0 / params.rate
        self.last_heard: Optional[float] = None   # wall time of the last sign of another node
        self.heard_from = ""                       # its caller id
        self.started: Optional[float] = None       # wall time of the first tick
        self.last_tick: Optional[float] = None
        self.held = False                          # the previous tick was late and held
        self.standing_in = False
        self.stood_in_at: Optional[float] = None   # wall time of the current stand-in's start
        self.zeros_now = 0                         # zeros of the current stand-in
        self.counts = StandbyCounts()

    def silence(self, wall: float) -> float:
        """Wall seconds since another node was last heard (before any: since the first tick)."""
        since = self.last_heard if self.last_heard is not None else self.started
        return 0.0 if since is None else max(0.0, wall - since)

    def cmd_vel(self, wall: float, own: bool, caller: str = "") -> StandbyOutput:
        """A cmd_vel message; ``own``: published by this node (its caller id is ours)."""
        _check_wall(wall)
        if own:
            self.counts.own += 1
            return StandbyOutput()
        self.counts.heard += 1
        return self._heard(wall, caller)

    def heartbeat(self, wall: float, caller: str = "") -> StandbyOutput:
        """A heartbeat of the watchdog."""
        _check_wall(wall)
        self.counts.heartbeats += 1
        return self._heard(wall, caller)

    def tick(self, wall: float) -> StandbyOutput:
        """A periodic check: zero while standing in, else nothing."""
        _check_wall(wall)
        if self.started is None:
            self.started = wall
        late = self.last_tick is not None and wall - self.last_tick > LATE_TICKS * self.period
        self.last_tick = wall
        if self.standing_in:
            return self._zero()
        if late and not self.held:
            self.held = True
            self.counts.late_ticks += 1
            return StandbyOutput()
        self.held = False
        silent_for = self.silence(wall)
        if silent_for <= self.p.silence_timeout:
            return StandbyOutput()
        self.standing_in, self.stood_in_at, self.zeros_now = True, wall, 0
        self.counts.stand_ins += 1
        if self.last_heard is None:
            return self._zero(NOT_HEARD_YET, f"nobody heard on cmd_vel or the heartbeat for "
                                             f"{silent_for:.2f} s since start: commanding zero at "
                                             f"{self.p.rate:g} Hz")
        return self._zero(STOOD_IN, f"{self.heard_from or 'the watchdog'} silent for {silent_for:.2f} s "
                                    f"(silence_timeout {self.p.silence_timeout:g} s: dead or hung?): "
                                    f"commanding zero at {self.p.rate:g} Hz")

    def _heard(self, wall: float, caller: str) -> StandbyOutput:
        silent_for = self.silence(wall)
        self.last_heard, self.heard_from = wall, caller
        if not self.standing_in:
            return StandbyOutput()
        self.standing_in = False
        return StandbyOutput(False, STOOD_DOWN, f"{caller or 'another node'} heard after "
                                                f"{silent_for:.2f} s of silence: silent again "
                                                f"({self.zeros_now} zeros sent)")

    def _zero(self, event: Optional[str] = None, message: str = "") -> StandbyOutput:
        self.counts.zeros += 1
        self.zeros_now += 1
        return StandbyOutput(True, event, message)


def _check_wall(wall: float) -> None:
    if not math.isfinite(wall):
        raise ValueError(f"time must be finite, got {wall!r}")
