"""
solartrack_bag.play: the player's reading of bags from several writers, in log-time order.

The reference for every case is read_bag (which sorts each topic by log time) and the
writers' own inputs: every message exactly once, in non-decreasing log time.
"""

from mcap.writer import Writer as McapWriter
import numpy as np
import pytest
import solartrack_bag as sb
from solartrack_bag.msgdef import MsgRegistry
from solartrack_bag.play import Playback, publisher_qos

T0 = 1_700_000_000_000_000_000


def _check(path, expected):
    """Check the played messages against `expected` ((t_ns, topic, payload) in any order)."""
    got = [(t, topic, bytes(data)) for t, topic, data in Playback(path).messages()]
    assert [t for t, _, _ in got] == sorted(t for t, _, _ in got)
    assert sorted(got) == sorted(expected)
    return got


def test_within_chunk_disorder_larger_than_any_fixed_window(tmp_path):
    """8000 messages in one chunk, in random order: ordered by a heap one chunk deep."""
    n = 8000
    rng = np.random.default_rng(1)
    t_ns = T0 + rng.permutation(n).astype(np.int64) * 1000
    q = np.column_stack([np.arange(n) * 1.0, np.zeros(n)])
    payloads = sb.encode_joint_state(t_ns, q)
    with sb.BagWriter(tmp_path / 'shuffled', chunk_size_bytes=8 * 1024 * 1024) as bag:
        bag.add_topic('/joint_states', 'sensor_msgs/msg/JointState')
        for t, p in zip(t_ns.tolist(), payloads):
            bag.write('/joint_states', t, p)
    _check(tmp_path / 'shuffled', [(t, '/joint_states', bytes(p))
                                   for t, p in zip(t_ns.tolist(), payloads)])


def test_overlapping_chunks_use_the_library_order(tmp_path):
    """Two topics written one after the other: their chunks overlap in time."""
    n = 20_000
    t_ns = T0 + np.arange(n, dtype=np.int64) * 1_000_000
    q = np.column_stack([np.arange(n) * 1.0, np.ones(n)])
    a = sb.encode_joint_state(t_ns, q)
    b = sb.encode_float64_multi_array(q)
    with sb.BagWriter(tmp_path / 'overlap', chunk_size_bytes=64 * 1024) as bag:
        bag.add_topic('/a', 'sensor_msgs/msg/JointState')
        bag.add_topic('/b', 'std_msgs/msg/Float64MultiArray')
        bag.write_many('/a', t_ns, a)
        bag.write_many('/b', t_ns, b)
    expected = [(t, '/a', bytes(p)) for t, p in zip(t_ns.tolist(), a)] + [
        (t, '/b', bytes(p)) for t, p in zip(t_ns.tolist(), b)]
    _check(tmp_path / 'overlap', expected)


def test_unchunked_reversed_file_like_rosbag2_fastwrite(tmp_path):
    registry = MsgRegistry()
    n = 6000
    times = T0 + np.arange(n, dtype=np.int64)
    payloads = sb.encode_joint_state(times, np.arange(2.0 * n).reshape(n, 2))
    path = tmp_path / 'fastwrite.mcap'
    with open(path, 'wb') as handle:
        writer = McapWriter(handle, use_chunking=False)
        writer.start(profile='ros2', library='test')
        schema_id = writer.register_schema(
            'sensor_msgs/msg/JointState', 'ros2msg',
            registry.full_text('sensor_msgs/msg/JointState').encode())
        channel_id = writer.register_channel('/joint_states', 'cdr', schema_id)
        for t_ns, payload in zip(times[::-1], payloads[::-1]):
            writer.add_message(channel_id, int(t_ns), payload.tobytes(), int(t_ns))
        writer.finish()
    _check(path, [(int(t), '/joint_states', bytes(p)) for t, p in zip(times, payloads)])


def test_a_rosbags_mcap_bag_with_its_qos(tmp_path):
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import get_typestore, Stores
    store = get_typestore(Stores.ROS2_JAZZY)
    String = store.types['std_msgs/msg/String']
    expected = []
    with Writer(tmp_path / 'rosbags', version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        connection = writer.add_connection('/chatter', 'std_msgs/msg/String', typestore=store)
        for i in range(500):
            raw = store.serialize_cdr(String(data=str(i)), 'std_msgs/msg/String')
            writer.write(connection, T0 + i * 1000, raw)
            expected.append((T0 + i * 1000, '/chatter', bytes(raw)))
    playback = Playback(tmp_path / 'rosbags')
    assert playback.topics['/chatter'].msgtype == 'std_msgs/msg/String'
    assert publisher_qos(playback.topics['/chatter'].offered).reliability == 'reliable'
    _check(tmp_path / 'rosbags', expected)


def test_start_time_and_topic_selection(tmp_path):
    n = 3000
    t_ns = T0 + np.arange(n, dtype=np.int64) * 1_000_000
    q = np.zeros((n, 2))
    with sb.BagWriter(tmp_path / 'bag', chunk_size_bytes=32 * 1024) as bag:
        bag.add_topic('/a', 'sensor_msgs/msg/JointState')
        bag.add_topic('/b', 'std_msgs/msg/Float64MultiArray')
        bag.write_interleaved({'/a': (t_ns, sb.encode_joint_state(t_ns, q)),
                               '/b': (t_ns, sb.encode_float64_multi_array(q))})
    playback = Playback(tmp_path / 'bag', topics=['/b'])
    got = list(playback.messages(start_ns=T0 + 1000 * 1_000_000))
    assert {topic for _, topic, _ in got} == {'/b'}
    assert [t for t, _, _ in got] == t_ns[1000:].tolist()
    with pytest.raises(sb.BagFormatError, match='no topic /c'):
        Playback(tmp_path / 'bag', topics=['/c'])
