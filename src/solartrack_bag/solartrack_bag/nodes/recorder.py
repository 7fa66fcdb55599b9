"""
The recorder node: the graph's topics, serialized, into a rosbag2-compatible MCAP bag.

``ros2 run solartrack_bag recorder --ros-args -p output:=runs/live``

Subscribes every topic of ``topics`` (default: the graph's, solartrack_bag.topics
``GRAPH_TOPICS``) as serialized messages (no decode) and writes each with the node clock's
time as its log time (sim time in a lockstep graph) through :class:`solartrack_bag.BagWriter`.
A topic whose type is not in the project's contract is resolved from the graph once a
publisher appears, so topics that start later are recorded from then on. On SIGINT or SIGTERM
the node takes what is still queued, then finalises the bag (summary, metadata.yaml); a killed
recorder leaves every complete chunk readable (``python -m solartrack_bag recover``).

Split, QoS capture, the player and crash recovery as a command belong to the record/replay
work (docs/graph.md, "What is not here yet").
"""

import importlib
import json
import time

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from solartrack_bag import BagWriter, topics
from solartrack_bag.errors import BagError
from solartrack_node import diagnostics
from solartrack_node.params import declare, Param
from solartrack_node.spin import run

PARAMS = [
    Param('output', '', 'Bag directory to create (must not exist or be empty).',
          read_only=True),
    Param('topics', list(topics.GRAPH_TOPICS), 'Topics to record.', read_only=True),
    Param('compression', 'zstd', 'Chunk compression.', read_only=True,
          choices=('zstd', 'lz4', 'none')),
    Param('run_metadata', '', "JSON object stored as the bag's run metadata (solartrack.run): "
          'the scenario and configuration of the run, as solartrack simulate stores them.',
          read_only=True),
]

#: Reader QoS: reliable, keep all (a recorder that falls behind slows a keep-all publisher
#: down rather than losing messages; docs/graph.md, "QoS").
RECORD_QOS = QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=1000,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)


class RecorderNode(Node):
    """Shell around BagWriter: one serialized subscription per topic."""

    drain_s = 0.2
    #: A passive consumer: callbacks in batches every 10 ms (solartrack_node.spin).
    batch_period_s = 0.01
    nice_increment = 10

    def __init__(self):
        super().__init__('recorder')
        self.values = v = declare(self, PARAMS)
        if not v['output']:
            raise ValueError("parameter output='': name the bag directory to create")
        try:
            metadata = json.loads(v['run_metadata']) if v['run_metadata'] else None
        except ValueError as error:
            raise ValueError(f'parameter run_metadata: not JSON ({error})') from None
        if metadata is not None and not isinstance(metadata, dict):
            raise ValueError('parameter run_metadata: must be a JSON object')
        try:
            self.writer = BagWriter(v['output'], compression=v['compression'],
                                    run_metadata=metadata)
        except (BagError, OSError) as error:
            raise ValueError(f'parameter output={v["output"]!r}: {error}') from None
        self.problems = diagnostics.Problems(self.get_logger())
        self.pending = list(dict.fromkeys(v['topics']))
        self.counts = {}
        self.held = []
        self.last_arrival = time.monotonic()
        self.subscriptions_ = []
        self.resolve()
        self.create_timer(1.0, self.resolve)
        self.diag = diagnostics.Diagnostics(self)
        self.diag.add('recorder', self.status)
        self.get_logger().info(f'recording {len(v["topics"])} topics to {self.writer.path}')

    def resolve(self):
        """Subscribe to the topics whose type is known (the contract) or now in the graph."""
        if not self.pending:
            return
        graph = dict(self.get_topic_names_and_types())
        for topic in list(self.pending):
            msgtype = topics.GRAPH_TYPES.get(topic)
            if msgtype is None and graph.get(topic):
                msgtype = graph[topic][0]
            if msgtype is None:
                continue
            try:
                qos_profile = topics.TOPIC_QOS.get(topic, topics.QOS_DEFAULT)
                self.writer.add_topic(topic, msgtype, qos_profile)
                cls = get_message(msgtype)
            except (BagError, AttributeError, ModuleNotFoundError, ValueError) as error:
                self.problems.report('unresolved_type', f'{topic}: type {msgtype} cannot be '
                                     f'resolved ({error}); not recorded', diagnostics.ERROR)
                self.pending.remove(topic)
                continue
            reader_qos = LATCHED_QOS if topic == topics.REFERENCE_TRAJECTORY else RECORD_QOS
            self.counts[topic] = 0
            self.subscriptions_.append(self.create_subscription(
                cls, topic, self._callback(topic), reader_qos, raw=True))
            self.pending.remove(topic)

    def _callback(self, topic):
        write = self.writer.write
        counts = self.counts
        clock = self.get_clock()
        held = self.held

        def on_message(data):
            t_ns = clock.now().nanoseconds
            if t_ns == 0:
                # Sim time before the first /clock: hold the message until the clock starts,
                # so the bag does not begin in 1970.
                held.append((topic, data))
            else:
                if held:
                    self.release(t_ns)
                write(topic, t_ns, data)
            counts[topic] += 1
            self.last_arrival = time.monotonic()
        return on_message

    def release(self, t_ns):
        """Write the messages held before the clock started, at the clock's first time."""
        for topic, data in self.held:
            self.writer.write(topic, t_ns, data)
        self.held.clear()

    def idle_s(self):
        """Return the time since the last message arrived. [s]."""
        return time.monotonic() - self.last_arrival

    def status(self):
        """Diagnostics: messages per topic, topics not yet resolved."""
        level, message, values = self.problems.status(f'recording to {self.writer.path}')
        values.update({f'messages {t}': n for t, n in self.counts.items()})
        if self.pending:
            values['waiting for'] = ', '.join(self.pending)
        return level, message, values

    def shutdown(self):
        """Finalise the bag: summary, statistics, metadata.yaml."""
        if self.held:
            now = self.get_clock().now().nanoseconds
            self.release(now if now else time.time_ns())
        self.writer.close()
        total = sum(self.counts.values())
        self.get_logger().info(f'bag {self.writer.path} closed: {total} messages')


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
