"""
Single-message CDR for the 1 kHz node paths: fixed-layout templates out, cached layouts in.

rclpy converts every message between Python objects and C structs; at the graph's rate that
conversion, not DDS, is what limits a lockstep run (docs/graph.md: a plant + controller +
recorder + metrics graph ran 1.2-1.3 k steps/s with message objects and 2.1-2.4 k steps/s with
serialized messages). So the nodes publish and subscribe serialized CDR (rclpy
``publish(bytes)`` and ``raw=True`` subscriptions) through this module:

- :class:`Template`: a message encoded once by :func:`solartrack_bag.encode_message`; its
  fixed-size leaves (numbers, fixed-length number sequences) are then overwritten in place
  with :mod:`struct` (a few microseconds a message). Lengths of strings and sequences are
  part of the layout and never change.
- :class:`Decoder`: reads chosen leaves of received messages. The layout (where each leaf
  sits) is computed by :func:`solartrack_bag.cdr.message_layout` for the first message and
  reused while the length prefixes of later messages match (checked on every message); any
  other message is walked again, and a malformed one raises :class:`CdrError` naming the
  field, so it is counted and dropped, never decoded into numbers.

Both are tested against rclpy's serialization and rosbags' codec, for every message type of the
graph (test/bag/test_wire.py; the trajectory decoder: test/bag/test_wire_trajectory.py).
"""

import struct
from typing import NamedTuple

import numpy as np
from solartrack_bag.cdr import CDR_HEADER, encode_message, HEADER_SIZE, message_layout
from solartrack_bag.errors import CdrError
from solartrack_bag.msgdef import default_registry

_FORMAT = {
    'bool': '?', 'byte': 'B', 'char': 'B', 'int8': 'b', 'uint8': 'B', 'int16': 'h',
    'uint16': 'H', 'int32': 'i', 'uint32': 'I', 'int64': 'q', 'uint64': 'Q', 'float32': 'f',
    'float64': 'd',
}
_U32 = struct.Struct('<I')


def _leaf_struct(spec, path, msgtype):
    kind = spec[0]
    if kind == 'p':
        return spec[1], struct.Struct('<' + _FORMAT[spec[2]]), None
    if kind == 'a':
        return spec[1], struct.Struct(f'<{spec[3]}{_FORMAT[spec[2]]}'), spec[3]
    raise CdrError(f'{msgtype}: {path} is not a number or an array of numbers')


