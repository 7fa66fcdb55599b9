"""
Bad input reaches no actuator: the nodes answer with the safe command, log, report, go on.

Issue 7, "What must hold" 4. The test process stands in for the plant (publishing
/joint_states to a real controller node) and for the controller (answering a real lockstep
plant node), and checks, per message:

- the controller: a NaN, an infinite, an out-of-range, a stale and a malformed measurement,
  and an expired reference, each give the configured safe command (zero torque) with the
  fault flag for that very tick; the next good measurement gives a normal command again; the
  diagnostics count each problem; the node stays up and stops cleanly;
- the plant: a wrong-length, a non-finite and a malformed command each apply zero torque
  over that step (the ground truth shows it), the run goes on, the diagnostics count them;
- a malformed parameter: every node refuses to start with one line naming it.
"""

import math
import signal
import subprocess
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
import pytest
import rclpy
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from solartrack_msgs.msg import ControllerState
from std_msgs.msg import Float64MultiArray

# Its module fixtures are built once: all its tests on one xdist worker (--dist loadgroup).
pytestmark = [pytest.mark.graph, pytest.mark.xdist_group('graph_bad_input')]

LOOP = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE,
                  durability=DurabilityPolicy.VOLATILE)
NODES = {
    'sun_reference': 'solartrack_ephemeris.nodes.sun_reference',
    'controller': 'solartrack_control.nodes.controller',
    'plant': 'solartrack_sim.nodes.plant',
    'metrics': 'solartrack_engine.nodes.metrics',
    'recorder': 'solartrack_bag.nodes.recorder',
}


def _start(name, env, *params):
    args = [sys.executable, '-m', NODES[name], '--ros-args', '-r', f'__node:={name}']
    for p in params:
        args += ['-p', p]
    return subprocess.Popen(args, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)


def _stop(process):
    if process.poll() is None:
        process.send_signal(signal.SIGINT)
        try:
            process.wait(timeout=15)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
    return process.returncode, process.stdout.read()


def _spin_until(executor, condition, timeout_s):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():
            return True
        executor.spin_once(timeout_sec=0.01)
    return condition()


def _stamp_ns(header):
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


class _Peer:
    """A node in the test process with an executor."""

    def __init__(self, context, name):
        from rclpy.executors import SingleThreadedExecutor
        self.node = rclpy.create_node(name, context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.diagnostics = {}
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 10)

    def _on_diag(self, msg):
        for status in msg.status:
            self.diagnostics[status.name] = {kv.key: kv.value for kv in status.values}
            self.diagnostics[status.name]['message'] = status.message

    def spin_until(self, condition, timeout_s=20.0):
        return _spin_until(self.executor, condition, timeout_s)

    def close(self):
        self.executor.remove_node(self.node)
        self.node.destroy_node()


@pytest.fixture
def controller_graph(ros_env, rclpy_context):
    """Start a realtime controller and sun reference, with a test node as the plant."""
    sun = _start('sun_reference', ros_env, 'time_base:=now')
    ctl = _start('controller', ros_env, 'stale_after_s:=0.5')
    peer = _Peer(rclpy_context, 'fake_plant')
    states = {}
    commands = []
    peer.node.create_subscription(ControllerState, '/solartrack/controller_state',
                                  lambda m: states.__setitem__(_stamp_ns(m.header), m), LOOP)
    peer.node.create_subscription(Float64MultiArray, '/effort_controller/commands',
                                  lambda m: commands.append(list(m.data)), LOOP)
    pub = peer.node.create_publisher(JointState, '/joint_states', LOOP)
    ok = peer.spin_until(lambda: pub.get_subscription_count() >= 1, 60.0)
    assert ok, 'the controller never subscribed to /joint_states:\n' + _stop(ctl)[1]
    yield peer, pub, states, commands, ctl
    peer.close()
    for process in (ctl, sun):
        _stop(process)


def _measure(peer, pub, states, q1, q2, stamp_ns=None):
    """Publish one measurement and return the controller state of its stamp."""
    msg = JointState()
    msg.name = ['azimuth_joint', 'elevation_joint']
    msg.position = [q1, q2]
    now = peer.node.get_clock().now().nanoseconds
    t_ns = now if stamp_ns is None else stamp_ns
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
    pub.publish(msg)
    assert peer.spin_until(lambda: t_ns in states, 10.0), 'no controller state for the stamp'
    return states[t_ns]


