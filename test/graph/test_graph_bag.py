"""
A recorded lockstep graph: every message equals the offline engine's, and runs repeat exactly.

Issue 7, "What must hold" 1 (one process per node, message by message) and 2 (determinism):
the bag the recorder node wrote of a 10 s run (the test bed case: voltage drive, wind gusts
from the seeded stream, encoder noise) is read with rosbags, an independent reader, and every
sample of /joint_states, the commands, the controller state, the energy, the ground truth and
the metrics must equal those of ``solartrack simulate --log-rate full`` over the same window.
Two runs with the same seed record identical joint states and commands; another seed not.
"""

import subprocess
import sys

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import get_typestore, Stores
from solartrack_bag import read_bag

pytestmark = [pytest.mark.graph, pytest.mark.slow]

TOPICS = ('/joint_states', '/effort_controller/commands', '/solartrack/controller_state',
          '/solartrack/energy', '/solartrack/sim/ground_truth', '/solartrack/metrics',
          '/solartrack/metrics_settled')
# Wall-clock timing fields exist only in the graph (NaN offline).
TIMING = ('compute_time_s', 'period_error_s', 'input_latency_s')
SCENARIO = ('--controller', 'aadrc', '--case', 'test_bed', '--start', '11:00', '--seed', '7',
            '--noise-deg', '0.05', '--settle', '5')


def _stamps(fields):
    return fields['header.stamp.sec'].astype(np.int64) * 10**9 + fields['header.stamp.nanosec']


def _same(a, b):
    if a.dtype.kind == 'f':
        return np.array_equal(a, b, equal_nan=True)
    return np.array_equal(a, b)


@pytest.fixture(scope='module')
def offline(tmp_path_factory):
    out = tmp_path_factory.mktemp('offline')
    subprocess.run([sys.executable, '-m', 'solartrack_cli.cli', 'simulate', *SCENARIO,
                    '--end', '11:00.1666666666666667', '--log-rate', 'full', '--quiet',
                    '--out', str(out)], check=True, capture_output=True, timeout=300)
    return read_bag(out / 'aadrc-test_bed', topics=TOPICS)


def test_every_message_of_a_recorded_graph_equals_the_engine(run_up, offline):
    run = run_up(*SCENARIO, '--mode', 'lockstep', '--duration', '10')
    assert run.returncode == 0, run.explain()
    graph = read_bag(run.bag, topics=TOPICS)
    for topic in TOPICS:
        g, o = graph[topic].fields, offline[topic].fields
        if 'header.stamp.sec' in g:
            common, ig, io = np.intersect1d(_stamps(g), _stamps(o), return_indices=True)
            expected = 10000 if 'metrics' not in topic else 11
            assert len(common) == len(io) == expected, topic
        else:
            ig = io = np.arange(len(graph[topic].t_ns))
            assert len(ig) == len(offline[topic].t_ns) == 10000, topic
        for name, values in g.items():
            if name.startswith('header') or name in TIMING:
                continue
            assert _same(np.asarray(values)[ig], np.asarray(o[name])[io]), (topic, name)


def test_the_graph_bag_opens_in_rosbags(run_up):
    run = run_up(*SCENARIO, '--mode', 'lockstep', '--duration', '2', name='rosbags')
    assert run.returncode == 0, run.explain()
    counts = {}
    with AnyReader([__import__('pathlib').Path(run.bag)],
                   default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        for connection, _, raw in reader.messages():
            if connection.topic == '/solartrack/controller_state':
                last = reader.deserialize(raw, connection.msgtype)
            counts[connection.topic] = counts.get(connection.topic, 0) + 1
    for topic in TOPICS[:5]:
        assert counts[topic] == 2000, (topic, counts)
    assert counts['/solartrack/reference_trajectory'] == 1
    assert counts['/solartrack/metrics'] == 3            # t = 0, 1 s and the last sample
    assert last.controller == 'aadrc' and not last.fault
    assert last.compute_time_s > 0.0                     # the live graph measured its ticks


def test_same_seed_same_recording_other_seed_other_noise(run_up):
    first = run_up(*SCENARIO, '--mode', 'lockstep', '--duration', '3', name='first')
    second = run_up(*SCENARIO, '--mode', 'lockstep', '--duration', '3', name='second')
    other = run_up(*SCENARIO[:-4], '--seed', '8', '--noise-deg', '0.05', '--settle', '5',
                   '--mode', 'lockstep', '--duration', '3', name='other')
    for run in (first, second, other):
        assert run.returncode == 0, run.explain()
    topics = ('/joint_states', '/effort_controller/commands')
    a, b, c = (read_bag(r.bag, topics=topics) for r in (first, second, other))
    for topic in topics:
        assert len(a[topic].t_ns) == 3000
        for name, values in a[topic].fields.items():
            assert _same(np.asarray(values), np.asarray(b[topic].fields[name])), (topic, name)
    assert not np.array_equal(a['/joint_states'].fields['position'],
                              c['/joint_states'].fields['position'])
