"""
Reader of rosbag2 MCAP bags into numpy arrays keyed by topic and field.

Reads bag directories (``metadata.yaml`` plus one or more ``.mcap`` or ``.mcap.zstd`` files),
a directory with only ``.mcap`` files (a run killed before ``metadata.yaml`` was written) and
single ``.mcap`` files, written by this package, by ``ros2 bag record`` (rosbag2's MCAP plugin)
or by rosbags. The MCAP container is read with foxglove's ``mcap`` library
(:mod:`solartrack_bag.storage`); message types are decoded from the ``ros2msg`` schemas stored
in the bag, so no ROS install is needed.

A file cut short is read up to its last complete chunk with a :class:`BagTruncatedWarning`; a
chunk that fails its CRC or does not decompress is skipped with a :class:`BagDataWarning`.

Decoding is vectorised: messages of a topic that share a layout (same string lengths and
sequence counts, the normal case for fixed-size state messages) are decoded together, one
numpy operation per field.
"""

from dataclasses import dataclass, field
import json
import os
from pathlib import Path
import warnings

import numpy as np
from solartrack_bag.cdr import (
    decode_message,
    empty_leaves,
    extract_leaves,
    flatten_message,
    leaf_bases,
    message_layout,
    rows_matching,
)
from solartrack_bag.errors import (
    BagDataWarning,
    BagError,
    BagFormatError,
    BagNotFoundError,
    BagTopicError,
    CdrError,
)
from solartrack_bag.metadata import METADATA_FILENAME, parse_metadata, TopicInfo
from solartrack_bag.msgdef import MsgRegistry, PRIMITIVES
from solartrack_bag.qos import parse_qos_profiles
from solartrack_bag.storage import gather_rows, scan_file
from solartrack_bag.writer import RUN_METADATA_NAME

# Give up grouping messages by layout after this many distinct layouts in a topic; the rest is
# decoded one message at a time.
_MAX_LAYOUTS = 16


class FieldGroup:
    """
    Attribute access to the leaves below a path (``data.header.stamp.sec``).

    Parameters
    ----------
    fields : dict
        Leaf path -> array.
    prefix : str
        Path of this group.

    """

    def __init__(self, fields, prefix):
        self._fields = fields
        self._prefix = prefix

    def __getattr__(self, name):
        if name.startswith('_'):
            raise AttributeError(name)
        return _lookup(self._fields, f'{self._prefix}.{name}', AttributeError)

    def __getitem__(self, name):
        return _lookup(self._fields, f'{self._prefix}.{name}', KeyError)

    def __repr__(self):
        names = sorted(path for path in self._fields if path.startswith(self._prefix + '.'))
        return f'FieldGroup({self._prefix!r}, {names})'


def _lookup(fields, path, error):
    if path in fields:
        return fields[path]
    if any(key.startswith(path + '.') for key in fields):
        return FieldGroup(fields, path)
    raise error(f'no field {path!r}; fields are {sorted(fields)}')


@dataclass
class TopicData:
    """
    All messages of one topic, as arrays.

    Attributes
    ----------
    topic : str
        Topic name.
    msgtype : str
        Message type.
    t_ns : numpy.ndarray
        int64 (N,) log (receive) times, ascending. [ns]
    publish_t_ns : numpy.ndarray
        int64 (N,) publish times, same order. [ns]
    fields : dict
        Leaf path (``'position'``, ``'header.stamp.sec'``) -> array with N rows: (N,) for
        scalars, (N, k) for arrays and sequences of constant length k, (N, k) str for string
        arrays, (N,) object arrays where a field's length varies between messages.
    raw : list of bytes or None
        The CDR payloads, kept only when the topic could not be decoded.

    Examples
    --------
    >>> data = read_bag('run')['/joint_states']  # doctest: +SKIP
    >>> data.position.shape, data.stamp_ns.shape  # doctest: +SKIP
    ((86400, 2), (86400,))

    """

    topic: str
    msgtype: str
    t_ns: np.ndarray
    publish_t_ns: np.ndarray
    fields: dict = field(default_factory=dict)
    raw: list = None

    def __len__(self):
        return len(self.t_ns)

    def __getitem__(self, path):
        return _lookup(self.fields, path, KeyError)

    def __getattr__(self, name):
        if name.startswith('_') or name in ('topic', 'msgtype', 't_ns', 'publish_t_ns',
                                            'fields', 'raw'):
            raise AttributeError(name)
        return _lookup(self.fields, name, AttributeError)

    @property
    def stamp_ns(self):
        """Return ``header.stamp`` as int64 nanoseconds since the epoch (N,). [ns]."""
        try:
            sec = self.fields['header.stamp.sec']
            nanosec = self.fields['header.stamp.nanosec']
        except KeyError:
            raise AttributeError(f'{self.msgtype} has no header.stamp') from None
        return sec.astype(np.int64) * 1_000_000_000 + nanosec.astype(np.int64)


