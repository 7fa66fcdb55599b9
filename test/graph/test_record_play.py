"""
Record and replay (issue 8): the recorder and the player as a ROS user uses them.

A lockstep graph run recorded by ``solartrack up --record`` (bag A) is played by
``solartrack play`` into a fresh ``solartrack record`` (bag B): B must hold the same messages
as A (payload bytes, order per topic) with the same offered QoS. Both bags are read by
independent readers: rosbags' AnyReader and the mcap library with CRC checks.
"""

import os
import signal
import subprocess
import sys
import time

from mcap.reader import make_reader
import pytest
from solartrack_bag.play import Playback
from solartrack_bag.qos import parse_qos_profiles

pytestmark = [pytest.mark.graph, pytest.mark.slow]

SOLARTRACK = os.path.join(os.path.dirname(sys.executable), 'solartrack')
#: The player publishes its own /diagnostics; the bag's are replayed beside them, so that
#: topic is left out of the comparison (as it would be with ros2 bag play).
COMPARED_EXCLUDE = {'/diagnostics'}
TALKER = os.path.join(os.path.dirname(__file__), 'talker.py')


def _messages(bag):
    """Return topic -> [payload bytes] in log-time order, read by the mcap library (CRCs)."""
    out = {}
    for name in sorted(os.listdir(bag)):
        if not name.endswith('.mcap'):
            continue
        with open(os.path.join(bag, name), 'rb') as handle:
            reader = make_reader(handle, validate_crcs=True)
            assert reader.get_summary() is not None
            for _, channel, message in reader.iter_messages(log_time_order=True):
                out.setdefault(channel.topic, []).append(bytes(message.data))
    return out


LOOP_TOPICS = ('/joint_states', '/effort_controller/commands', '/solartrack/controller_state',
               '/solartrack/sim/ground_truth', '/solartrack/energy')


def _sequences(bag, topics):
    out = {}
    for name in sorted(os.listdir(bag)):
        if name.endswith('.mcap'):
            with open(os.path.join(bag, name), 'rb') as handle:
                reader = make_reader(handle, validate_crcs=True)
                for _, channel, message in reader.iter_messages(topics=list(topics),
                                                                log_time_order=False):
                    out.setdefault(channel.topic, []).append(message.sequence)
    return out


def _channels(bag):
    out = {}
    for name in sorted(os.listdir(bag)):
        if name.endswith('.mcap'):
            with open(os.path.join(bag, name), 'rb') as handle:
                summary = make_reader(handle, validate_crcs=True).get_summary()
            for channel in summary.channels.values():
                out[channel.topic] = (
                    summary.schemas[channel.schema_id].name,
                    parse_qos_profiles(channel.metadata['offered_qos_profiles']),
                    channel.metadata['topic_type_hash'])
    return out


def _start_recorder(spawn, ros_env, tmp_path, *args, name='recorder'):
    log = open(tmp_path / f'{name}.log', 'w')
    process = spawn([SOLARTRACK, 'record', *args], env=ros_env, stdout=log,
                    stderr=subprocess.STDOUT, cwd=tmp_path)
    return process, tmp_path / f'{name}.log'


def _stop(process, timeout=30):
    process.send_signal(signal.SIGINT)
    return process.wait(timeout=timeout)


