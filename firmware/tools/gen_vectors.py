#!/usr/bin/env python3
"""
Turn docs/protocol_vectors.json into a C header for the firmware's host tests.

The C tests need no JSON parser: every vector becomes a C initializer (bytes as escaped string
literals with their lengths, fields as designated initializers of the protocol.h structs,
floats as exact hexadecimal constants). The script is strict: a key it does not know, in a
frame's fields or a watchdog event, is an error, so that a new kind of vector cannot be
skipped silently by the C tests.

    python3 firmware/tools/gen_vectors.py docs/protocol_vectors.json build/vectors.h
"""

import json
import pathlib
import struct
import sys

REASONS = ('overrun', 'cobs', 'short', 'crc', 'version', 'type', 'length')

# type: (struct member, C struct, [(json key, C field)]); arrays as 'counts[0]'.
FRAME_FIELDS = {
    0x01: ('tm', [('t_us', 't_us'), ('counts0', 'counts[0]'), ('counts1', 'counts[1]'),
                  ('current_ma0', 'current_ma[0]'), ('current_ma1', 'current_ma[1]'),
                  ('supply_mv', 'supply_mv'), ('duty0', 'duty[0]'), ('duty1', 'duty[1]'),
                  ('status', 'status'), ('last_cmd_seq', 'last_cmd_seq'),
                  ('rx_bad', 'rx_bad')]),
    0x02: ('cmd', [('flags', 'flags'), ('duty0', 'duty[0]'), ('duty1', 'duty[1]')]),
    0x03: ('cfg', [('period_us', 'period_us'), ('watchdog_ms', 'watchdog_ms'),
                   ('duty_limit', 'duty_limit'), ('current_limit_ma', 'current_limit_ma')]),
    0x04: ('ack', [('result', 'result'), ('field', 'field'), ('period_us', 'config.period_us'),
                   ('watchdog_ms', 'config.watchdog_ms'), ('duty_limit', 'config.duty_limit'),
                   ('current_limit_ma', 'config.current_limit_ma')]),
    0x05: ('info', [('protocol', 'protocol'), ('fw_major', 'fw_major'),
                    ('fw_minor', 'fw_minor'), ('fw_patch', 'fw_patch'),
                    ('variant', 'variant'), ('period_us', 'config.period_us'),
                    ('watchdog_ms', 'config.watchdog_ms'), ('duty_limit', 'config.duty_limit'),
                    ('current_limit_ma', 'config.current_limit_ma')]),
    0x06: ('none', []),
    0x10: ('truth', [('t_us', 't_us'), ('q0', 'q[0]'), ('q1', 'q[1]'), ('qd0', 'qd[0]'),
                     ('qd1', 'qd[1]'), ('tau0', 'tau[0]'), ('tau1', 'tau[1]')]),
    0x11: ('reset', [('q0', 'q[0]'), ('q1', 'q[1]')]),
}
FLOAT_TYPES = (0x10, 0x11)


class VectorError(ValueError):
    """The vectors file holds something this generator does not understand."""


def c_bytes(hex_text):
    """Return (C string literal, length) for a hex string."""
    data = bytes.fromhex(hex_text)
    return '"' + ''.join(f'\\x{b:02x}' for b in data) + '"', len(data)


def c_int(value):
    """Return an integer constant that is valid C for every int32 value."""
    value = int(value)
    if value == -2 ** 31:
        return '(-2147483647 - 1)'
    return str(value)


def c_float(value):
    """Return an exact float constant (the JSON value must be a binary32 value)."""
    value = float(value)
    if struct.unpack('<f', struct.pack('<f', value))[0] != value:
        raise VectorError(f'{value!r} is not exactly representable as f32')
    if value == 0.0:
        return '-0.0f' if str(value).startswith('-') else '0.0f'
    return f'{value.hex()}f'


