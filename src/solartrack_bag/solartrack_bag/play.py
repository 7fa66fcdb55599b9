"""
What a player plays: the topics of a bag and its messages in time order, streamed.

No ROS here (the player node, solartrack_bag.nodes.player, is the shell). A
:class:`Playback` opens a bag directory (one or several split files, with or without
``metadata.yaml``) or one ``.mcap`` file written by this package, by ``solartrack simulate``
or by ``ros2 bag record``, and an sqlite3 bag of ``ros2 bag record`` through rosbags; it
gives each topic's type, offered QoS and type hash, and iterates ``(log_t_ns, topic,
payload)`` in log-time order across files, reading one chunk at a time (the mcap library's
seeking reader with CRC checks), so memory does not grow with the bag.

A file without a summary (a recorder killed midway) is read record by record up to its last
complete chunk, with a warning (:class:`~solartrack_bag.errors.BagTruncatedWarning`); a
chunk whose CRC does not match is never played.

:func:`publisher_qos` is the QoS a player offers for a topic given what was recorded.
"""

from dataclasses import dataclass
import heapq
from pathlib import Path
import struct
from typing import Optional, Tuple
import warnings

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader
from solartrack_bag.errors import BagFormatError, BagTruncatedWarning
from solartrack_bag.metadata import METADATA_FILENAME, parse_metadata
from solartrack_bag.qos import parse_qos_profiles, QOS_DEFAULT, QosProfile
from solartrack_bag.reader import _bag_files

#: History depth of the player's volatile publishers: one second at 1 kHz.
PLAYER_DEPTH = 1000