def _wait_for_line(path, text, timeout=30.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if text in path.read_text():
            return True
        time.sleep(0.1)
    return False


def test_record_play_record_gives_the_same_messages_and_qos(run_up, ros_env, tmp_path, spawn):
    wall_start_ns = time.time_ns()
    first = run_up('--controller', 'aadrc', '--case', 'disturbed', '--mode', 'lockstep',
                   '--start', '12:00', '--duration', '3', name='a')
    assert first.returncode == 0, first.explain()
    bag_a = first.bag
    topics = sorted(set(Playback(bag_a).topics) - COMPARED_EXCLUDE)
    recorder, log = _start_recorder(spawn, ros_env, tmp_path, *topics, '-o',
                                    str(tmp_path / 'b'))
    assert _wait_for_line(log, 'recording'), log.read_text()
    play = subprocess.run([SOLARTRACK, 'play', bag_a, '--topics', *topics,
                           '--wait-for-subscribers', '1', '--rate', '2'],
                          env=ros_env, capture_output=True, text=True, timeout=120)
    assert play.returncode == 0, play.stdout + play.stderr
    assert _stop(recorder) == 0, log.read_text()
    a, b = _messages(bag_a), _messages(str(tmp_path / 'b'))
    assert sorted(b) == topics
    for topic in topics:
        assert b[topic] == a[topic], (topic, len(a[topic]), len(b[topic]))
    assert len(b['/joint_states']) == 3000
    # Nothing lost by the recorder of A, counted by the publishers' sequence numbers (MCAP
    # ``sequence``): 1..N on every 1 kHz topic. The lockstep plant runs faster than real time
    # and waits for the controller only, never for the recorder, so this is the full rate.
    for topic, seq in _sequences(bag_a, LOOP_TOPICS).items():
        assert seq == list(range(1, len(seq) + 1)) and len(seq) >= 3000, (topic, len(seq))
    # Log times are the graph's sim time (the paper's day, 2021); publish times are the
    # middleware's source timestamps, on the wall clock of this run.
    with open(os.path.join(bag_a, 'a_0.mcap'), 'rb') as handle:
        for _, channel, message in make_reader(handle).iter_messages(topics=['/joint_states']):
            assert message.log_time < 1_700_000_000 * 10**9 < wall_start_ns
            assert wall_start_ns <= message.publish_time <= time.time_ns()
    channels_a, channels_b = _channels(bag_a), _channels(str(tmp_path / 'b'))
    for topic in topics:
        type_a, qos_a, hash_a = channels_a[topic]
        type_b, qos_b, hash_b = channels_b[topic]
        assert (type_b, hash_b) == (type_a, hash_a), topic
        assert [(q.reliability, q.durability) for q in qos_b] == [
            (q.reliability, q.durability) for q in qos_a], topic
    # rosbags reads B and deserializes every message.
    from pathlib import Path

    from rosbags.highlevel import AnyReader
    with AnyReader([Path(tmp_path / 'b')]) as reader:
        count = 0
        for connection, _, raw in reader.messages():
            reader.deserialize(raw, connection.msgtype)
            count += 1
    assert count == sum(len(v) for v in b.values())
    # The recorded run replayed into the same controller, open loop: the same commands.
    replayed = subprocess.run([SOLARTRACK, 'replay', bag_a, '--out', str(tmp_path / 'r')],
                              env=ros_env, capture_output=True, text=True, timeout=120)
    assert replayed.returncode == 0, replayed.stderr
    assert 'identical to the 3000 recorded ones' in replayed.stdout, replayed.stdout
    assert 'the recorded reference trajectory' in replayed.stdout


def test_recorder_picks_up_a_topic_that_appears_later_and_splits(ros_env, tmp_path, spawn):
    """-a records a publisher started after it; -d splits the bag into files by duration."""
    recorder, log = _start_recorder(spawn, ros_env, tmp_path, '-a', '-x',
                                    '^/(rosout|parameter_events)$', '-o',
                                    str(tmp_path / 'late'), '-d', '1')
    assert _wait_for_line(log, 'recording'), log.read_text()
    time.sleep(1.0)
    talker = subprocess.run([sys.executable, TALKER, '/late/topic', '3000', '1000'],
                            env=ros_env, capture_output=True, text=True, timeout=60)
    assert talker.returncode == 0, talker.stderr
    assert _stop(recorder) == 0, log.read_text()
    messages = _messages(str(tmp_path / 'late'))
    assert len(messages['/late/topic']) == 3000
    numbers = [int(bytes(m[8:]).split(b'\0')[0].split(b' ')[0]) for m in messages['/late/topic']]
    assert numbers == list(range(3000))
    files = sorted(p for p in os.listdir(tmp_path / 'late') if p.endswith('.mcap'))
    assert len(files) >= 3, files
