#!/usr/bin/env python3
"""
Write the protocol's test vectors: docs/protocol_vectors.json, docs/protocol.md's tables.

This script is a second, deliberately plain implementation of docs/protocol.md's framing (a
bitwise CRC loop, a hand-written COBS encoder, ``struct`` layouts written out here): the
project's codec (``solartrack_sim.link.protocol``, which uses the ``cobs`` package and
``binascii.crc_hqx``) and the firmware's C codec are tested against its output, never against
their own. The watchdog scenarios' expected states are written by hand from section 3 of the
protocol, not computed.

    python scripts/protocol_vectors.py           # rewrite both files
    python scripts/protocol_vectors.py --check   # exit 1 if either is out of date
"""

import argparse
import json
import pathlib
import struct
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
JSON_PATH = ROOT / 'docs' / 'protocol_vectors.json'
MD_PATH = ROOT / 'docs' / 'protocol.md'
BEGIN = ('<!-- vectors:begin (generated from protocol_vectors.json by '
         'scripts/protocol_vectors.py; a test checks it) -->')
END = '<!-- vectors:end -->'

VERSION = 1
# type: (name, struct layout of the body after the header, field names)
LAYOUTS = {
    0x01: ('TELEMETRY', '<IiihhHhhHHH',
           ['t_us', 'counts0', 'counts1', 'current_ma0', 'current_ma1', 'supply_mv', 'duty0',
            'duty1', 'status', 'last_cmd_seq', 'rx_bad']),
    0x02: ('COMMAND', '<Bhh', ['flags', 'duty0', 'duty1']),
    0x03: ('CONFIG', '<HHHH', ['period_us', 'watchdog_ms', 'duty_limit', 'current_limit_ma']),
    0x04: ('CONFIG_ACK', '<BBHHHH', ['result', 'field', 'period_us', 'watchdog_ms', 'duty_limit',
                                     'current_limit_ma']),
    0x05: ('INFO', '<BBBBBHHHH', ['protocol', 'fw_major', 'fw_minor', 'fw_patch', 'variant',
                                  'period_us', 'watchdog_ms', 'duty_limit', 'current_limit_ma']),
    0x06: ('INFO_REQUEST', '<', []),
    0x10: ('SIM_TRUTH', '<Iffffff', ['t_us', 'q0', 'q1', 'qd0', 'qd1', 'tau0', 'tau1']),
    0x11: ('SIM_RESET', '<ff', ['q0', 'q1']),
}


def crc16_ccitt_false(data):
    """CRC-16/CCITT-FALSE, bit by bit."""
    crc = 0xFFFF
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) if crc & 0x8000 else (crc << 1)
            crc &= 0xFFFF
    return crc


def cobs_encode(data):
    """
    COBS, as in Cheshire and Baker's paper: code byte = distance to the next zero.

    A block of 254 non-zero bytes that ends the data is not followed by a code byte 0x01
    (the common convention, e.g. Wikipedia's examples and the cobs package; frames here are
    shorter than 254 bytes, so only this vector sees it).
    """
    out = bytearray()
    block = bytearray()
    full_at_end = False
    for byte in data:
        full_at_end = False
        if byte == 0:
            out.append(len(block) + 1)
            out += block
            block = bytearray()
        else:
            block.append(byte)
            if len(block) == 254:
                out.append(255)
                out += block
                block = bytearray()
                full_at_end = True
    if not full_at_end:
        out.append(len(block) + 1)
        out += block
    return bytes(out)


def payload(type_, seq, fields, version=VERSION, body=None):
    name, layout, names = LAYOUTS[type_]
    if body is None:
        body = struct.pack(layout, *[fields[n] for n in names])
    head = struct.pack('<BBH', version, type_, seq) + body
    return head + struct.pack('<H', crc16_ccitt_false(head))


def wire(data):
    return cobs_encode(data) + b'\x00'


def frame_vector(name, type_, seq, fields):
    data = payload(type_, seq, fields)
    return {'name': name, 'type': type_, 'type_name': LAYOUTS[type_][0], 'seq': seq,
            'fields': fields, 'payload_hex': data.hex(), 'wire_hex': wire(data).hex()}