@dataclass(frozen=True)
class BagInfo:
    """
    What a bag holds, without its messages.

    Attributes
    ----------
    path : pathlib.Path
        The bag as given.
    files : tuple of pathlib.Path
        Storage files read.
    topics : dict
        Topic name -> :class:`~solartrack_bag.metadata.TopicInfo` (type, counts read, QoS,
        type hash).
    message_count : int
        Messages readable.
    start_ns, end_ns : int or None
        First and last log times (None without messages). [ns]
    run_metadata : dict
        The run configuration (see :func:`read_run_metadata`).
    metadata : BagMetadata or None
        ``metadata.yaml``, else the ``rosbag2`` record of the MCAP file, else None.
    truncated : bool
        Whether a file ended early (a killed run).
    library : str
        Writer named in the MCAP header.

    """

    path: Path
    files: tuple
    topics: dict
    message_count: int
    start_ns: int
    end_ns: int
    run_metadata: dict
    metadata: object
    truncated: bool
    library: str


def _bag_files(path):
    """Return (storage files, metadata or None) of a bag path."""
    path = Path(path)
    if not path.exists():
        raise BagNotFoundError(f'{path}: no such bag (file or directory)')
    if path.is_file() and path.name == METADATA_FILENAME:
        path = path.parent
    if path.is_file():
        return [path], None
    metadata = None
    meta_path = path / METADATA_FILENAME
    if meta_path.is_file():
        try:
            metadata = parse_metadata(meta_path.read_text(encoding='utf-8'), str(meta_path))
        except (BagFormatError, OSError, UnicodeDecodeError) as error:
            warnings.warn(BagDataWarning(f'{meta_path}: ignored ({error})'), stacklevel=3)
    if metadata is not None:
        if metadata.storage_identifier != 'mcap':
            raise BagFormatError(
                f'{path}: storage {metadata.storage_identifier!r} is not supported, only mcap '
                '(convert with: ros2 bag convert)')
        files = []
        for relative in metadata.relative_file_paths:
            candidates = [path / relative, path / Path(relative).name]
            if metadata.compression_mode == 'file':
                candidates += [Path(f'{item}.zstd') for item in candidates]
            found = next((item for item in candidates if item.is_file()), None)
            if found is None:
                warnings.warn(BagDataWarning(
                    f'{path}: file {relative} listed in metadata.yaml is missing'),
                    stacklevel=3)
            else:
                files.append(found)
        if files:
            return files, metadata
    files = sorted(path.glob('*.mcap')) + sorted(path.glob('*.mcap.zstd'))
    if not files:
        raise BagFormatError(f'{path}: not a bag (no {METADATA_FILENAME} and no .mcap file)')
    return files, metadata


def _decode_json_values(mapping):
    result = {}
    for key, value in mapping.items():
        try:
            result[key] = json.loads(value)
        except (TypeError, ValueError):
            result[key] = value
    return result


def _rosbag2_record(scans):
    for scan in scans:
        for item in reversed(scan.metadata):
            if item.name == 'rosbag2' and item.metadata.get('serialized_metadata'):
                try:
                    return parse_metadata(item.metadata['serialized_metadata'],
                                          f'{scan.path} (rosbag2 record)')
                except BagFormatError:
                    return None
    return None


def _run_metadata(scans, metadata):
    for scan in scans:
        for item in reversed(scan.metadata):
            if item.name == RUN_METADATA_NAME:
                return _decode_json_values(item.metadata)
    if metadata is not None and metadata.custom_data:
        return _decode_json_values(metadata.custom_data)
    return {}


