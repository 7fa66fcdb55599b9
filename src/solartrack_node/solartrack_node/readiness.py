"""
The start gate of a lockstep producer: every consumer it needs, and every one it has, matched.

A lockstep run publishes each tick once, on volatile topics: a subscriber that is not matched
when tick 0 goes out never gets it, and if that subscriber is the loop's peer the run waits
forever (docs/graph.md, "Start-up"). Counting subscribers is not enough: a recorder started
before the graph (``solartrack record -a``) counted as the controller, the plant started
before the controller had subscribed, and the graph stalled in 3 starts of 5.

An output is ready when all of these hold:

1. every node named as a consumer (``wait_for.<output>``, e.g. the controller on
   ``/joint_states``) has a subscription on the topic in the ROS graph;
2. the publisher has matched at least ``min_subscribers.<output>`` readers, and at least as
   many as the ROS graph shows subscriptions on the topic: a recorder or a viewer that was
   there first gets tick 0 too;
3. the discovery grace (``discovery_grace_s``, 1 s, since the gate was made) is over, so
   that a recorder started earlier has discovered the new topics and subscribed. Measured
   (benchmarks/bench_startup.py) with Fast DDS's default 3 s participant announcements:
   ``solartrack record -a`` subscribed to ``/joint_states`` up to 2.2 s after the plant's
   publisher appeared, and with a 1 s grace the plant stepped tick 0 before that in 2 of 8
   starts (the recorder lost 735 and 2000 of 2000 states); the grace was 3 s. Every
   solartrack process now announces every 0.5 s (solartrack_node.dds), which bounds that
   delay by about 0.7 s, and the grace is 1 s again: docs/graph.md, "Start-up", has the
   50 starts that measure it.

A subscription that the graph shows but that never matches (an incompatible QoS) holds the
start for ``unmatched_timeout_s`` at most: then the gate opens with a warning naming the topic.
A named consumer that never comes holds it for good; ``solartrack up`` reports that by name.

Test hook: ``SOLARTRACK_TEST_START_DELAY="controller=2.0,metrics=0.5"`` holds the gates of the
named nodes that much longer, so that the suite can make a start-up race happen on purpose
(test/graph/test_graph_startup.py).
"""

import os
import time

#: The test hook's environment variable (see the module docstring).
DELAY_ENV = 'SOLARTRACK_TEST_START_DELAY'


def hook_delay_s(node_name, environ=os.environ):
    """Return the test hook's extra start delay of a node (0 without the hook), in seconds."""
    for item in environ.get(DELAY_ENV, '').split(','):
        name, _, value = item.partition('=')
        if name.strip() == node_name and value.strip():
            return float(value)
    return 0.0


def parse_names(text):
    """Return the node names of a ``wait_for.*`` parameter (comma separated, blanks ignored)."""
    return tuple(name.strip() for name in str(text).split(',') if name.strip())


class Output:
    """One output of the gate: a publisher, its minimum reader count and its named readers."""

    def __init__(self, publisher, min_count=0, names=()):
        self.publisher = publisher
        self.topic = publisher.topic_name
        self.min_count = int(min_count)
        self.names = tuple(names)
        self.unmatched_since = None


