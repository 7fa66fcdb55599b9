"""
The recorder node: topics, serialized, into a rosbag2-compatible MCAP bag.

``ros2 run solartrack_bag recorder --ros-args -p output:=runs/live [-p all:=true]``
(``solartrack record`` runs it with ``ros2 bag record``'s options).

- **What**: ``topics`` (a list), ``regex`` (``re.search`` on the full name), ``all``; never
  what ``exclude_regex`` matches; hidden topics only with ``include_hidden_topics`` (or when
  named). With none of the three: the graph's topics (solartrack_bag.topics ``GRAPH_TOPICS``).
  The graph is polled every ``topic_polling_interval_s``: a topic that appears later is
  recorded from then on.
- **How it subscribes**: once a topic has a publisher, with the QoS solartrack_bag.record
  derives from the publishers' offered profiles (reliable keep-all unless a publisher is best
  effort; transient local when every publisher is, so a latched message is received). The
  offered profiles and the publisher's type hash go into the bag (``offered_qos_profiles``,
  ``topic_type_hash``).
- **Times**: log time from the node's clock (sim time with ``use_sim_time``); publish time
  and the publication sequence number (MCAP ``sequence``, modulo 2^32) from the middleware's
  message info. Messages that arrive before a sim clock has started are held and written at
  its first time.
- **Taking**: the subscriptions live on a hidden helper node that no executor spins; every
  ``take_period_s`` the recorder takes everything queued (rcl's take with message info: ~15 us
  a message here), so it pays one wake-up per batch, not one per message; the keep-all
  queues of the middleware hold what waits.
- **Split**: ``max_bag_size`` bytes, ``max_bag_duration_s`` seconds (0: never); zstd chunks.
- **Crash safety**: SIGINT/SIGTERM take what is still queued and finalise the bag; a killed
  recorder leaves every complete chunk readable (``solartrack bag recover``). A failing disk
  (no space, a file-size limit) stops the recorder with one line naming the bag and the error
  (exit status 1); what was written stays readable.
"""

import importlib
import json
import signal
import time

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from solartrack_bag import BagWriter, record, topics
from solartrack_bag.errors import BagError
from solartrack_bag.qos import QosProfile
from solartrack_node import diagnostics
from solartrack_node.params import declare, Param
from solartrack_node.spin import run

PARAMS = [
    Param('output', '', 'Bag directory to create (must not exist or be empty).',
          read_only=True),
    Param('topics', [], 'Topics to record (with neither regex nor all: default the graph '
          'topics).', read_only=True, kind='string_array'),
    Param('regex', '', 'Also record every topic whose name matches this regular expression.',
          read_only=True),
    Param('exclude_regex', '', 'Never record a topic whose name matches this.',
          read_only=True),
    Param('all', False, 'Record every topic (hidden ones only with include_hidden_topics).',
          read_only=True),
    Param('include_hidden_topics', False, 'Record hidden topics (a token starting with _).',
          read_only=True),
    Param('compression', 'zstd', 'Chunk compression.', read_only=True,
          choices=('zstd', 'lz4', 'none')),
    Param('max_bag_size', 0, 'Split the bag when a file reaches this size (0: never). [bytes]',
          read_only=True, low=0, high=2 ** 62),
    Param('max_bag_duration_s', 0.0, 'Split the bag when a file spans this long (0: never). '
          '[s]', read_only=True, low=0.0, high=1e9),
    Param('topic_polling_interval_s', 0.1, 'How often the graph is searched for new topics. '
          '[s]', read_only=True, low=0.01, high=60.0),
    Param('take_period_s', 0.01, 'How often the queued messages are taken. [s]',
          read_only=True, low=0.001, high=1.0),
    Param('run_metadata', '', "JSON object stored as the bag's run metadata (solartrack.run): "
          'the scenario and configuration of the run, as solartrack simulate stores them.',
          read_only=True),
]

_RELIABILITY = {'reliable': ReliabilityPolicy.RELIABLE,
                'best_effort': ReliabilityPolicy.BEST_EFFORT}
_DURABILITY = {'volatile': DurabilityPolicy.VOLATILE,
               'transient_local': DurabilityPolicy.TRANSIENT_LOCAL}
_HISTORY = {'keep_all': HistoryPolicy.KEEP_ALL, 'keep_last': HistoryPolicy.KEEP_LAST}
_INFINITE_NS = 9223372036854775807


def _duration(value):
    ns = value.nanoseconds
    if ns >= _INFINITE_NS or ns < 0:
        return (9223372036, 854775807)
    return divmod(int(ns), 1_000_000_000)


def bag_qos(profile):
    """Return a solartrack_bag QosProfile of an rclpy QoSProfile (as discovered)."""
    def name(policy):
        return policy.name.lower()
    return QosProfile(
        history=name(profile.history), depth=int(profile.depth),
        reliability=name(profile.reliability), durability=name(profile.durability),
        deadline=_duration(profile.deadline), lifespan=_duration(profile.lifespan),
        liveliness=name(profile.liveliness),
        liveliness_lease_duration=_duration(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions))