class _Bag:
    """A bag opened and scanned: files, scans and topic -> [(scan, channel id)]."""

    def __init__(self, path, wanted):
        self.path = Path(path)
        files, self.metadata = _bag_files(self.path)
        self.scans = [scan_file(item, wanted) for item in files]
        self.files = tuple(files)
        self.topics = {}
        for scan in self.scans:
            for channel_id, channel in scan.channels.items():
                self.topics.setdefault(channel.topic, []).append((scan, channel_id))
        if self.metadata is None:
            self.metadata = _rosbag2_record(self.scans)

    def msgtype(self, topic):
        scan, channel_id = self.topics[topic][0]
        channel = scan.channels[channel_id]
        schema = scan.schemas.get(channel.schema_id)
        if schema is not None:
            return schema.name
        if self.metadata is not None:
            for info in self.metadata.topics:
                if info.name == topic:
                    return info.msgtype
        return ''

    def registry(self, topic):
        scan, channel_id = self.topics[topic][0]
        channel = scan.channels[channel_id]
        schema = scan.schemas.get(channel.schema_id)
        registry = MsgRegistry()
        if schema is not None and schema.encoding == 'ros2msg' and schema.data:
            registry.add_schema(schema.name, schema.data.decode('utf-8'))
        return registry

    def info(self):
        topics = {}
        start = end = None
        total = 0
        for name, entries in self.topics.items():
            scan, channel_id = entries[0]
            channel = scan.channels[channel_id]
            try:
                qos = tuple(parse_qos_profiles(channel.metadata.get('offered_qos_profiles', '')))
            except BagFormatError:
                qos = ()
            count = sum(item_scan.count(item_id) for item_scan, item_id in entries)
            total += count
            topics[name] = TopicInfo(
                name, self.msgtype(name), qos, channel.metadata.get('topic_type_hash', ''),
                count, channel.message_encoding)
            for item_scan, item_id in entries:
                times = item_scan.time_range(item_id)
                if times is not None:
                    start = times[0] if start is None else min(start, times[0])
                    end = times[1] if end is None else max(end, times[1])
        return BagInfo(
            path=self.path, files=self.files, topics=topics, message_count=total,
            start_ns=start, end_ns=end, run_metadata=_run_metadata(self.scans, self.metadata),
            metadata=self.metadata, truncated=any(scan.truncated for scan in self.scans),
            library=self.scans[0].library if self.scans else '')


def _collect(bag, topic):
    """Return payload length -> (payload matrix, log times, publish times), file order."""
    segments = [segment for scan, channel_id in bag.topics[topic]
                for segment in scan.segments.get(channel_id, ()) if segment.buffer is not None]
    counts = {}
    for segment in segments:
        for width, count in zip(*np.unique(segment.lengths, return_counts=True)):
            counts[int(width)] = counts.get(int(width), 0) + int(count)
    groups = {width: (np.empty((count, width), dtype=np.uint8), np.empty(count, np.int64),
                      np.empty(count, np.int64), [0]) for width, count in counts.items()}
    for segment in segments:
        for width in np.unique(segment.lengths):
            matrix, logs, publishes, filled = groups[int(width)]
            mask = segment.lengths == width if len(counts) > 1 else slice(None)
            starts = segment.starts[mask]
            first = filled[0]
            last = first + len(starts)
            gather_rows(segment.buffer, starts, int(width), matrix[first:last])
            logs[first:last] = segment.log_t_ns[mask]
            publishes[first:last] = segment.publish_t_ns[mask]
            filled[0] = last
    return {width: group[:3] for width, group in groups.items()}


def _decode_rows(matrix, msgtype, registry, problems):
    """Decode same-length messages: yields (row indices, leaves)."""
    remaining = np.arange(matrix.shape[0])
    layouts = 0
    while remaining.size and layouts < _MAX_LAYOUTS:
        first = remaining[0]
        try:
            leaves, checks, _ = message_layout(msgtype, matrix[first].tobytes(), registry)
        except CdrError as error:
            problems.append(str(error))
            remaining = remaining[1:]
            continue
        candidates = matrix if remaining.size == matrix.shape[0] else matrix[remaining]
        mask = rows_matching(candidates, checks)
        if mask.all():
            yield remaining, extract_leaves(candidates, leaves)
            return
        rows = remaining[mask]
        yield rows, extract_leaves(matrix[rows], leaves)
        remaining = remaining[~mask]
        layouts += 1
    if remaining.size:
        # Too many layouts to group (strings that differ in every message): one at a time.
        yield from _decode_one_by_one(matrix, remaining, msgtype, registry, problems)


