"""The connector protocol core: codec, resynchronising parser (fuzzed), ADC scaling, the node's
parameters and its polling / silence / reconnect policy. No rospy, no pyserial."""
from __future__ import annotations

import math
import os
import random
import time

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from leela_docking.hardware import connector as c
from leela_docking.core.config import dataclass_from_params
from leela_docking.core.errors import ConfigError, DockingState
from leela_docking.hardware.connector import SupplyStatus

CONFIG = os.path.join(os.path.dirname(__file__), "..", "..", "config", "dock_connector.yaml")


# -- codec ----------------------------------------------------------------------------------

def test_request_frame_is_start_len_cmd_negated_sum():
    # 0x05 + 2 + 0 = 7 -> ~7 & 0xFF = 0xF8
    assert c.encode_request() == bytes([0x05, 0x02, 0x00, 0xF8])
    assert c.encode_request(1) == bytes([0x05, 0x02, 0x01, 0xF7])
    with pytest.raises(ValueError):
        c.encode_request(256)


def test_response_frame_layout_and_checksum():
    frame = c.encode_response(0x04, 0x0285, 0x0226)
    assert frame[:7] == bytes([0x05, 0x06, 0x04, 0x02, 0x85, 0x02, 0x26])
    assert frame[7] == (~sum(frame[:7])) & 0xFF == 0x41
    assert len(frame) == c.RESPONSE_SIZE == 8
    assert c.checksum(frame[:7]) == frame[7]


def test_checksum_wraps_to_eight_bits():
    assert c.checksum(bytes([0xFF, 0xFF, 0x02])) == (~0x200) & 0xFF == 0xFF
    assert c.checksum(b"") == 0xFF


def test_status_bits():
    s = c.DockStatus(0b1011_0111)
    assert s.relay == 3
    assert s.contact is True
    assert s.unused_bit is False
    assert s.errors == 0b1011
    assert s.error_bits() == [4, 5, 7]
    assert c.DockStatus(0x08).unused_bit and not c.DockStatus(0x08).contact
    assert c.DockStatus(0x03).contact is False
    assert c.DockStatus(0).error_bits() == []


# -- parser ---------------------------------------------------------------------------------

def frames_of(data: bytes, chunks=None):
    p = c.FrameParser()
    out = []
    if chunks is None:
        out = p.feed(data)
    else:
        i = 0
        for n in chunks:
            out += p.feed(data[i:i + n])
            i += n
        out += p.feed(data[i:])
    return out, p


def test_one_frame_decoded():
    out, p = frames_of(c.encode_response(0x04, 700, 512))
    assert len(out) == 1
    r = out[0]
    assert (r.contact, r.voltage_raw, r.current_raw, r.status.raw) == (True, 700, 512, 0x04)
    assert p.counts.good == 1 and p.counts.resyncs == 0 and p.pending == 0


def test_frame_split_at_every_boundary():
    frame = c.encode_response(0x05, 1023, 1)
    for cut in range(1, 8):
        out, p = frames_of(frame + frame, chunks=[cut, 8 - cut + 3])
        assert [r.frame for r in out] == [frame, frame], cut
    p = c.FrameParser()
    got = []
    for b in frame:
        got += p.feed(bytes([b]))
    assert [r.frame for r in got] == [frame]


def test_noise_before_a_frame_is_skipped_and_counted_as_one_resync():
    frame = c.encode_response(0x04, 100, 200)
    out, p = frames_of(bytes([0x00, 0x17, 0xFF]) + frame)
    assert [r.frame for r in out] == [frame]
    assert p.counts.discarded_bytes == 3 and p.counts.resyncs == 1


def test_real_frame_hidden_after_a_false_start_byte_is_found():
    frame = c.encode_response(0x04, 640, 512)
    # A false 0x05 with a plausible Len right before the real frame: the false "frame" is the
    # first 8 bytes and fails its checksum; only its start byte may be dropped.
    stream = bytes([0x05, 0x06]) + frame
    out, p = frames_of(stream)
    assert [r.frame for r in out] == [frame]
    assert p.counts.bad_checksum == 1
    # ...and a false start byte inside a truncated frame followed by a whole one
    out, p = frames_of(frame[:5] + frame)
    assert [r.frame for r in out] == [frame]


