"""
Writer of rosbag2-compatible bags: a directory with ``metadata.yaml`` and one MCAP file.

The MCAP container is written by foxglove's ``mcap`` library (:class:`mcap.writer.Writer`):
profile ``ros2``, zstd-compressed chunks each followed by its message indexes, statistics,
summary, chunk and metadata indexes, summary CRC. What this module adds is what rosbag2 Jazzy's
MCAP storage plugin puts in: schemas ``pkg/msg/Type`` in ``ros2msg`` with their dependencies,
``cdr`` channels carrying ``offered_qos_profiles`` and ``topic_type_hash``, the ``rosbag2``
metadata record, and ``metadata.yaml``; and the fast paths that feed the library whole blocks
of CDR messages encoded with numpy.

Crash safety: the header, the run metadata record and every schema and channel reach the file
as soon as they are known (schemas and channels as top-level records, besides the copies the
library puts in the next chunk), and the file is unbuffered, so each chunk the library
finishes is in the operating system at once. A process killed midway leaves a file whose
complete chunks all read back (``metadata.yaml`` and the summary are written by
:meth:`BagWriter.close`).
"""

import json
import os
from pathlib import Path

from mcap.data_stream import RecordBuilder
from mcap.records import Channel, Schema
from mcap.writer import CompressionType, LIBRARY_IDENTIFIER, Writer
import numpy as np
from solartrack_bag.errors import BagClosedError, BagExistsError, BagTopicError, BagValueError
from solartrack_bag.metadata import (
    BagMetadata,
    dump_metadata,
    FileInfo,
    METADATA_FILENAME,
    NO_MESSAGES_START_NS,
    TopicInfo,
)
from solartrack_bag.msgdef import default_registry, MsgRegistry, normalize_type_name
from solartrack_bag.qos import dump_qos_profiles, QOS_DEFAULT, QosProfile
from solartrack_bag.typehash import rihs01
from solartrack_bag.version import __version__

#: libmcap's default chunk size, which rosbag2 uses. [bytes]
DEFAULT_CHUNK_SIZE = 768 * 1024
#: Name of the MCAP metadata record holding the run configuration.
RUN_METADATA_NAME = 'solartrack.run'
ROSBAG2_METADATA_NAME = 'rosbag2'
COMPRESSIONS = ('zstd', 'lz4', 'none')
_COMPRESSION_TYPES = {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4,
                      'none': CompressionType.NONE}
#: The zstd level of the mcap writer (zstandard's default; the writer has no setting for it).
ZSTD_LEVEL = 3
_UINT64_MAX = 2 ** 64 - 1


def _json_default(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (tuple, set, frozenset)):
        return sorted(value) if isinstance(value, (set, frozenset)) else list(value)
    if isinstance(value, Path):
        return str(value)
    if hasattr(value, '__dataclass_fields__'):
        return {name: getattr(value, name) for name in value.__dataclass_fields__}
    raise TypeError(f'{type(value).__name__} is not JSON serializable')


def encode_run_metadata(run_metadata):
    """
    Encode a run configuration as str -> str pairs: each value as JSON text.

    Parameters
    ----------
    run_metadata : mapping
        str keys; values that JSON can hold (numpy scalars and arrays, tuples, dataclasses and
        paths are converted).

    Returns
    -------
    dict
        str -> JSON text.

    Raises
    ------
    BagValueError
        Naming the key whose value cannot be encoded.

    """
    encoded = {}
    for key, value in dict(run_metadata or {}).items():
        if not isinstance(key, str) or not key:
            raise BagValueError(f'run_metadata keys must be non-empty strings, got {key!r}')
        try:
            encoded[key] = json.dumps(value, default=_json_default, ensure_ascii=False)
        except (TypeError, ValueError) as error:
            raise BagValueError(
                f'run_metadata[{key!r}] cannot be stored as JSON: {error}') from None
    return encoded


def _check_t_ns(t_ns, n, what):
    array = np.asarray(t_ns)
    if array.dtype.kind not in 'iu':
        raise BagValueError(f'{what} must be integer nanoseconds, got dtype {array.dtype}')
    if array.shape != (n,):
        raise BagValueError(f'{what} must have shape ({n},), got {array.shape}')
    if n and array.dtype.kind == 'i' and array.min() < 0:
        raise BagValueError(f'{what} must be >= 0 (nanoseconds since the epoch)')
    return array.astype('<u8')


