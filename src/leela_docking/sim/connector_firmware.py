"""The connector's microcontroller as ``nodes/dock_connector_emulator`` plays it, pure Python.

What it reports: the DockStatus byte (relay bits 0-1, contact bit 2, error bits 4-7) and the
raw 10-bit U and I readings. U and I follow the battery model (``sim/battery.py``) over the
time passed in: while contact is set, the station's charger charges the battery (CC-CV) and
the current sensor reads the charge current; without contact it reads the robot's load,
discharging. A test can instead HOLD either reading at a value it sets (``set`` with
``voltage``/``current`` or their raw forms), until it sets another value or releases it back
to the model (``"voltage": null``, ``"current": null``, or ``{"cmd": "model"}``).

The charger delivers when the contact bit is set, the station's supply is on (``charger``, on by
default) and, only if ``relay_gates_charging`` (off by default: the thesis' firmware never drove
the relay, the plates are wired to the battery through its fuse), the relay bits are non-zero
(closed).

Injected faults (the next N answers with a wrong checksum, a wrong Len, or truncated; silence;
noise bytes; how long an unplugged device stays away) and the request statistics are kept here
too, so the emulator node only moves bytes between its pseudo-terminal, its control socket and
this object. Time ``now`` is in seconds of any monotonic clock (the emulator: time.monotonic,
the serial line runs in wall time).
"""
from __future__ import annotations

import random
from typing import Any, Dict, Optional

from ..hardware import connector
from .battery import Battery, BatteryParams, BatteryReading

# Control commands this object handles (the emulator adds "noise" and "unplug", which act on its
# pseudo-terminal: ``Firmware.noise`` and ``unplug_seconds`` read their arguments).
COMMANDS = ("set", "model", "bad_checksum", "bad_length", "truncate", "silence", "stats",
            "reset_stats")


def checked_int(value, low, high, name) -> int:
    """``value`` if it is an integer in low..high, else ValueError naming it."""
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise ValueError(f"{name} must be an integer in {low}..{high}, got {value!r}")
    return value


def unplug_seconds(args: Dict[str, Any]) -> float:
    """How long (s, >= 0) the ``unplug`` command ``args`` keeps the device away: ``seconds``, 2."""
    return max(0.0, float(args.get("seconds", 2.0)))


def _number(value, name) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{name} must be a number or null, got {value!r}")
    return float(value)


def _bool(value, name) -> bool:
    if not isinstance(value, bool):
        raise ValueError(f"{name} must be true or false, got {value!r}")
    return value