def _leaf_array(values, base):
    dtype = str if base not in PRIMITIVES else bool if base == 'bool' else np.dtype(
        PRIMITIVES[base][0])
    try:
        return np.array(values, dtype=dtype)
    except ValueError:  # lengths differ between messages
        boxed = np.empty(len(values), dtype=object)
        for index, value in enumerate(values):
            boxed[index] = np.array(value, dtype=dtype)
        return boxed


def _decode_one_by_one(matrix, rows, msgtype, registry, problems):
    bases = leaf_bases(msgtype, registry)
    columns = {path: [] for path in bases}
    kept = []
    for row in rows:
        try:
            tree = decode_message(msgtype, matrix[row].tobytes(), registry)
        except CdrError as error:
            problems.append(str(error))
            continue
        for path, value in flatten_message(msgtype, tree, registry).items():
            columns[path].append(value)
        kept.append(row)
    if kept:
        yield np.asarray(kept), {
            path: _leaf_array(values, bases[path]) for path, values in columns.items()}


def _merge(parts, total):
    """Merge (global rows, leaves) parts into arrays of `total` rows."""
    if len(parts) == 1 and len(parts[0][0]) == total:
        return parts[0][1]
    paths = []
    for _, leaves in parts:
        for path in leaves:
            if path not in paths:
                paths.append(path)
    merged = {}
    for path in paths:
        pieces = [(rows, leaves[path]) for rows, leaves in parts if path in leaves]
        shapes = {array.shape[1:] for _, array in pieces}
        if len(shapes) == 1 and all(array.dtype != object for _, array in pieces):
            dtype = np.result_type(*[array.dtype for _, array in pieces])
            out = np.empty((total,) + shapes.pop(), dtype=dtype)
            for rows, array in pieces:
                out[rows] = array
        else:
            out = np.empty(total, dtype=object)
            for rows, array in pieces:
                for position, row in enumerate(rows):
                    out[row] = array[position]
        merged[path] = out
    return merged


def _decode_topic(bag, topic):
    msgtype = bag.msgtype(topic)
    groups = _collect(bag, topic)
    matrices = [group[0] for group in groups.values()]
    logs = [group[1] for group in groups.values()]
    publishes = [group[2] for group in groups.values()]
    t_ns = np.concatenate(logs) if logs else np.empty(0, dtype=np.int64)
    publish_t_ns = np.concatenate(publishes) if publishes else np.empty(0, dtype=np.int64)
    total = len(t_ns)
    try:
        registry = bag.registry(topic)
        if total == 0:
            fields = empty_leaves(msgtype, registry)
            return TopicData(topic, msgtype, t_ns, publish_t_ns, fields)
        parts = []
        problems = []
        start = 0
        for matrix in matrices:
            for rows, leaves in _decode_rows(matrix, msgtype, registry, problems):
                parts.append((rows + start, leaves))
            start += matrix.shape[0]
    except BagError as error:
        raw = [bytes(row) for matrix in matrices for row in matrix]
        warnings.warn(BagDataWarning(
            f'{bag.path}: topic {topic} ({msgtype}) not decoded, raw payloads kept ({error})'),
            stacklevel=3)
        order = np.argsort(t_ns, kind='stable')
        return TopicData(topic, msgtype, t_ns[order], publish_t_ns[order], {},
                         [raw[index] for index in order])
    keep = np.zeros(total, dtype=bool)
    for rows, _ in parts:
        keep[rows] = True
    if problems:
        warnings.warn(BagDataWarning(
            f'{bag.path}: topic {topic}: {len(problems)} malformed message(s) skipped '
            f'({problems[0]})'), stacklevel=3)
    fields = _merge(parts, total)
    if keep.all() and (np.diff(t_ns) >= 0).all():
        return TopicData(topic, msgtype, t_ns, publish_t_ns, fields)
    kept = np.flatnonzero(keep)
    order = kept[np.argsort(t_ns[kept], kind='stable')]
    return TopicData(topic, msgtype, t_ns[order], publish_t_ns[order],
                     {path: array[order] for path, array in fields.items()})