class _Recorded:
    """One recorded topic: its subscription, counters and sequence tracking."""

    __slots__ = ('name', 'subscription', 'count', 'gaps', 'last_sequence', 'publishers')

    def __init__(self, name, subscription, publishers):
        self.name = name
        self.subscription = subscription
        self.count = 0
        self.gaps = 0
        self.last_sequence = None
        self.publishers = publishers


class RecorderNode(Node):
    """Shell around BagWriter and solartrack_bag.record: discovery, taking, diagnostics."""

    drain_s = 0.2
    #: A passive consumer: woken every 10 ms (solartrack_node.spin); see poll().
    batch_period_s = 0.01
    nice_increment = 10

    def __init__(self, node_name='recorder', **kwargs):
        super().__init__(node_name, **kwargs)
        self.values = v = declare(self, PARAMS)
        if not v['output']:
            raise ValueError("parameter output='': name the bag directory to create")
        topics_ = tuple(dict.fromkeys(v['topics']))
        if not (topics_ or v['regex'] or v['all']):
            topics_ = tuple(topics.GRAPH_TOPICS)
        try:
            self.selection = record.Selection(topics_, v['regex'], v['exclude_regex'],
                                              v['all'], v['include_hidden_topics'])
        except ValueError as error:
            raise ValueError(f'parameter {error}') from None
        try:
            metadata = json.loads(v['run_metadata']) if v['run_metadata'] else None
        except ValueError as error:
            raise ValueError(f'parameter run_metadata: not JSON ({error})') from None
        if metadata is not None and not isinstance(metadata, dict):
            raise ValueError('parameter run_metadata: must be a JSON object')
        try:
            self.writer = BagWriter(
                v['output'], compression=v['compression'], run_metadata=metadata,
                max_file_size_bytes=int(v['max_bag_size']),
                max_file_duration_ns=int(round(v['max_bag_duration_s'] * 1e9)))
        except (BagError, OSError) as error:
            raise ValueError(f'parameter output={v["output"]!r}: {error}') from None
        # A full disk or a file-size limit must be an error (EFBIG), not a kill (SIGXFSZ).
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        self.problems = diagnostics.Problems(self.get_logger())
        # The subscriptions' node: hidden, never spun; poll() takes from its subscriptions.
        self.reader = Node(f'_{self.get_name()}_reader', context=self.context,
                           start_parameter_services=False, enable_rosout=False)
        self.recorded = {}
        self.refused = {}
        self.held = []
        self.failed = None
        self.finished = False
        self.exit_code = 0
        self.taken = 0
        self.last_arrival = time.monotonic()
        self.next_take = 0.0
        self.next_poll = 0.0
        self.discover()
        self.diag = diagnostics.Diagnostics(self)
        self.diag.add('recorder', self.status)
        what = (', '.join(topics_) if topics_ else '') + (
            f' regex {v["regex"]!r}' if v['regex'] else '') + (' all topics' if v['all'] else '')
        self.get_logger().info(f'recording{" " if what else ""}{what.strip()} to '
                               f'{self.writer.path}')

    # ---------------------------------------------------------------------------- discovery

    def discover(self):
        """Subscribe to every wanted topic that now has a publisher (or a known type)."""
        if self.failed:
            return
        graph = dict(self.get_topic_names_and_types())
        names = set(graph) | set(self.selection.topics)
        for topic in sorted(names):
            if topic in self.recorded or topic in self.refused:
                continue
            if not self.selection.wants(topic):
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue            # recorded once someone publishes it
            types = sorted({p.topic_type for p in publishers})
            if len(types) != 1:
                self._refuse(topic, f'published with several types {types}')
                continue
            self._subscribe(topic, types[0], publishers)

    def _refuse(self, topic, why):
        self.refused[topic] = why
        self.problems.report('unresolved_type', f'{topic}: {why}; not recorded',
                             diagnostics.ERROR)

    def _subscribe(self, topic, msgtype, publishers):
        offered = [bag_qos(p.qos_profile) for p in publishers]
        hashes = {str(p.topic_type_hash) for p in publishers}
        type_hash = next(iter(hashes)) if len(hashes) == 1 else None
        if type_hash is not None and not type_hash.startswith('RIHS01_'):
            type_hash = None        # not given by this middleware: computed from the definition
        try:
            cls = get_message(msgtype)
            self.writer.add_topic(topic, msgtype, offered, type_hash=type_hash)
        except (BagError, AttributeError, ImportError, ValueError) as error:
            self._refuse(topic, f'type {msgtype} cannot be resolved ({error})')
            return
        wanted = record.subscription_qos(offered)
        profile = QoSProfile(history=_HISTORY[wanted.history], depth=wanted.depth,
                             reliability=_RELIABILITY[wanted.reliability],
                             durability=_DURABILITY[wanted.durability])
        subscription = self.reader.create_subscription(cls, topic, _never, profile, raw=True)
        self.recorded[topic] = _Recorded(topic, subscription, len(publishers))
        self.get_logger().info(f'recording {topic} ({msgtype}, {wanted.reliability}, '
                               f'{wanted.durability}, {len(publishers)} publisher(s))')

    # ------------------------------------------------------------------------------ taking

    def poll(self):
        """Take every queued message; search the graph for new topics when due."""
        now = time.monotonic()
        if now >= self.next_poll:
            self.next_poll = now + self.values['topic_polling_interval_s']
            self.discover()
        if now >= self.next_take:
            self.next_take = now + self.values['take_period_s']
            self.take()

    def take(self):
        """Write everything the subscriptions hold (log time: this node's clock now)."""
        if self.failed:
            return
        clock = self.get_clock()
        write = self.writer.write
        try:
            for entry in self.recorded.values():
                handle = entry.subscription.handle
                with handle:
                    while True:
                        taken = handle.take_message(entry.subscription.msg_type, True)
                        if taken is None:
                            break
                        data, info = taken
                        t_ns = clock.now().nanoseconds
                        self._count(entry, info)
                        if t_ns == 0:
                            # Sim time before the first /clock: hold the message until the
                            # clock starts, so the bag does not begin in 1970.
                            self.held.append((entry.name, data, info))
                            continue
                        if self.held:
                            self.release(t_ns)
                        write(entry.name, t_ns, data,
                              publish_t_ns=_publish_time(info, t_ns),
                              sequence=_sequence(info))
        except OSError as error:
            self.fail(error)

    def _count(self, entry, info):
        entry.count += 1
        self.taken += 1
        self.last_arrival = time.monotonic()
        sequence = info.get('publication_sequence_number')
        if sequence is not None and entry.publishers == 1:
            if entry.last_sequence is not None and sequence > entry.last_sequence + 1:
                entry.gaps += sequence - entry.last_sequence - 1
            entry.last_sequence = sequence

    def release(self, t_ns):
        """Write the messages held before the clock started, at the clock's first time."""
        for topic, data, info in self.held:
            self.writer.write(topic, t_ns, data, publish_t_ns=_publish_time(info, t_ns),
                              sequence=_sequence(info))
        self.held.clear()

    def fail(self, error):
        """Stop after a failed write (disk full, file-size limit): one line; keep the data."""
        self.failed = error
        self.finished = True
        self.exit_code = 1
        self.get_logger().error(
            f'bag {self.writer.path}: write failed ({error.strerror or error}); recording '
            f'stopped after {self.writer.message_count} messages; every complete chunk is '
            f'readable (solartrack bag recover {self.writer.path})')

    def idle_s(self):
        """Return the time since the last message arrived. [s]."""
        return time.monotonic() - self.last_arrival

    def status(self):
        """Diagnostics: messages per topic, sequence gaps, refused and awaited topics."""
        level, message, values = self.problems.status(f'recording to {self.writer.path}')
        for topic, entry in self.recorded.items():
            values[f'messages {topic}'] = entry.count
            if entry.gaps:
                values[f'lost {topic}'] = entry.gaps
                level = max(level, diagnostics.WARN)
        waiting = [t for t in self.selection.topics
                   if t not in self.recorded and t not in self.refused]
        if waiting:
            values['waiting for'] = ', '.join(waiting)
        if self.failed:
            level, message = diagnostics.ERROR, f'write failed: {self.failed}'
        values['files'] = ', '.join(self.writer.file_names)
        return level, message, values

    def shutdown(self):
        """Take what is still queued, finalise the bag: summary, statistics, metadata.yaml."""
        self.take()
        if self.failed:
            self.writer.abandon()
            return
        if self.held:
            now = self.get_clock().now().nanoseconds
            self.release(now if now else time.time_ns())
        try:
            self.writer.close()
        except OSError as error:
            self.fail(error)
            return
        self.get_logger().info(f'bag {self.writer.path} closed: {self.writer.message_count} '
                               f'messages in {len(self.writer.file_names)} file(s)')

    def destroy_node(self):
        """Destroy the helper node too."""
        self.reader.destroy_node()
        return super().destroy_node()


def _never(_):
    raise AssertionError('the recorder takes its messages itself; no executor spins them')


def _publish_time(info, default):
    t = info.get('source_timestamp')
    return int(t) if t and t > 0 else default


def _sequence(info):
    sequence = info.get('publication_sequence_number')
    return int(sequence) % (2 ** 32) if sequence else 0


def get_message(msgtype):
    """Return the rclpy message class of ``pkg/msg/Type`` (ValueError if it is not one)."""
    package, kind, name = (msgtype.split('/') + ['', ''])[:3]
    if kind != 'msg' or not package or not name:
        raise ValueError(f'{msgtype!r} is not a pkg/msg/Type name')
    return getattr(importlib.import_module(f'{package}.msg'), name)


def main(args=None):
    """Run the recorder node."""
    raise SystemExit(run(RecorderNode, args))


if __name__ == '__main__':
    main()
