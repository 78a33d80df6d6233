"""The connector microcontroller the emulator plays (leela_docking.sim.connector_firmware): the
readings from the battery model or held by a test, the status bits, the injected faults."""
from __future__ import annotations

import random

import pytest

from leela_docking.hardware import connector as c
from leela_docking.sim.connector_firmware import Firmware, unplug_seconds
from leela_docking.sim.battery import BatteryParams

SCALING = c.AdcScaling()
AMP_LSB = 5.0 / 1024 / 0.185
VOLT_LSB = 5.0 / 1024 * 4.0
P = BatteryParams()
THRESHOLD = c.ConnectorParams().charging_current_threshold


def firmware(**kwargs):
    return Firmware(SCALING, random.Random(0), **kwargs)


def amps(fw, now):
    return SCALING.current(fw.readings(now)[1])


def volts(fw, now):
    return SCALING.voltage(fw.readings(now)[0])


def reported(fw, now):
    """What dock_connector would make of the next answer."""
    frames = c.FrameParser().feed(fw.answer(c.Request(0, c.encode_request()), now))
    assert len(frames) == 1
    return frames[0]


def test_without_contact_it_reports_the_load_discharging_at_rest_voltage():
    fw = firmware()
    assert amps(fw, 0.0) == pytest.approx(-P.load_current, abs=AMP_LSB)
    assert volts(fw, 0.0) == pytest.approx(12.6 - P.load_current * P.internal_resistance, abs=VOLT_LSB)
    assert not reported(fw, 0.0).contact


def test_contact_makes_the_current_rise_above_the_charging_threshold():
    fw = firmware()
    before = amps(fw, 0.0)
    fw.set({"contact": True}, now=1.0)
    frame = reported(fw, 1.0)
    assert frame.contact
    charging = SCALING.current(frame.current_raw)
    assert charging > THRESHOLD > before
    assert SCALING.voltage(frame.voltage_raw) > 13.5   # the charger's voltage at the plates
    fw.set({"contact": False}, now=2.0)
    assert amps(fw, 2.0) == pytest.approx(-P.load_current, abs=AMP_LSB)


def test_the_model_runs_on_the_time_passed_in():
    fw = firmware(battery=BatteryParams(initial_soc=0.3), now=100.0)
    fw.set({"contact": True}, now=100.0)
    assert amps(fw, 100.0) == pytest.approx(P.charge_current - P.load_current, abs=AMP_LSB)
    fw.readings(100.0 + 3600.0)
    expected = 0.3 + (P.charge_current - P.load_current) / P.capacity
    assert fw.battery.soc == pytest.approx(expected)
    assert fw.stats(3700.0)["model"]["soc"] == pytest.approx(expected)


def test_an_explicit_current_or_voltage_holds_until_released():
    fw = firmware()
    fw.set({"contact": True, "current": 0.0, "voltage": 13.0}, now=0.0)
    for now in (0.0, 10.0, 1000.0):
        assert amps(fw, now) == pytest.approx(0.0, abs=AMP_LSB)
        assert volts(fw, now) == pytest.approx(13.0, abs=VOLT_LSB)
    fw.set({"contact": False}, now=1001.0)              # contact changes do not release it
    assert amps(fw, 1001.0) == pytest.approx(0.0, abs=AMP_LSB)
    fw.set({"contact": True, "current": None}, now=1002.0)   # current back to the model
    assert amps(fw, 1002.0) > THRESHOLD
    assert volts(fw, 1002.0) == pytest.approx(13.0, abs=VOLT_LSB)   # voltage still held
    fw.set({"current_raw": 512}, now=1003.0)
    assert fw.readings(1003.0)[1] == 512
    fw.model({}, now=1004.0)                           # both back to the model
    assert amps(fw, 1004.0) > THRESHOLD
    assert volts(fw, 1004.0) == pytest.approx(P.charge_voltage, abs=VOLT_LSB)
    stats = fw.stats(1004.0)["model"]
    assert not stats["voltage_held"] and not stats["current_held"]


def test_raw_values_above_the_adc_range_are_held_as_given():
    fw = firmware()
    fw.set({"voltage_raw": 0xFFFF, "current_raw": 1024}, now=0.0)
    assert fw.readings(0.0)[:2] == (0xFFFF, 1024)