def frames():
    f = []
    f.append(frame_vector('telemetry at rest after reset', 0x01, 0, {
        't_us': 1000, 'counts0': 0, 'counts1': 0, 'current_ma0': 0, 'current_ma1': 0,
        'supply_mv': 12000, 'duty0': 0, 'duty1': 0, 'status': 0x0060, 'last_cmd_seq': 0,
        'rx_bad': 0}))
    f.append(frame_vector('telemetry tracking, negative counts and currents', 0x01, 4660, {
        't_us': 3_600_000_123, 'counts0': -1234567, 'counts1': 363, 'current_ma0': -215,
        'current_ma1': 1870, 'supply_mv': 11987, 'duty0': -733, 'duty1': 2500,
        'status': 0x0001, 'last_cmd_seq': 4659, 'rx_bad': 3}))
    f.append(frame_vector('telemetry after a watchdog trip (seq wraps)', 0x01, 65535, {
        't_us': 4_294_967_295, 'counts0': 2_147_483_647, 'counts1': -2_147_483_648,
        'current_ma0': 32767, 'current_ma1': -32768, 'supply_mv': 65535, 'duty0': 0,
        'duty1': 0, 'status': 0x0002, 'last_cmd_seq': 65535, 'rx_bad': 65535}))
    f.append(frame_vector('command enable', 0x02, 1,
                          {'flags': 1, 'duty0': 2000, 'duty1': -3000}))
    f.append(frame_vector('command disable (all zero body)', 0x02, 256, {
        'flags': 0, 'duty0': 0, 'duty1': 0}))
    f.append(frame_vector('command clear faults and enable, full scale', 0x02, 65535, {
        'flags': 3, 'duty0': 10000, 'duty1': -10000}))
    f.append(frame_vector('command in current mode (68 mA, -12.5 mA)', 0x02, 77, {
        'flags': 5, 'duty0': 680, 'duty1': -125}))
    f.append(frame_vector('config defaults', 0x03, 2, {
        'period_us': 1000, 'watchdog_ms': 5, 'duty_limit': 10000, 'current_limit_ma': 0}))
    f.append(frame_vector('config ack ok', 0x04, 7, {
        'result': 0, 'field': 255, 'period_us': 1000, 'watchdog_ms': 20, 'duty_limit': 8000,
        'current_limit_ma': 3000}))
    f.append(frame_vector('config ack out of range (watchdog_ms)', 0x04, 8, {
        'result': 1, 'field': 1, 'period_us': 1000, 'watchdog_ms': 5, 'duty_limit': 10000,
        'current_limit_ma': 0}))
    f.append(frame_vector('info of the QEMU build', 0x05, 0, {
        'protocol': 1, 'fw_major': 0, 'fw_minor': 1, 'fw_patch': 0, 'variant': 1,
        'period_us': 1000, 'watchdog_ms': 5, 'duty_limit': 10000, 'current_limit_ma': 0}))
    f.append(frame_vector('info request', 0x06, 3, {}))
    f.append(frame_vector('sim truth', 0x10, 100, {
        't_us': 100_000, 'q0': 1.5, 'q1': -0.25, 'qd0': 6.103515625e-05, 'qd1': -3.0517578125e-05,
        'tau0': 0.0, 'tau1': 0.3125}))
    f.append(frame_vector('sim reset to a start pose', 0x11, 9, {'q0': 1.75, 'q1': 0.5}))
    return f