class Template:
    """
    A message of fixed layout whose numeric leaves are rewritten for each publication.

    Parameters
    ----------
    msgtype : str
        Type name (``pkg/msg/Type``).
    value : mapping, optional
        The prototype: strings and the lengths of sequences are fixed by it (e.g. the joint
        names, and 2 positions); see :func:`solartrack_bag.encode_message`.
    registry : MsgRegistry, optional
        Definitions (default :func:`solartrack_bag.default_registry`).

    """

    def __init__(self, msgtype, value=None, registry=None):
        registry = default_registry() if registry is None else registry
        self.msgtype = msgtype
        self.buffer = bytearray(encode_message(msgtype, value, registry))
        self.leaves, _, _ = message_layout(msgtype, bytes(self.buffer), registry)

    def writer(self, path):
        """
        Return a function writing one leaf into the template.

        Parameters
        ----------
        path : str
            Leaf path (``'header.stamp.sec'``, ``'position'``).

        Returns
        -------
        callable
            ``write(value)`` for a scalar leaf, ``write(*values)`` for an array leaf (as many
            values as the prototype's sequence had).

        """
        if path not in self.leaves:
            raise CdrError(f'{self.msgtype} has no leaf {path!r}; leaves: {sorted(self.leaves)}')
        offset, codec, count = _leaf_struct(self.leaves[path], path, self.msgtype)
        buffer = self.buffer
        pack_into = codec.pack_into
        if count == 0:
            return lambda *values: None

        def write(*values):
            pack_into(buffer, offset, *values)
        return write

    def stamp_writer(self, path='header.stamp'):
        """
        Return ``write(t_ns)`` setting a builtin_interfaces/Time leaf from nanoseconds.

        Parameters
        ----------
        path : str
            Path of the Time field.

        Returns
        -------
        callable
            ``write(t_ns)`` (``t_ns`` >= 0). [ns]

        """
        sec = self.leaves.get(path + '.sec')
        nsec = self.leaves.get(path + '.nanosec')
        if sec is None or nsec is None or sec[1] + 4 != nsec[1]:
            raise CdrError(f'{self.msgtype}: {path} is not a builtin_interfaces/Time')
        offset = sec[1]
        codec = struct.Struct('<iI')
        buffer = self.buffer

        def write(t_ns):
            codec.pack_into(buffer, offset, t_ns // 1_000_000_000, t_ns % 1_000_000_000)
        return write

    def payload(self):
        """Return the current message (a copy, safe to hand to the middleware)."""
        return bytes(self.buffer)


class Decoder:
    """
    Read chosen leaves of received serialized messages of one type.

    Parameters
    ----------
    msgtype : str
        Type name.
    paths : sequence of str
        Leaf paths to return, in this order. A number leaf gives a Python number, an array
        of numbers a tuple, a string a str, strings inside a sequence (e.g. JointState
        ``name``) a tuple of str.
    registry : MsgRegistry, optional
        Definitions.

    """

    def __init__(self, msgtype, paths, registry=None):
        self.msgtype = msgtype
        self.paths = tuple(paths)
        self.registry = default_registry() if registry is None else registry
        self._checks = None
        self._size = 0
        self._readers = ()
        self.layouts_computed = 0

    def _learn(self, data):
        leaves, checks, size = message_layout(self.msgtype, data, self.registry)
        readers = []
        for path in self.paths:
            if path not in leaves:
                raise CdrError(f'{self.msgtype} has no leaf {path!r}')
            readers.append(_reader(leaves[path], data))
        self._checks = tuple((offset, value) for offset, value in checks)
        self._size = size
        self._readers = tuple(readers)
        self.layouts_computed += 1

    def _matches(self, data):
        if self._checks is None or len(data) < self._size:
            return False
        unpack = _U32.unpack_from
        for offset, value in self._checks:
            if unpack(data, offset)[0] != value:
                return False
        return True

    def decode(self, data):
        """
        Return the chosen leaves of one message.

        Parameters
        ----------
        data : bytes
            One serialized message (as a ``raw=True`` subscription delivers it).

        Returns
        -------
        tuple
            The leaves in the order of ``paths``.

        Raises
        ------
        CdrError
            If the message is malformed for its type (too short, bad header, lengths that run
            past its end).

        """
        if data[:2] != CDR_HEADER[:2] or len(data) < HEADER_SIZE:
            raise CdrError(f'{self.msgtype}: not a little-endian CDR message '
                           f'(header {bytes(data[:4]).hex()})')
        if not self._matches(data):
            self._learn(data)
        return tuple(reader(data) for reader in self._readers)


def _reader(spec, data):
    kind = spec[0]
    if kind == 'p':
        codec = struct.Struct('<' + _FORMAT[spec[2]])
        offset = spec[1]
        return lambda d: codec.unpack_from(d, offset)[0]
    if kind == 'a':
        count = spec[3]
        if count == 0:
            return lambda d: ()
        codec = struct.Struct(f'<{count}{_FORMAT[spec[2]]}')
        offset = spec[1]
        return lambda d: codec.unpack_from(d, offset)
    if kind == 's':
        offset, nbytes = spec[1], spec[2]
        return lambda d: bytes(d[offset:offset + nbytes]).decode('utf-8', 'replace')
    if kind == 'l':
        subs = spec[1]
        if not all(sub[0] == 's' for sub in subs):
            raise CdrError('a sequence inside a sequence of messages is read only if it '
                           'holds strings')
        spans = tuple((sub[1], sub[1] + sub[2]) for sub in subs)
        return lambda d: tuple(bytes(d[a:b]).decode('utf-8', 'replace') for a, b in spans)
    raise CdrError(f'unsupported leaf kind {kind!r}')


# ------------------------------------------------------------------------------------------
# trajectory_msgs/JointTrajectory, decoded into arrays.

class JointTrajectoryArrays(NamedTuple):
    """A JointTrajectory message as arrays (what the graph's nodes need of one)."""

    stamp_ns: int                 # header.stamp [ns]
    joint_names: tuple            # joint names, in the message's order
    times_ns: np.ndarray          # int64[n] points' time_from_start [ns]
    positions: np.ndarray         # float64[n, J]; J = 0 where the points have none
    velocities: np.ndarray        # float64[n, J'] (J' = 0: none given)
    accelerations: np.ndarray     # float64[n, J'']


class _Cursor:
    """A bounds-checked reader of a CDR payload (offsets from the buffer's start)."""

    def __init__(self, data, offset):
        self.data = data
        self.pos = offset

    def align(self, n):
        self.pos += (-(self.pos - HEADER_SIZE)) % n

    def need(self, size, what):
        if self.pos + size > len(self.data):
            raise CdrError(f'JointTrajectory: the message ends inside {what} '
                           f'(offset {self.pos}, {len(self.data)} bytes)')

    def u32(self, what):
        self.align(4)
        self.need(4, what)
        value = _U32.unpack_from(self.data, self.pos)[0]
        self.pos += 4
        return value

    def i32(self, what):
        self.align(4)
        self.need(4, what)
        value = struct.unpack_from('<i', self.data, self.pos)[0]
        self.pos += 4
        return value

    def string(self, what):
        size = self.u32(what)
        if size == 0:
            raise CdrError(f'JointTrajectory: {what} has length 0 (no terminating NUL)')
        self.need(size, what)
        raw = bytes(self.data[self.pos:self.pos + size])
        if raw[-1] != 0:
            raise CdrError(f'JointTrajectory: {what} is not NUL terminated')
        self.pos += size
        try:
            return raw[:-1].decode('utf-8')
        except UnicodeDecodeError:
            raise CdrError(f'JointTrajectory: {what} is not UTF-8') from None

    def doubles(self, what):
        """Return (count, offset of the first double) of a float64[] and skip it."""
        count = self.u32(what + ' length')
        if count:
            self.align(8)
        self.need(8 * count, what)
        start = self.pos
        self.pos += 8 * count
        return count, start


#: Fields of a JointTrajectoryPoint, in order (each float64[]), then time_from_start.
_POINT_SEQUENCES = ('positions', 'velocities', 'accelerations', 'effort')


class _Point(NamedTuple):
    """Where one walked point's fields are (absolute offsets)."""

    start: int
    end: int
    lengths: tuple        # element counts of the four sequences
    length_at: tuple      # offsets of their length fields
    data_at: tuple        # offsets of their first double
    time_at: int          # offset of time_from_start


def _walk_point(cursor, index):
    """Walk one point from the cursor (moved past it)."""
    start = cursor.pos
    lengths, length_at, data_at = [], [], []
    for name in _POINT_SEQUENCES:
        cursor.align(4)
        length_at.append(cursor.pos)
        count, at = cursor.doubles(f'points[{index}].{name}')
        lengths.append(count)
        data_at.append(at)
    cursor.align(4)
    cursor.need(8, f'points[{index}].time_from_start')
    time_at = cursor.pos
    cursor.pos += 8
    return _Point(start, cursor.pos, tuple(lengths), tuple(length_at), tuple(data_at), time_at)


def decode_joint_trajectory(data, max_points=10_000_000):
    """
    Decode a serialized trajectory_msgs/JointTrajectory into arrays.

    rclpy's own conversion makes a Python object of every point (18 ms for 1441 points
    here, in the loop thread of the node that takes it: docs/graph.md, "Reference changes").
    This reads the CDR bytes: the first three points are walked, and when every point has the
    same sequence lengths (the graph's trajectories do) the rest are read through strided
    numpy views: with the doubles 8-aligned the layout repeats every point or every second
    point (:func:`_strided`). Any other message is walked point by point. A malformed
    message raises :class:`CdrError` naming what is wrong.

    Parameters
    ----------
    data : bytes-like
        The serialized message (rclpy ``raw=True``), with its 4-byte encapsulation header.
    max_points : int
        More points than this are refused (a corrupted count). [-]

    Returns
    -------
    JointTrajectoryArrays
        The stamp, the joint names and per-point arrays (copies, independent of ``data``).

    Raises
    ------
    CdrError
        If the message is not a little-endian CDR JointTrajectory or is malformed.

    """
    data = memoryview(data).cast('B')
    if len(data) < HEADER_SIZE or bytes(data[:2]) != CDR_HEADER[:2]:
        raise CdrError('JointTrajectory: not a little-endian CDR message')
    cur = _Cursor(data, HEADER_SIZE)
    sec = cur.i32('header.stamp.sec')
    nanosec = cur.u32('header.stamp.nanosec')
    cur.string('header.frame_id')
    n_names = cur.u32('joint_names length')
    if n_names * 5 > len(data):
        raise CdrError(f'JointTrajectory: {n_names} joint names cannot be in {len(data)} bytes')
    names = tuple(cur.string(f'joint_names[{i}]') for i in range(n_names))
    n = cur.u32('points length')
    if n > max_points or n * 24 > len(data):
        raise CdrError(f'JointTrajectory: {n} points cannot be in {len(data)} bytes')
    stamp_ns = sec * 1_000_000_000 + nanosec
    if n == 0:
        return JointTrajectoryArrays(stamp_ns, names, np.zeros(0, dtype=np.int64),
                                     np.zeros((0, 0)), np.zeros((0, 0)), np.zeros((0, 0)))
    walked = [_walk_point(cur, i) for i in range(min(n, 3))]
    arrays = _strided(data, n, walked) if n > 3 else None
    if arrays is None:
        arrays = _walked(data, n, walked[0].start)
    return JointTrajectoryArrays(stamp_ns, names, *arrays)


def _phase(point):
    """Return a point's alignment phase: its start modulo 8 in the payload (0 or 4)."""
    return (point.start - HEADER_SIZE) % 8


def _strided(data, n, walked):
    """
    Read n points whose layout repeats (see decode_joint_trajectory), or return None.

    Points start 4-aligned, so a point's layout depends on its start modulo 8 only. Either
    points 1 and 2 have the same phase (then every point from 1 on has point 1's layout,
    one point apart) or points 0 and 2 have (the layouts alternate, two points apart).
    """
    p0, p1, p2 = walked
    if not p0.lengths == p1.lengths == p2.lengths or p1.start != p0.end \
            or p2.start != p1.end:
        return None
    if _phase(p1) == _phase(p2):
        first, phases = 1, (p1,)
    else:
        first, phases = 0, (p0, p1)
    sizes = [p.end - p.start for p in phases]
    stride = sum(sizes)
    period = len(phases)
    m = n - first
    end = phases[0].start + (m // period) * stride + sum(sizes[:m % period])
    if end > len(data):
        return None
    counts = [(m - phase + period - 1) // period for phase in range(period)]
    for phase, point in enumerate(phases):
        for k, expected in enumerate(point.lengths):
            got = np.ndarray((counts[phase],), '<u4', data, point.length_at[k], (stride,))
            if not np.all(got == expected):
                return None
    out = []
    for k in range(3):
        width = p0.lengths[k]
        arr = np.empty((n, width))
        if width:
            if first:
                arr[0] = np.frombuffer(data, '<f8', width, p0.data_at[k])
            for phase, point in enumerate(phases):
                arr[first + phase::period] = np.ndarray(
                    (counts[phase], width), '<f8', data, point.data_at[k], (stride, 8))
        out.append(arr)
    times = np.empty(n, dtype=np.int64)
    if first:
        s0, ns0 = struct.unpack_from('<iI', data, p0.time_at)
        times[0] = s0 * 1_000_000_000 + ns0
    for phase, point in enumerate(phases):
        sec = np.ndarray((counts[phase],), '<i4', data, point.time_at, (stride,))
        nsec = np.ndarray((counts[phase],), '<u4', data, point.time_at + 4, (stride,))
        times[first + phase::period] = sec.astype(np.int64) * 1_000_000_000 + nsec
    return (times, *out)


def _walked(data, n, first):
    """Read n points by walking each one."""
    cur = _Cursor(data, first)
    rows = ([], [], [])
    times = np.empty(n, dtype=np.int64)
    for i in range(n):
        point = _walk_point(cur, i)
        for k in range(3):
            rows[k].append(np.frombuffer(data, '<f8', point.lengths[k], point.data_at[k]))
        s, ns = struct.unpack_from('<iI', data, point.time_at)
        times[i] = s * 1_000_000_000 + ns
    out = []
    for k, name in enumerate(_POINT_SEQUENCES[:3]):
        widths = sorted({len(r) for r in rows[k]})
        if len(widths) != 1:
            raise CdrError(f'JointTrajectory: the points have {name} of different lengths '
                           f'{widths}')
        out.append(np.array(rows[k], dtype=np.float64).reshape(n, widths[0]))
    return (times, *out)