def frame_initializer(frame):
    """Return the C initializer of one frame vector."""
    type_ = frame['type']
    if type_ not in FRAME_FIELDS:
        raise VectorError(f'frame {frame["name"]!r}: unknown type {type_}')
    member, fields = FRAME_FIELDS[type_]
    known = {key for key, _ in fields}
    unknown = set(frame['fields']) - known
    missing = known - set(frame['fields'])
    if unknown or missing:
        raise VectorError(f'frame {frame["name"]!r}: fields {sorted(unknown)} unknown, '
                          f'{sorted(missing)} missing')
    parts = []
    for key, cfield in fields:
        convert = c_float if type_ in FLOAT_TYPES and key != 't_us' else c_int
        parts.append(f'.{member}.{cfield} = {convert(frame["fields"][key])}')
    payload, payload_len = c_bytes(frame['payload_hex'])
    wire, wire_len = c_bytes(frame['wire_hex'])
    head = [f'.name = {json.dumps(frame["name"])}', f'.type = {type_}', f'.seq = {frame["seq"]}',
            f'.payload = (const uint8_t *){payload}', f'.payload_len = {payload_len}',
            f'.wire = (const uint8_t *){wire}', f'.wire_len = {wire_len}']
    return '    {' + ', '.join(head + parts) + '},'


def event_initializer(event):
    """Return the C initializer of one watchdog event."""
    kind = event['event']
    allowed = {'t_us', 'event', 'expect'}
    parts = [f'.t_us = {c_int(event["t_us"])}']
    expect = event['expect']
    if kind == 'command':
        allowed |= {'seq', 'flags', 'duty'}
        parts += ['.kind = EV_COMMAND', f'.seq = {event["seq"]}', f'.flags = {event["flags"]}',
                  f'.duty = {{{event["duty"][0]}, {event["duty"][1]}}}']
        expect_keys = {'status', 'duty', 'last_cmd_seq'}
    elif kind == 'tick':
        allowed |= {'current_ma', 'supply_mv', 'driver_fault'}
        parts.append('.kind = EV_TICK')
        if 'current_ma' in event:
            parts.append(f'.current_ma = {{{event["current_ma"][0]}, {event["current_ma"][1]}}}')
        if 'supply_mv' in event:
            parts += ['.has_supply = 1', f'.supply_mv = {event["supply_mv"]}']
        if event.get('driver_fault', False):
            parts.append('.driver_fault = 1')
        expect_keys = {'status', 'duty', 'last_cmd_seq'}
    elif kind == 'config':
        allowed |= {'config'}
        c = event['config']
        parts += ['.kind = EV_CONFIG', f'.config = {{{c[0]}, {c[1]}, {c[2]}, {c[3]}}}']
        expect_keys = {'result', 'field', 'config'}
    else:
        raise VectorError(f'unknown watchdog event {kind!r}')
    if set(event) - allowed:
        raise VectorError(f'{kind} event at {event["t_us"]}: unknown keys '
                          f'{sorted(set(event) - allowed)}')
    if set(expect) - expect_keys:
        raise VectorError(f'{kind} event at {event["t_us"]}: unknown expectations '
                          f'{sorted(set(expect) - expect_keys)}')
    if kind == 'config':
        c = expect['config']
        parts += [f'.expect_result = {expect["result"]}', f'.expect_field = {expect["field"]}',
                  f'.expect_config = {{{c[0]}, {c[1]}, {c[2]}, {c[3]}}}']
    else:
        parts += [f'.expect_status = {expect["status"]}',
                  f'.expect_duty = {{{expect["duty"][0]}, {expect["duty"][1]}}}']
        if 'last_cmd_seq' in expect:
            parts += ['.has_last = 1', f'.expect_last = {expect["last_cmd_seq"]}']
    return '        {' + ', '.join(parts) + '},'


