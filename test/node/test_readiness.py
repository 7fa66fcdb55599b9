"""
solartrack_node.readiness, the lockstep start gate, against the start-up race of issue 18.

The race: a recorder started before the graph was counted as the plant's consumer, the plant
stepped tick 0 before the controller had subscribed, and the run waited forever for a command.
These tests drive the gate with a scripted ROS graph (which subscriptions the graph shows,
how many the publisher matched, the clock), so each order of events is made to happen.
"""

import types

import pytest
from solartrack_node import readiness


class FakeGraph:
    """The ROS graph as the gate asks it: subscriptions per topic, matches per publisher."""

    def __init__(self, name='plant'):
        self.name = name
        self.subs = {}            # topic -> list of node names that subscribed
        self.matched = {}         # topic -> matched reader count
        self.warnings = []

    def get_name(self):
        return self.name

    def get_subscriptions_info_by_topic(self, topic):
        return [types.SimpleNamespace(node_name=n) for n in self.subs.get(topic, [])]

    def get_logger(self):
        return types.SimpleNamespace(warning=self.warnings.append)

    def publisher(self, topic):
        return types.SimpleNamespace(topic_name=topic,
                                     get_subscription_count=lambda: self.matched.get(topic, 0))

    def subscribe(self, topic, node, matched=True):
        self.subs.setdefault(topic, []).append(node)
        if matched:
            self.matched[topic] = self.matched.get(topic, 0) + 1


class Clock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def _gate(graph, clock, min_count=1, names=('controller',), grace=1.0):
    gate = readiness.Readiness(graph, grace, unmatched_timeout_s=5.0, clock=clock)
    gate.add_output(graph.publisher('/joint_states'), min_count, names)
    return gate


def test_a_recorder_that_came_first_does_not_count_as_the_controller():
    graph, clock = FakeGraph(), Clock()
    gate = _gate(graph, clock)
    clock.t += 10.0
    graph.subscribe('/joint_states', '_recorder_reader')
    # The count the old check asked for (one subscriber) is there: the gate still waits.
    ready, why = gate.check()
    assert not ready and why == '/joint_states: waiting for controller to subscribe'
    graph.subscribe('/joint_states', 'controller')
    assert gate.check() == (True, '')


def test_every_subscriber_the_graph_shows_is_matched_before_the_start():
    graph, clock = FakeGraph(), Clock()
    gate = _gate(graph, clock)
    clock.t += 10.0
    graph.subscribe('/joint_states', 'controller')
    graph.subscribe('/joint_states', '_viewer', matched=False)     # discovered, not matched yet
    ready, why = gate.check()
    assert not ready and '1 of the 2 subscribers' in why
    graph.matched['/joint_states'] += 1
    assert gate.check() == (True, '')


def test_a_subscriber_that_never_matches_holds_the_start_for_a_bounded_time():
    graph, clock = FakeGraph(), Clock()
    gate = _gate(graph, clock)
    clock.t += 10.0
    graph.subscribe('/joint_states', 'controller')
    graph.subscribe('/joint_states', 'best_effort_echo', matched=False)   # incompatible QoS
    assert not gate.check()[0]
    clock.t += 4.9
    assert not gate.check()[0]
    clock.t += 0.2
    assert gate.check() == (True, '')
    assert len(graph.warnings) == 1 and 'did not match within 5 s' in graph.warnings[0]


def test_the_discovery_grace_lets_a_polling_recorder_subscribe_first():
    graph, clock = FakeGraph(), Clock()
    gate = _gate(graph, clock, grace=1.0)
    graph.subscribe('/joint_states', 'controller')
    ready, why = gate.check()
    assert not ready and why == 'discovery grace'
    clock.t += 0.5
    graph.subscribe('/joint_states', '_recorder_reader', matched=False)   # its poll found us
    clock.t += 0.6
    assert not gate.check()[0]                    # discovered: it is waited for
    graph.matched['/joint_states'] += 1
    assert gate.check() == (True, '')


def test_min_count_and_inputs():
    graph, clock = FakeGraph(), Clock()
    gate = _gate(graph, clock, min_count=2, names=())
    publishers = {'n': 0}
    gate.add_input(types.SimpleNamespace(topic_name='/effort_controller/commands',
                                         get_publisher_count=lambda: publishers['n']))
    clock.t += 10.0
    graph.subscribe('/joint_states', 'controller')
    assert gate.check() == (False, '/joint_states: 1 of 2 subscribers matched')
    graph.subscribe('/joint_states', 'recorder')
    assert gate.check() == (False, '/effort_controller/commands: waiting for its publisher')
    publishers['n'] = 1
    assert gate.check() == (True, '')


def test_the_test_hook_delays_only_the_named_node(monkeypatch):
    monkeypatch.setenv(readiness.DELAY_ENV, 'controller=2.5, metrics=1')
    assert readiness.hook_delay_s('controller') == 2.5
    assert readiness.hook_delay_s('metrics') == 1.0
    assert readiness.hook_delay_s('plant') == 0.0
    graph, clock = FakeGraph('controller'), Clock()
    gate = _gate(graph, clock, min_count=0, names=())
    clock.t += 2.0
    assert gate.check() == (False, 'test hook: start delayed by 2.5 s')
    clock.t += 0.6
    assert gate.check() == (True, '')


@pytest.mark.parametrize('text,names', [('', ()), ('controller', ('controller',)),
                                        (' controller, supervisor ,', ('controller',
                                                                       'supervisor'))])
def test_parse_names(text, names):
    assert readiness.parse_names(text) == names
