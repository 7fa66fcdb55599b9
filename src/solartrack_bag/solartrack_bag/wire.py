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

Both are tested byte for byte against rclpy's own serialization (test/bag/test_wire.py).
"""

import struct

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
            raise CdrError('only sequences of strings and numbers are supported by Decoder')
        spans = tuple((sub[1], sub[1] + sub[2]) for sub in subs)
        return lambda d: tuple(bytes(d[a:b]).decode('utf-8', 'replace') for a, b in spans)
    raise CdrError(f'unsupported leaf kind {kind!r}')
