"""
Split bags (``--max-bag-size``, ``--max-bag-duration``): several complete MCAP files, one bag.

Checked with three independent readers: rosbags' AnyReader (which follows metadata.yaml's
file list, as ``ros2 bag play`` does), the mcap library's seeking reader with CRC checks on
each file, and this package's read_bag.
"""

from mcap.reader import make_reader
import numpy as np
import pytest
import solartrack_bag as sb
from solartrack_bag.errors import BagValueError
from solartrack_bag.metadata import parse_metadata

TOPIC_A = '/joint_states'
TOPIC_B = '/effort_controller/commands'


def _write(path, n, **split):
    t_ns = 1_700_000_000_000_000_000 + np.arange(n, dtype=np.int64) * 1_000_000
    q = np.column_stack([np.sin(np.arange(n) / 100.0), np.cos(np.arange(n) / 100.0)])
    with sb.BagWriter(path, chunk_size_bytes=16 * 1024, run_metadata={'seed': 3},
                      **split) as bag:
        bag.add_topic(TOPIC_A, 'sensor_msgs/msg/JointState')
        bag.add_topic(TOPIC_B, 'std_msgs/msg/Float64MultiArray')
        for start in range(0, n, 500):
            block = slice(start, min(n, start + 500))
            bag.write_interleaved({
                TOPIC_A: (t_ns[block], sb.encode_joint_state(t_ns[block], q[block])),
                TOPIC_B: (t_ns[block], sb.encode_float64_multi_array(q[block]))})
        names = bag.file_names
    return t_ns, q, names


def _mcap_messages(path):
    with open(path, 'rb') as handle:
        reader = make_reader(handle, validate_crcs=True)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        return [(channel.topic, message.log_time, bytes(message.data))
                for _, channel, message in reader.iter_messages(log_time_order=False)]


def test_split_by_duration_makes_files_of_that_duration(tmp_path):
    n = 10_000          # 10 s at 1 kHz, split every 3 s: 4 files
    t_ns, q, names = _write(tmp_path / 'bag', n, max_file_duration_ns=3_000_000_000)
    assert names == [f'bag_{i}.mcap' for i in range(4)]
    meta = parse_metadata((tmp_path / 'bag' / 'metadata.yaml').read_text())
    assert list(meta.relative_file_paths) == names
    assert [f.message_count for f in meta.files] == [6000, 6000, 6000, 2000]
    assert all(f.duration_ns < 3_000_000_000 for f in meta.files)
    assert sum(f.message_count for f in meta.files) == meta.message_count == 2 * n
    every = [m for name in names for m in _mcap_messages(tmp_path / 'bag' / name)]
    assert len(every) == 2 * n
    data = sb.read_bag(tmp_path / 'bag')
    assert np.array_equal(data[TOPIC_A].position, q)
    assert np.array_equal(data[TOPIC_A].t_ns, t_ns)


def test_split_by_size_keeps_each_file_near_the_limit(tmp_path):
    limit = 64 * 1024
    _, q, names = _write(tmp_path / 'bag', 20_000, max_file_size_bytes=limit)
    assert len(names) > 2
    sizes = [(tmp_path / 'bag' / name).stat().st_size for name in names]
    chunk = 16 * 1024 + 4096  # one chunk (compressed it is smaller) and the summary
    assert all(size < limit + chunk for size in sizes[:-1]), sizes
    assert all(size >= limit for size in sizes[:-1]), sizes
    data = sb.read_bag(tmp_path / 'bag')
    assert np.array_equal(data[TOPIC_B].data, q)


def test_split_bag_reads_in_rosbags_in_order(tmp_path):
    from rosbags.highlevel import AnyReader
    t_ns, q, names = _write(tmp_path / 'bag', 5000, max_file_duration_ns=1_000_000_000)
    assert len(names) == 5
    with AnyReader([tmp_path / 'bag']) as reader:
        assert reader.message_count == 10_000
        seen = []
        for connection, timestamp, raw in reader.messages(
                connections=[c for c in reader.connections if c.topic == TOPIC_A]):
            seen.append((timestamp, reader.deserialize(raw, connection.msgtype).position))
    assert [t for t, _ in seen] == t_ns.tolist()
    assert np.array_equal(np.array([p for _, p in seen]), q)


def test_each_split_file_carries_every_channel_and_the_run_metadata(tmp_path):
    _, _, names = _write(tmp_path / 'bag', 3000, max_file_duration_ns=1_000_000_000)
    for name in names:
        with open(tmp_path / 'bag' / name, 'rb') as handle:
            reader = make_reader(handle, validate_crcs=True)
            summary = reader.get_summary()
            topics = {c.topic for c in summary.channels.values()}
            assert topics == {TOPIC_A, TOPIC_B}
            metadata = {m.name: m.metadata for m in reader.iter_metadata()}
            assert metadata['solartrack.run'] == {'seed': '3'}


@pytest.mark.parametrize('field', ['max_file_size_bytes', 'max_file_duration_ns'])
@pytest.mark.parametrize('value', [-1, 1.5, True])
def test_bad_split_limits_are_refused_with_the_field_named(tmp_path, field, value):
    with pytest.raises(BagValueError, match=field):
        sb.BagWriter(tmp_path / 'bag', **{field: value})
