"""
The player (issue 8): what ``solartrack play`` publishes, when, and what its services do.

A bag written here (1 kHz /joint_states for 2 s, a 100 Hz /other, one latched message) is
played into test/graph/player_probe.py, a separate rclpy subscriber that records receive
times and payloads; the payloads must be the bag's, in order, at the bag's pace scaled by
--rate.
"""

import json
import os
import signal
import subprocess
import sys
import warnings

import numpy as np
import pytest
import solartrack_bag as sb
from solartrack_bag.play import Playback

pytestmark = [pytest.mark.graph]

SOLARTRACK = os.path.join(os.path.dirname(sys.executable), 'solartrack')
PROBE = os.path.join(os.path.dirname(__file__), 'player_probe.py')
T0_NS = 1_700_000_000_000_000_000
N = 2000
JS = '/joint_states=sensor_msgs/msg/JointState'


def _write_bag(path, **split):
    t_ns = T0_NS + np.arange(N, dtype=np.int64) * 1_000_000
    q = np.column_stack([np.arange(N) * 1e-3, -np.arange(N) * 1e-3])
    other_t = t_ns[::10]
    with sb.BagWriter(path, **split) as bag:
        bag.add_topic('/joint_states', 'sensor_msgs/msg/JointState')
        bag.add_topic('/other', 'std_msgs/msg/Float64MultiArray')
        bag.add_topic('/latched', 'std_msgs/msg/Float64MultiArray', sb.QOS_LATCHED)
        bag.write_interleaved({
            '/joint_states': (t_ns, sb.encode_joint_state(t_ns, q)),
            '/other': (other_t, sb.encode_float64_multi_array(q[::10])),
            '/latched': (t_ns[:1], sb.encode_float64_multi_array(np.array([[7.0, 8.0]])))})
    return path


@pytest.fixture(scope='module')
def bag(tmp_path_factory):
    return _write_bag(tmp_path_factory.mktemp('player') / 'source')


def _payloads(path, topic):
    return [bytes(data).hex() for _, name, data in Playback(path).messages() if name == topic]