def bad_frames():
    good = payload(0x02, 5, {'flags': 1, 'duty0': 100, 'duty1': -100})
    flipped = bytearray(good)
    flipped[3] ^= 0x10
    v2 = bytearray(payload(0x02, 5, {'flags': 1, 'duty0': 100, 'duty1': -100}, version=2))
    unknown = bytearray(struct.pack('<BBH', 1, 0x7F, 5) + b'\x01\x02')
    unknown += struct.pack('<H', crc16_ccitt_false(unknown))
    short_body = bytearray(payload(0x02, 5, None, body=b'\x01\x64\x00\x9c'))
    return [
        {'name': 'overrun: 70 non-zero bytes', 'reason': 'overrun',
         'wire_hex': (b'\x41' * 70 + b'\x00').hex()},
        {'name': 'cobs: code byte points past the end', 'reason': 'cobs',
         'wire_hex': '0511223300'},
        {'name': 'short: five payload bytes', 'reason': 'short',
         'wire_hex': wire(b'\x01\x02\x05\x00\x01').hex()},
        {'name': 'crc: one bit of seq flipped', 'reason': 'crc',
         'wire_hex': wire(bytes(flipped)).hex()},
        {'name': 'crc: last byte changed', 'reason': 'crc',
         'wire_hex': wire(good[:-1] + bytes([good[-1] ^ 0xFF])).hex()},
        {'name': 'version 2 with a valid crc', 'reason': 'version',
         'wire_hex': wire(bytes(v2)).hex()},
        {'name': 'unknown type 0x7f with a valid crc', 'reason': 'type',
         'wire_hex': wire(bytes(unknown)).hex()},
        {'name': 'command with a 4-byte body and a valid crc', 'reason': 'length',
         'wire_hex': wire(bytes(short_body)).hex()},
    ]


def stream():
    """Return a byte stream of garbage, good and damaged frames, and what a receiver sees."""
    a = payload(0x02, 10, {'flags': 1, 'duty0': 1, 'duty1': 2})
    b = payload(0x02, 11, {'flags': 1, 'duty0': 3, 'duty1': 4})
    c = payload(0x06, 12, {})
    truncated = wire(b)[:5]          # cut short: the next frame's bytes run into it
    data = (b'\xff\xfe\x13' + wire(a)           # garbage spoils the frame it runs into
            + wire(a)                              # good
            + truncated + wire(c)                  # spoiled
            + b'\x00\x00'                          # empty frames: ignored, not counted
            + wire(c)                              # good
            + wire(a)[:-1] + b'\x55\x00'           # a byte too many: dropped
            + wire(b))                             # good
    return {'name': 'garbage, spoiled, good, truncated, empty, good, corrupted, good',
            'wire_hex': data.hex(),
            'frames': [{'type': 2, 'seq': 10}, {'type': 6, 'seq': 12}, {'type': 2, 'seq': 11}],
            'dropped': 3,
            'note': 'garbage and a truncated frame each spoil the frame they run into; the '
                    'decoder drops what fails (3 frames, whatever the reasons) and keeps the '
                    'rest'}


def cobs_vectors():
    cases = [b'', b'\x00', b'\x00\x00', b'\x00\x11\x00', b'\x11\x22\x00\x33',
             b'\x11\x22\x33\x44', b'\x11\x00\x00\x00', bytes(range(1, 255)),
             bytes(range(0, 255))]
    return [{'decoded_hex': c.hex(), 'encoded_hex': cobs_encode(c).hex()} for c in cases]


def crc_vectors():
    cases = [b'123456789', b'', b'\x00', b'\x01\x02\x00\x00\x00\x00\x00']
    return [{'data_hex': c.hex(), 'crc': crc16_ccitt_false(c)} for c in cases]


ENABLE, CLEAR, CURRENT = 1, 2, 4
S_EN, S_WD, S_OC, S_DRV, S_LOW, S_NOCMD, S_RESET, S_REJ = 1, 2, 4, 8, 16, 32, 64, 128
S_CUR = 512


def ev_tick(t, status, duty, last=None, **inputs):
    e = {'t_us': t, 'event': 'tick', 'expect': {'status': status, 'duty': duty}}
    if last is not None:
        e['expect']['last_cmd_seq'] = last
    e.update(inputs)
    return e


def ev_cmd(t, seq, flags, duty, status, out, last):
    return {'t_us': t, 'event': 'command', 'seq': seq, 'flags': flags, 'duty': duty,
            'expect': {'status': status, 'duty': out, 'last_cmd_seq': last}}


def ev_cfg(t, config, result, field, in_effect):
    return {'t_us': t, 'event': 'config', 'config': config,
            'expect': {'result': result, 'field': field, 'config': in_effect}}