def test_relay_bits_gate_the_charge_only_when_asked():
    fw = firmware()
    fw.set({"contact": True, "relay": 0}, now=0.0)
    assert amps(fw, 0.0) > THRESHOLD                    # thesis firmware: no relay fitted
    fw.model({"relay_gates_charging": True}, now=1.0)
    assert amps(fw, 1.0) == pytest.approx(-P.load_current, abs=AMP_LSB)
    assert fw.stats(1.0)["model"]["phase"] == "off"
    fw.set({"relay": 1}, now=2.0)
    assert amps(fw, 2.0) > THRESHOLD
    assert reported(fw, 2.0).status.relay == 1
    gated = firmware(relay_gates_charging=True)
    gated.set({"contact": True}, now=0.0)
    assert amps(gated, 0.0) < 0


def test_charger_off_is_contact_without_charge():
    fw = firmware()
    fw.set({"contact": True}, now=0.0)
    fw.model({"charger": False}, now=1.0)
    frame = reported(fw, 1.0)
    assert frame.contact and SCALING.current(frame.current_raw) < THRESHOLD
    fw.model({"charger": True}, now=2.0)
    assert amps(fw, 2.0) > THRESHOLD


def test_model_sets_the_state_of_charge():
    fw = firmware()
    fw.set({"contact": True}, now=0.0)
    fw.model({"soc": 1.0}, now=1.0)
    stats = fw.stats(1.0)["model"]
    assert stats["soc"] == 1.0 and stats["phase"] == "float"
    assert volts(fw, 1.0) == pytest.approx(P.float_voltage, abs=VOLT_LSB)
    fw.model({"soc": 0.2}, now=2.0)
    assert fw.stats(2.0)["model"]["phase"] == "cc"


@pytest.mark.parametrize("cmd, args", [
    ("set", {"current": "1.0"}), ("set", {"voltage": True}), ("set", {"relay": 4}),
    ("set", {"errors": 16}), ("set", {"status": 256}), ("set", {"current_raw": -1}),
    ("model", {"soc": 1.5}), ("model", {"charger": 1}), ("model", {"relay_gates_charging": "yes"}),
])
def test_a_bad_argument_changes_nothing(cmd, args):
    fw = firmware()
    fw.set({"contact": True, "current": 1.0}, now=0.0)
    before = fw.stats(0.0)
    with pytest.raises(ValueError):
        fw.control(dict(args, cmd=cmd, contact=False), now=0.0)
    assert fw.stats(0.0) == before


def test_status_bits_as_before():
    fw = firmware()
    fw.set({"status": 0x04}, now=0.0)
    assert fw.status == 0x04 and fw.contact
    fw.set({"relay": 3, "errors": 0b1010}, now=0.0)
    assert fw.status == 0b1010_0111
    fw.set({"contact": False}, now=0.0)
    assert fw.status == 0b1010_0011
    assert reported(fw, 0.0).status.error_bits() == [5, 7]


REQUEST = c.Request(0, c.encode_request())


def answer_and_parse(fw, now=0.0):
    """The next answer's bytes and what a fresh parser makes of them (frames, counts)."""
    parser = c.FrameParser()
    data = fw.answer(REQUEST, now)
    return data, parser.feed(data), parser.counts


def good_frame(fw, now=0.0):
    u, i, _ = fw.readings(now)
    return c.encode_response(fw.status, u, i)


def test_bad_checksum_spoils_only_the_checksum_of_the_next_answers():
    fw = firmware()
    fw.set({"contact": True}, now=0.0)
    expected = good_frame(fw)
    fw.control({"cmd": "bad_checksum", "count": 2}, now=0.0)
    for left in (1, 0):
        data, frames, counts = answer_and_parse(fw)
        assert frames == [] and counts.bad_checksum == 1
        assert data[:-1] == expected[:-1] and data[-1] != expected[-1]
        assert fw.bad_checksum == left
    assert answer_and_parse(fw)[0] == expected


def test_bad_length_sends_a_wrong_len_with_a_matching_checksum():
    fw = firmware()
    expected = good_frame(fw)
    fw.control({"cmd": "bad_length", "count": 1}, now=0.0)
    data, frames, counts = answer_and_parse(fw)
    assert frames == [] and counts.bad_length == 1 and counts.bad_checksum == 0
    assert data[1] != c.RESPONSE_LEN and data[0] == c.START_BYTE and data[2:-1] == expected[2:-1]
    assert data[-1] == c.checksum(data[:-1])
    assert fw.bad_length == 0 and answer_and_parse(fw)[0] == expected


