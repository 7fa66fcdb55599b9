"""
The serial protocol between the host and the STM32 test bed, version 1 (docs/protocol.md).

Pure codec, no I/O: :func:`encode` turns a message into its bytes on the wire (COBS frame and
0x00 delimiter), :class:`Decoder` turns any byte stream back into frames, dropping and counting
whatever fails a check (docs/protocol.md section 1, in that order), so a corrupted byte never
becomes a command or a state. COBS is the ``cobs`` package (a C extension); the CRC is
CRC-16/CCITT-FALSE, which is ``binascii.crc_hqx`` with the initial value 0xFFFF.

Messages are named tuples whose fields are the protocol's, flattened (``counts0``,
``counts1``...), as in docs/protocol_vectors.json; integers in protocol units (counts, mA, mV,
duty in 1e-4, microseconds), floats in SI.
"""

import binascii
import struct
from typing import NamedTuple

from cobs import cobs

VERSION = 1
MAX_PAYLOAD = 64
MAX_FRAME = 66                        # encoded, with the delimiter
_MAX_ENCODED = MAX_FRAME - 1          # bytes before the delimiter
HEADER = struct.Struct('<BBH')        # version, type, seq
CRC = struct.Struct('<H')
DUTY_FULL = 10000                     # duty units per 100 %
SEQ_MOD = 1 << 16
T_US_MOD = 1 << 32

# Frame types.
TELEMETRY = 0x01
COMMAND = 0x02
CONFIG = 0x03
CONFIG_ACK = 0x04
INFO = 0x05
INFO_REQUEST = 0x06
SIM_TRUTH = 0x10
SIM_RESET = 0x11

# COMMAND flags.
ENABLE = 0x01
CLEAR_FAULTS = 0x02
CURRENT = 0x04                        # setpoints are motor currents in CURRENT_UNIT_A
COMMAND_FLAGS = ENABLE | CLEAR_FAULTS | CURRENT
SETPOINT_FULL = 10000                 # the range of both setpoint kinds
CURRENT_UNIT_A = 1e-4                 # 0.1 mA

# TELEMETRY status bits.
ST_ENABLED = 1 << 0
ST_WATCHDOG = 1 << 1
ST_OVERCURRENT = 1 << 2
ST_DRIVER_FAULT = 1 << 3
ST_SUPPLY_LOW = 1 << 4
ST_NO_COMMAND = 1 << 5
ST_RESET = 1 << 6
ST_CMD_REJECTED = 1 << 7
ST_SIMULATED = 1 << 8
ST_CURRENT_MODE = 1 << 9
ST_FAULTS = ST_WATCHDOG | ST_OVERCURRENT | ST_DRIVER_FAULT
STATUS_NAMES = ('enabled', 'watchdog', 'overcurrent', 'driver_fault', 'supply_low',
                'no_command', 'reset', 'cmd_rejected', 'simulated', 'current_mode')

# CONFIG_ACK results.
ACK_OK = 0
ACK_OUT_OF_RANGE = 1
ACK_BUSY = 2
ACK_NO_FIELD = 0xFF

# INFO variants.
VARIANT_HARDWARE = 0
VARIANT_QEMU = 1
VARIANT_VIRTUAL = 2
VARIANT_NAMES = {0: 'hardware', 1: 'qemu', 2: 'virtual'}

#: CONFIG fields' ranges (docs/protocol.md section 2), in field order.
CONFIG_RANGES = (('period_us', 250, 10000), ('watchdog_ms', 1, 1000),
                 ('duty_limit', 0, 10000), ('current_limit_ma', 0, 30000))

#: Drop reasons, in the order the receiver checks them.
REASONS = ('overrun', 'cobs', 'short', 'crc', 'version', 'type', 'length')


class Telemetry(NamedTuple):
    """TELEMETRY: the board's sample of one control period."""

    t_us: int
    counts0: int
    counts1: int
    current_ma0: int
    current_ma1: int
    supply_mv: int
    duty0: int
    duty1: int
    status: int
    last_cmd_seq: int
    rx_bad: int


class Command(NamedTuple):
    """COMMAND: flags and the two setpoints (duty in 1e-4, or with CURRENT current in 0.1 mA)."""

    flags: int
    duty0: int
    duty1: int