def _payload_matrix_or_list(payloads, topic):
    if isinstance(payloads, np.ndarray):
        if payloads.dtype != np.uint8 or payloads.ndim != 2:
            raise BagValueError(
                f'{topic}: payloads must be a uint8 array (N, L) or a sequence of bytes, got '
                f'{payloads.dtype} {payloads.shape}')
        if payloads.shape[1] < 4:
            raise BagValueError(f'{topic}: payloads of {payloads.shape[1]} bytes are not CDR')
        if payloads.shape[0] and (payloads[:, 0].any() or (payloads[:, 1] > 1).any()):
            raise BagValueError(f'{topic}: payloads do not start with a CDR header')
        return np.ascontiguousarray(payloads)
    items = [memoryview(item).cast('B') for item in payloads]
    for index, item in enumerate(items):
        if len(item) < 4 or item[0] != 0 or item[1] > 1:
            raise BagValueError(f'{topic}: payload {index} does not start with a CDR header')
    return items


class _Sink:
    """
    Unbuffered binary file for the mcap writer: whatever it writes is in the OS at once.

    The writer builds each chunk in memory and writes it (then its message indexes) in one
    call when the chunk is full, so a buffer of ours would only delay complete chunks.
    """

    def __init__(self, path):
        self._file = open(path, 'xb', buffering=0)
        self._position = 0
        #: Whether bytes were written since the last :meth:`sync`.
        self.pending = False

    def write(self, data):
        view = memoryview(data).cast('B')
        size = len(view)
        while view:
            view = view[self._file.write(view):]
        self._position += size
        self.pending = self.pending or size > 0
        return size

    def tell(self):
        return self._position

    def flush(self):
        """Do nothing: nothing is buffered."""

    def sync(self):
        """Force what was written to the disk (``os.fsync``)."""
        os.fsync(self._file.fileno())
        self.pending = False

    def close(self):
        self._file.close()


class _Topic:
    __slots__ = ('name', 'msgtype', 'channel_id', 'qos', 'type_hash', 'count')

    def __init__(self, name, msgtype, channel_id, qos, type_hash):
        self.name = name
        self.msgtype = msgtype
        self.channel_id = channel_id
        self.qos = qos
        self.type_hash = type_hash
        self.count = 0


class _Block:
    """One topic's batch, checked: channel, payload buffers, times as Python ints."""

    __slots__ = ('topic', 'payloads', 'log', 'publish')

    def __init__(self, topic, payloads, log, publish):
        self.topic = topic
        self.payloads = payloads
        self.log = log
        self.publish = publish


