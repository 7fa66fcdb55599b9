"""
Stopping the graph: SIGTERM mid-run leaves no process and a complete bag (issue 7, item 5).

``solartrack up`` gets SIGTERM while a recorded lockstep run is under way: it stops the
nodes (the plant first, the recorder last), exits 0, every node process is gone, and the bag
is finalised (metadata.yaml, summary) and holds every sample up to the last one: the same
number of measurements, commands, controller states, truth and energy messages, each stamp
once, without a gap. A single node given SIGTERM exits 0 without a traceback.
"""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from solartrack_bag import bag_info, read_bag

pytestmark = pytest.mark.graph

LOOP_TOPICS = ('/joint_states', '/solartrack/controller_state', '/solartrack/energy',
               '/solartrack/sim/ground_truth')


def _processes_mentioning(text):
    found = []
    for pid in os.listdir('/proc'):
        if not pid.isdigit():
            continue
        try:
            with open(f'/proc/{pid}/cmdline', 'rb') as f:
                if text.encode() in f.read():
                    found.append(int(pid))
        except OSError:
            continue
    return found


def test_sigterm_mid_run_stops_every_node_and_leaves_a_complete_bag(ros_env, tmp_path):
    bag = tmp_path / 'bag'
    up = subprocess.Popen(
        [os.path.join(os.path.dirname(sys.executable), 'solartrack'), 'up', '--quiet',
         '--mode', 'lockstep', '--start', '12:00', '--duration', '600', '--record', str(bag)],
        env=dict(ros_env, TMPDIR=str(tmp_path)), stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True)
    params = str(bag) + '.run/params.yaml'
    # Well into the run: a few chunks (768 kB each) of the bag written.
    mcap = bag / 'bag_0.mcap'
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (mcap.exists() and mcap.stat().st_size > 2e6):
        time.sleep(0.2)
    assert up.poll() is None, up.communicate()
    assert len(_processes_mentioning(params)) == 5
    up.send_signal(signal.SIGTERM)
    out, err = up.communicate(timeout=60)
    assert up.returncode == 0, err
    assert _processes_mentioning(params) == []
    info = bag_info(str(bag))
    assert not info.truncated
    assert (bag / 'metadata.yaml').is_file()
    data = read_bag(str(bag), topics=LOOP_TOPICS + ('/effort_controller/commands',))
    counts = {t: len(data[t].t_ns) for t in data}
    n = counts['/solartrack/sim/ground_truth']
    assert n > 3000, counts
    for topic in LOOP_TOPICS:
        f = data[topic].fields
        stamps = f['header.stamp.sec'].astype(np.int64) * 10**9 + f['header.stamp.nanosec']
        steps = np.diff(np.sort(stamps))
        assert np.all(steps == 1_000_000), topic          # every tick once, no gap
    # The state of the last tick may be out without its command: at most one more of it.
    assert counts['/joint_states'] - n in (0, 1), counts
    assert counts['/solartrack/controller_state'] - n in (0, 1), counts
    assert counts['/effort_controller/commands'] == counts['/solartrack/controller_state']
    assert counts['/solartrack/energy'] == n
    assert 'stopping (signal)' in err


NODES = {
    'controller': ('solartrack_control.nodes.controller', []),
    'plant': ('solartrack_sim.nodes.plant', []),
    'sun_reference': ('solartrack_ephemeris.nodes.sun_reference', []),
    'metrics': ('solartrack_engine.nodes.metrics', []),
    'recorder': ('solartrack_bag.nodes.recorder', ['-p', 'output:={bag}']),
}


@pytest.mark.parametrize('node', sorted(NODES))
@pytest.mark.parametrize('signum', [signal.SIGTERM, signal.SIGINT])
def test_every_node_stops_cleanly_on_a_signal(ros_env, tmp_path, node, signum):
    module, params = NODES[node]
    params = [p.format(bag=tmp_path / 'bag') for p in params]
    process = subprocess.Popen([sys.executable, '-m', module, '--ros-args', *params],
                               env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                               text=True)
    first = process.stdout.readline()     # the node's first log line: it is up and spinning
    assert '[INFO]' in first, first + process.communicate()[0]
    time.sleep(1.0)
    assert process.poll() is None, process.communicate()[0]
    process.send_signal(signum)
    output, _ = process.communicate(timeout=30)
    assert process.returncode == 0, output
    assert 'Traceback' not in output, output
    if node == 'recorder':
        assert (tmp_path / 'bag' / 'metadata.yaml').is_file()    # the bag was finalised


def test_topics_and_node_names_are_remappable(ros_env, rclpy_context):
    process = subprocess.Popen(
        [sys.executable, '-m', 'solartrack_ephemeris.nodes.sun_reference', '--ros-args', '-r',
         '__node:=sun_east', '-r', '/solartrack/sun_reference:=/east/sun', '-p',
         'publish_rate_hz:=50.0'], env=ros_env, stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT, text=True)
    import rclpy
    from solartrack_msgs.msg import SunReference
    node = rclpy.create_node('listener', context=rclpy_context)
    got = []
    node.create_subscription(SunReference, '/east/sun', got.append, 10)
    executor = rclpy.executors.SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(node)
    try:
        deadline = time.monotonic() + 60
        while not got and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
        assert got, 'nothing on the remapped topic'
        names = []
        while 'sun_east' not in names and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
            names = [n for n, _ in node.get_node_names_and_namespaces()]
        assert 'sun_east' in names and 'sun_reference' not in names, names
    finally:
        executor.remove_node(node)
        node.destroy_node()
        process.send_signal(signal.SIGINT)
        process.communicate(timeout=30)