class Config(NamedTuple):
    """CONFIG (and the configuration block of CONFIG_ACK and INFO)."""

    period_us: int = 1000
    watchdog_ms: int = 5
    duty_limit: int = 10000
    current_limit_ma: int = 0


class ConfigAck(NamedTuple):
    """CONFIG_ACK: the result and the configuration in effect."""

    result: int
    field: int
    period_us: int
    watchdog_ms: int
    duty_limit: int
    current_limit_ma: int

    @property
    def config(self):
        """Return the configuration in effect."""
        return Config(*self[2:])


class Info(NamedTuple):
    """INFO: versions, build variant and the configuration in effect."""

    protocol: int
    fw_major: int
    fw_minor: int
    fw_patch: int
    variant: int
    period_us: int
    watchdog_ms: int
    duty_limit: int
    current_limit_ma: int

    @property
    def config(self):
        """Return the configuration in effect."""
        return Config(*self[5:])


class InfoRequest(NamedTuple):
    """INFO_REQUEST: no body."""


class SimTruth(NamedTuple):
    """SIM_TRUTH: the simulated plant's true state at a sample. [us, rad, rad/s, N m]."""

    t_us: int
    q0: float
    q1: float
    qd0: float
    qd1: float
    tau0: float
    tau1: float


class SimReset(NamedTuple):
    """SIM_RESET: put the simulated mount at rest at these angles. [rad]."""

    q0: float
    q1: float


#: type -> (message class, body layout, direction 'board' (board -> host) or 'host')
TYPES = {
    TELEMETRY: (Telemetry, struct.Struct('<IiihhHhhHHH'), 'board'),
    COMMAND: (Command, struct.Struct('<Bhh'), 'host'),
    CONFIG: (Config, struct.Struct('<HHHH'), 'host'),
    CONFIG_ACK: (ConfigAck, struct.Struct('<BBHHHH'), 'board'),
    INFO: (Info, struct.Struct('<BBBBBHHHH'), 'board'),
    INFO_REQUEST: (InfoRequest, struct.Struct('<'), 'host'),
    SIM_TRUTH: (SimTruth, struct.Struct('<Iffffff'), 'board'),
    SIM_RESET: (SimReset, struct.Struct('<ff'), 'host'),
}
_TYPE_OF = {cls: (t, layout) for t, (cls, layout, _) in TYPES.items()}


class Frame(NamedTuple):
    """A decoded frame: its type, the sender's sequence number and the message."""

    type: int  # noqa: A003 (the protocol's name for it)
    seq: int
    message: tuple


def crc16(data):
    """Return the CRC-16/CCITT-FALSE of ``data`` (poly 0x1021, init 0xFFFF)."""
    return binascii.crc_hqx(data, 0xFFFF)


def encode_payload(message, seq):
    """Return a message's payload (header, body, CRC) before COBS."""
    type_, layout = _TYPE_OF[type(message)]
    head = HEADER.pack(VERSION, type_, seq % SEQ_MOD) + layout.pack(*message)
    return head + CRC.pack(crc16(head))


def encode(message, seq):
    """
    Return a message's frame on the wire: COBS(payload) and the 0x00 delimiter.

    Parameters
    ----------
    message : tuple
        One of the message classes (Telemetry, Command, ...), fields in protocol units.
    seq : int
        The sender's sequence number (taken modulo 2^16).

    Raises
    ------
    struct.error
        If a field does not fit its type (e.g. a duty beyond int16).

    """
    return cobs.encode(encode_payload(message, seq)) + b'\x00'


