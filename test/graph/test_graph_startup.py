"""
Start-up: a node is ready within a stated time, and nothing is compiled at start (item 7).

The controller process is started with the sun reference already up and the test process in
the plant's place publishing /joint_states at 1 kHz: its first command must arrive within
READY_S (measured here: 2-4 s, mostly imports and discovery; docs/graph.md). The numba kernels
were compiled into their caches by ``make setup`` (solartrack_tools.warm): a fresh process
running every kernel of the nodes and the engine compiles none.
"""

import subprocess
import sys
import time

import pytest

pytestmark = pytest.mark.graph

READY_S = 10.0


def test_every_kernel_loads_from_the_cache(venv_python):
    code = ('from solartrack_tools.warm import warm; '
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