def test_bad_checksum_is_rejected_and_counted():
    frame = bytearray(c.encode_response(0x04, 640, 512))
    frame[7] ^= 0x01
    out, p = frames_of(bytes(frame))
    assert out == [] and p.counts.bad_checksum == 1 and p.counts.good == 0


def test_bad_length_is_rejected_and_counted():
    frame = bytearray(c.encode_response(0x04, 640, 512))
    frame[1] = 7
    frame[7] = c.checksum(frame[:7])  # a right checksum does not save a wrong Len
    out, p = frames_of(bytes(frame))
    assert out == [] and p.counts.bad_length == 1


def test_out_of_range_adc_value_is_rejected():
    out, p = frames_of(c.encode_response(0x04, 1024, 0) + c.encode_response(0x04, 0, 0xFFFF))
    assert out == [] and p.counts.out_of_range == 2


def test_a_byte_flip_anywhere_never_yields_contact():
    frame = c.encode_response(0x04, 640, 512)
    for i in range(8):
        for bit in range(8):
            bad = bytearray(frame)
            bad[i] ^= 1 << bit
            out, _ = frames_of(bytes(bad))
            assert out == [], (i, bit)


def test_reset_forgets_a_partial_frame():
    frame = c.encode_response(0x04, 640, 512)
    p = c.FrameParser()
    assert p.feed(frame[:4]) == [] and p.pending == 4
    p.reset()
    assert p.feed(frame[4:]) == [] and p.pending == 0


def test_request_parser_for_the_emulator():
    p = c.FrameParser(c.REQUEST_SIZE)
    out = p.feed(b"\x05\x05" + c.encode_request() + c.encode_request(3)[:3])
    assert [r.cmd for r in out] == [0]
    assert [r.cmd for r in p.feed(c.encode_request(3)[3:])] == [3]
    with pytest.raises(ValueError):
        c.FrameParser(5)


# -- fuzzing --------------------------------------------------------------------------------

def reference_frames(stream: bytes, max_raw: int = c.ADC_MAX):
    """Greedy whole-stream scan written independently of FrameParser: at each 0x05, take the
    8-byte window if it is a valid response frame, else move one byte on."""
    out = []
    n = len(stream)
    i = stream.find(0x05)
    while 0 <= i <= n - 8:
        w = stream[i:i + 8]
        if (w[1] == 0x06 and (0xFF - sum(w[:7]) % 256) == w[7]
                and w[3] * 256 + w[4] <= max_raw and w[5] * 256 + w[6] <= max_raw):
            out.append(w)
            i = stream.find(0x05, i + 8)
        else:
            i = stream.find(0x05, i + 1)
    return out


def assert_accepted_frames_are_real(stream: bytes, frames) -> None:
    for r in frames:
        f = r.frame
        assert len(f) == 8 and f[0] == 0x05 and f[1] == 0x06 and c.checksum(f[:7]) == f[7]
        assert r.voltage_raw <= 1023 and r.current_raw <= 1023
        assert f in stream  # byte-exact, never assembled from pieces
        assert r.contact == bool(f[2] & 0x04)


def _r(rng: random.Random, n: int) -> int:
    """0..n-1; cheaper than randrange, which dominated the fuzz test's time."""
    return int(rng.random() * n)


def no_contact_status(rng: random.Random) -> int:
    return _r(rng, 256) & ~c.CONTACT_BIT


_NOT_LEN = [b for b in range(256) if b != c.RESPONSE_LEN]


def corrupted_contact_frame(rng: random.Random) -> bytes:
    """A contact=1 frame that is not valid any more: a byte changed, cut short, or a wrong Len
    with a checksum that is right for it."""
    frame = bytearray(c.encode_response(no_contact_status(rng) | c.CONTACT_BIT, _r(rng, 1024), _r(rng, 1024)))
    kind = _r(rng, 3)
    if kind == 0:
        frame[_r(rng, 8)] ^= 1 + _r(rng, 255)
    elif kind == 1:
        frame = frame[:1 + _r(rng, 7)]
    else:
        frame[1] = _NOT_LEN[_r(rng, 255)]
        frame[7] = c.checksum(frame[:7])
    return bytes(frame)