class Readiness:
    """
    The start gate of one node (see the module docstring).

    Parameters
    ----------
    node : rclpy.node.Node
        The node whose graph view is asked.
    discovery_grace_s : float
        Shortest time between the gate's creation and the start. [s]
    unmatched_timeout_s : float
        Longest wait for a subscription the graph shows but the publisher has not matched. [s]
    clock : callable
        Monotonic time in seconds (a test hook).

    """

    def __init__(self, node, discovery_grace_s=1.0, unmatched_timeout_s=5.0,
                 clock=time.monotonic):
        self.node = node
        self.grace_s = float(discovery_grace_s)
        self.unmatched_timeout_s = float(unmatched_timeout_s)
        self.clock = clock
        self.created = clock()
        self.hook_s = hook_delay_s(node.get_name())
        self.outputs = []
        self.inputs = []
        self.warned = set()

    def add_output(self, publisher, min_count=0, names=()):
        """Add a publisher whose readers must be in before the start."""
        self.outputs.append(Output(publisher, min_count, names))

    def add_input(self, subscription, min_publishers=1):
        """Add a subscription that must be matched to ``min_publishers`` writers."""
        self.inputs.append((subscription, int(min_publishers)))

    def _subscriber_names(self, topic):
        infos = self.node.get_subscriptions_info_by_topic(topic)
        return len(infos), {info.node_name for info in infos}

    def check(self):
        """
        Return (ready, why): why names the first thing waited for ('' when ready).

        Returns
        -------
        tuple
            ``(True, '')``, or ``(False, reason)`` with a reason such as ``"/joint_states:
            waiting for controller to subscribe"``.

        """
        now = self.clock()
        if now - self.created < self.hook_s:
            return False, f'test hook: start delayed by {self.hook_s:g} s'
        for out in self.outputs:
            discovered, names = self._subscriber_names(out.topic)
            missing = [n for n in out.names if n not in names]
            if missing:
                return False, f'{out.topic}: waiting for {", ".join(missing)} to subscribe'
            matched = out.publisher.get_subscription_count()
            if matched < out.min_count:
                return False, (f'{out.topic}: {matched} of {out.min_count} subscribers '
                               'matched')
            if matched < discovered:
                if out.unmatched_since is None:
                    out.unmatched_since = now
                if now - out.unmatched_since < self.unmatched_timeout_s:
                    return False, (f'{out.topic}: {matched} of the {discovered} subscribers '
                                   'the graph shows matched')
                if out.topic not in self.warned:
                    self.warned.add(out.topic)
                    self.node.get_logger().warning(
                        f'{out.topic}: {discovered - matched} of its {discovered} subscribers '
                        f'did not match within {self.unmatched_timeout_s:g} s (an '
                        'incompatible QoS?): starting without them')
            else:
                out.unmatched_since = None
        for sub, count in self.inputs:
            if sub.get_publisher_count() < count:
                return False, f'{sub.topic_name}: waiting for its publisher'
        if now - self.created < self.grace_s:
            return False, 'discovery grace'
        return True, ''


def params(outputs, discovery_grace_s=1.0):
    """
    Return the gate's parameters for a node's outputs.

    Parameters
    ----------
    outputs : dict
        ``{output: (min_count, names, topic)}``: the defaults of ``min_subscribers.<output>``
        and ``wait_for.<output>`` (a comma-separated string of node names), and the topic
        named in the descriptions.
    discovery_grace_s : float
        Default of ``discovery_grace_s``. [s]

    Returns
    -------
    list of solartrack_node.params.Param
        One ``min_subscribers.*`` and one ``wait_for.*`` per output, and the grace.

    """
    from solartrack_node.params import Param
    specs = []
    for output, (min_count, names, topic) in outputs.items():
        specs.append(Param(f'min_subscribers.{output}', int(min_count),
                           f'Readers of {topic} that must be matched before the first step '
                           '(and as many as the ROS graph shows).', read_only=True, low=0,
                           high=32))
        specs.append(Param(f'wait_for.{output}', str(names),
                           f'Nodes that must subscribe to {topic} before the first step, '
                           'comma separated (docs/graph.md, "Start-up").', read_only=True,
                           kind='string'))
    specs.append(Param('discovery_grace_s', float(discovery_grace_s),
                       'Shortest time from start-up to the first step, for subscribers that '
                       'discover the topics late (a recorder took up to 2.2 s). [s]',
                       read_only=True, low=0.0, high=60.0))
    return specs


def from_values(node, values, publishers):
    """Return a :class:`Readiness` of ``publishers`` (``{output: publisher}``) from values."""
    gate = Readiness(node, values['discovery_grace_s'])
    for output, publisher in publishers.items():
        gate.add_output(publisher, values[f'min_subscribers.{output}'],
                        parse_names(values[f'wait_for.{output}']))
    return gate