def test_controller_answers_bad_measurements_with_the_safe_command(controller_graph):
    peer, pub, states, commands, ctl = controller_graph
    for _ in range(20):     # good measurements: a normal command
        good = _measure(peer, pub, states, 3.0, 1.2)
    assert not good.fault and math.isfinite(good.effort_nm[1])
    assert good.fault_code == ControllerState.FAULT_NONE
    cases = [
        ('nan', math.nan, 1.2, None, ControllerState.FAULT_NAN_MEASUREMENT),
        ('inf', 3.0, math.inf, None, ControllerState.FAULT_NAN_MEASUREMENT),
        ('out of range', 3.0, 3.0, None, ControllerState.FAULT_OUT_OF_RANGE),
        ('stale', 3.0, 1.2, peer.node.get_clock().now().nanoseconds - 2 * 10**9,
         ControllerState.FAULT_STALE_MEASUREMENT),
    ]
    for kind, q1, q2, stamp, code in cases:
        bad = _measure(peer, pub, states, q1, q2, stamp)
        assert bad.fault, kind
        assert bad.fault_code == code, (kind, bad.fault_code)    # the message's constants
        assert list(bad.effort_nm) == [0.0, 0.0], kind           # AadrcConfig.safe_effort_nm
        after = _measure(peer, pub, states, 3.0, 1.2)            # good data returns
        assert not after.fault and after.fault_code == 0, kind
    # A message that is not a JointState at all: counted, the safe command goes out.
    garbage = bytes([0, 1, 0, 0]) + b'\xff' * 9
    peer.spin_until(lambda: False, 0.2)          # the last good command is in
    n = len(commands)
    pub.publish(garbage)
    assert peer.spin_until(lambda: [0.0, 0.0] in commands[n:], 10.0), commands[n:]
    _measure(peer, pub, states, 3.0, 1.2)
    name = 'controller: control loop'
    assert peer.spin_until(lambda: int(peer.diagnostics.get(name, {}).get(
        'count malformed_measurement', 0)) >= 1, 5.0), peer.diagnostics
    counts = peer.diagnostics[name]
    assert int(counts['count nan_measurement']) == 2
    assert int(counts['count out_of_range_measurement']) == 1
    assert int(counts['count stale_measurement']) == 1
    assert ctl.poll() is None, 'the controller died'
    code, output = _stop(ctl)
    assert code == 0 and 'Traceback' not in output, output
    assert 'nan measurement' in output                          # the throttled log line


def test_a_badly_stamped_trajectory_gives_the_safe_command_and_the_controller_lives(
        controller_graph):
    # Issue 18: a plan stamped before the graph's time (or with absurd knots) reached the
    # nodes unchecked. Now the controller refuses it by name, drops its reference (the safe
    # command, FAULT_NO_REFERENCE, an ERROR diagnostic) and takes the next good plan.
    from trajectory_msgs.msg import JointTrajectory
    peer, pub, states, commands, ctl = controller_graph
    latched = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    good = []
    peer.node.create_subscription(JointTrajectory, '/solartrack/reference_trajectory',
                                  good.append, latched)
    assert peer.spin_until(lambda: good, 20.0), 'no sun trajectory'
    assert not _measure(peer, pub, states, 3.0, 1.2).fault
    plan = peer.node.create_publisher(JointTrajectory, '/solartrack/reference_trajectory',
                                      latched)
    early = JointTrajectory()
    early.header.stamp.sec = -1617460789            # the early STOW's stamp
    early.joint_names = list(good[0].joint_names)
    early.points = list(good[0].points)
    plan.publish(early)
    name = 'controller: control loop'
    assert peer.spin_until(lambda: 'count bad_trajectory' in peer.diagnostics.get(name, {}),
                           10.0), peer.diagnostics
    bad = _measure(peer, pub, states, 3.0, 1.2)
    assert bad.fault and bad.fault_code == ControllerState.FAULT_NO_REFERENCE
    assert list(bad.effort_nm) == [0.0, 0.0]
    plan.publish(good[0])
    assert peer.spin_until(lambda: not _measure(peer, pub, states, 3.0, 1.2).fault, 10.0)
    assert ctl.poll() is None, 'the controller died'
    code, output = _stop(ctl)
    assert code == 0 and 'Traceback' not in output, output
    assert 'not between 1970 and 2100' in output