def _reorder_window(summary):
    """
    Return how many messages a reordering heap needs for a file in log-time order, or None.

    When the chunks' time ranges follow each other (each starts at or after the previous one
    ended), a message can only be out of order within its own chunk, so a heap as deep as
    the largest chunk (its message-index records hold 16 bytes a message) orders the file.
    None when chunks overlap or the file has none.
    """
    chunks = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
    if not chunks:
        return None
    for before, after in zip(chunks, chunks[1:]):
        if after.message_start_time < before.message_end_time:
            return None
    return max(c.message_index_length // 16 for c in chunks) + 1


@dataclass(frozen=True)
class PlayTopic:
    """A topic of a bag, as a player needs it."""

    name: str
    msgtype: str
    offered: Tuple[QosProfile, ...]
    type_hash: Optional[str]
    definition: Optional[str] = None    # the recorded ros2msg schema text


@dataclass(frozen=True)
class PublisherQos:
    """The QoS a player publishes a topic with (plain values; the node maps them)."""

    reliability: str      # 'reliable' or 'best_effort'
    durability: str       # 'volatile' or 'transient_local'
    history: str          # 'keep_all' or 'keep_last'
    depth: int


def publisher_qos(offered):
    """
    Return the QoS to publish a topic with, from the profiles recorded for it.

    As ``ros2 bag play``: the recorded reliability and durability when every recorded
    publisher agreed (best effort if any was best effort; transient local only if all were);
    history keep-last :data:`PLAYER_DEPTH` for a volatile topic (``ros2 bag play`` uses 10: at
    1 kHz a subscriber 10 ms late would lose messages; keep-all would let one slow or dead
    subscriber block the player until its lease expires, measured), keep-last with the
    recorded depth (at least 1) for a transient-local one, so a late subscriber gets the last
    latched message(s).

    Parameters
    ----------
    offered : sequence of QosProfile
        The profiles recorded for the topic (``offered_qos_profiles``).

    Returns
    -------
    PublisherQos
        What to publish with.

    """
    profiles = list(offered) or [QOS_DEFAULT]
    best_effort = any(p.reliability == 'best_effort' for p in profiles)
    latched = all(p.durability == 'transient_local' for p in profiles)
    reliability = 'best_effort' if best_effort else 'reliable'
    if latched:
        depth = max([1] + [p.depth for p in profiles if p.history == 'keep_last'])
        return PublisherQos(reliability, 'transient_local', 'keep_last', depth)
    return PublisherQos(reliability, 'volatile', 'keep_last', PLAYER_DEPTH)


def _profiles(channel):
    try:
        return tuple(parse_qos_profiles(channel.metadata.get('offered_qos_profiles', '')))
    except BagFormatError:
        return ()


def _scan_truncated(path, warn=True):
    """Yield the records of a file without summary, up to its last complete chunk."""
    with open(path, 'rb') as handle:
        reader = StreamReader(handle, validate_crcs=True)
        try:
            for record in reader.records:
                if isinstance(record, (Schema, Channel, Message)):
                    yield record
        except (McapError, EOFError, ValueError, OSError, struct.error) as error:
            if warn:
                warnings.warn(BagTruncatedWarning(
                    f'{path}: truncated ({type(error).__name__}: {error}); played up to its '
                    'last complete chunk'), stacklevel=4)


class Playback:
    """
    The topics and the time-ordered messages of a bag.

    Parameters
    ----------
    path : path-like
        Bag directory or ``.mcap`` file.
    topics : sequence of str, optional
        Only these topics (default: all).

    Attributes
    ----------
    topics : dict
        Topic name -> :class:`PlayTopic`.
    files : list of pathlib.Path
        The storage files, in play order.
    start_ns, end_ns : int or None
        Log time of the first and last message (None for an empty bag).
    truncated : list of pathlib.Path
        Files read without a summary (to their last complete chunk).
    storage : str
        ``'mcap'`` or ``'sqlite3'``.

    """

    def __init__(self, path, topics=None):
        self.path = Path(path)
        self.wanted = None if topics is None else set(topics)
        self.topics = {}
        self.truncated = []
        self.start_ns = self.end_ns = None
        self._summaries = {}
        if self._is_sqlite3():
            self.storage = 'sqlite3'
            self.files = [self.path]
            self._open_sqlite3()
            return
        self.storage = 'mcap'
        self.files, _ = _bag_files(self.path)
        for file in self.files:
            self._open_mcap(file)
        missing = (self.wanted or set()) - set(self.topics)
        if missing:
            raise BagFormatError(f'{self.path}: no topic {", ".join(sorted(missing))} in the '
                                 f'bag (topics: {", ".join(sorted(self.topics)) or "none"})')

    # ------------------------------------------------------------------------------ opening

    def _is_sqlite3(self):
        meta = self.path / METADATA_FILENAME
        if self.path.is_dir() and meta.is_file():
            try:
                return parse_metadata(meta.read_text(encoding='utf-8')).storage_identifier \
                    == 'sqlite3'
            except (BagFormatError, OSError, UnicodeDecodeError):
                return False
        return self.path.suffix == '.db3'

    def _add_topic(self, channel, schema):
        if self.wanted is not None and channel.topic not in self.wanted:
            return
        if channel.topic in self.topics:
            return
        msgtype = schema.name if schema is not None else ''
        if not msgtype:
            raise BagFormatError(f'{self.path}: topic {channel.topic} has no schema (type)')
        definition = None
        if schema.encoding == 'ros2msg' and schema.data:
            definition = bytes(schema.data).decode('utf-8', errors='replace')
        self.topics[channel.topic] = PlayTopic(
            channel.topic, msgtype, _profiles(channel) or (QOS_DEFAULT,),
            channel.metadata.get('topic_type_hash') or None, definition)

    def _times(self, first, last):
        if first is None:
            return
        self.start_ns = first if self.start_ns is None else min(self.start_ns, first)
        self.end_ns = last if self.end_ns is None else max(self.end_ns, last)

    def _open_mcap(self, file):
        try:
            with open(file, 'rb') as handle:
                summary = make_reader(handle, validate_crcs=True).get_summary()
        except (McapError, EOFError, ValueError, OSError, AssertionError, struct.error):
            summary = None
        if summary is None:
            self.truncated.append(file)
            schemas, first, last = {}, None, None
            for record in _scan_truncated(file):
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    self._add_topic(record, schemas.get(record.schema_id))
                else:
                    first = record.log_time if first is None else min(first, record.log_time)
                    last = record.log_time if last is None else max(last, record.log_time)
            self._times(first, last)
            return
        self._summaries[file] = summary
        for channel in summary.channels.values():
            self._add_topic(channel, summary.schemas.get(channel.schema_id))
        stats = summary.statistics
        if stats is not None and stats.message_count:
            self._times(stats.message_start_time, stats.message_end_time)

    def _open_sqlite3(self):
        from rosbags.rosbag2 import Reader
        self._sqlite = Reader(self.path)
        self._sqlite.open()
        for connection in self._sqlite.connections:
            if self.wanted is not None and connection.topic not in self.wanted:
                continue
            offered = ()
            ext = getattr(connection, 'ext', None)
            text = getattr(ext, 'offered_qos_profiles', '')
            if isinstance(text, str) and text:
                try:
                    offered = tuple(parse_qos_profiles(text))
                except BagFormatError:
                    offered = ()
            self.topics.setdefault(connection.topic, PlayTopic(
                connection.topic, connection.msgtype, offered or (QOS_DEFAULT,),
                getattr(connection, 'digest', None) or None))
        if self._sqlite.message_count:
            self._times(self._sqlite.start_time, self._sqlite.end_time - 1)

    # ----------------------------------------------------------------------------- messages

    def messages(self, start_ns=None):
        """
        Iterate ``(log_t_ns, topic, payload)`` in log-time order from `start_ns` on.

        Parameters
        ----------
        start_ns : int, optional
            Skip messages logged before this time. [ns]

        """
        if self.storage == 'sqlite3':
            yield from self._sqlite_messages(start_ns)
            return
        streams = [self._file_messages(file, start_ns) for file in self.files]
        if len(streams) == 1:
            yield from streams[0]
        else:
            yield from heapq.merge(*streams, key=lambda item: item[0])

    def _file_messages(self, file, start_ns):
        topics = self.topics
        if file in self._summaries:
            window = _reorder_window(self._summaries[file])
            with open(file, 'rb') as handle:
                reader = make_reader(handle, validate_crcs=True)
                if window is None:
                    # Overlapping chunks or none (rosbag2's fastwrite): the library's order.
                    for _, channel, message in reader.iter_messages(
                            topics=list(topics), starting_at=start_ns, log_time_order=True):
                        yield message.log_time, channel.topic, message.data
                    return
                # Chunks that follow each other in time: file order through a reordering heap
                # one chunk deep is exact, and four times cheaper than the library's log-time
                # order (11 us a message against 40 us).
                heap = []
                counter = 0
                for _, channel, message in reader.iter_messages(
                        topics=list(topics), starting_at=start_ns, log_time_order=False):
                    heapq.heappush(heap, (message.log_time, counter, channel.topic,
                                          message.data))
                    counter += 1
                    if len(heap) > window:
                        t_ns, _, topic, data = heapq.heappop(heap)
                        yield t_ns, topic, data
            while heap:
                t_ns, _, topic, data = heapq.heappop(heap)
                yield t_ns, topic, data
            return
        channels = {}
        pending = []
        for record in _scan_truncated(file, warn=False):
            if isinstance(record, Channel):
                channels[record.id] = record.topic
            elif isinstance(record, Message):
                topic = channels.get(record.channel_id)
                if topic in topics and (start_ns is None or record.log_time >= start_ns):
                    pending.append((record.log_time, topic, record.data))
                    if len(pending) >= 4096:
                        pending.sort(key=lambda item: item[0])
                        yield from pending
                        pending = []
        pending.sort(key=lambda item: item[0])
        yield from pending

    def _sqlite_messages(self, start_ns):
        connections = [c for c in self._sqlite.connections if c.topic in self.topics]
        for connection, t_ns, data in self._sqlite.messages(connections=connections,
                                                            start=start_ns):
            yield t_ns, connection.topic, bytes(data)

    def close(self):
        """Release the sqlite3 reader (mcap files are opened per iteration)."""
        if self.storage == 'sqlite3':
            self._sqlite.close()
