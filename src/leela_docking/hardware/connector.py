"""The docking connector's serial protocol (thesis 7.3.1 "dock_connector.py", 7.4), pure Python.

Frames (fixed length; all bytes unsigned 8 bit):

- request, computer -> microcontroller, 4 bytes: ``0x05, Len=2, Cmd, CS``
  (Cmd 0 = report status; relay commands were planned but never implemented);
- response, microcontroller -> computer, 8 bytes:
  ``0x05, Len=6, DockStatus, Uhigh, Ulow, Ihigh, Ilow, CS``.

``Len`` is "the length of the rest of the message" (thesis: "delka zbytku zpravy, zde Len = 2"
for the request, and the response's Len "has the same meaning"), so the response carries 6.
``CS`` is the bitwise negation of the 8-bit sum of all the other bytes: ``(~sum) & 0xFF``.
DockStatus: bits 0-1 relay state, bit 2 connector inserted (the optical gate: contact),
bit 3 unused, bits 4-7 error states. U and I are raw 10-bit ADC readings (0..1023).

Contents: the codec (``encode_request``, ``encode_response``), a resynchronising byte-stream
parser (``FrameParser``), the ADC scaling (``AdcScaling``), the node's parameters
(``ConnectorParams``), its polling / silence / reconnect policy (``ConnectorMonitor``, time
passed in), what the node publishes when (``ConnectorMonitor.publication``: each good frame once,
never re-sent; a no-contact "unknown" heartbeat while no frame is fresh) and its
sensor_msgs/BatteryState status and health (``ConnectorMonitor.supply``). No rospy, no pyserial:
the emulator and the unit tests use the same code as the node.
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import List, Optional, Tuple

from ..core.config import at_least, in_range, non_negative, one_of, positive
from ..core.errors import DockingState

START_BYTE = 0x05
REQUEST_SIZE = 4             # bytes of a request frame
RESPONSE_SIZE = 8            # bytes of a response frame
REQUEST_LEN = REQUEST_SIZE - 2    # the Len field: bytes after Len (Cmd, CS)
RESPONSE_LEN = RESPONSE_SIZE - 2  # the Len field: bytes after Len (status, U, I, CS)
CMD_STATUS = 0               # the only implemented command
ADC_MAX = 1023               # 10-bit ADC

RELAY_MASK = 0x03            # bits 0-1
CONTACT_BIT = 0x04           # bit 2
UNUSED_BIT = 0x08            # bit 3
ERROR_MASK = 0xF0            # bits 4-7


def checksum(data: bytes) -> int:
    """The frame checksum over ``data`` (every byte except CS): negated 8-bit sum."""
    return (~sum(data)) & 0xFF


def encode_request(cmd: int = CMD_STATUS) -> bytes:
    """The 4-byte request frame for command ``cmd`` (0..255)."""
    if not 0 <= cmd <= 0xFF:
        raise ValueError(f"command {cmd} is not a byte")
    body = bytes((START_BYTE, REQUEST_LEN, cmd))
    return body + bytes((checksum(body),))


def encode_response(status: int, voltage_raw: int, current_raw: int) -> bytes:
    """The 8-byte response frame (what the firmware sends). Raw values are 16-bit big-endian;
    a value above 1023 can be encoded (to test the receiver) but the parser rejects it."""
    for name, value, top in (("status", status, 0xFF), ("voltage_raw", voltage_raw, 0xFFFF),
                             ("current_raw", current_raw, 0xFFFF)):
        if not 0 <= value <= top:
            raise ValueError(f"{name} {value} out of 0..{top}")
    body = bytes((START_BYTE, RESPONSE_LEN, status, voltage_raw >> 8, voltage_raw & 0xFF,
                  current_raw >> 8, current_raw & 0xFF))
    return body + bytes((checksum(body),))


@dataclass(frozen=True)
class DockStatus:
    """The DockStatus byte, bit by bit."""

    raw: int

    @property
    def relay(self) -> int:
        """Relay state, bits 0-1 (0..3; reserved, the thesis firmware leaves them 0)."""
        return self.raw & RELAY_MASK

    @property
    def contact(self) -> bool:
        """Bit 2: the connector is inserted (the optical gate is interrupted)."""
        return bool(self.raw & CONTACT_BIT)

    @property
    def unused_bit(self) -> bool:
        return bool(self.raw & UNUSED_BIT)

    @property
    def errors(self) -> int:
        """Error states, bits 4-7 shifted down (0..15; 0 = no error)."""
        return (self.raw & ERROR_MASK) >> 4

    def error_bits(self) -> List[int]:
        """Numbers (4..7) of the error bits that are set."""
        return [bit for bit in range(4, 8) if self.raw & (1 << bit)]


@dataclass(frozen=True)
class Response:
    """One accepted response frame."""

    status: DockStatus
    voltage_raw: int      # ADC counts 0..1023
    current_raw: int      # ADC counts 0..1023
    frame: bytes          # the 8 bytes as received

    @property
    def contact(self) -> bool:
        return self.status.contact


@dataclass(frozen=True)
class Request:
    """One accepted request frame (the emulator's side)."""

    cmd: int
    frame: bytes


@dataclass
class ParserCounts:
    good: int = 0               # frames accepted
    bad_checksum: int = 0       # a start byte and the right Len, but CS wrong
    bad_length: int = 0         # a start byte followed by a wrong Len
    out_of_range: int = 0       # checksum right but an ADC value above 1023
    resyncs: int = 0            # good frames found after bytes had to be discarded
    discarded_bytes: int = 0    # bytes dropped while looking for a frame


class FrameParser:
    """Finds fixed-length frames in a byte stream fed in arbitrary chunks.

    Scans for the start byte 0x05, checks Len, then CS. On a bad frame it drops ONLY the start
    byte and scans again, so a real frame that begins inside a false one (noise that happened to
    contain 0x05) is still found. Greedy: a valid frame is taken as soon as it is complete, so
    the result does not depend on how the stream is chunked.
    """

    def __init__(self, size: int = RESPONSE_SIZE, max_raw: int = ADC_MAX):
        if size not in (REQUEST_SIZE, RESPONSE_SIZE):
            raise ValueError(f"frame size {size} is neither {REQUEST_SIZE} nor {RESPONSE_SIZE}")
        self.size = size
        self.len_field = size - 2
        self.max_raw = max_raw
        self.counts = ParserCounts()
        self._buffer = bytearray()
        self._lost_sync = False  # bytes were discarded since the last good frame

    def reset(self) -> None:
        """Forget buffered bytes (after the port was reopened); counts are kept."""
        self._buffer.clear()
        self._lost_sync = False

    @property
    def pending(self) -> int:
        """Bytes buffered, waiting for the rest of a frame."""
        return len(self._buffer)

    def _discard(self, n: int) -> None:
        del self._buffer[:n]
        self.counts.discarded_bytes += n
        self._lost_sync = True

    def feed(self, data: bytes) -> list:
        """Add ``data``; return the frames completed by it (``Response`` or ``Request``)."""
        buf = self._buffer
        buf += data
        out = []
        size = self.size
        counts = self.counts
        while buf:
            start = buf.find(START_BYTE)
            if start < 0:
                self._discard(len(buf))
                break
            if start:
                self._discard(start)
            if len(buf) < 2:
                break
            if buf[1] != self.len_field:
                counts.bad_length += 1
                self._discard(1)
                continue
            if len(buf) < size:
                break
            frame = bytes(buf[:size])
            if checksum(frame[:-1]) != frame[-1]:
                counts.bad_checksum += 1
                self._discard(1)
                continue
            if size == RESPONSE_SIZE:
                voltage = (frame[3] << 8) | frame[4]
                current = (frame[5] << 8) | frame[6]
                if voltage > self.max_raw or current > self.max_raw:
                    counts.out_of_range += 1
                    self._discard(1)
                    continue
                out.append(Response(DockStatus(frame[2]), voltage, current, frame))
            else:
                out.append(Request(frame[2], frame))
            del buf[:size]
            counts.good += 1
            if self._lost_sync:
                counts.resyncs += 1
                self._lost_sync = False
        return out


# -- ADC scaling -----------------------------------------------------------------------------

@dataclass
class AdcScaling:
    """Raw ADC counts -> volts and amperes.

    pin voltage = raw * adc_reference / adc_counts (AVR convention: the ADC returns
    floor(Vin * 1024 / Vref)); battery voltage = pin voltage * divider_ratio
    ((R1 + R2) / R2); battery current = (pin voltage - current_zero_offset) /
    current_sensitivity, positive INTO the battery (charging), as sensor_msgs/BatteryState
    expects; a negative sensitivity flips a sensor mounted the other way round.
    """

    adc_reference: float = 5.0          # V, ADC reference voltage
    adc_counts: int = 1024              # 1, counts per reference voltage
    divider_ratio: float = 4.0          # 1, battery voltage / ADC pin voltage
    current_sensitivity: float = 0.185  # V/A, current sensor (e.g. ACS712-05B)
    current_zero_offset: float = 2.5    # V, sensor output at zero current

    def pin_volts(self, raw: int) -> float:
        return raw * self.adc_reference / self.adc_counts

    def voltage(self, raw: int) -> float:
        """Battery voltage (V) from the raw U reading."""
        return self.pin_volts(raw) * self.divider_ratio

    def current(self, raw: int) -> float:
        """Battery current (A, + = charging) from the raw I reading."""
        return (self.pin_volts(raw) - self.current_zero_offset) / self.current_sensitivity

    def _raw(self, pin_volts: float) -> int:
        raw = int(round(pin_volts * self.adc_counts / self.adc_reference))
        return max(0, min(ADC_MAX, raw))

    def voltage_raw(self, volts: float) -> int:
        """The raw reading closest to battery voltage ``volts`` (clamped to 0..1023)."""
        return self._raw(volts / self.divider_ratio)

    def current_raw(self, amperes: float) -> int:
        """The raw reading closest to battery current ``amperes`` (clamped to 0..1023)."""
        return self._raw(self.current_zero_offset + amperes * self.current_sensitivity)


ADC_CHECKS = {
    "adc_reference": positive,
    "adc_counts": at_least(1),
    "divider_ratio": at_least(1, "(a divider only divides)"),
    "current_sensitivity": lambda v: None if v != 0 else "must not be 0",
}


# -- the node's parameters and policy --------------------------------------------------------

FAST_POLL_STATES = (DockingState.DOCKING_STATION, DockingState.MATING)


class Publish(enum.Enum):
    """What dock_connector publishes in one pass of its loop (``ConnectorMonitor.publication``)."""

    NOTHING = "nothing"   # the last frame is fresh and already published: re-sending it would
                          #   make a stale value look new to the docking core (std_msgs/Bool has
                          #   no stamp; the core ages dock_endstop and battery_state by arrival)
    FRAME = "frame"       # a good frame not published yet: dock_endstop, battery_voltage,
                          #   battery_current and battery_state (stamped at its arrival) from it
    UNKNOWN = "unknown"   # no fresh frame: dock_endstop False and battery_state present=False
                          #   (the core's "don't know"), at once when the last frame goes stale or
                          #   the port is lost, then every 1/slow_rate (a heartbeat)


class SupplyStatus(enum.IntEnum):
    """The power_supply_status values of sensor_msgs/BatteryState (same numbers)."""

    UNKNOWN = 0
    CHARGING = 1
    DISCHARGING = 2
    NOT_CHARGING = 3
    FULL = 4


class SupplyHealth(enum.IntEnum):
    """The power_supply_health values of sensor_msgs/BatteryState the node reports (same numbers)."""

    UNKNOWN = 0
    GOOD = 1
    UNSPEC_FAILURE = 5


@dataclass
class ConnectorParams:
    """Parameters of the dock_connector node. The defaults, with their units, are written to
    config/dock_connector.yaml from here (leela_docking.params.config_files)."""

    port: str = "/dev/usbDock"          # serial device: the udev symlink of the CP2102 BR_DOCK_01
                                        #   (thesis 7.5)
    baud: int = 115200                  # bit/s (the thesis does not give it; the firmware must match)
    slow_rate: float = 1.0              # Hz, polling while not docking; also the heartbeat while no
                                        #   frame is fresh (dock_endstop False, battery_state
                                        #   present=False)
    fast_rate: float = 20.0             # Hz, polling while docking_state is DOCKING_STATION (2) or
                                        #   MATING (3)
    silence_timeout: float = 2.5        # s without a valid answer -> endstop False (no contact),
                                        #   battery not present (values stale); must exceed one slow
                                        #   period, 1/slow_rate
    reconnect_interval: float = 2.0     # s between attempts to (re)open a missing or failed port
    charging_current_threshold: float = 0.1  # A, contact and more current than this -> BatteryState
                                             #   CHARGING
    warn_throttle: float = 5.0          # s, at most one warning of a kind (bad frames, open errors)
                                        #   per period
    design_capacity: float = 7.2        # Ah, the 12 V 7.2 Ah lead-acid battery (SPEC 1;
                                        #   BatteryState.design_capacity)
    battery_frame: str = "base_link"    # frame_id of battery_state (sensor_msgs/BatteryState)
    # ADC scaling of the raw 10-bit readings (0..1023):
    #   battery V = raw * adc_reference / adc_counts * divider_ratio
    #   battery A = (raw * adc_reference / adc_counts - current_zero_offset) / current_sensitivity
    #   (+ = into the battery; a negative sensitivity flips a sensor mounted the other way round)
    adc_reference: float = 5.0          # V, ADC reference voltage
    adc_counts: int = 1024              # 1, counts per adc_reference (AVR: ADC = Vin * 1024 / Vref)
    divider_ratio: float = 4.0          # 1, (R1 + R2) / R2 of the battery voltage divider: 20 V full
                                        #   scale
    current_sensitivity: float = 0.185  # V/A, current sensor output slope (ACS712-05B)
    current_zero_offset: float = 2.5    # V, current sensor output at 0 A

    def scaling(self) -> AdcScaling:
        return AdcScaling(self.adc_reference, self.adc_counts, self.divider_ratio,
                          self.current_sensitivity, self.current_zero_offset)


_rate = in_range(0, 200, low_open=True, note="Hz")

CONNECTOR_CHECKS = dict(ADC_CHECKS)
CONNECTOR_CHECKS.update({
    "baud": one_of((1200, 2400, 4800, 9600, 19200, 38400, 57600, 115200, 230400),
                   "must be a standard baud rate"),
    "slow_rate": _rate,
    "fast_rate": _rate,
    "silence_timeout": positive,
    "reconnect_interval": positive,
    "charging_current_threshold": non_negative,
    "warn_throttle": non_negative,
    "design_capacity": positive,
})


def check_connector_params(p: ConnectorParams) -> Optional[Tuple[str, str]]:
    """Checks across parameters: (name, problem) or None."""
    if p.fast_rate < p.slow_rate:
        return "fast_rate", f"must be >= slow_rate ({p.slow_rate}), got {p.fast_rate}"
    if p.silence_timeout <= 1.0 / p.slow_rate:
        return ("silence_timeout", f"must be longer than one slow polling period "
                f"({1.0 / p.slow_rate:g} s), got {p.silence_timeout}")
    return None


@dataclass
class Reading:
    """The connector's state as the node reports it."""

    fresh: bool                 # a good frame within silence_timeout
    contact: bool               # endstop: only True from a fresh, accepted frame
    voltage: float = math.nan   # V
    current: float = math.nan   # A, + = charging
    status: Optional[DockStatus] = None
    voltage_raw: int = -1
    current_raw: int = -1


@dataclass
class MonitorCounts:
    timeouts: int = 0          # requests not answered by a good frame before the next poll
    reconnects: int = 0        # successful reopenings after the port was lost
    open_failures: int = 0     # attempts to open the port that failed
    port_errors: int = 0       # read/write errors that closed the port
    requests: int = 0


class ConnectorMonitor:
    """When to poll, when to (re)open the port, and what to report; time ``now`` in seconds
    (monotonic) is passed in, so each rule is a unit test."""

    def __init__(self, params: ConnectorParams):
        self.p = params
        self.scaling = params.scaling()
        self.counts = MonitorCounts()
        self.docking_state = int(DockingState.IDLE)   # the docking_state topic's value
        self.connected = False
        self.ever_connected = False
        self.last_frame: Optional[Response] = None
        self.last_frame_time = -math.inf
        self.next_poll = -math.inf
        self.next_open = -math.inf
        self.awaiting = False   # a request is out and no good frame came since
        self.frames = 0         # good frames received (``on_frame``)
        self._published_frames = 0          # ``frames`` at the last Publish.FRAME
        self._reported_fresh = False        # the last publication was a frame, not UNKNOWN
        self._next_heartbeat = -math.inf    # the next UNKNOWN while no frame is fresh

    # polling ------------------------------------------------------------------------------
    @property
    def fast(self) -> bool:
        return self.docking_state in FAST_POLL_STATES

    @property
    def poll_period(self) -> float:
        return 1.0 / (self.p.fast_rate if self.fast else self.p.slow_rate)

    def set_docking_state(self, state: int, now: float) -> None:
        was_fast = self.fast
        self.docking_state = int(state)
        if self.fast and not was_fast:
            self.next_poll = now  # the approach has begun: do not wait out a slow period

    def poll_due(self, now: float) -> bool:
        """True when a request should be sent now; the caller then sends it and calls
        ``request_sent``."""
        return self.connected and now >= self.next_poll

    def request_sent(self, now: float) -> None:
        if self.awaiting:
            self.counts.timeouts += 1
        self.awaiting = True
        self.counts.requests += 1
        # Keep the phase, but never let a stall make a burst of catch-up requests.
        self.next_poll = max(self.next_poll + self.poll_period, now)
        if self.next_poll <= now:
            self.next_poll = now + self.poll_period

    def on_frame(self, frame: Response, now: float) -> None:
        self.last_frame = frame
        self.last_frame_time = now
        self.awaiting = False
        self.frames += 1

    # the port -----------------------------------------------------------------------------
    def open_due(self, now: float) -> bool:
        return not self.connected and now >= self.next_open

    def opened(self, now: float) -> None:
        if self.ever_connected:
            self.counts.reconnects += 1
        self.connected = True
        self.ever_connected = True
        self.awaiting = False
        self.next_poll = now

    def open_failed(self, now: float) -> None:
        self.counts.open_failures += 1
        self.next_open = now + self.p.reconnect_interval

    def lost(self, now: float) -> None:
        """A read or write failed: the caller has closed the port. The last reading is dropped
        at once (no contact while in doubt), not only after ``silence_timeout``."""
        self.counts.port_errors += 1
        self.last_frame = None
        self.last_frame_time = -math.inf
        self.connected = False
        self.awaiting = False
        self.next_open = now + self.p.reconnect_interval

    # the report ---------------------------------------------------------------------------
    def fresh(self, now: float) -> bool:
        return self.last_frame is not None and now - self.last_frame_time <= self.p.silence_timeout

    def publication(self, now: float) -> Publish:
        """What to publish now; calling it counts it as published (the node calls it once per
        pass of its loop and publishes what it returns, ``reading(now)``'s values).

        FRAME once for each new good frame (the last one, when several came at once). NOTHING
        while the last frame is fresh but published already: it is never re-sent, so the age
        the core sees is that of the frame. UNKNOWN as soon as no frame is fresh (silent for
        ``silence_timeout``, the port lost or never opened), then every 1/``slow_rate`` until a
        frame comes."""
        if self.fresh(now):
            if self.frames == self._published_frames:
                return Publish.NOTHING
            self._published_frames = self.frames
            self._reported_fresh = True
            return Publish.FRAME
        if not self._reported_fresh and now < self._next_heartbeat:
            return Publish.NOTHING
        self._reported_fresh = False
        self._next_heartbeat = now + 1.0 / self.p.slow_rate
        return Publish.UNKNOWN

    def reading(self, now: float) -> Reading:
        if not self.fresh(now):
            return Reading(fresh=False, contact=False)
        f = self.last_frame
        return Reading(True, f.contact, self.scaling.voltage(f.voltage_raw),
                       self.scaling.current(f.current_raw), f.status, f.voltage_raw, f.current_raw)

    def charging(self, reading: Reading) -> bool:
        return (reading.fresh and reading.contact
                and reading.current > self.p.charging_current_threshold)

    def supply(self, reading: Reading) -> Tuple[SupplyStatus, SupplyHealth]:
        """BatteryState's power_supply_status and power_supply_health for ``reading``: both
        UNKNOWN while it is not fresh; CHARGING (``charging``), NOT_CHARGING (contact, no
        charge) or DISCHARGING (no contact); health UNSPEC_FAILURE while the connector reports
        error bits, else GOOD."""
        if not reading.fresh:
            return SupplyStatus.UNKNOWN, SupplyHealth.UNKNOWN
        if self.charging(reading):
            status = SupplyStatus.CHARGING
        elif reading.contact:
            status = SupplyStatus.NOT_CHARGING
        else:
            status = SupplyStatus.DISCHARGING
        return status, SupplyHealth.UNSPEC_FAILURE if reading.status.errors else SupplyHealth.GOOD