# Dense start bytes (~16 %) and Len values (~9 %): the hard case for resynchronisation.
_DENSE = bytes([0x05] * 40 + [0x06] * 24 + list(range(64, 256)))


def garbage(rng: random.Random, n: int) -> bytes:
    if n == 0:
        return b""
    return rng.getrandbits(8 * n).to_bytes(n, "little").translate(_DENSE)


def random_stream(rng: random.Random) -> bytes:
    """1..8 segments: valid contact=0 frames, corrupted contact=1 frames, garbage. No valid
    contact=1 frame is put in on purpose (garbage may still form one by chance)."""
    parts = []
    for _ in range(1 + _r(rng, 8)):
        kind = _r(rng, 4)
        if kind == 0:
            parts.append(c.encode_response(no_contact_status(rng), _r(rng, 1024), _r(rng, 1024)))
        elif kind == 1:
            parts.append(corrupted_contact_frame(rng))
        else:
            parts.append(garbage(rng, _r(rng, 24)))
    return b"".join(parts)


def feed_in_chunks(parser: c.FrameParser, stream: bytes, rng: random.Random):
    out = []
    i = 0
    n = len(stream)
    while i < n:
        j = i + 1 + _r(rng, 11)
        out += parser.feed(stream[i:j])
        i = j
    return out


STREAMS_PER_EXAMPLE = 1000
FUZZ_EXAMPLES = 110          # x 1000 streams = 110 000 random byte streams


def fuzz_streams(rng: random.Random, streams: int):
    """``streams`` random streams mixing valid contact=0 frames, corrupted contact=1 frames and
    garbage, fed in random chunks (one parser per stream, and one across all of them). Asserts
    that the parser never raises, accepts only byte-exact valid frames present in the stream,
    finds exactly what the independent reference scan finds, and reports contact only from a
    valid contact frame that really is in the stream (garbage may form one by chance). Returns
    the per-stream parsers' counts, summed, and the number of contact frames accepted."""
    total = c.ParserCounts()
    contacts = 0
    shared = c.FrameParser()
    tail = b""  # a frame may span two consecutive streams in the shared parser
    for _ in range(streams):
        stream = random_stream(rng)
        parser = c.FrameParser()
        frames = feed_in_chunks(parser, stream, rng)
        assert_accepted_frames_are_real(stream, frames)
        assert [r.frame for r in frames] == reference_frames(stream)
        assert parser.counts.good == len(frames)
        contacts += sum(r.contact for r in frames)
        assert_accepted_frames_are_real(tail + stream, shared.feed(stream))
        tail = (tail + stream)[-7:]
        for name in vars(total):
            setattr(total, name, getattr(total, name) + getattr(parser.counts, name))
    return total, contacts


@settings(max_examples=FUZZ_EXAMPLES, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2 ** 32 - 1))
def test_fuzz_many_streams_per_example(seed):
    """Each example: 1000 streams of ``fuzz_streams`` from its own seed."""
    fuzz_streams(random.Random(seed), STREAMS_PER_EXAMPLE)


def test_fuzz_streams_hold_every_case_the_parser_must_handle():
    """The fuzz above only proves something if its streams contain what the parser must cope
    with: measured on a seeded run of its own (not on whatever the fuzz test ran before), every
    kind of bad frame is rejected and counted, valid frames are found again after garbage, and
    the corrupted contact frames never come out as contact. A generator that lost a case (say,
    corrupted frames that are valid after all, or no garbage) fails here; the counts and the
    time are printed."""
    streams = 2000
    started = time.perf_counter()
    counts, contacts = fuzz_streams(random.Random(20190607), streams)
    seconds = time.perf_counter() - started
    print(f"\nfuzz: {streams} streams in {seconds:.2f} s, {contacts} contact frames formed by "
          f"garbage: {counts}")
    # Per stream on average: 4.5 segments, 1.1 valid frames, 1.1 corrupted contact frames (a
    # third each with a flipped byte, cut short, a wrong Len), 2.2 garbage runs. Each kind is
    # required at a tenth of the stream count, far below its expected frequency.
    assert counts.good >= streams // 2
    for kind in ("bad_checksum", "bad_length", "resyncs"):
        assert getattr(counts, kind) >= streams // 10, (kind, counts)
    assert counts.discarded_bytes >= 8 * streams, counts
    # ~2200 corrupted contact=1 frames went in; only garbage may form a valid one (a start byte,
    # Len 6, bit 2 set, ADC values <= 1023 and a checksum right by chance: ~1e-4 per stream).
    assert contacts <= streams // 100, contacts


