"""
The recorder when things go wrong (issue 8): killed, disk full, bad output, unknown type.

A killed recorder must leave every complete chunk readable and ``solartrack bag recover``
must make it a complete bag; a full disk (a file-size limit here) stops it with one line and
keeps what was written; a bad output directory is refused at start; a topic whose type cannot
be resolved is reported and the others are recorded. Messages are std_msgs/String "0", "1",
... from test/graph/talker.py, so what a bag holds is checked against what was sent.
"""

import os
import resource
import signal
import subprocess
import sys
import time
import warnings

from mcap.reader import make_reader
import pytest
from solartrack_bag import bag_info
from solartrack_bag.play import Playback

pytestmark = [pytest.mark.graph]

SOLARTRACK = os.path.join(os.path.dirname(sys.executable), 'solartrack')
TALKER = os.path.join(os.path.dirname(__file__), 'talker.py')


def _numbers(bag):
    """Return the talker's numbers in a complete bag, read by the mcap library with CRCs."""
    numbers = []
    for name in sorted(os.listdir(bag)):
        if name.endswith('.mcap'):
            with open(os.path.join(bag, name), 'rb') as handle:
                reader = make_reader(handle, validate_crcs=True)
                for _, channel, message in reader.iter_messages(topics=['/t']):
                    numbers.append(int(bytes(message.data[8:]).split(b'\0')[0].split(b' ')[0]))
    return numbers


def _recorder(spawn, ros_env, tmp_path, *args, preexec_fn=None, python_prelude=None):
    log = open(tmp_path / 'recorder.log', 'w')
    if python_prelude:
        command = [sys.executable, '-c', python_prelude + '\nfrom solartrack_cli.cli import '
                   'main\nimport sys\nsys.exit(main(["record", *sys.argv[1:]]))', *args]
    else:
        command = [SOLARTRACK, 'record', *args]
    process = spawn(command, env=ros_env, stdout=log, stderr=subprocess.STDOUT,
                    preexec_fn=preexec_fn, cwd=tmp_path)
    return process, tmp_path / 'recorder.log'


def _wait_for(path, text, timeout=30.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if text in path.read_text():
            return True
        time.sleep(0.05)
    return False


def _talker(spawn, ros_env, *args):
    return spawn([sys.executable, TALKER, '/t', *args], env=ros_env, stdout=subprocess.PIPE,
                 stderr=subprocess.PIPE, text=True)


def test_a_killed_recorder_leaves_complete_chunks_that_recover_makes_a_bag(
        ros_env, tmp_path, spawn):
    bag = tmp_path / 'killed'
    recorder, log = _recorder(spawn, ros_env, tmp_path, '/t', '-o', str(bag))
    assert _wait_for(log, 'recording /t to'), log.read_text()
    # 1 kB messages at 1 kHz: a 768 KiB chunk fills about every 0.75 s.
    talker = _talker(spawn, ros_env, '20000', '1000', '--size', '1000', '--no-wait')
    assert _wait_for(log, 'recording /t (std_msgs/msg/String'), log.read_text()
    time.sleep(4.0)
    recorder.send_signal(signal.SIGKILL)
    recorder.wait(timeout=10)
    talker.kill()
    talker.wait()
    assert not (bag / 'metadata.yaml').exists()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        info = bag_info(bag)
    assert info.truncated and any('truncated' in str(w.message) for w in caught)
    assert info.message_count >= 2000, info.message_count
    result = subprocess.run([SOLARTRACK, 'bag', 'recover', str(bag), '-o',
                             str(tmp_path / 'recovered')], env=ros_env, capture_output=True,
                            text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    assert f'recovered {info.message_count} messages' in result.stdout
    numbers = _numbers(tmp_path / 'recovered')
    # Every complete chunk, in order, from the first message on: a gap-free prefix.
    assert numbers == list(range(len(numbers))) and len(numbers) == info.message_count
    # The player plays the truncated original too, with a warning.
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        played = sum(1 for _ in Playback(bag).messages())
    assert played == info.message_count


def test_a_full_disk_stops_the_recorder_with_one_line_and_keeps_the_data(
        ros_env, tmp_path, spawn):
    limit = 2_000_000

    def small_files():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    bag = tmp_path / 'full'
    recorder, log = _recorder(spawn, ros_env, tmp_path, '/t', '-o', str(bag),
                              preexec_fn=small_files)
    assert _wait_for(log, 'recording /t to'), log.read_text()
    talker = _talker(spawn, ros_env, '6000', '1000', '--size', '1000', '--no-wait')
    status = recorder.wait(timeout=60)
    talker.kill()
    talker.wait()
    text = log.read_text()
    assert status == 1, text
    errors = [line for line in text.splitlines() if 'write failed' in line]
    assert len(errors) == 1 and 'File too large' in errors[0], text
    assert 'Traceback' not in text
    assert (bag / 'full_0.mcap').stat().st_size <= limit
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        info = bag_info(bag)
    assert info.message_count >= 1000
    result = subprocess.run([SOLARTRACK, 'bag', 'recover', str(bag), '-o',
                             str(tmp_path / 'recovered')], env=ros_env, capture_output=True,
                            text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    numbers = _numbers(tmp_path / 'recovered')
    assert numbers == list(range(info.message_count))


@pytest.mark.parametrize('case', ['exists', 'unwritable'])
def test_a_bad_output_directory_is_refused_in_one_line(ros_env, tmp_path, case):
    if case == 'exists':
        output = tmp_path / 'taken'
        output.mkdir()
        (output / 'something').write_text('x')
    else:
        (tmp_path / 'file').write_text('x')
        output = tmp_path / 'file' / 'bag'
    result = subprocess.run([SOLARTRACK, 'record', '/t', '-o', str(output)], env=ros_env,
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2, result.stderr
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and str(output) in lines[0], result.stderr
    if case == 'exists':
        assert (output / 'something').read_text() == 'x'


def test_a_topic_whose_type_cannot_be_resolved_is_reported_the_others_recorded(
        ros_env, tmp_path, spawn):
    bag = tmp_path / 'mixed'
    # This recorder cannot import geometry_msgs (as if that package were not installed).
    recorder, log = _recorder(spawn, ros_env, tmp_path, '-a', '-x', '^/(rosout|parameter_events)$',
                              '-o', str(bag),
                              python_prelude="import sys\nsys.modules['geometry_msgs'] = None")
    assert _wait_for(log, 'recording'), log.read_text()
    talker = _talker(spawn, ros_env, '500', '500', '--point')
    assert talker.wait(timeout=60) == 0, talker.stderr.read()
    recorder.send_signal(signal.SIGINT)
    assert recorder.wait(timeout=30) == 0, log.read_text()
    text = log.read_text()
    refused = [line for line in text.splitlines() if '/t/point' in line and 'ERROR' in line]
    assert len(refused) == 1 and 'cannot be resolved' in refused[0], text
    assert _numbers(bag) == list(range(500))
    assert '/t/point' not in bag_info(bag).topics