def test_truncate_sends_the_start_of_the_frame_only_and_the_parser_recovers():
    fw = firmware()
    expected = good_frame(fw)
    fw.control({"cmd": "truncate", "count": 3}, now=0.0)
    parser = c.FrameParser()
    for _ in range(3):
        data = fw.answer(REQUEST, 0.0)
        assert 1 <= len(data) < c.RESPONSE_SIZE and expected.startswith(data)
        assert parser.feed(data) == []
    assert fw.truncate == 0
    # What comes next is read again once the parser has dropped the stubs.
    frames = parser.feed(fw.answer(REQUEST, 0.0)) + parser.feed(fw.answer(REQUEST, 0.0))
    assert [f.frame for f in frames][-1] == expected


def test_one_fault_per_answer_checksum_then_length_then_truncation():
    fw = firmware()
    for cmd in ("truncate", "bad_length", "bad_checksum"):
        fw.control({"cmd": cmd, "count": 1}, now=0.0)
    counts = [answer_and_parse(fw)[2] for _ in range(3)]
    assert (counts[0].bad_checksum, counts[1].bad_length) == (1, 1)
    assert len(fw.answer(REQUEST, 0.0)) == c.RESPONSE_SIZE    # the truncation was the third
    assert (fw.bad_checksum, fw.bad_length, fw.truncate) == (0, 0, 0)


def test_silence_answers_nothing_counts_the_requests_and_keeps_the_faults():
    fw = firmware()
    fw.control({"cmd": "bad_checksum", "count": 1}, now=0.0)
    fw.control({"cmd": "silence", "on": True}, now=0.0)
    assert fw.answer(REQUEST, 1.0) == b"" and fw.answer(REQUEST, 2.0) == b""
    stats = fw.stats(2.0)
    assert (stats["requests"], stats["responses"], stats["faults"]["silence"]) == (2, 0, True)
    fw.control({"cmd": "silence", "on": False}, now=3.0)
    assert answer_and_parse(fw, 3.0)[2].bad_checksum == 1    # the fault still waited its turn
    assert len(reported(fw, 3.0).frame) == c.RESPONSE_SIZE


@pytest.mark.parametrize("cmd", ["bad_checksum", "bad_length", "truncate"])
@pytest.mark.parametrize("count", [-1, True, 2.5, "3"])
def test_a_fault_count_must_be_a_whole_number(cmd, count):
    fw = firmware()
    with pytest.raises(ValueError, match="count"):
        fw.control({"cmd": cmd, "count": count}, now=0.0)
    assert fw.stats(0.0)["faults"][cmd] == 0


def test_noise_is_the_data_given_or_random_bytes_rich_in_start_bytes():
    fw = firmware()
    assert fw.noise({"data": [5, 6, 4]}) == bytes([5, 6, 4])
    assert len(fw.noise({})) == 32
    noise = fw.noise({"bytes": 2000})
    assert len(noise) == 2000 and noise.count(c.START_BYTE) > 2000 * 0.1
    assert firmware().noise({"bytes": 50}) == firmware().noise({"bytes": 50})   # seeded
    for bad in ({"bytes": -1}, {"bytes": 1.5}, {"data": [256]}):
        with pytest.raises(ValueError):
            fw.noise(bad)


@pytest.mark.parametrize("args, seconds", [({}, 2.0), ({"seconds": 0.5}, 0.5),
                                           ({"seconds": -3}, 0.0), ({"seconds": 4}, 4.0)])
def test_unplug_keeps_the_device_away_this_long(args, seconds):
    assert unplug_seconds(args) == seconds


def test_unplug_refuses_what_is_not_a_number():
    with pytest.raises(ValueError):
        unplug_seconds({"seconds": "soon"})


def test_stats_count_requests_and_commands_and_reset():
    fw = firmware()
    fw.answer(c.Request(0, b""), 1.0)
    fw.answer(c.Request(7, b""), 2.0)
    stats = fw.control({"cmd": "stats"}, now=3.0)
    assert stats["ok"] and stats["requests"] == 2 and stats["responses"] == 2
    assert stats["request_times"] == [1.0, 2.0] and stats["commands"] == {0: 1, 7: 1}
    assert set(stats) >= {"faults", "status", "voltage_raw", "current_raw", "now", "model"}
    fw.control({"cmd": "reset_stats"}, now=3.0)
    assert fw.stats(3.0)["requests"] == 0
    with pytest.raises(ValueError, match="unknown cmd"):
        fw.control({"cmd": "bogus"}, now=3.0)
