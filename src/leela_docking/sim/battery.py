"""Leela's 12 V lead-acid battery and the station's CC-CV charger, pure Python, time as an input.

The battery (thesis 5.1, SPEC 1: 12 V, 7.2 Ah, lead) is one state, its state of charge ``soc``
(0..1). Its terminal voltage, with the current ``I`` positive INTO the battery (the sign of
sensor_msgs/BatteryState and of the connector's current sensor, which is in series with the
battery, thesis 7.4):

    open circuit  E(soc) = empty_voltage + (full_voltage - empty_voltage) * soc
    discharging   V = E(soc) + I * internal_resistance                        (I <= 0)
    charging      V = E(soc) + I * (internal_resistance + polarization / (1 - soc + 0.01))

The charge term is the overpotential that makes a lead-acid cell's voltage climb steeply as its
plates fill (the "1 / (1 - soc)" of Shepherd's model): a constant charge current meets the
charger's voltage limit at about 60-65 % with the defaults, after which the accepted current
tapers off toward zero as the battery fills. There is no relaxation (surface charge) dynamics:
the voltage follows the current at once.

The charger is the station's supply behind the connector plates (in the thesis a laboratory
supply, thesis 8.3). It feeds the robot's electronics (``load_current``) and the battery, and
works in three phases, like a three-stage lead-acid charger:

- CONSTANT_CURRENT: its output is limited to ``charge_current``, so the battery takes
  ``charge_current - load_current``;
- CONSTANT_VOLTAGE: the terminal voltage is held at ``charge_voltage`` and the battery current
  tapers; once it has fallen to ``end_current`` the charge is complete and the charger
- FLOAT: holds ``float_voltage`` (a small current keeps the battery full), until contact ends.

It delivers only while the robot's plates touch the station's (``contact``) and the charger is
enabled (``charger_enabled``: the supply is on and, where the connector has one, its relay is
closed). Otherwise the battery alone feeds the robot: ``I = -load_current``.

``Battery.update(now, contact, charger_enabled)`` integrates the state of charge from the last
call to ``now`` (s, any monotonic clock) under the inputs given last, then applies the new ones;
the same calls give the same results (no clock, no randomness).
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import NamedTuple, Optional

from ..core.config import in_range, non_negative, positive, probability
from ..hardware.connector import SupplyStatus

SECONDS_PER_HOUR = 3600.0
# Keeps the charge overpotential finite at 100 % (the "+ 0.01" in the module docstring).
FULL_MARGIN = 0.01


class ChargerPhase(enum.Enum):
    OFF = "off"                  # no contact, or contact without a charger delivering
    CONSTANT_CURRENT = "cc"      # current-limited at charge_current (battery: minus the load)
    CONSTANT_VOLTAGE = "cv"      # voltage-limited at charge_voltage, the current tapering
    FLOAT = "float"              # charge complete: held at float_voltage


@dataclass
class BatteryParams:
    """The battery, the robot's load and the station's charger (config/simulation.yaml
    ``leela_simulator/battery``, written from here; the connector emulator's ``--battery
    NAME=VALUE``)."""

    # The 12 V 7.2 Ah lead-acid battery (thesis 5.1) and the station's CC-CV charger
    # (leela_docking/sim/battery.py): open-circuit voltage linear in the state of charge (soc),
    # V = E(soc) + I * R while discharging, + I * polarization / (1 - soc + 0.01) more while
    # charging; the charger feeds the robot's load and the battery, at most charge_current, until
    # the voltage reaches charge_voltage, then tapers; at end_current it floats at float_voltage.
    # It charges only while the endstop is closed (and the charger is enabled). Current + = into
    # the battery. The same model answers for the connector emulator (nodes/dock_connector_emulator).
    capacity: float = 7.2              # Ah, rated capacity (thesis 5.1: 12 V 7.2 Ah lead battery)
    initial_soc: float = 0.8           # 1, state of charge at start, 0..1 (12.6 V at rest)
    empty_voltage: float = 11.8        # V, open-circuit voltage at 0 % (12 V SLA rest-voltage tables)
    full_voltage: float = 12.8         # V, open-circuit voltage at 100 %
    internal_resistance: float = 0.025  # ohm, ohmic resistance (7 Ah SLA blocks: ~20-30 mOhm)
    polarization: float = 0.5          # ohm, charge overpotential scale: V += I * this / (1 - soc + 0.01)
    load_current: float = 0.5          # A, the robot's electronics at rest (Jetson TK1, lidar, router: ~6 W)
    charge_current: float = 2.0        # A, charger output limit (7.2 Ah SLA: initial current at most
                                       #   0.3 C = 2.16 A)
    charge_voltage: float = 14.4       # V, constant-voltage limit (SLA cycle use: 14.4-15.0 V)
    end_current: float = 0.15          # A, battery current that completes the charge, ending CV (~0.02 C)
    float_voltage: float = 13.6        # V, held after completion (SLA standby use: 13.5-13.8 V)
    max_step: float = 1.0              # s, longest integration step of the state of charge


BATTERY_CHECKS = {
    "capacity": positive,
    "initial_soc": probability,
    "empty_voltage": positive,
    "full_voltage": positive,
    "internal_resistance": positive,
    "polarization": non_negative,
    "load_current": non_negative,
    "charge_current": positive,
    "charge_voltage": positive,
    "end_current": positive,
    "float_voltage": positive,
    "max_step": in_range(0, 60, low_open=True, note="s"),
}


def check_battery_params(p: BatteryParams):
    """Checks across fields: (name, problem) or None."""
    if p.full_voltage <= p.empty_voltage:
        return "full_voltage", f"must be > empty_voltage ({p.empty_voltage}), got {p.full_voltage}"
    if p.charge_current <= p.load_current:
        return ("charge_current", f"must be > load_current ({p.load_current}): the charger must "
                f"feed the robot and the battery, got {p.charge_current}")
    if p.end_current >= p.charge_current - p.load_current:
        return ("end_current", f"must be < charge_current - load_current "
                f"({p.charge_current - p.load_current:g}), got {p.end_current}")
    if p.float_voltage <= p.full_voltage:
        return ("float_voltage", f"must be > full_voltage ({p.full_voltage}): a float below the "
                f"open-circuit voltage would discharge the battery, got {p.float_voltage}")
    if p.charge_voltage < p.float_voltage:
        return "charge_voltage", f"must be >= float_voltage ({p.float_voltage}), got {p.charge_voltage}"
    return None


class BatteryReading(NamedTuple):
    """The battery at one instant (SI units; current + into the battery)."""

    time: float                  # s, the clock the caller passes in
    soc: float                   # 1, state of charge 0..1 (BatteryState.percentage)
    charge: float                # Ah, soc * capacity (BatteryState.charge)
    voltage: float               # V, terminal voltage
    current: float               # A, + = into the battery (charging)
    phase: ChargerPhase
    contact: bool                # the plates touch
    charger_enabled: bool

    @property
    def status(self) -> SupplyStatus:
        """BatteryState.power_supply_status: CHARGING while the charger charges, FULL once it
        floats, NOT_CHARGING with contact but no charge, DISCHARGING without contact."""
        if self.phase in (ChargerPhase.CONSTANT_CURRENT, ChargerPhase.CONSTANT_VOLTAGE):
            return SupplyStatus.CHARGING
        if self.phase is ChargerPhase.FLOAT:
            return SupplyStatus.FULL
        return SupplyStatus.NOT_CHARGING if self.contact else SupplyStatus.DISCHARGING


class Battery:
    """The state of charge over time, and the charger's phase."""

    def __init__(self, params: Optional[BatteryParams] = None, now: float = 0.0,
                 soc: Optional[float] = None):
        self.p = params or BatteryParams()
        problem = check_battery_params(self.p)
        if problem:
            raise ValueError(f"{problem[0]} {problem[1]}")
        self.time = float(now)
        self.soc = self.p.initial_soc if soc is None else _soc(soc)
        self.contact = False
        self.charger_enabled = True
        self.floating = False    # latched: the charge completed during this contact

    # -- the model ------------------------------------------------------------------------
    def open_circuit_voltage(self, soc: float) -> float:
        p = self.p
        return p.empty_voltage + (p.full_voltage - p.empty_voltage) * soc

    def charge_resistance(self, soc: float) -> float:
        """ohm: terminal voltage rise per ampere of charge current at ``soc``."""
        return self.p.internal_resistance + self.p.polarization / (1.0 - soc + FULL_MARGIN)

    def terminal_voltage(self, soc: float, current: float) -> float:
        """V at ``soc`` with battery current ``current`` (A, + = charging)."""
        r = self.charge_resistance(soc) if current > 0 else self.p.internal_resistance
        return self.open_circuit_voltage(soc) + current * r

    @property
    def delivering(self) -> bool:
        """The charger can deliver: contact and enabled."""
        return self.contact and self.charger_enabled

    def _current(self, soc: float, floating: bool):
        """(battery current A, phase) at ``soc`` under the present inputs."""
        p = self.p
        if not self.delivering:
            return -p.load_current, ChargerPhase.OFF
        limit = p.float_voltage if floating else p.charge_voltage
        by_voltage = (limit - self.open_circuit_voltage(soc)) / self.charge_resistance(soc)
        by_current = p.charge_current - p.load_current
        if floating:
            return min(by_current, by_voltage), ChargerPhase.FLOAT
        if by_current <= by_voltage:
            return by_current, ChargerPhase.CONSTANT_CURRENT
        return by_voltage, ChargerPhase.CONSTANT_VOLTAGE

    def _settle_phase(self) -> None:
        """Latch FLOAT when constant voltage has tapered to the end current."""
        if self.delivering and not self.floating:
            current, phase = self._current(self.soc, False)
            if phase is ChargerPhase.CONSTANT_VOLTAGE and current <= self.p.end_current:
                self.floating = True

    def _advance(self, now: float) -> None:
        if now < self.time:
            raise ValueError(f"time went backwards: {now} < {self.time}")
        span = now - self.time
        if span <= 0.0:
            return
        per_ah = 1.0 / (SECONDS_PER_HOUR * self.p.capacity)
        if not self.delivering:
            # A constant discharge: exact in one step.
            self.soc = _soc(self.soc - self.p.load_current * span * per_ah)
        else:
            steps = max(1, int(math.ceil(span / self.p.max_step - 1e-9)))
            h = span / steps
            for _ in range(steps):
                current, _ = self._current(self.soc, self.floating)
                self.soc = _soc(self.soc + current * h * per_ah)
                self._settle_phase()
        self.time = float(now)

    # -- the interface --------------------------------------------------------------------
    def update(self, now: float, contact: Optional[bool] = None,
               charger_enabled: Optional[bool] = None) -> BatteryReading:
        """Integrate to ``now`` (s) under the previous inputs, then apply ``contact`` and
        ``charger_enabled`` (None: unchanged); the reading at ``now`` with the new inputs.
        Contact ending, or the charger being disabled, ends the charge session: the next
        one starts again in constant current. ValueError if ``now`` is before the last call."""
        self.advance(now, contact, charger_enabled)
        return self.reading()

    def advance(self, now: float, contact: Optional[bool] = None,
                charger_enabled: Optional[bool] = None) -> None:
        """``update`` without the reading (for a caller that reads it less often)."""
        self._advance(now)
        was = self.delivering
        if contact is not None:
            self.contact = bool(contact)
        if charger_enabled is not None:
            self.charger_enabled = bool(charger_enabled)
        if not self.delivering or not was:
            self.floating = False
        self._settle_phase()

    def set_soc(self, now: float, soc: float) -> BatteryReading:
        """Put the state of charge at ``soc`` (0..1) from ``now`` on (tests, fault injection)."""
        self._advance(now)
        self.soc = _soc(soc)
        self.floating = False
        self._settle_phase()
        return self.reading()

    def reading(self) -> BatteryReading:
        """The battery at the time of the last call (no integration)."""
        current, phase = self._current(self.soc, self.floating)
        return BatteryReading(self.time, self.soc, self.soc * self.p.capacity,
                              self.terminal_voltage(self.soc, current), current, phase,
                              self.contact, self.charger_enabled)


def _soc(value: float) -> float:
    value = float(value)
    if math.isnan(value):
        raise ValueError("state of charge is NaN")
    return min(1.0, max(0.0, value))