_segment = st.one_of(
    st.builds(lambda s, u, i: c.encode_response(s & ~c.CONTACT_BIT, u, i),
              st.integers(0, 255), st.integers(0, 1023), st.integers(0, 1023)),
    st.builds(lambda seed: corrupted_contact_frame(random.Random(seed)), st.integers(0, 2 ** 32 - 1)),
    st.binary(max_size=24),
    st.lists(st.sampled_from([0x05, 0x06, 0x04, 0x00, 0xFF]), max_size=12).map(bytes),
)


@settings(max_examples=600, deadline=None, database=None)
@given(st.lists(_segment, max_size=10), st.lists(st.integers(1, 16), max_size=20))
def test_fuzz_structured_streams_shrinkable(segments, chunks):
    """Hypothesis builds (and on failure shrinks) the stream: the same properties, any chunking."""
    stream = b"".join(segments)
    frames, parser = frames_of(stream, chunks)
    assert_accepted_frames_are_real(stream, frames)
    assert [r.frame for r in frames] == reference_frames(stream)
    counts = parser.counts
    assert counts.good == len(frames)
    assert counts.discarded_bytes + 8 * len(frames) + parser.pending == len(stream)


@settings(max_examples=600, deadline=None, database=None)
@given(st.binary(max_size=200))
def test_fuzz_arbitrary_bytes_never_raise(data):
    frames, parser = frames_of(data)
    assert_accepted_frames_are_real(data, frames)
    assert parser.pending < 8


def test_intact_frames_after_noise_are_all_found():
    """Noise without start bytes cannot hide a frame: every inserted frame comes out."""
    rng = random.Random(7)
    for _ in range(2000):
        parts, expected = [], []
        for _ in range(rng.randrange(1, 6)):
            noise = bytes(b for b in garbage(rng, rng.randrange(12)) if b != 0x05)
            frame = c.encode_response(rng.randrange(256), rng.randrange(1024), rng.randrange(1024))
            parts += [noise, frame]
            expected.append(frame)
        stream = b"".join(parts)
        frames = feed_in_chunks(c.FrameParser(), stream, rng)
        assert [r.frame for r in frames] == expected


# -- ADC scaling ----------------------------------------------------------------------------

def test_scaling_defaults():
    s = c.AdcScaling()
    assert s.voltage(0) == 0.0
    assert s.voltage(512) == pytest.approx(512 * 5.0 / 1024 * 4.0)  # 10.0 V
    assert s.current(512) == pytest.approx(0.0)
    assert s.current(550) == pytest.approx((550 * 5.0 / 1024 - 2.5) / 0.185)
    assert s.current(400) < 0  # discharging


def test_scaling_round_trips_within_one_count():
    s = c.AdcScaling(adc_reference=3.3, adc_counts=1023, divider_ratio=5.7,
                     current_sensitivity=-0.1, current_zero_offset=1.65)
    for volts in (10.5, 12.0, 13.8, 14.4):
        assert abs(s.voltage(s.voltage_raw(volts)) - volts) <= 3.3 / 1023 * 5.7
    for amps in (-5.0, -0.5, 0.0, 1.0, 5.0):
        assert abs(s.current(s.current_raw(amps)) - amps) <= 3.3 / 1023 / 0.1
    assert s.current_raw(1.0) < s.current_raw(0.0)  # negative sensitivity flips the sensor
    assert s.voltage_raw(1000.0) == 1023 and s.voltage_raw(-3.0) == 0


# -- parameters -----------------------------------------------------------------------------

def load_params(overrides=None):
    with open(CONFIG) as f:
        source = yaml.safe_load(f)
    source.update(overrides or {})
    return dataclass_from_params(c.ConnectorParams, source, prefix="/dock_connector/",
                                 checks=c.CONNECTOR_CHECKS)


