"""
Property tests of the codec (hypothesis): no crash, no bad CRC accepted, resync, round trip.

The accepted-frame check recomputes the CRC with an independent bitwise implementation.
"""

import struct

from hypothesis import given, settings
from hypothesis import strategies as st
from solartrack_sim.link import protocol as p

# The suite's profile (test/conftest.py) is derandomized; this module's examples per test.
EXAMPLES = settings(max_examples=300)

u16 = st.integers(0, 0xFFFF)
i16 = st.integers(-0x8000, 0x7FFF)
u32 = st.integers(0, 0xFFFFFFFF)
i32 = st.integers(-0x80000000, 0x7FFFFFFF)
u8 = st.integers(0, 0xFF)
f32 = st.floats(width=32, allow_nan=False)

MESSAGES = st.one_of(
    st.builds(p.Telemetry, u32, i32, i32, i16, i16, u16, i16, i16, u16, u16, u16),
    st.builds(p.Command, u8, i16, i16),
    st.builds(p.Config, u16, u16, u16, u16),
    st.builds(p.ConfigAck, u8, u8, u16, u16, u16, u16),
    st.builds(p.Info, u8, u8, u8, u8, u8, u16, u16, u16, u16),
    st.just(p.InfoRequest()),
    st.builds(p.SimTruth, u32, f32, f32, f32, f32, f32, f32),
    st.builds(p.SimReset, f32, f32),
)


def crc_bitwise(data):
    crc = 0xFFFF
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
    return crc


def check_accepted(frames, wire):
    """Every accepted frame re-encodes to bytes present in the stream, with a valid CRC."""
    for frame in frames:
        payload = p.encode_payload(frame.message, frame.seq)
        assert crc_bitwise(payload[:-2]) == struct.unpack('<H', payload[-2:])[0]
        assert p.cobs.encode(payload) + b'\x00' in wire
        cls, layout, _ = p.TYPES[frame.type]
        assert isinstance(frame.message, cls)


@EXAMPLES
@given(MESSAGES, u16)
def test_every_valid_frame_round_trips(message, seq):
    wire = p.encode(message, seq)
    assert len(wire) <= p.MAX_FRAME and wire.count(0) == 1 and wire[-1] == 0
    frames = p.Decoder(accept=None).feed(wire)
    assert frames == [p.Frame(p._TYPE_OF[type(message)][0], seq, message)]


@EXAMPLES
@given(st.binary(max_size=2000))
def test_random_bytes_never_crash_and_never_yield_a_bad_frame(data):
    decoder = p.Decoder(accept=None)
    frames = decoder.feed(data)
    check_accepted(frames, data)
    assert decoder.frames == len(frames)


@EXAMPLES
@given(st.lists(MESSAGES, min_size=1, max_size=8), u16, st.binary(max_size=300),
       st.data())
def test_resynchronises_after_garbage(messages, seq, garbage, data):
    """Garbage (then a flush zero) before a run of frames costs none of them."""
    wire = b''.join(p.encode(m, seq + i) for i, m in enumerate(messages))
    stream = garbage + b'\x00' + wire
    chunk = data.draw(st.integers(1, 80))
    decoder = p.Decoder(accept=None)
    frames = []
    for start in range(0, len(stream), chunk):
        frames += decoder.feed(stream[start:start + chunk])
    check_accepted(frames, stream)
    assert [f.message for f in frames[-len(messages):]] == messages


@EXAMPLES
@given(st.lists(MESSAGES, min_size=1, max_size=6), st.data())
def test_corrupted_frames_are_dropped_not_misread(messages, data):
    """Flip, delete or insert bytes: whatever is accepted has a valid CRC and the rest survive."""
    frames_wire = [bytearray(p.encode(m, i)) for i, m in enumerate(messages)]
    damaged = data.draw(st.sets(st.integers(0, len(messages) - 1)))
    for index in damaged:
        frame = frames_wire[index]
        kind = data.draw(st.sampled_from(['flip', 'delete', 'insert', 'truncate']))
        pos = data.draw(st.integers(0, len(frame) - 2))
        if kind == 'flip':
            frame[pos] ^= data.draw(st.integers(1, 255))
        elif kind == 'delete':
            del frame[pos]
        elif kind == 'insert':
            frame.insert(pos, data.draw(st.integers(1, 255)))
        else:
            del frame[pos:-1]
    stream = b''.join(bytes(f) for f in frames_wire)
    decoder = p.Decoder(accept=None)
    frames = decoder.feed(stream)
    check_accepted(frames, stream)
    # A frame whose neighbours are intact is decoded whenever it was not damaged itself
    # (a damaged frame can merge with the next one only if its delimiter was hit).
    intact = [messages[i] for i in range(len(messages))
              if i not in damaged and (i - 1) not in damaged]
    got = [f.message for f in frames]
    for message in intact:
        assert message in got


@EXAMPLES
@given(st.binary(min_size=1, max_size=64), u16)
def test_a_crc_error_anywhere_is_caught(body, seq):
    """Every single-bit error in a payload is detected (CRC-16 detects all of them)."""
    head = p.HEADER.pack(p.VERSION, p.COMMAND, seq) + body[:5]
    payload = head + p.CRC.pack(p.crc16(head))
    for bit in range(len(payload) * 8):
        bad = bytearray(payload)
        bad[bit // 8] ^= 1 << (bit % 8)
        decoder = p.Decoder(accept=None)
        assert decoder.feed(p.cobs.encode(bytes(bad)) + b'\x00') == []
