"""solartrack bag info / recover and solartrack record's argument checks, as a user types them."""

import os
import subprocess
import sys

import numpy as np
import solartrack_bag as sb

SOLARTRACK = os.path.join(os.path.dirname(sys.executable), 'solartrack')
T0 = 1_700_000_000_000_000_000


def _bag(path, n=100):
    t_ns = T0 + np.arange(n, dtype=np.int64) * 1_000_000
    with sb.BagWriter(path, run_metadata={'controller': 'pid'}) as bag:
        bag.add_topic('/joint_states', 'sensor_msgs/msg/JointState', sb.QOS_SENSOR_DATA)
        bag.add_topic('/latched', 'std_msgs/msg/Float64MultiArray', sb.QOS_LATCHED)
        bag.write_many('/joint_states', t_ns, sb.encode_joint_state(t_ns, np.zeros((n, 2))))
        bag.write_many('/latched', t_ns[:1], sb.encode_float64_multi_array(np.ones((1, 2))))


def _run(*args, env=None):
    return subprocess.run([SOLARTRACK, *args], capture_output=True, text=True, timeout=120,
                          env=env)


def test_bag_info_on_a_folder_lists_every_bag_with_qos_and_hash(tmp_path):
    _bag(tmp_path / 'day' / 'one')
    _bag(tmp_path / 'day' / 'nested' / 'two', n=50)
    result = _run('bag', 'info', str(tmp_path / 'day'))
    assert result.returncode == 0, result.stderr
    out = result.stdout
    assert out.count('bag:       ') == 2
    assert f'bag:       {tmp_path / "day" / "nested" / "two"}' in out
    assert '/joint_states' in out and 'best_effort/volatile' in out
    assert 'reliable/transient_local' in out
    hashed = [line for line in out.splitlines() if '/joint_states' in line and 'RIHS01_' in line]
    assert hashed and hashed[0].split()[-1] == sb.rihs01(sb.default_registry(),
                                                         'sensor_msgs/msg/JointState')


def test_bag_info_on_something_that_is_no_bag_is_one_line(tmp_path):
    (tmp_path / 'empty').mkdir()
    result = _run('bag', 'info', str(tmp_path / 'empty'))
    assert result.returncode == 1
    assert len(result.stderr.strip().splitlines()) == 1 and 'not a bag' in result.stderr


def test_bag_recover_makes_a_killed_bag_complete(tmp_path):
    _bag(tmp_path / 'whole', n=30_000)
    source = tmp_path / 'whole' / 'whole_0.mcap'
    killed = tmp_path / 'killed'
    killed.mkdir()
    data = source.read_bytes()
    (killed / 'killed_0.mcap').write_bytes(data[:len(data) // 2])
    result = _run('bag', 'recover', str(killed))
    assert result.returncode == 0, result.stderr
    assert 'truncated' in result.stderr
    recovered = tmp_path / 'killed_recovered'
    info = sb.bag_info(recovered)
    assert not info.truncated and (recovered / 'metadata.yaml').is_file()
    n = info.topics['/joint_states'].message_count
    assert 0 < n < 30_000
    original = sb.read_bag(tmp_path / 'whole')['/joint_states'].t_ns[:n]
    assert np.array_equal(sb.read_bag(recovered)['/joint_states'].t_ns, original)


def test_record_needs_something_to_record_and_valid_limits(tmp_path, ros_env):
    # ros_env: a refused node may still have started rclpy (loopback, a domain of its own).
    nothing = _run('record', '-o', str(tmp_path / 'x'), env=ros_env)
    assert nothing.returncode == 2 and '-a (all) or -e REGEX' in nothing.stderr
    bad_regex = _run('record', '-e', '(', '-o', str(tmp_path / 'y'), env=ros_env)
    assert bad_regex.returncode == 2 and 'regex' in bad_regex.stderr
    assert len(bad_regex.stderr.strip().splitlines()) == 1, bad_regex.stderr
    negative = _run('record', '-a', '-b', '-5', '-o', str(tmp_path / 'z'), env=ros_env)
    assert negative.returncode == 2 and '--max-bag-size' in negative.stderr
    assert not (tmp_path / 'x').exists() and not (tmp_path / 'z').exists()