def read_bag(path, topics=None):
    """
    Read a bag into arrays keyed by topic.

    Parameters
    ----------
    path : path-like
        Bag directory (with or without ``metadata.yaml``) or one ``.mcap`` file.
    topics : iterable of str, optional
        Topics to read (default all).

    Returns
    -------
    dict
        Topic name -> :class:`TopicData`, messages in log-time order.

    Raises
    ------
    BagNotFoundError
        If the path does not exist.
    BagFormatError
        If the path is not a bag (one line naming it).
    BagTopicError
        If a requested topic is not in the bag (its ``missing`` attribute names them).

    Warns
    -----
    BagTruncatedWarning
        If a file ends early; everything up to its last complete chunk is returned.
    BagDataWarning
        If a chunk or a topic could not be read and was skipped (or kept raw).

    """
    wanted = None if topics is None else set(topics) if not isinstance(topics, str) else {topics}
    bag = _Bag(path, wanted)
    if wanted is not None:
        missing = sorted(wanted - set(bag.topics))
        if missing:
            raise BagTopicError(
                f'{bag.path}: missing topic(s) {", ".join(missing)} (has: '
                f'{", ".join(sorted(bag.topics)) or "none"})', missing)
    names = sorted(bag.topics) if wanted is None else sorted(wanted)
    return {name: _decode_topic(bag, name) for name in names}


def bag_info(path):
    """
    Describe a bag: topics with types and counts, times, run metadata, truncation.

    Parameters
    ----------
    path : path-like
        Bag directory or ``.mcap`` file.

    Returns
    -------
    BagInfo
        The description (counts are of the messages actually readable).

    """
    return _Bag(path, frozenset()).info()


def read_run_metadata(path):
    """
    Read the run configuration stored by :class:`~solartrack_bag.BagWriter`.

    Parameters
    ----------
    path : path-like
        Bag directory or ``.mcap`` file.

    Returns
    -------
    dict
        Key -> value decoded from JSON, from the ``solartrack.run`` MCAP metadata record, or
        else from ``metadata.yaml`` custom_data (values that are not JSON stay strings); empty
        when the bag has neither.

    """
    return bag_info(path).run_metadata


def is_bag(path):
    """Return whether `path` is a bag: a ``.mcap`` file, or a directory with its own files."""
    path = Path(path)
    if path.is_file():
        return path.suffix == '.mcap' or path.name.endswith('.mcap.zstd') \
            or path.suffix == '.db3'
    if not path.is_dir():
        return False
    return (path / METADATA_FILENAME).is_file() or any(path.glob('*.mcap')) \
        or any(path.glob('*.mcap.zstd'))


def find_bags(path):
    """
    Return the bags a path names: itself if it is a bag, else every bag under it.

    A folder of runs (the ``--out`` of ``solartrack simulate``, ``solartrack up --record``'s
    parent, a sweep) gives each bag directory below it, sorted by path; the search does not
    descend into a bag.

    Parameters
    ----------
    path : path-like
        A bag directory, an ``.mcap`` file, or a folder holding bags.

    Returns
    -------
    list of pathlib.Path

    Raises
    ------
    BagNotFoundError
        If the path does not exist.
    BagFormatError
        If it is neither a bag nor a folder with a bag under it.

    """
    path = Path(path)
    if not path.exists():
        raise BagNotFoundError(f'{path}: no such bag (file or directory)')
    if is_bag(path):
        return [path]
    found = []
    if path.is_dir():
        for root, dirs, _ in os.walk(path):
            dirs.sort()
            for name in list(dirs):
                candidate = Path(root) / name
                if is_bag(candidate):
                    found.append(candidate)
                    dirs.remove(name)      # a bag's own files are not other bags
    if not found:
        raise BagFormatError(f'{path}: not a bag, and no bag under it (no {METADATA_FILENAME} '
                             'or .mcap file)')
    return sorted(found)