class Firmware:
    """The microcontroller's answers, from the battery model or from values a test holds."""

    def __init__(self, scaling: connector.AdcScaling, rng: random.Random,
                 battery: Optional[BatteryParams] = None, now: float = 0.0,
                 relay_gates_charging: bool = False):
        self.scaling = scaling
        self.rng = rng
        self.battery = Battery(battery, now)
        self.relay_gates_charging = relay_gates_charging
        self.charger = True            # the station's supply is on
        self.status = 0
        self.voltage_hold: Optional[int] = None   # raw U held by a test; None: the model
        self.current_hold: Optional[int] = None   # raw I held by a test; None: the model
        self.bad_checksum = 0
        self.bad_length = 0
        self.truncate = 0
        self.silent = False
        self.reset_stats()

    def reset_stats(self) -> None:
        self.requests = 0
        self.responses = 0
        self.request_times = []
        self.commands = {}

    # -- the battery ------------------------------------------------------------------------
    @property
    def contact(self) -> bool:
        return bool(self.status & connector.CONTACT_BIT)

    @property
    def charger_enabled(self) -> bool:
        """The charger may deliver through the plates (given contact)."""
        relay_closed = (self.status & connector.RELAY_MASK) != 0
        return self.charger and (relay_closed or not self.relay_gates_charging)

    def _apply(self, now: float) -> BatteryReading:
        return self.battery.update(now, self.contact, self.charger_enabled)

    def readings(self, now: float):
        """(voltage_raw, current_raw, the model's reading) at ``now``."""
        model = self._apply(now)
        u = self.voltage_hold if self.voltage_hold is not None else self.scaling.voltage_raw(model.voltage)
        i = self.current_hold if self.current_hold is not None else self.scaling.current_raw(model.current)
        return u, i, model

    # -- control ----------------------------------------------------------------------------
    def set(self, args: Dict[str, Any], now: float = 0.0) -> None:
        """The ``set`` command: status bits, and voltage/current held (null: the model again).
        Checked completely before anything changes; the model runs up to ``now`` under the old
        status first."""
        status = self.status
        if "status" in args:
            status = checked_int(args["status"], 0, 0xFF, "status")
        if "contact" in args:
            status = (status | connector.CONTACT_BIT) if args["contact"] else (status & ~connector.CONTACT_BIT)
        if "relay" in args:
            status = (status & ~connector.RELAY_MASK) | (checked_int(args["relay"], 0, 3, "relay"))
        if "errors" in args:
            status = (status & ~connector.ERROR_MASK) | (checked_int(args["errors"], 0, 15, "errors") << 4)
        voltage_hold, current_hold = self.voltage_hold, self.current_hold
        if "voltage" in args:
            v = args["voltage"]
            voltage_hold = None if v is None else self.scaling.voltage_raw(_number(v, "voltage"))
        if "current" in args:
            a = args["current"]
            current_hold = None if a is None else self.scaling.current_raw(_number(a, "current"))
        if "voltage_raw" in args:
            v = args["voltage_raw"]
            voltage_hold = None if v is None else checked_int(v, 0, 0xFFFF, "voltage_raw")
        if "current_raw" in args:
            a = args["current_raw"]
            current_hold = None if a is None else checked_int(a, 0, 0xFFFF, "current_raw")
        self._apply(now)   # up to now with the old status
        self.status, self.voltage_hold, self.current_hold = status & 0xFF, voltage_hold, current_hold
        self._apply(now)

    def model(self, args: Dict[str, Any], now: float = 0.0) -> None:
        """The ``model`` command: both readings follow the model again; optionally ``soc``
        (0..1), ``charger`` (the station's supply on) and ``relay_gates_charging``."""
        soc = args.get("soc")
        if soc is not None:
            soc = _number(soc, "soc")
            if not 0.0 <= soc <= 1.0:
                raise ValueError(f"soc must be in [0, 1], got {soc!r}")
        charger = _bool(args["charger"], "charger") if "charger" in args else self.charger
        gates = (_bool(args["relay_gates_charging"], "relay_gates_charging")
                 if "relay_gates_charging" in args else self.relay_gates_charging)
        self._apply(now)
        self.voltage_hold = self.current_hold = None
        self.charger, self.relay_gates_charging = charger, gates
        if soc is not None:
            self.battery.set_soc(now, soc)
        self._apply(now)

    def control(self, msg: Dict[str, Any], now: float) -> Dict[str, Any]:
        """One control command of ``COMMANDS`` (ValueError for another or a bad argument);
        the reply's firmware part (``stats``)."""
        cmd = msg.get("cmd")
        args = {k: v for k, v in msg.items() if k != "cmd"}
        if cmd == "set":
            self.set(args, now)
        elif cmd == "model":
            self.model(args, now)
        elif cmd in ("bad_checksum", "bad_length", "truncate"):
            setattr(self, cmd, checked_int(msg.get("count", 1), 0, 1 << 30, "count"))
        elif cmd == "silence":
            self.silent = bool(msg.get("on", True))
        elif cmd == "reset_stats":
            self.reset_stats()
        elif cmd != "stats":
            raise ValueError(f"unknown cmd {cmd!r}")
        return self.stats(now)

    def stats(self, now: float) -> Dict[str, Any]:
        u, i, model = self.readings(now)
        return {"ok": True, "requests": self.requests, "responses": self.responses,
                "request_times": list(self.request_times), "commands": self.commands,
                "faults": {"bad_checksum": self.bad_checksum, "bad_length": self.bad_length,
                           "truncate": self.truncate, "silence": self.silent},
                "status": self.status, "voltage_raw": u, "current_raw": i,
                "model": {"soc": model.soc, "voltage": model.voltage, "current": model.current,
                          "phase": model.phase.value, "charger": self.charger,
                          "charger_enabled": self.charger_enabled,
                          "relay_gates_charging": self.relay_gates_charging,
                          "voltage_held": self.voltage_hold is not None,
                          "current_held": self.current_hold is not None},
                "now": now}

    # -- the serial side --------------------------------------------------------------------
    def answer(self, request: connector.Request, now: float) -> bytes:
        """The bytes sent back for ``request`` (empty while silent), faults applied."""
        self.requests += 1
        self.request_times.append(now)
        del self.request_times[:-2000]
        self.commands[request.cmd] = self.commands.get(request.cmd, 0) + 1
        if self.silent:
            return b""
        u, i, _ = self.readings(now)
        frame = bytearray(connector.encode_response(self.status, u, i))
        if self.bad_checksum > 0:
            self.bad_checksum -= 1
            frame[-1] ^= 1 << self.rng.randrange(8)
        elif self.bad_length > 0:
            self.bad_length -= 1
            frame[1] = self.rng.choice([b for b in range(256) if b != connector.RESPONSE_LEN])
            frame[-1] = connector.checksum(frame[:-1])
        elif self.truncate > 0:
            self.truncate -= 1
            frame = frame[:self.rng.randrange(1, len(frame))]
        self.responses += 1
        return bytes(frame)

    def noise(self, args: Dict[str, Any]) -> bytes:
        """The bytes the ``noise`` command ``args`` writes: its ``data`` as given, else ``bytes``
        (32) random ones, in which start bytes and plausible Len values make the parser's
        resynchronisation work hard."""
        if "data" in args:
            return bytes(args["data"])
        n = checked_int(args.get("bytes", 32), 0, 1 << 20, "bytes")
        pool = [connector.START_BYTE, connector.RESPONSE_LEN, connector.CONTACT_BIT]
        return bytes(self.rng.choice(pool) if self.rng.random() < 0.4 else self.rng.randrange(256)
                     for _ in range(n))