def _play(spawn, ros_env, tmp_path, bag, *play_args, probe_args=(), timeout=60,
          kill_player=False):
    out = tmp_path / 'probe.json'
    probe = spawn([sys.executable, PROBE, str(out), *probe_args], env=ros_env,
                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    player = spawn([SOLARTRACK, 'play', str(bag), '--wait-for-subscribers', '1', *play_args],
                   env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    _, probe_err = probe.communicate(timeout=timeout)
    if kill_player:
        player.send_signal(signal.SIGINT)
    player_out, _ = player.communicate(timeout=timeout)
    assert probe.returncode == 0, probe_err
    assert player.returncode == 0, player_out
    with open(out, encoding='utf-8') as handle:
        return json.load(handle), player_out


@pytest.mark.solo       # the pace is wall-clock timing: a loaded CI machine stretched it 3.5x
@pytest.mark.parametrize('rate', [1.0, 4.0])
def test_every_message_in_order_at_the_recorded_pace_times_the_rate(spawn, ros_env, tmp_path, bag,
                                                                    rate):
    got, _ = _play(spawn, ros_env, tmp_path, bag, '--rate', str(rate),
                   probe_args=('--topic', JS, '--topic',
                               '/other=std_msgs/msg/Float64MultiArray', '--latched',
                               '/latched=std_msgs/msg/Float64MultiArray',
                               '--count', str(N + N // 10 + 1), '--timeout', '40'))
    topics = got['topics']
    for topic in ('/joint_states', '/other', '/latched'):
        assert [p for _, p in topics[topic]] == _payloads(bag, topic), topic
    times = np.array([t for t, _ in topics['/joint_states']])
    span = times[-1] - times[0]
    expected = (N - 1) * 1e-3 / rate
    # The probe is a Python subscriber (rclpy spin_once per message): on a busy machine it
    # falls behind at the start and catches up on the backlog, which shortens the span it
    # sees, or lags at the end, which lengthens it. benchmarks/bench_record_play.py measures
    # the player's timing in the steady state.
    assert expected * 0.6 < span < expected * 2.0 + 0.3, span
    # Each message's delay against the bag's schedule (anchored on the earliest message).
    lateness = (times - times[0]) - np.arange(N) * 1e-3 / rate
    lateness -= lateness.min()
    print(f'rate {rate}: span {span:.3f} s for {expected:.3f} s, lateness p50/p99 '
          f'{np.percentile(lateness, 50) * 1e3:.2f}/{np.percentile(lateness, 99) * 1e3:.2f} ms')


def test_start_offset_topics_and_remap(spawn, ros_env, tmp_path, bag):
    got, _ = _play(spawn, ros_env, tmp_path, bag, '--start-offset', '1.5', '--topics',
                   '/joint_states', '--remap', '/joint_states:=/replayed',
                   probe_args=('--topic', '/replayed=sensor_msgs/msg/JointState', '--topic',
                               '/other=std_msgs/msg/Float64MultiArray', '--timeout', '6'))
    assert [p for _, p in got['topics']['/replayed']] == _payloads(bag, '/joint_states')[1500:]
    assert got['topics']['/other'] == []


def test_pause_play_next_resume_through_the_services(spawn, ros_env, tmp_path, bag):
    # After the pause, 0.6 s before the first count: a message published just before it that
    # DDS repairs arrives within a few of the writers' 0.1 s heartbeats (solartrack_node.dds;
    # with 0.2 s, two such messages arrived after the count).
    steps = ('wait:1.0,call:is_paused,count,call:play_next,call:play_next,call:play_next,'
             'wait:0.5,count,call:resume,wait:0.3,call:pause,wait:0.6,count,wait:0.5,count,'
             'call:is_paused,call:toggle_paused')
    got, _ = _play(spawn, ros_env, tmp_path, bag, '--start-paused', '--topics', '/joint_states',
                   probe_args=('--topic', JS, '--steps', steps, '--count', str(N),
                               '--timeout', '40'))
    services = got['services']
    assert services[0] == ['is_paused', True, 'paused']
    counts = [item[1] for item in services if item[0] == 'count']
    assert counts[0] == 0                      # paused from the start: nothing yet
    assert counts[1] == 3                      # three play_next calls: three messages
    assert 3 < counts[2] < N                   # played a while, then paused
    assert counts[3] == counts[2]              # nothing while paused
    assert ['is_paused', True, 'paused'] in services[-2:]
    assert [p for _, p in got['topics']['/joint_states']] == _payloads(bag, '/joint_states')


def test_loop_plays_the_bag_again(spawn, ros_env, tmp_path, bag):
    got, _ = _play(spawn, ros_env, tmp_path, bag, '--loop', '--rate', '4', '--topics',
                   '/joint_states',
                   probe_args=('--topic', JS, '--count', str(N + 500), '--timeout', '40'),
                   kill_player=True)
    payloads = [p for _, p in got['topics']['/joint_states']]
    source = _payloads(bag, '/joint_states')
    assert payloads[:N] == source and payloads[N:N + 500] == source[:500]


def test_clock_follows_the_bag_time(spawn, ros_env, tmp_path, bag):
    got, _ = _play(spawn, ros_env, tmp_path, bag, '--clock', '100', '--topics', '/joint_states',
                   probe_args=('--topic', JS, '--topic', '/clock=rosgraph_msgs/msg/Clock',
                               '--count', str(N + 150), '--timeout', '20'))
    clocks = []
    for _, payload in got['topics']['/clock']:
        msg = sb.decode_message('rosgraph_msgs/msg/Clock', bytes.fromhex(payload))
        clocks.append(msg['clock']['sec'] * 1_000_000_000 + msg['clock']['nanosec'])
    assert len(clocks) >= 150
    assert all(b >= a for a, b in zip(clocks, clocks[1:]))
    assert T0_NS <= clocks[0] and clocks[-1] <= T0_NS + N * 1_000_000


def test_split_truncated_and_sqlite3_bags_play(spawn, ros_env, tmp_path):
    split = _write_bag(tmp_path / 'split', max_file_duration_ns=500_000_000)
    assert len(list(split.glob('*.mcap'))) == 4
    got, _ = _play(spawn, ros_env, tmp_path, split, '--rate', '4', '--topics', '/joint_states',
                   probe_args=('--topic', JS, '--count', str(N), '--timeout', '30'))
    assert [p for _, p in got['topics']['/joint_states']] == _payloads(split, '/joint_states')
    # A truncated file: played to its last complete chunk, with a warning.
    small = _write_bag(tmp_path / 'small', chunk_size_bytes=16 * 1024)
    cut = tmp_path / 'cut.mcap'
    data = (small / 'small_0.mcap').read_bytes()
    cut.write_bytes(data[:len(data) // 2])
    with warnings.catch_warnings(record=True):
        warnings.simplefilter('always')
        expected = _payloads(cut, '/joint_states')
    assert 0 < len(expected) < N
    assert expected == _payloads(small, '/joint_states')[:len(expected)]
    got, player_out = _play(spawn, ros_env, tmp_path, cut, '--topics', '/joint_states',
                            probe_args=('--topic', JS, '--count', str(len(expected)),
                                        '--timeout', '20'))
    assert [p for _, p in got['topics']['/joint_states']] == expected
    assert 'truncated' in player_out
    # An sqlite3 bag written by rosbags (ros2 bag record's other storage).
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import get_typestore, Stores
    db = tmp_path / 'sqlite'
    source_payloads = _payloads(split, '/joint_states')[:300]
    times = [T0_NS + k * 1_000_000 for k in range(300)]
    with Writer(db, version=8, storage_plugin=StoragePlugin.SQLITE3) as writer:
        connection = writer.add_connection('/joint_states', 'sensor_msgs/msg/JointState',
                                           typestore=get_typestore(Stores.ROS2_JAZZY))
        for t_ns, payload in zip(times, source_payloads):
            writer.write(connection, t_ns, bytes.fromhex(payload))
    got, _ = _play(spawn, ros_env, tmp_path, db, '--topics', '/joint_states',
                   probe_args=('--topic', JS, '--count', '300', '--timeout', '20'))
    assert [p for _, p in got['topics']['/joint_states']] == source_payloads