def test_yaml_matches_dataclass_defaults():
    with open(CONFIG) as f:
        source = yaml.safe_load(f)
    assert set(source) == set(c.ConnectorParams.__dataclass_fields__)
    assert load_params() == c.ConnectorParams()
    assert c.check_connector_params(c.ConnectorParams()) is None


@pytest.mark.parametrize("name, value", [
    ("slow_rate", 0.0), ("fast_rate", -1.0), ("baud", 12345), ("silence_timeout", 0.0),
    ("reconnect_interval", 0), ("current_sensitivity", 0.0), ("divider_ratio", 0.5),
    ("adc_reference", -5.0), ("port", ""), ("slow_rte", 1.0)])
def test_bad_parameters_are_named(name, value):
    with pytest.raises(ConfigError) as info:
        load_params({name: value})
    assert info.value.name == "/dock_connector/" + name


def test_cross_parameter_checks():
    assert c.check_connector_params(c.ConnectorParams(slow_rate=5.0, fast_rate=2.0))[0] == "fast_rate"
    assert c.check_connector_params(c.ConnectorParams(slow_rate=1.0, silence_timeout=0.8))[0] == "silence_timeout"


# -- the monitor (time passed in) -----------------------------------------------------------

def monitor(**kw):
    m = c.ConnectorMonitor(c.ConnectorParams(**kw))
    m.opened(0.0)
    return m


def frame(contact=True, voltage=645, current=550, status_extra=0):
    data = c.encode_response((c.CONTACT_BIT if contact else 0) | status_extra, voltage, current)
    return c.FrameParser().feed(data)[0]


def polls(m, t0, t1, step=0.001):
    n = 0
    t = t0
    while t < t1:
        if m.poll_due(t):
            m.request_sent(t)
            n += 1
        t += step
    return n


def test_slow_polling_until_docking_then_fast():
    m = monitor(slow_rate=1.0, fast_rate=20.0)
    assert polls(m, 0.0, 10.0) == 10
    m.set_docking_state(1, 10.0)   # SEARCHING_STATION: still slow
    assert not m.fast
    m.set_docking_state(2, 10.0)   # DOCKING_STATION: fast, and a poll right away
    assert m.fast and m.poll_due(10.0)
    assert polls(m, 10.0, 12.0) == 40
    m.set_docking_state(3, 12.0)   # MATING stays fast
    assert polls(m, 12.0, 13.0) == 20
    m.set_docking_state(0, 13.0)
    assert polls(m, 13.0, 23.0) in (10, 11)


def test_a_stall_does_not_burst_catch_up_requests():
    m = monitor(slow_rate=1.0, fast_rate=20.0)
    m.set_docking_state(3, 0.0)
    assert polls(m, 0.0, 0.2) == 4
    # the loop stalled for 2 s: one request now, then the normal rate again
    assert m.poll_due(2.2)
    m.request_sent(2.2)
    assert not m.poll_due(2.2) and not m.poll_due(2.24) and m.poll_due(2.25)


def test_no_poll_while_disconnected():
    m = c.ConnectorMonitor(c.ConnectorParams())
    assert not m.poll_due(100.0)


def test_unanswered_requests_are_timeouts():
    m = monitor()
    m.request_sent(0.0)
    m.on_frame(frame(), 0.01)
    m.request_sent(1.0)
    m.request_sent(2.0)   # the one at 1.0 was not answered
    m.request_sent(3.0)
    assert m.counts.timeouts == 2 and m.counts.requests == 4


def test_contact_only_from_a_fresh_frame():
    m = monitor(silence_timeout=2.5)
    assert m.reading(0.0).contact is False and not m.reading(0.0).fresh  # nothing received yet
    m.on_frame(frame(contact=True), 1.0)
    r = m.reading(1.5)
    assert r.fresh and r.contact and r.voltage == pytest.approx(645 * 5 / 1024 * 4)
    assert m.reading(3.5).contact is True
    silent = m.reading(3.6)   # 2.6 s after the last good frame
    assert not silent.fresh and silent.contact is False and math.isnan(silent.voltage)