def watchdog_scenarios():
    """Hand-written from section 3. `duty` in expect is the duty on the bridges after the event."""
    default = [1000, 5, 10000, 0]
    return [
        {'name': 'the watchdog trips 5 ms after the last command and needs CLEAR_FAULTS',
         'config': default, 'events': [
             ev_tick(0, S_RESET | S_NOCMD, [0, 0]),
             ev_cmd(500, 1, ENABLE, [2000, -3000], S_EN | S_RESET, [2000, -3000], 1),
             ev_tick(1000, S_EN | S_RESET, [2000, -3000], 1),
             ev_tick(5500, S_EN | S_RESET, [2000, -3000], 1),      # 5.000 ms: not yet
             ev_tick(6000, S_WD | S_RESET, [0, 0], 1),             # 5.5 ms > 5 ms
             ev_cmd(6100, 2, ENABLE, [1000, 1000], S_WD | S_RESET | S_REJ, [0, 0], 2),
             ev_tick(7000, S_WD | S_RESET | S_REJ, [0, 0], 2),
             ev_cmd(7100, 3, ENABLE | CLEAR, [1000, -1000], S_EN, [1000, -1000], 3),
             ev_tick(8000, S_EN, [1000, -1000], 3),
             ev_cmd(8300, 4, 0, [500, 500], 0, [0, 0], 4),
             ev_tick(20000, 0, [0, 0], 4),                          # disabled: never trips
         ]},
        {'name': 'rejected commands change nothing and do not feed the watchdog; clamping; '
                 'configuration only while disabled',
         'config': [1000, 5, 5000, 0], 'events': [
             ev_cmd(0, 10, ENABLE, [8000, -8000], S_EN | S_RESET, [5000, -5000], 10),
             ev_cmd(100, 11, ENABLE, [10001, 0], S_EN | S_RESET | S_REJ, [5000, -5000], 10),
             ev_cfg(150, [1000, 10, 5000, 0], 2, 255, [1000, 5, 5000, 0]),
             ev_cmd(200, 12, ENABLE | 8, [0, 0], S_EN | S_RESET | S_REJ, [5000, -5000], 10),
             ev_tick(5000, S_EN | S_RESET | S_REJ, [5000, -5000], 10),
             ev_tick(5050, S_WD | S_RESET | S_REJ, [0, 0], 10),
             ev_cmd(5100, 13, CLEAR, [0, 0], 0, [0, 0], 13),
             ev_cfg(5200, [1000, 1001, 5000, 0], 1, 1, [1000, 5, 5000, 0]),
             ev_cfg(5300, [249, 5, 5000, 0], 1, 0, [1000, 5, 5000, 0]),
             ev_cfg(5400, [1000, 20, 10001, 0], 1, 2, [1000, 5, 5000, 0]),
             ev_cfg(5500, [1000, 20, 10000, 30001], 1, 3, [1000, 5, 5000, 0]),
             ev_cfg(5600, [2000, 20, 8000, 3000], 0, 255, [2000, 20, 8000, 3000]),
             ev_cmd(5700, 14, ENABLE, [9000, 0], S_EN, [8000, 0], 14),
             ev_tick(25700, S_EN, [8000, 0], 14),                   # 20 ms: not yet
             ev_tick(25701, S_WD, [0, 0], 14),
         ]},
        {'name': 'the board clock wraps at 2^32 us',
         'config': default, 'events': [
             ev_cmd(4294966000, 1, ENABLE | CLEAR, [100, 200], S_EN, [100, 200], 1),
             ev_tick(4294967000, S_EN, [100, 200], 1),
             ev_tick(3704, S_EN, [100, 200], 1),                    # 5.000 ms after
             ev_tick(4704, S_WD, [0, 0], 1),
         ]},
        {'name': 'current mode: setpoints are not clamped by duty_limit, the watchdog is the '
                 'same, CURRENT_MODE follows each accepted command',
         'config': [1000, 5, 2000, 0], 'events': [
             ev_cmd(0, 1, ENABLE | CLEAR | CURRENT, [6800, -9000], S_EN | S_CUR,
                    [6800, -9000], 1),
             ev_tick(1000, S_EN | S_CUR, [6800, -9000], 1),
             ev_cmd(1500, 2, ENABLE | CURRENT, [10001, 0], S_EN | S_CUR | S_REJ,
                    [6800, -9000], 1),
             ev_tick(6001, S_WD | S_CUR | S_REJ, [0, 0], 1),
             ev_cmd(6100, 3, ENABLE | CLEAR, [3000, 3000], S_EN, [2000, 2000], 3),
             ev_cmd(6200, 4, CURRENT, [100, 100], S_CUR, [0, 0], 4),
         ]},
        {'name': 'over-current and driver faults latch; a low supply holds the duties at 0',
         'config': [1000, 5, 10000, 2000], 'events': [
             ev_cmd(0, 1, ENABLE | CLEAR, [3000, 3000], S_EN, [3000, 3000], 1),
             ev_tick(1000, S_EN, [3000, 3000], 1, current_ma=[1999, -2000],
                     supply_mv=12000),
             ev_tick(2000, S_EN | S_LOW, [0, 0], 1, current_ma=[0, 0], supply_mv=8999),
             ev_tick(3000, S_EN, [3000, 3000], 1, current_ma=[0, 0], supply_mv=9000),
             ev_cmd(3500, 2, ENABLE, [3000, 3000], S_EN, [3000, 3000], 2),
             ev_tick(4000, S_OC, [0, 0], 2, current_ma=[0, -2001], supply_mv=12000),
             ev_cmd(4100, 3, ENABLE | CLEAR, [-3000, 3000], S_EN, [-3000, 3000], 3),
             ev_tick(5000, S_DRV, [0, 0], 3, driver_fault=True),
             ev_cmd(5100, 4, ENABLE, [100, 100], S_DRV | S_REJ, [0, 0], 4),
             ev_cmd(5200, 5, ENABLE | CLEAR, [100, 100], S_EN, [100, 100], 5),
         ]},
    ]


