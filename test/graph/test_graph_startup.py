"""
Start-up: a node is ready within a stated time, and nothing is compiled at start (item 7).

The controller process is started with the sun reference already up and the test process in
the plant's place publishing /joint_states at 1 kHz: its first command must arrive within
READY_S (measured here: 2-4 s, mostly imports and discovery; docs/graph.md). The numba kernels
were compiled into their caches by ``make setup`` (solartrack_engine.warm): a fresh process
running every kernel of the nodes and the engine compiles none.
"""

import subprocess
import sys
import time

import pytest

pytestmark = pytest.mark.graph

READY_S = 10.0


def test_every_kernel_loads_from_the_cache(venv_python):
    code = ('from solartrack_engine.warm import warm; '
            'compiled, loaded = warm(report=lambda line: None); print(compiled, loaded)')
    result = subprocess.run([venv_python, '-c', code], capture_output=True, text=True,
                            timeout=600)
    assert result.returncode == 0, result.stderr
    compiled, loaded = map(int, result.stdout.split())
    assert compiled == 0 and loaded > 0, (compiled, loaded)


def test_controller_sends_its_first_command_within_the_stated_time(ros_env, rclpy_context):
    rclpy = pytest.importorskip('rclpy')
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    qos = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
    sun = subprocess.Popen([sys.executable, '-m', 'solartrack_ephemeris.nodes.sun_reference',
                            '--ros-args', '-p', 'time_base:=now'], env=ros_env,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    node = rclpy.create_node('fake_plant', context=rclpy_context)
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(node)
    first = []
    node.create_subscription(Float64MultiArray, '/effort_controller/commands',
                             lambda m: first.append(time.monotonic()), qos)
    pub = node.create_publisher(JointState, '/joint_states', qos)
    msg = JointState(name=['azimuth_joint', 'elevation_joint'], position=[3.0, 1.2])
    time.sleep(2.0)
    started = time.monotonic()
    ctl = subprocess.Popen([sys.executable, '-m', 'solartrack_control.nodes.controller'],
                           env=ros_env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        while not first and time.monotonic() - started < 60.0:
            now = node.get_clock().now()
            msg.header.stamp = now.to_msg()
            pub.publish(msg)
            executor.spin_once(timeout_sec=0.001)
        assert first, 'no command within 60 s'
        ready = first[0] - started
        print(f'controller: first command {ready:.2f} s after the process started')
        assert ready < READY_S
    finally:
        for process in (ctl, sun):
            process.terminate()
            process.wait(timeout=30)
        executor.remove_node(node)
        node.destroy_node()


LOOP_TOPICS = ('/joint_states', '/effort_controller/commands', '/solartrack/controller_state',
               '/solartrack/energy', '/solartrack/sim/ground_truth')


@pytest.mark.parametrize('late', ['controller', 'metrics'])
def test_a_recorder_started_first_and_a_late_peer_stall_nothing(
        run_up, ros_env, spawn, tmp_path, late):
    # Issue 18's start-up race, made to happen: a recorder started before the graph (it counts
    # as a subscriber of every topic), and the controller (or the metrics node) subscribing
    # 2 s late through the readiness test hook. The old subscriber-count gate let the plant
    # step tick 0 before the late peer was in: a stall (controller) or a metrics node that
    # missed the start. Now the run ends, its metrics cover every sample, and the recorder has
    # every loop message from tick 0.
    import os
    import signal

    from solartrack_bag.reader import read_bag
    from solartrack_node.readiness import DELAY_ENV

    bag = tmp_path / 'first'
    log = open(tmp_path / 'recorder.log', 'w')
    recorder = spawn([os.path.join(os.path.dirname(sys.executable), 'solartrack'), 'record',
                      '-a', '-o', str(bag)], env=ros_env, stdout=log, stderr=subprocess.STDOUT)
    deadline = time.monotonic() + 60
    while 'recording' not in (tmp_path / 'recorder.log').read_text():
        assert time.monotonic() < deadline and recorder.poll() is None, \
            (tmp_path / 'recorder.log').read_text()
        time.sleep(0.1)
    run = run_up('--controller', 'pid', '--mode', 'lockstep', '--duration', '2', record=False,
                 timeout=180, env={DELAY_ENV: f'{late}=2.0'})
    assert run.returncode == 0, run.explain()
    assert run.summary['samples'] == 2000
    assert 'test hook: start delayed' not in run.stdout
    recorder.send_signal(signal.SIGINT)
    assert recorder.wait(timeout=30) == 0, (tmp_path / 'recorder.log').read_text()
    data = read_bag(str(bag), LOOP_TOPICS)
    for topic in LOOP_TOPICS:
        assert len(data[topic]) == 2000, topic
    first = data['/joint_states'].stamp_ns[0]
    for topic in set(LOOP_TOPICS) - {'/effort_controller/commands'}:   # no header there
        assert data[topic].stamp_ns[0] == first, topic


def test_up_names_who_waits_for_what_when_the_graph_does_not_start(run_up):
    # A controller held back for longer than up's start bound (the readiness hook): up stops
    # the graph START_STALL_S after the last node came up, says who waits for what, exits 1.
    from solartrack_bringup.up import START_STALL_S
    from solartrack_node.readiness import DELAY_ENV

    t0 = time.monotonic()
    run = run_up('--controller', 'pid', '--mode', 'lockstep', '--duration', '2', record=False,
                 timeout=180, env={DELAY_ENV: 'controller=600'})
    wall = time.monotonic() - t0
    assert run.returncode == 1, run.explain()
    assert 'the graph has not started' in run.stderr, run.stderr
    assert 'plant: waiting: /joint_states: waiting for controller to subscribe' in run.stderr
    assert 'controller: waiting: test hook: start delayed by 600 s' in run.stderr
    assert START_STALL_S < wall < START_STALL_S + 60.0, wall


def test_an_operator_request_before_the_graphs_time_is_refused_and_the_graph_runs_on(
        ros_env, tmp_path):
    # Issue 18: a STOW asked 2 s after `up --supervisor --mode lockstep` started was planned
    # at sim time 0, its trajectory stamped 51 years early; the plant took its stamp as the
    # clock and a negative /clock killed every sim-time node. The plant is held back here (the
    # readiness hook) so that the request surely comes before the graph's time has started.
    import os

    from solartrack_node.readiness import DELAY_ENV

    solartrack = os.path.join(os.path.dirname(sys.executable), 'solartrack')
    up = subprocess.Popen([solartrack, 'up', '--quiet', '--supervisor', '--controller', 'pid',
                           '--mode', 'lockstep', '--duration', '2'],
                          env=dict(ros_env, TMPDIR=str(tmp_path), **{DELAY_ENV: 'plant=8'}),
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        ask = subprocess.run([sys.executable, os.path.join(os.path.dirname(__file__),
                                                           'early_request.py'), 'STOW',
                              '--again-while', 'no sun trajectory yet'],
                             env=ros_env, capture_output=True, text=True, timeout=120)
        out, err = up.communicate(timeout=240)
    finally:
        if up.poll() is None:
            up.kill()
            up.communicate()
    assert ask.returncode == 0, ask.stdout + ask.stderr
    assert ask.stdout.startswith('accepted=False'), ask.stdout
    assert "the graph's time has not started" in ask.stdout
    assert up.returncode == 0, out + err
    assert '2000 samples' in out, out