def test_charging_needs_contact_and_current():
    m = monitor(charging_current_threshold=0.1)
    s = c.AdcScaling()
    m.on_frame(frame(contact=True, current=s.current_raw(1.0)), 0.0)
    assert m.charging(m.reading(0.0))
    m.on_frame(frame(contact=True, current=s.current_raw(0.0)), 0.1)
    assert not m.charging(m.reading(0.1))
    m.on_frame(frame(contact=False, current=s.current_raw(1.0)), 0.2)
    assert not m.charging(m.reading(0.2))
    assert not m.charging(m.reading(10.0))  # stale


@pytest.mark.parametrize("contact, amperes, errors, status, health", [
    (True, 1.0, 0, SupplyStatus.CHARGING, c.SupplyHealth.GOOD),
    (True, 0.05, 0, SupplyStatus.NOT_CHARGING, c.SupplyHealth.GOOD),      # contact, no charge
    (True, -0.5, 0, SupplyStatus.NOT_CHARGING, c.SupplyHealth.GOOD),
    (False, 1.0, 0, SupplyStatus.DISCHARGING, c.SupplyHealth.GOOD),       # current without contact
    (False, -0.5, 0, SupplyStatus.DISCHARGING, c.SupplyHealth.GOOD),
    (True, 1.0, 0x10, SupplyStatus.CHARGING, c.SupplyHealth.UNSPEC_FAILURE),   # error bit 4
    (False, -0.5, 0x80, SupplyStatus.DISCHARGING, c.SupplyHealth.UNSPEC_FAILURE),  # error bit 7
    (True, 1.0, 0x0B, SupplyStatus.CHARGING, c.SupplyHealth.GOOD),        # relay and bit 3: no errors
])
def test_battery_state_status_and_health(contact, amperes, errors, status, health):
    m = monitor(charging_current_threshold=0.1)
    m.on_frame(frame(contact=contact, current=c.AdcScaling().current_raw(amperes), status_extra=errors), 0.0)
    assert m.supply(m.reading(0.0)) == (status, health)


def test_battery_state_is_unknown_without_fresh_data():
    m = monitor(silence_timeout=2.5)
    unknown = (SupplyStatus.UNKNOWN, c.SupplyHealth.UNKNOWN)
    assert m.supply(m.reading(0.0)) == unknown                  # nothing received yet
    m.on_frame(frame(contact=True, status_extra=0x10), 1.0)
    assert m.supply(m.reading(1.0)) != unknown
    assert m.supply(m.reading(3.6)) == unknown                  # silent for silence_timeout
    m.on_frame(frame(contact=True), 4.0)
    m.lost(4.5)
    assert m.supply(m.reading(4.5)) == unknown                  # the port failed


def test_polling_states_are_the_approach_states():
    m = monitor()
    assert m.docking_state == DockingState.IDLE and not m.fast
    m.set_docking_state(7, 0.0)                                  # not a state: slow
    assert not m.fast


def test_reconnect_policy():
    m = c.ConnectorMonitor(c.ConnectorParams(reconnect_interval=2.0))
    assert m.open_due(0.0)
    m.open_failed(0.0)
    assert not m.open_due(1.9) and m.open_due(2.0)
    m.opened(2.0)
    assert m.counts.reconnects == 0 and m.counts.open_failures == 1 and m.poll_due(2.0)
    m.on_frame(frame(contact=True), 4.9)
    assert m.reading(5.0).contact
    m.lost(5.0)
    assert not m.reading(5.0).contact and not m.reading(5.0).fresh  # at once, not after a timeout
    assert not m.poll_due(5.0) and not m.open_due(6.0) and m.open_due(7.0)
    m.opened(7.0)
    assert m.counts.reconnects == 1 and m.counts.port_errors == 1


# -- what the node publishes when ------------------------------------------------

def publications(m, t0, t1, step=0.01):
    """(time, Publish) of every publication the node's loop would make, polling every ``step``
    from ``t0`` until before ``t1``."""
    out = []
    for k in range(int(round((t1 - t0) / step))):
        t = t0 + k * step
        what = m.publication(t)
        if what is not c.Publish.NOTHING:
            out.append((t, what))
    return out


