"""
Send every custom message between two processes over DDS, on a private loopback-only domain.

The subscriber starts first and the publisher joins late (the slow discovery case). A second test
runs a publisher under strace and checks that every datagram it sends goes to the loopback
address, which is what ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST in the ``ros_env`` fixture must
guarantee.
"""

import json
import os
import re
import shutil
import subprocess
import sys

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
PEER = os.path.join(HERE, 'msg_peer.py')
TYPE_NAMES = ('ControllerState', 'Energy', 'SunReference', 'SupervisorMode',
              'TrackingMetrics', 'WindSpeed')


def _stop(process):
    """Terminate a peer process we started and reap it."""
    if process.poll() is None:
        process.terminate()
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


@pytest.fixture
def exchange(ros_env):
    """Run the subscriber, then the publisher, and return the subscriber's report."""
    subscriber = subprocess.Popen([sys.executable, PEER, 'sub', '--timeout', '20'],
                                  env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                  text=True)
    publisher = subprocess.Popen([sys.executable, PEER, 'pub', '--duration', '25'],
                                 env=ros_env, stdout=subprocess.DEVNULL,
                                 stderr=subprocess.PIPE, text=True)
    try:
        out, err = subscriber.communicate(timeout=40)
    finally:
        _stop(subscriber)
        _stop(publisher)
    lines = [line for line in out.splitlines() if line.startswith('{')]
    assert lines, f'subscriber printed no report (exit {subscriber.returncode}):\n{err}'
    return subscriber.returncode, json.loads(lines[-1]), err


def test_samples_cover_every_message_type(repo_root, msg_samples):
    msg_dir = os.path.join(repo_root, 'src', 'solartrack_msgs', 'msg')
    defined = sorted(os.path.splitext(f)[0] for f in os.listdir(msg_dir) if f.endswith('.msg'))
    assert defined == list(TYPE_NAMES) == list(msg_samples.TYPE_NAMES)


@pytest.mark.graph
def test_every_custom_message_crosses_dds_intact(exchange, msg_samples):
    returncode, report, err = exchange
    assert report['missing'] == [], f'never received: {report["missing"]}\n{err}'
    problems = {name: r['differences'] for name, r in report['received'].items()
                if r['differences']}
    assert problems == {}
    assert sorted(report['received']) == list(TYPE_NAMES)
    assert returncode == 0
    # The samples set every field of every type, so no field went unchecked.
    for name, received in report['received'].items():
        assert received['fields'] == sorted(msg_samples.SAMPLES[name]), name


_SEND = re.compile(r'\b(sendto|sendmsg|sendmmsg)\(')
_INET4 = re.compile(r'sin_addr=inet_addr\("([0-9.]+)"\)')
_INET6 = re.compile(r'inet_pton\(AF_INET6, "([0-9a-fA-F:.]+)"')
LOOPBACK = ('127.0.0.1', '::1')


def send_destinations(trace):
    """
    Extract the IP destinations of the send calls in an ``strace -e trace=send*`` log.

    Parameters
    ----------
    trace : str
        The strace output.

    Returns
    -------
    list of str
        One address per datagram destination, in order.

    """
    destinations = []
    for line in trace.splitlines():
        if _SEND.search(line) and 'AF_NETLINK' not in line and 'AF_UNIX' not in line:
            destinations += _INET4.findall(line) + _INET6.findall(line)
    return destinations


def test_send_destinations_finds_multicast_and_lan_addresses():
    trace = '\n'.join([
        '101 sendto(12, "RTPS"..., 72, 0, {sa_family=AF_INET, sin_port=htons(7400), '
        'sin_addr=inet_addr("239.255.0.1")}, 16) = 72',
        '101 sendmsg(13, {msg_name={sa_family=AF_INET, sin_port=htons(7412), '
        'sin_addr=inet_addr("192.0.2.7")}, msg_namelen=16, ...}, 0) = 60',
        '101 sendto(14, "RTPS"..., 72, 0, {sa_family=AF_INET6, sin6_port=htons(7410), '
        'sin6_flowinfo=htonl(0), inet_pton(AF_INET6, "ff02::1", &sin6_addr)}, 28) = 72',
        '101 sendto(12, "RTPS"..., 72, 0, {sa_family=AF_INET, sin_port=htons(7410), '
        'sin_addr=inet_addr("127.0.0.1")}, 16) = 72',
        '101 sendto(4, [{nlmsg_len=20, nlmsg_type=RTM_GETADDR}], 20, 0, '
        '{sa_family=AF_NETLINK, nl_pid=0}, 12) = 20',
    ])
    assert send_destinations(trace) == ['239.255.0.1', '192.0.2.7', 'ff02::1', '127.0.0.1']


@pytest.mark.graph
def test_dds_traffic_stays_on_loopback(ros_env, tmp_path):
    strace = shutil.which('strace')
    if strace is None:
        pytest.skip('strace is not installed')
    trace = tmp_path / 'strace.txt'
    result = subprocess.run(
        [strace, '-f', '-qq', '-e', 'trace=sendto,sendmsg,sendmmsg', '-o', str(trace),
         sys.executable, PEER, 'pub', '--duration', '2.5'],
        env=ros_env, capture_output=True, text=True, timeout=60)
    if result.returncode != 0 and 'ptrace' in result.stderr:
        pytest.skip(f'strace cannot trace here: {result.stderr.strip()[:200]}')
    assert result.returncode == 0, result.stderr[-2000:]
    destinations = send_destinations(trace.read_text())
    assert destinations, 'no datagram seen: the trace does not show DDS discovery'
    foreign = sorted({d for d in destinations if d not in LOOPBACK})
    assert foreign == [], f'DDS sent to non-loopback addresses: {foreign}'