def test_controller_sends_the_safe_command_when_the_reference_expired(ros_env, rclpy_context):
    # The paper's window of 2021 on the wall clock of today: long over.
    sun = _start('sun_reference', ros_env, 'time_base:=table')
    ctl = _start('controller', ros_env)
    peer = _Peer(rclpy_context, 'fake_plant')
    states = {}
    peer.node.create_subscription(ControllerState, '/solartrack/controller_state',
                                  lambda m: states.__setitem__(_stamp_ns(m.header), m), LOOP)
    pub = peer.node.create_publisher(JointState, '/joint_states', LOOP)
    try:
        assert peer.spin_until(lambda: pub.get_subscription_count() >= 1, 60.0)
        state = _measure(peer, pub, states, 3.0, 1.2)
        assert state.fault and list(state.effort_nm) == [0.0, 0.0]
        assert state.fault_code == ControllerState.FAULT_REFERENCE_EXPIRED
        name = 'controller: control loop'
        assert peer.spin_until(lambda: 'count reference_expired' in peer.diagnostics.get(
            name, {}), 5.0), peer.diagnostics
        assert peer.diagnostics[name]['reference'] == 'reference expired'
    finally:
        peer.close()
        _stop(ctl)
        _stop(sun)


def test_plant_applies_zero_torque_on_bad_commands_and_steps_on(ros_env, rclpy_context):
    sun = _start('sun_reference', ros_env, 'use_sim_time:=true', 'start_solar_h:=12.0',
                 'end_solar_h:=12.1')
    plant = _start('plant', ros_env, 'mode:=lockstep', 'duration_s:=0.02',
                   'min_subscribers.ground_truth:=1', 'wait_for.joint_states:=fake_controller')
    peer = _Peer(rclpy_context, 'fake_controller')
    truth = {}
    measured = []
    peer.node.create_subscription(JointState, '/solartrack/sim/ground_truth',
                                  lambda m: truth.__setitem__(_stamp_ns(m.header), m), LOOP)
    peer.node.create_subscription(JointState, '/joint_states',
                                  lambda m: measured.append(_stamp_ns(m.header)), LOOP)
    pub = peer.node.create_publisher(Float64MultiArray, '/effort_controller/commands', LOOP)
    # Step 3 gets three values, step 5 a NaN, step 7 bytes that are no Float64MultiArray.
    bad = {3: Float64MultiArray(data=[0.1, 0.2, 0.3]),
           5: Float64MultiArray(data=[math.nan, 0.2]),
           7: bytes([0, 1, 0, 0, 0xff, 0xff, 0xff, 0x7f])}
    try:
        for step in range(20):
            assert peer.spin_until(lambda: len(measured) > step, 30.0), f'no state {step}'
            pub.publish(bad.get(step, Float64MultiArray(data=[0.05, 0.3])))
        assert peer.spin_until(lambda: len(truth) == 20, 10.0)
        applied = [list(truth[t].effort) for t in sorted(truth)]
        for step in range(20):
            if step in bad:
                assert applied[step] == [0.0, 0.0], (step, applied[step])
            else:
                assert applied[step][1] > 0.2, (step, applied[step])
        code, output = _stop(plant)
        assert code == 0 and 'Traceback' not in output, output
        for kind in ('wrong_length_command', 'non_finite_command', 'malformed_command'):
            assert kind in output, kind                          # the throttled log lines
        assert 'finished after 20 ticks' in output
    finally:
        peer.close()
        _stop(plant)
        _stop(sun)


@pytest.mark.parametrize('node,parameter,words', [
    ('controller', 'algorithm:=mpc', ('algorithm', 'mpc')),
    ('controller', 'aadrc.l1:=-1.0', ('l1', '-1.0')),
    ('controller', 'stale_after_s:=1', ('stale_after_s', '1.0')),
    ('plant', 'case:=windy', ('case', 'windy')),
    ('plant', 'dt_s:=5.0', ('dt_s', '5.0')),
    ('sun_reference', 'latitude_deg:=95.0', ('latitude_deg', '95.0')),
    ('metrics', 'join:=maybe', ('join', 'maybe')),
    ('recorder', "output:=''", ('output',)),
])
def test_a_malformed_parameter_stops_the_node_with_one_line(ros_env, node, parameter, words):
    process = _start(node, ros_env, parameter)
    code = process.wait(timeout=60)
    output = process.stdout.read()
    errors = [line for line in output.splitlines() if ': error: ' in line]
    assert code == 2, output
    assert len(errors) == 1 and 'Traceback' not in output, output
    for word in words:
        assert word in errors[0], (word, errors[0])