def assert_publications(found, expected, step=0.01):
    """``found`` (``publications``) is ``expected``: the same kinds, each within one loop step
    (the float sums of the times may move one by a step)."""
    assert [w for _, w in found] == [w for _, w in expected], found
    for (t, _), (e, _) in zip(found, expected):
        assert t == pytest.approx(e, abs=step * 1.01), found


def test_a_frame_is_published_once_and_never_re_sent():
    """A frame at t = 0 and none after: its contact is published once; at 0.5, 1.0 and 2.0 s it
    is not re-sent (a Bool has no stamp: the core would age it from the re-send); after
    silence_timeout a False, "unknown" (battery present=False) heartbeat every slow period."""
    m = monitor(slow_rate=1.0, silence_timeout=2.5)
    m.on_frame(frame(contact=True), 0.0)
    assert m.publication(0.0) is c.Publish.FRAME and m.reading(0.0).contact
    for t in (0.0, 0.5, 1.0, 2.0, 2.5):
        assert m.publication(t) is c.Publish.NOTHING, t
    assert m.reading(2.5).fresh and m.reading(2.5).contact    # fresh, yet not re-sent
    assert m.publication(2.51) is c.Publish.UNKNOWN           # stale: unknown at once
    assert not m.reading(2.51).contact and not m.reading(2.51).fresh
    assert_publications(publications(m, 2.52, 5.6), [(3.51, c.Publish.UNKNOWN),
                                                     (4.51, c.Publish.UNKNOWN),
                                                     (5.51, c.Publish.UNKNOWN)])


def test_the_loop_publishes_the_last_frame_once_then_unknown():
    """The node's loop (every 10 ms) after a last frame at 0: one FRAME, nothing while it is
    fresh, then UNKNOWN once per slow period."""
    m = monitor(slow_rate=1.0, silence_timeout=2.5)
    m.on_frame(frame(contact=True), 0.0)
    assert_publications(publications(m, 0.0, 5.0), [(0.0, c.Publish.FRAME), (2.51, c.Publish.UNKNOWN),
                                                    (3.51, c.Publish.UNKNOWN), (4.51, c.Publish.UNKNOWN)])


def test_each_new_frame_is_published_once():
    m = monitor(slow_rate=1.0, fast_rate=20.0, silence_timeout=2.5)
    m.set_docking_state(DockingState.MATING, 0.0)
    assert m.publication(0.0) is c.Publish.UNKNOWN            # nothing received yet
    count = 0
    t = 0.0
    while t < 1.0:                                            # 20 Hz answers, a 100 Hz loop
        if round(t * 100) % 5 == 0:
            m.on_frame(frame(contact=True), t)
        if m.publication(t) is c.Publish.FRAME:
            count += 1
        t += 0.01
    assert count == 20
    m.on_frame(frame(contact=True), 1.0)
    m.on_frame(frame(contact=False), 1.0)                     # two in one read: the last, once
    assert m.publication(1.0) is c.Publish.FRAME and not m.reading(1.0).contact
    assert m.publication(1.0) is c.Publish.NOTHING


def test_unknown_at_once_when_the_port_is_lost_and_while_it_is_closed():
    m = monitor(slow_rate=2.0, reconnect_interval=2.0)
    assert m.publication(0.0) is c.Publish.UNKNOWN            # opened, no answer yet
    m.on_frame(frame(contact=True), 0.1)
    assert m.publication(0.1) is c.Publish.FRAME
    assert m.publication(0.2) is c.Publish.NOTHING
    m.lost(0.3)
    assert m.publication(0.3) is c.Publish.UNKNOWN            # not after silence_timeout
    assert_publications(publications(m, 0.31, 1.85), [(0.81, c.Publish.UNKNOWN),
                                                      (1.31, c.Publish.UNKNOWN),
                                                      (1.81, c.Publish.UNKNOWN)])
    m.opened(2.3)
    m.on_frame(frame(contact=True), 2.35)
    assert m.publication(2.35) is c.Publish.FRAME


def test_a_port_that_never_opens_gives_unknown_every_slow_period():
    m = c.ConnectorMonitor(c.ConnectorParams(slow_rate=5.0))
    assert_publications(publications(m, 0.0, 1.0), [(0.2 * k, c.Publish.UNKNOWN) for k in range(5)])