class Decoder:
    """
    Split a byte stream into frames, dropping and counting bad ones (docs/protocol.md 1).

    Parameters
    ----------
    accept : str or None
        ``'board'`` to accept only board -> host types (the host's receiver), ``'host'`` only
        host -> board types (the board's), None both.

    Attributes
    ----------
    dropped : dict
        Frames dropped per reason (:data:`REASONS`).
    frames : int
        Frames accepted.

    """

    def __init__(self, accept='board'):
        if accept not in ('board', 'host', None):
            raise ValueError(f'accept={accept!r} must be "board", "host" or None')
        self.types = {t: (cls, layout) for t, (cls, layout, way) in TYPES.items()
                      if accept is None or way == accept}
        self.buffer = bytearray()
        self.overrun = False
        self.dropped = dict.fromkeys(REASONS, 0)
        self.frames = 0

    @property
    def bad(self):
        """Return the number of frames dropped for any reason."""
        return sum(self.dropped.values())

    def feed(self, data):
        """Add received bytes; return the frames they completed (a list of Frame)."""
        out = []
        start = 0
        n = len(data)
        buffer = self.buffer
        while start < n:
            end = data.find(b'\x00', start)
            if end < 0:
                if not self.overrun:
                    buffer += data[start:]
                    if len(buffer) > _MAX_ENCODED:
                        self.overrun = True
                        buffer.clear()
                return out
            if self.overrun:
                self.overrun = False
                self.dropped['overrun'] += 1
            else:
                if buffer:
                    buffer += data[start:end]
                    chunk = bytes(buffer)
                    buffer.clear()
                else:
                    chunk = data[start:end]
                if len(chunk) > _MAX_ENCODED:
                    self.dropped['overrun'] += 1
                elif chunk:
                    frame = self.decode_frame(chunk)
                    if frame is not None:
                        out.append(frame)
            start = end + 1
        return out

    def decode_frame(self, encoded):
        """Decode one frame's bytes (without the delimiter); None if dropped (and counted)."""
        try:
            payload = cobs.decode(encoded)
        except cobs.DecodeError:
            self.dropped['cobs'] += 1
            return None
        if len(payload) < HEADER.size + CRC.size:
            self.dropped['short'] += 1
            return None
        if crc16(payload[:-2]) != CRC.unpack_from(payload, len(payload) - 2)[0]:
            self.dropped['crc'] += 1
            return None
        version, type_, seq = HEADER.unpack_from(payload)
        if version != VERSION:
            self.dropped['version'] += 1
            return None
        entry = self.types.get(type_)
        if entry is None:
            self.dropped['type'] += 1
            return None
        cls, layout = entry
        if len(payload) - HEADER.size - CRC.size != layout.size:
            self.dropped['length'] += 1
            return None
        self.frames += 1
        return Frame(type_, seq, cls._make(layout.unpack_from(payload, HEADER.size)))


def status_names(status):
    """Return the names of the set status bits (docs/protocol.md, status flags)."""
    return [name for bit, name in enumerate(STATUS_NAMES) if status & (1 << bit)]


def check_config(config):
    """
    Return (result, field) for a configuration: ACK_OK and ACK_NO_FIELD, or ACK_OUT_OF_RANGE.

    Parameters
    ----------
    config : Config
        The requested configuration.

    """
    for index, (_, low, high) in enumerate(CONFIG_RANGES):
        if not low <= config[index] <= high:
            return ACK_OUT_OF_RANGE, index
    return ACK_OK, ACK_NO_FIELD


class SequenceCounter:
    """Count the frames lost between received sequence numbers (16-bit, wrapping)."""

    def __init__(self):
        self.last = None
        self.lost = 0
        self.repeated = 0

    def update(self, seq):
        """Record a received sequence number; return how many were missing before it."""
        if self.last is None:
            self.last = seq
            return 0
        gap = (seq - self.last - 1) % SEQ_MOD
        self.last = seq
        if gap == SEQ_MOD - 1:          # the same number again
            self.repeated += 1
            return 0
        if gap > SEQ_MOD // 2:          # far backwards: a restarted sender, not a loss
            return 0
        self.lost += gap
        return gap

    def reset(self):
        """Forget the last number (after a reconnect)."""
        self.last = None


def unwrap_us(previous_us, t_us):
    """
    Return the board time extended past the u32 wrap. [us].

    Parameters
    ----------
    previous_us : int or None
        The previous extended time (None for the first frame).
    t_us : int
        The frame's 32-bit time.

    """
    if previous_us is None:
        return t_us
    delta = (t_us - previous_us) % T_US_MOD
    if delta >= T_US_MOD // 2:
        delta -= T_US_MOD             # a frame from before the previous one
    return previous_us + delta