class BagWriter:
    """
    Write a rosbag2 bag directory (metadata.yaml version 9 + one MCAP file, ros2 profile).

    Parameters
    ----------
    path_dir : path-like
        Bag directory to create. It may exist only as an empty directory.
    compression : {'zstd', 'lz4', 'none'}
        Chunk compression.
    compression_level : int
        zstd level. Only 3 (zstandard's default): the mcap writer compresses at that level.
    chunk_size_bytes : int
        The mcap writer finishes a chunk once its uncompressed records exceed this size (so a
        chunk holds at most this plus one message). [bytes]
    run_metadata : mapping, optional
        The run's configuration (controller, gains, scenario, seed, software version...). Stored
        as the MCAP metadata record ``solartrack.run`` (written at once, so a killed run keeps
        it) and in ``metadata.yaml`` ``custom_data``; each value as JSON text.
    registry : MsgRegistry, optional
        Where message definitions come from. Default: the shared registry.
    ros_distro : str, optional
        ``ros_distro`` of the metadata. Default: ``$ROS_DISTRO`` or ``'jazzy'``.
    fsync : bool
        Also ``os.fsync`` after each call that wrote a chunk out (survives power loss, not only
        a killed process).
    max_file_size_bytes : int
        Split: once the current file holds this many bytes, the next message starts a new file
        ``<name>_<i>.mcap`` (as ``ros2 bag record --max-bag-size``; the file ends with the
        chunk that crossed the size, so it exceeds the limit by at most one chunk). 0: never.
        [bytes]
    max_file_duration_ns : int
        Split: a message whose log time is this far from the current file's first message
        starts a new file (``--max-bag-duration``). 0: never. [ns]

    Each split file is a complete MCAP file (summary, footer) with every schema and channel
    of the bag so far and the run metadata; ``metadata.yaml`` is rewritten at every split, so
    a killed recorder leaves the finished files described.

    Examples
    --------
    >>> with BagWriter(tmp / 'run', run_metadata={'seed': 1}) as bag:  # doctest: +SKIP
    ...     bag.add_topic('/joint_states', 'sensor_msgs/msg/JointState')
    ...     bag.write_many('/joint_states', t_ns, encode_joint_state(t_ns, q))

    """

    def __init__(self, path_dir, *, compression='zstd', compression_level=ZSTD_LEVEL,
                 chunk_size_bytes=DEFAULT_CHUNK_SIZE, run_metadata=None, registry=None,
                 ros_distro=None, fsync=False, max_file_size_bytes=0, max_file_duration_ns=0):
        if compression in ('', None):
            compression = 'none'
        if compression not in COMPRESSIONS:
            raise BagValueError(f'compression must be one of {COMPRESSIONS}, got {compression!r}')
        if compression_level != ZSTD_LEVEL or isinstance(compression_level, bool):
            raise BagValueError(
                f'compression_level must be {ZSTD_LEVEL} (the level of the mcap writer), got '
                f'{compression_level!r}')
        if not isinstance(chunk_size_bytes, int) or chunk_size_bytes < 1:
            raise BagValueError(
                f'chunk_size_bytes must be a positive int, got {chunk_size_bytes!r}')
        for name, value in (('max_file_size_bytes', max_file_size_bytes),
                            ('max_file_duration_ns', max_file_duration_ns)):
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise BagValueError(f'{name} must be an int >= 0 (0: no split), got {value!r}')
        self._max_size = max_file_size_bytes
        self._max_duration = max_file_duration_ns
        self._split = bool(max_file_size_bytes or max_file_duration_ns)
        self._compression = compression
        self._chunk_size = chunk_size_bytes
        self._run_metadata = encode_run_metadata(run_metadata)
        self._registry = default_registry() if registry is None else registry
        self._ros_distro = ros_distro or os.environ.get('ROS_DISTRO') or 'jazzy'
        self._fsync = bool(fsync)

        self.path = Path(path_dir)
        if self.path.exists() and (not self.path.is_dir() or any(self.path.iterdir())):
            raise BagExistsError(f'{self.path}: exists and is not an empty directory')
        self.path.mkdir(parents=True, exist_ok=True)
        self._closed = False
        self._schemas = {}
        self._schema_data = {}
        self._topics = {}
        self._message_count = 0
        self._start = None
        self._end = None
        #: Finished files (FileInfo), and the current one's name, first/last time and count.
        self._files = []
        self._file_start = None
        self._file_end = None
        self._file_count = 0
        self._open_file(0)

    def _open_file(self, index):
        self.mcap_name = f'{self.path.name}_{index}.mcap'
        self.mcap_path = self.path / self.mcap_name
        self._sink = _Sink(self.mcap_path)
        # The library's defaults are what rosbag2 writes (libmcap's): chunk CRCs, message,
        # chunk and metadata indexes, repeated schemas and channels, statistics, summary
        # offsets and CRC; no data-section CRC (its DataEnd CRC is 0, "not computed").
        self._mcap = Writer(self._sink, chunk_size=self._chunk_size,
                            compression=_COMPRESSION_TYPES[self._compression])
        self._mcap.start(profile='ros2', library=f'solartrack_bag {__version__}; '
                         f'{LIBRARY_IDENTIFIER}')
        if self._run_metadata:
            self._mcap.add_metadata(RUN_METADATA_NAME, self._run_metadata)
        self._file_start = self._file_end = None
        self._file_count = 0
        # A new file of a split bag declares every schema and channel again (ids of its own).
        self._schemas = {}
        for topic in self._topics.values():
            topic.channel_id = self._register(topic.name, topic.msgtype,
                                              self._schema_data[topic.msgtype],
                                              topic.qos, topic.type_hash)

    def _register(self, name, msgtype, data, profiles, type_hash):
        schema_id = self._schemas.get(msgtype)
        if schema_id is None:
            schema_id = self._mcap.register_schema(msgtype, 'ros2msg', data)
            self._schemas[msgtype] = schema_id
            self._write_top_level(Schema(id=schema_id, name=msgtype, encoding='ros2msg',
                                         data=data))
        metadata = {'offered_qos_profiles': dump_qos_profiles(profiles),
                    'topic_type_hash': type_hash}
        channel_id = self._mcap.register_channel(name, 'cdr', schema_id, metadata)
        self._write_top_level(Channel(id=channel_id, topic=name, message_encoding='cdr',
                                      metadata=metadata, schema_id=schema_id))
        return channel_id

    def _finish_file(self):
        """Finish the current file (last chunk, rosbag2 record, summary) and note it."""
        self._files.append(self._current_file_info())
        metadata = self._bag_metadata()
        self._mcap.flush()
        self._mcap.add_metadata(
            ROSBAG2_METADATA_NAME, {'serialized_metadata': dump_metadata(metadata, False)})
        self._mcap.finish()
        if self._fsync:
            self._sink.sync()
        self._sink.close()
        return metadata

    def _current_file_info(self):
        start = NO_MESSAGES_START_NS if self._file_start is None else self._file_start
        duration = 0 if self._file_start is None else self._file_end - self._file_start
        return FileInfo(self.mcap_name, start, duration, self._file_count)

    def _maybe_split(self, log_time):
        """Start the next file if the current one is full (size or duration)."""
        if not self._file_count:
            return
        if (self._max_size and self._sink.tell() >= self._max_size) or (
                self._max_duration and log_time - self._file_start >= self._max_duration):
            self._finish_file()
            self._write_metadata_yaml(self._bag_metadata())
            self._open_file(len(self._files))

    def _add(self, entry, log_time, data, publish_time, sequence=0):
        """Add one message on the split path: check the split, count per file."""
        self._maybe_split(log_time)
        self._mcap.add_message(entry.channel_id, log_time, data, publish_time, sequence)
        self._count(entry, 1, log_time, log_time)

    # ------------------------------------------------------------------------------ public

    @property
    def closed(self):
        """Return whether :meth:`close` has run."""
        return self._closed

    @property
    def message_count(self):
        """Return the number of messages written so far."""
        return self._message_count

    @property
    def topics(self):
        """Return topic name -> message type of the topics added so far."""
        return {name: topic.msgtype for name, topic in self._topics.items()}

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        self.close()

    def add_topic(self, name, msgtype, qos=QOS_DEFAULT, *, definition=None, type_hash=None):
        """
        Declare a topic (an MCAP channel, and its schema if new).

        Parameters
        ----------
        name : str
            Fully qualified topic name (``/joint_states``).
        msgtype : str
            Message type (``sensor_msgs/msg/JointState``).
        qos : QosProfile or sequence of QosProfile
            Offered QoS profiles of the topic's publishers, as rosbag2 records them.
        definition : str, optional
            ``ros2msg`` schema text to store (the root definition followed by delimited
            dependencies). Default: built from the ``.msg`` files, as rosbag2 does.
        type_hash : str, optional
            RIHS01 type hash. Default: computed from the definitions.

        Returns
        -------
        int
            The channel id.

        Raises
        ------
        BagTopicError
            If the topic exists with another type.
        MsgDefinitionError
            If the type's definition cannot be found.

        """
        self._check_open()
        if not isinstance(name, str) or not name.startswith('/') or any(
                char.isspace() for char in name):
            raise BagValueError(f'topic name must be absolute (start with "/"), got {name!r}')
        msgtype = normalize_type_name(msgtype)
        existing = self._topics.get(name)
        if existing is not None:
            if existing.msgtype != msgtype:
                raise BagTopicError(
                    f'{name} already added with type {existing.msgtype}, not {msgtype}', [name])
            return existing.channel_id
        profiles = (qos,) if isinstance(qos, QosProfile) else tuple(qos)
        if not profiles or not all(isinstance(item, QosProfile) for item in profiles):
            raise BagValueError(f'{name}: qos must be a QosProfile or a sequence of them')
        registry = self._registry
        if definition is not None:
            # A private registry: a given definition must not replace the shared one.
            registry = MsgRegistry(self._registry.search_paths)
            registry.add_schema(msgtype, definition)
        data = self._schema_data.get(msgtype)
        if data is None:
            if definition is None:
                definition = registry.full_text(msgtype)
            data = definition.encode('utf-8')
        if type_hash is None:
            type_hash = rihs01(registry, msgtype)
        channel_id = self._register(name, msgtype, data, profiles, type_hash)
        self._schema_data[msgtype] = data
        self._topics[name] = _Topic(name, msgtype, channel_id, profiles, type_hash)
        return channel_id

    def write(self, topic, t_ns, cdr_bytes, *, publish_t_ns=None, sequence=0):
        """
        Write one message.

        Parameters
        ----------
        topic : str
            A topic added with :meth:`add_topic`.
        t_ns : int
            Log (receive) time since the Unix epoch. [ns]
        cdr_bytes : bytes-like
            The CDR message, encapsulation header included (as rclpy serializes it).
        publish_t_ns : int, optional
            Publish time. Default: `t_ns`. [ns]
        sequence : int
            The MCAP message sequence number (uint32; the recorder stores the publication
            sequence number there). Default 0, as rosbag2 writes.

        """
        self._check_open()
        entry = self._topic(topic)
        data = memoryview(cdr_bytes).cast('B')
        if len(data) < 4 or data[0] != 0 or data[1] > 1:
            raise BagValueError(f'{topic}: payload does not start with a CDR header')
        log_time = self._check_time(t_ns, 't_ns')
        publish_time = log_time if publish_t_ns is None else self._check_time(
            publish_t_ns, 'publish_t_ns')
        if self._split:
            self._add(entry, log_time, data, publish_time, sequence)
        else:
            self._mcap.add_message(entry.channel_id, log_time, data, publish_time, sequence)
            self._count(entry, 1, log_time, log_time)
        self._sync_if_asked()

    def write_many(self, topic, t_ns, payloads, *, publish_t_ns=None):
        """
        Write a batch of messages of one topic, in the given order.

        Parameters
        ----------
        topic : str
            A topic added with :meth:`add_topic`.
        t_ns : array_like of int
            Log times, shape (N,). [ns]
        payloads : numpy.ndarray or sequence of bytes-like
            uint8 array (N, L) of same-size CDR messages (what the ``encode_*`` functions
            return), or N CDR messages.
        publish_t_ns : array_like of int, optional
            Publish times, shape (N,). Default: `t_ns`. [ns]

        """
        self._check_open()
        block = self._block(topic, t_ns, payloads, publish_t_ns)
        if self._split:
            for log_time, data, publish_time in zip(block.log.tolist(), block.payloads,
                                                    block.publish.tolist()):
                self._add(block.topic, log_time, data, publish_time)
            self._sync_if_asked()
            return
        channel_id = block.topic.channel_id
        add = self._mcap.add_message
        written = 0
        try:
            for log_time, data, publish_time in zip(block.log.tolist(), block.payloads,
                                                    block.publish.tolist()):
                add(channel_id, log_time, data, publish_time)
                written += 1
        finally:
            self._count_written(np.full(written, channel_id), block.log[:written])
        self._sync_if_asked()

    def write_interleaved(self, batches):
        """
        Write batches of several topics merged in log-time order (stable).

        ``ros2 bag play`` and most viewers read a file in time order anyway; merging here keeps
        each chunk's time range short, so a time-window read touches few chunks.

        Parameters
        ----------
        batches : mapping
            Topic -> ``(t_ns, payloads)`` or ``(t_ns, payloads, publish_t_ns)``, each as for
            :meth:`write_many`.

        """
        self._check_open()
        blocks = []
        for topic, batch in batches.items():
            if len(batch) not in (2, 3):
                raise BagValueError(f'{topic}: expected (t_ns, payloads[, publish_t_ns])')
            blocks.append(self._block(topic, *batch))
        total = sum(len(block.log) for block in blocks)
        if not total:
            return
        log = np.concatenate([block.log for block in blocks])
        order = np.argsort(log, kind='stable')
        log = log[order]
        channels = np.concatenate([np.full(len(block.log), block.topic.channel_id)
                                   for block in blocks])[order]
        publish = np.concatenate([block.publish for block in blocks])[order]
        payloads = [data for block in blocks for data in block.payloads]
        if self._split:
            entries = [block.topic for block in blocks for _ in block.payloads]
            for index, log_time, publish_time in zip(order.tolist(), log.tolist(),
                                                     publish.tolist()):
                self._add(entries[index], log_time, payloads[index], publish_time)
            self._sync_if_asked()
            return
        add = self._mcap.add_message
        written = 0
        try:
            for index, channel_id, log_time, publish_time in zip(
                    order.tolist(), channels.tolist(), log.tolist(), publish.tolist()):
                add(channel_id, log_time, payloads[index], publish_time)
                written += 1
        finally:
            self._count_written(channels[:written], log[:written])
        self._sync_if_asked()

    def flush(self):
        """Write out the pending chunk now (the file itself is unbuffered)."""
        self._check_open()
        self._mcap.flush()
        self._sync_if_asked()

    def close(self):
        """
        Finish the bag: last chunk, rosbag2 metadata, summary, footer and ``metadata.yaml``.

        Safe to call more than once; the first call does the work.
        """
        if self._closed:
            return
        self._closed = True
        try:
            self._finish_file()
        finally:
            self._sink.close()
        self._write_metadata_yaml(self._bag_metadata(final=True))

    def abandon(self):
        """
        Stop without finishing: close the file as it is (after a failed write, e.g. a full disk).

        Every complete chunk already in the file stays readable; ``recover_bag`` makes the
        file a complete bag. Safe to call after :meth:`close`.
        """
        if self._closed:
            return
        self._closed = True
        self._sink.close()

    @property
    def file_names(self):
        """Return the names of the bag's files so far (split bags have several)."""
        names = [f.path for f in self._files]
        if not self._closed:
            names.append(self.mcap_name)
        return names

    def _write_metadata_yaml(self, metadata):
        temporary = self.path / (METADATA_FILENAME + '.tmp')
        temporary.write_text(dump_metadata(metadata, True), encoding='utf-8')
        os.replace(temporary, self.path / METADATA_FILENAME)

    # ----------------------------------------------------------------------------- internals

    def _check_open(self):
        if self._closed:
            raise BagClosedError(f'{self.path}: the bag writer is closed')

    def _topic(self, topic):
        entry = self._topics.get(topic)
        if entry is None:
            raise BagTopicError(
                f'{self.path}: topic {topic!r} was not added (topics: '
                f'{sorted(self._topics) or "none"})', [topic])
        return entry

    @staticmethod
    def _check_time(value, what):
        if isinstance(value, (bool, float)) or not isinstance(value, (int, np.integer)):
            raise BagValueError(f'{what} must be integer nanoseconds, got {value!r}')
        value = int(value)
        if not 0 <= value <= _UINT64_MAX:
            raise BagValueError(f'{what} must be in [0, 2**64), got {value}')
        return value

    def _write_top_level(self, record):
        # A top-level copy of a schema or channel record the library holds back for the next
        # chunk: a truncated file then keeps every topic, even if that chunk never completes
        # or is corrupt. Written between library calls, when the library has nothing pending
        # outside its chunk (the MCAP specification allows repeated, identical records).
        builder = RecordBuilder()
        record.write(builder)
        self._sink.write(builder.end())

    def _sync_if_asked(self):
        if self._fsync and self._sink.pending:
            self._sink.sync()

    def _count(self, entry, count, first, last):
        entry.count += count
        self._message_count += count
        self._start = first if self._start is None else min(self._start, first)
        self._end = last if self._end is None else max(self._end, last)
        self._file_count += count
        self._file_start = first if self._file_start is None else min(self._file_start, first)
        self._file_end = last if self._file_end is None else max(self._file_end, last)

    def _count_written(self, channels, log):
        # What reached the mcap writer, also when a block was interrupted midway, so that
        # metadata.yaml written by close() agrees with the file.
        if not len(channels):
            return
        topics = {topic.channel_id: topic for topic in self._topics.values()}
        for channel_id in np.unique(channels):
            times = log[channels == channel_id]
            self._count(topics[int(channel_id)], len(times), int(times.min()),
                        int(times.max()))

    def _block(self, topic, t_ns, payloads, publish_t_ns=None):
        entry = self._topic(topic)
        payloads = _payload_matrix_or_list(payloads, topic)
        n = len(payloads)
        log = _check_t_ns(t_ns, n, f'{topic}: t_ns')
        publish = log if publish_t_ns is None else _check_t_ns(
            publish_t_ns, n, f'{topic}: publish_t_ns')
        if isinstance(payloads, np.ndarray):
            payloads = list(payloads)  # row views: the library copies each into its chunk
        return _Block(entry, payloads, log, publish)

    def _bag_metadata(self, final=False):
        # The files finished so far; the current one too while it is being written (at a split
        # it is already in _files; at close, _finish_file put it there).
        files = list(self._files)
        if not final and (not files or files[-1].path != self.mcap_name):
            files.append(self._current_file_info())
        start = NO_MESSAGES_START_NS if self._start is None else self._start
        duration = 0 if self._start is None else self._end - self._start
        topics = tuple(
            TopicInfo(topic.name, topic.msgtype, topic.qos, topic.type_hash, topic.count)
            for topic in self._topics.values())
        return BagMetadata(
            topics=topics, relative_file_paths=tuple(f.path for f in files),
            files=tuple(files),
            starting_time_ns=start, duration_ns=duration, message_count=self._message_count,
            custom_data=dict(self._run_metadata) or None, ros_distro=self._ros_distro)