def render(vectors, source):
    """Return the header's text."""
    if vectors['protocol_version'] != 1:
        raise VectorError(f'protocol_version {vectors["protocol_version"]} is not 1')
    out = [f'/* Generated from {source} by firmware/tools/gen_vectors.py; do not edit. */',
           '#ifndef SOLARTRACK_TEST_VECTORS_H', '#define SOLARTRACK_TEST_VECTORS_H', '',
           '#include <stddef.h>', '#include <stdint.h>', '', '#include "protocol.h"', '',
           'typedef struct { const uint8_t *data; size_t len; uint16_t crc; } vec_crc_t;',
           'typedef struct { const uint8_t *decoded; size_t decoded_len; '
           'const uint8_t *encoded; size_t encoded_len; } vec_cobs_t;',
           'typedef struct {', '    const char *name;', '    uint8_t type;', '    uint16_t seq;',
           '    const uint8_t *payload;', '    size_t payload_len;', '    const uint8_t *wire;',
           '    size_t wire_len;', '    proto_telemetry_t tm;', '    proto_command_t cmd;',
           '    proto_config_t cfg;', '    proto_config_ack_t ack;', '    proto_info_t info;',
           '    proto_sim_truth_t truth;', '    proto_sim_reset_t reset;', '    int none;',
           '} vec_frame_t;',
           'typedef struct { const char *name; enum proto_drop reason; const uint8_t *wire; '
           'size_t wire_len; } vec_bad_t;',
           'typedef struct { uint8_t type; uint16_t seq; } vec_stream_frame_t;',
           'enum vec_event_kind { EV_TICK = 1, EV_COMMAND, EV_CONFIG };',
           'typedef struct {', '    enum vec_event_kind kind;', '    uint32_t t_us;',
           '    uint16_t seq;', '    uint8_t flags;', '    int16_t duty[2];',
           '    int16_t current_ma[2];', '    int has_supply;', '    uint16_t supply_mv;',
           '    int driver_fault;', '    uint16_t config[4];', '    uint16_t expect_status;',
           '    int16_t expect_duty[2];', '    int has_last;', '    uint16_t expect_last;',
           '    uint8_t expect_result;', '    uint8_t expect_field;',
           '    uint16_t expect_config[4];', '} vec_event_t;',
           'typedef struct { const char *name; uint16_t config[4]; const vec_event_t *events; '
           'size_t n_events; } vec_scenario_t;', '']

    out.append('static const vec_crc_t VEC_CRC[] = {')
    for v in vectors['crc16_ccitt_false']:
        data, n = c_bytes(v['data_hex'])
        out.append(f'    {{(const uint8_t *){data}, {n}, 0x{v["crc"]:04X}u}},')
    out += ['};', '']

    out.append('static const vec_cobs_t VEC_COBS[] = {')
    for v in vectors['cobs']:
        dec, dn = c_bytes(v['decoded_hex'])
        enc, en = c_bytes(v['encoded_hex'])
        out.append(f'    {{(const uint8_t *){dec}, {dn}, (const uint8_t *){enc}, {en}}},')
    out += ['};', '']

    out.append('static const vec_frame_t VEC_FRAMES[] = {')
    out += [frame_initializer(f) for f in vectors['frames']]
    out += ['};', '']

    out.append('static const vec_bad_t VEC_BAD[] = {')
    for v in vectors['bad_frames']:
        if v['reason'] not in REASONS:
            raise VectorError(f'bad frame {v["name"]!r}: unknown reason {v["reason"]!r}')
        wire, n = c_bytes(v['wire_hex'])
        reason = 'PROTO_DROP_' + v['reason'].upper()
        out.append(f'    {{{json.dumps(v["name"])}, {reason}, (const uint8_t *){wire}, {n}}},')
    out += ['};', '']

    stream = vectors['stream']
    wire, n = c_bytes(stream['wire_hex'])
    out.append(f'static const uint8_t *const VEC_STREAM = (const uint8_t *){wire};')
    out.append(f'static const size_t VEC_STREAM_LEN = {n};')
    out.append(f'static const uint32_t VEC_STREAM_DROPPED = {stream["dropped"]};')
    out.append('static const vec_stream_frame_t VEC_STREAM_FRAMES[] = {')
    out += [f'    {{{f["type"]}, {f["seq"]}}},' for f in stream['frames']]
    out += ['};', '']

    for i, scenario in enumerate(vectors['watchdog']):
        out.append(f'static const vec_event_t VEC_WD_EVENTS_{i}[] = {{')
        out += [event_initializer(e) for e in scenario['events']]
        out += ['};']
    out.append('static const vec_scenario_t VEC_WATCHDOG[] = {')
    for i, scenario in enumerate(vectors['watchdog']):
        c = scenario['config']
        out.append(f'    {{{json.dumps(scenario["name"])}, {{{c[0]}, {c[1]}, {c[2]}, {c[3]}}}, '
                   f'VEC_WD_EVENTS_{i}, {len(scenario["events"])}}},')
    out += ['};', '', '#define VEC_COUNT(a) (sizeof(a) / sizeof((a)[0]))', '',
            '#endif /* SOLARTRACK_TEST_VECTORS_H */', '']
    return '\n'.join(out)


def main(argv):
    if len(argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    source = pathlib.Path(argv[1])
    vectors = json.loads(source.read_text(encoding='utf-8'))
    try:
        text = render(vectors, source.name)
    except (VectorError, KeyError) as error:
        print(f'gen_vectors: {source}: {error}', file=sys.stderr)
        return 1
    pathlib.Path(argv[2]).write_text(text, encoding='utf-8')
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv))