def build():
    return {
        'protocol_version': VERSION,
        'note': 'Generated by scripts/protocol_vectors.py from docs/protocol.md; hex is '
                'lower-case; wire_hex includes the 0x00 delimiter.',
        'crc16_ccitt_false': crc_vectors(),
        'cobs': cobs_vectors(),
        'frames': frames(),
        'bad_frames': bad_frames(),
        'stream': stream(),
        'watchdog': watchdog_scenarios(),
    }


def markdown(vectors):
    lines = ['', '### Frames', '', '| vector | type | seq | fields | wire (hex) |',
             '|---|---|---|---|---|']
    for v in vectors['frames']:
        fields = ', '.join(f'{k}={val}' for k, val in v['fields'].items()) or '-'
        lines.append(f"| {v['name']} | {v['type_name']} | {v['seq']} | {fields} | "
                     f"`{v['wire_hex']}` |")
    lines += ['', '### Frames every receiver drops', '', '| vector | reason | wire (hex) |',
              '|---|---|---|']
    for v in vectors['bad_frames']:
        hexs = v['wire_hex'] if len(v['wire_hex']) < 80 else v['wire_hex'][:40] + '...'
        lines.append(f"| {v['name']} | `{v['reason']}` | `{hexs}` |")
    lines += ['', '### CRC-16/CCITT-FALSE', '', '| data (hex) | crc |', '|---|---|']
    for v in vectors['crc16_ccitt_false']:
        lines.append(f"| `{v['data_hex'] or '(empty)'}` | 0x{v['crc']:04X} |")
    lines += ['', 'The COBS vectors, the mixed stream and the watchdog scenarios (event by '
              'event with the expected status, duties and last_cmd_seq) are in the JSON file.',
              '']
    return '\n'.join(lines)


def render_md(text, vectors):
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    return head + BEGIN + '\n' + markdown(vectors) + END + tail


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--check', action='store_true', help='only check; exit 1 if stale')
    args = parser.parse_args(argv)
    vectors = build()
    new_json = json.dumps(vectors, indent=1) + '\n'
    new_md = render_md(MD_PATH.read_text(), vectors)
    stale = [p for p, new in ((JSON_PATH, new_json), (MD_PATH, new_md))
             if not p.exists() or p.read_text() != new]
    if args.check:
        for p in stale:
            print(f'{p.relative_to(ROOT)} is out of date: run scripts/protocol_vectors.py')
        return 1 if stale else 0
    JSON_PATH.write_text(new_json)
    MD_PATH.write_text(new_md)
    return 0


if __name__ == '__main__':
    sys.exit(main())
