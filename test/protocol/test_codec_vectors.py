"""
The Python codec against docs/protocol_vectors.json (an independent encoder's output).

Every vector frame encodes to exactly its wire bytes and decodes to exactly its fields; every
bad frame is dropped with exactly its reason; the mixed stream yields exactly its frames.
"""

import json
import math
import pathlib
import struct
import subprocess
import sys

import pytest
from solartrack_sim.link import protocol as p

ROOT = pathlib.Path(__file__).resolve().parents[2]
VECTORS = json.loads((ROOT / 'docs' / 'protocol_vectors.json').read_text())
CLASSES = {t: cls for t, (cls, _, _) in p.TYPES.items()}


def f32(x):
    return struct.unpack('<f', struct.pack('<f', x))[0]


@pytest.mark.parametrize('vector', VECTORS['crc16_ccitt_false'], ids=lambda v: v['data_hex'])
def test_crc_vectors(vector):
    assert p.crc16(bytes.fromhex(vector['data_hex'])) == vector['crc']


def test_crc_check_value():
    # The catalogued check value of CRC-16/CCITT-FALSE (a.k.a. CRC-16/IBM-3740).
    assert p.crc16(b'123456789') == 0x29B1


@pytest.mark.parametrize('vector', VECTORS['frames'], ids=lambda v: v['name'])
def test_frame_encodes_to_the_wire_bytes(vector):
    message = CLASSES[vector['type']](**vector['fields'])
    assert p.encode(message, vector['seq']).hex() == vector['wire_hex']


@pytest.mark.parametrize('vector', VECTORS['frames'], ids=lambda v: v['name'])
def test_frame_decodes_to_the_fields(vector):
    decoder = p.Decoder(accept=None)
    frames = decoder.feed(bytes.fromhex(vector['wire_hex']))
    assert len(frames) == 1 and decoder.bad == 0
    frame = frames[0]
    assert (frame.type, frame.seq) == (vector['type'], vector['seq'])
    got = frame.message._asdict()
    for name, value in vector['fields'].items():
        if isinstance(value, float):
            assert got[name] == f32(value) and math.isfinite(got[name])
        else:
            assert got[name] == value, name


@pytest.mark.parametrize('vector', VECTORS['frames'], ids=lambda v: v['name'])
def test_direction_filter(vector):
    """A host never accepts a host -> board type, a board never a board -> host one."""
    direction = p.TYPES[vector['type']][2]
    other = 'host' if direction == 'board' else 'board'
    assert len(p.Decoder(accept=direction).feed(bytes.fromhex(vector['wire_hex']))) == 1
    decoder = p.Decoder(accept=other)
    assert decoder.feed(bytes.fromhex(vector['wire_hex'])) == []
    assert decoder.dropped['type'] == 1


@pytest.mark.parametrize('vector', VECTORS['bad_frames'], ids=lambda v: v['name'])
def test_bad_frame_dropped_for_its_reason(vector):
    decoder = p.Decoder(accept=None)
    assert decoder.feed(bytes.fromhex(vector['wire_hex'])) == []
    assert decoder.dropped[vector['reason']] == 1
    assert decoder.bad == 1


@pytest.mark.parametrize('chunk', [1, 2, 3, 7, 64, 10_000])
def test_stream_in_any_chunking(chunk):
    stream = VECTORS['stream']
    data = bytes.fromhex(stream['wire_hex'])
    decoder = p.Decoder(accept=None)
    frames = []
    for start in range(0, len(data), chunk):
        frames += decoder.feed(data[start:start + chunk])
    assert [{'type': f.type, 'seq': f.seq} for f in frames] == stream['frames']
    assert decoder.bad == stream['dropped']


@pytest.mark.parametrize('vector', VECTORS['cobs'], ids=lambda v: v['decoded_hex'][:16])
def test_cobs_vectors_of_the_library(vector):
    """The cobs package encodes as the hand-written COBS of the generator."""
    from cobs import cobs
    assert cobs.encode(bytes.fromhex(vector['decoded_hex'])).hex() == vector['encoded_hex']
    assert cobs.decode(bytes.fromhex(vector['encoded_hex'])).hex() == vector['decoded_hex']


def test_overrun_then_recovers():
    decoder = p.Decoder(accept='host')
    good = p.encode(p.Command(1, 5, 6), 9)
    frames = decoder.feed(b'\x41' * 40) + decoder.feed(b'\x41' * 40 + good[:3])
    frames += decoder.feed(good[3:] + good)
    # The overrun swallows everything up to its zero (the first copy's end): one overrun.
    assert decoder.dropped['overrun'] == 1
    assert [f.message for f in frames] == [p.Command(1, 5, 6)]


def test_longest_legal_frame_passes_and_one_more_byte_overruns():
    """65 encoded bytes before the delimiter are legal, 66 are an overrun."""
    decoder = p.Decoder(accept=None)
    body = bytes(range(1, 60))                # 59 bytes: a 65-byte payload after COBS
    frame = p.cobs.encode(body) + b'\x00'
    assert len(frame) - 1 == 60
    decoder.feed(b'\x01' * 5 + frame)         # 65 bytes: decoded (and dropped by its CRC)
    assert decoder.dropped['overrun'] == 0
    decoder.feed(b'\x01' * 6 + frame)         # 66 bytes
    assert decoder.dropped['overrun'] == 1


def test_sequence_counter_counts_gaps_across_the_wrap():
    counter = p.SequenceCounter()
    for seq in (65533, 65534, 1, 2, 2, 5):
        counter.update(seq)
    assert counter.lost == 2 + 2 and counter.repeated == 1     # 65535, 0 and 3, 4


def test_unwrap_us():
    t = None
    seen = []
    for raw in (4294966000, 4294967000, 3704, 4704, 4600):
        t = p.unwrap_us(t, raw)
        seen.append(t)
    assert seen == [4294966000, 4294967000, 4294970999 + 1, 4294972000, 4294971896]


def test_check_config_names_the_first_field_out_of_range():
    assert p.check_config(p.Config()) == (p.ACK_OK, p.ACK_NO_FIELD)
    assert p.check_config(p.Config(watchdog_ms=0)) == (p.ACK_OUT_OF_RANGE, 1)
    assert p.check_config(p.Config(period_us=249, duty_limit=20000)) == (p.ACK_OUT_OF_RANGE, 0)


def test_documented_tables_match_the_vectors_file():
    """docs/protocol.md's generated tables and protocol_vectors.json are current."""
    result = subprocess.run([sys.executable, str(ROOT / 'scripts' / 'protocol_vectors.py'),
                             '--check'], capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr
