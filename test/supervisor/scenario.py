"""
A scripted day for the supervisor in a live graph: wind, an operator and two faults.

The test process starts ``solartrack up --supervisor`` (lockstep or realtime) and plays, on the
graph's clock: a wind gust series from the plant's wind model (solartrack_sim.wind) on
``/solartrack/wind_speed``, operator requests through the supervisor's services, a controller
fault (its accepted elevation range narrowed under the mount, then restored) and a stalled
plant (SIGSTOP, then SIGCONT). It returns what the graph recorded and what was asked.
"""

import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
import rclpy
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from solartrack_msgs.msg import SupervisorMode, WindSpeed
from solartrack_msgs.srv import Goto, SetMode
from solartrack_sim import wind as sw
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
MODES = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                   reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.TRANSIENT_LOCAL)
MODES_OUT = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                       reliability=ReliabilityPolicy.RELIABLE)
STATUS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                    reliability=ReliabilityPolicy.RELIABLE)
WIND_PERIOD_S = 0.1
#: Controller and plant case of the supervisor's graphs by default: the graph's own default,
#: the AADRC's service preset (docs/control.md 5.3), on the paper's undisturbed plant. The
#: paper preset of the AADRC left the elevation up to 5 deg off for many seconds after a bridge
#: (its slow pole), so the supervisor's tests used the LADRC until issue 17.
LOCKSTEP = ('aadrc:service', 'undisturbed')
#: The scripted lockstep day runs with each of these (test_supervisor_graph.py); the AADRC's
#: two run in the solo phase, so that their graphs do not add to the parallel phase's load on
#: the timing-sensitive graph tests (a lockstep day is deterministic in sim time either way).
LOCKSTEP_DAYS = (('ladrc', 'undisturbed'), ('aadrc:service', 'undisturbed'),
                 ('aadrc:service', 'disturbed'))
#: ... and in realtime: the AADRC's service preset on the disturbed plant. The LADRC's
#: overshoot through the stow bridge to pi/2 reached the controller's accepted elevation range
#: on the wall clock of a loaded 2-core machine (measured 1.86 rad): a controller fault.
REALTIME = ('aadrc:service', 'disturbed')
WIND_LEAD_S = 3.0

#: Supervisor parameters of the scripted day: short windows so that a day fits in seconds.
SUPERVISOR = {
    'supervisor.tick_s': 0.02, 'supervisor.wind_gust_window_s': 1.0,
    'supervisor.wind_mean_window_s': 2.0, 'supervisor.wind_stow_gust_m_s': 15.0,
    'supervisor.wind_stow_mean_m_s': 12.0, 'supervisor.wind_release_mean_m_s': 8.0,
    'supervisor.wind_release_dwell_s': 1.5, 'supervisor.rate_limit_rad_s': [0.2, 0.2],
    'supervisor.accel_limit_rad_s2': [0.2, 0.2], 'supervisor.min_bridge_s': 1.0,
}


def gust_series(phases, seed=7, period_s=WIND_PERIOD_S):
    """Return wind speeds every period_s from the wind model, phase by phase (m/s, s)."""
    rng = np.random.default_rng(seed)
    w = np.zeros(sw.N_STATE)
    speeds = []
    for mean, seconds in phases:
        config = sw.WindConfig(mean_speed_m_s=mean)
        for _ in range(int(round(seconds / period_s))):
            w, out = sw.step(config, w, rng.standard_normal(2), (3.1, 1.3), period_s)
            speeds.append(out.speed_m_s)
    return np.array(speeds)


def expected_wind_events(speeds, tick_s, params=SUPERVISOR, period_s=WIND_PERIOD_S):
    """
    Return the times of stow and release, from running means computed here.

    The supervisor holds the latest sample over its ticks: sample i covers
    [i period_s, (i + 1) period_s).
    """
    per = int(round(period_s / tick_s))
    held = np.repeat(speeds, per)
    c = np.concatenate([[0.0], np.cumsum(held)])
    k = np.arange(1, held.size + 1)
    ng = int(round(params['supervisor.wind_gust_window_s'] / tick_s))
    nm = int(round(params['supervisor.wind_mean_window_s'] / tick_s))
    gust = (c[k] - c[np.maximum(k - ng, 0)]) / np.minimum(k, ng)
    mean = (c[k] - c[np.maximum(k - nm, 0)]) / np.minimum(k, nm)
    need = int(round(params['supervisor.wind_release_dwell_s'] / tick_s))
    events, stowed, calm = [], False, 0
    for i in range(held.size):
        if not stowed and (gust[i] >= params['supervisor.wind_stow_gust_m_s']
                           or mean[i] >= params['supervisor.wind_stow_mean_m_s']):
            stowed, calm = True, 0
            events.append(('STOW', i * tick_s))
        elif stowed:
            quiet = (mean[i] < params['supervisor.wind_release_mean_m_s']
                     and gust[i] < params['supervisor.wind_stow_gust_m_s'])
            calm = calm + 1 if quiet else 0
            if calm >= need:
                stowed = False
                events.append(('TRACK', i * tick_s))
    return events


class Operator:
    """The test's node: the clock, the wind, the services, the mode stream."""

    def __init__(self, context, lockstep):
        from rclpy.executors import SingleThreadedExecutor
        self.node = rclpy.create_node('scenario_operator', context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.lockstep = lockstep
        self.sim_ns = None
        self.t0_ns = None
        self.speeds = None
        self.next_wind = 0
        self.wind_matched = False
        self.modes = []
        self.node.create_subscription(JointTrajectory, '/solartrack/sun_trajectory',
                                      self.on_sun, LATCHED)
        if lockstep:
            self.node.create_subscription(Clock, '/clock', self.on_clock, 1)
        self.node.create_subscription(SupervisorMode, '/solartrack/supervisor/mode',
                                      self.modes.append, MODES)
        self.wind = self.node.create_publisher(WindSpeed, '/solartrack/wind_speed', MODES_OUT)
        self.clients = {
            'set_mode': self.node.create_client(SetMode, '/supervisor/set_mode'),
            'goto': self.node.create_client(Goto, '/supervisor/goto'),
            'reset': self.node.create_client(Trigger, '/supervisor/reset'),
            'param': self.node.create_client(SetParameters, '/controller/set_parameters'),
        }

    def on_sun(self, msg):
        self.t0_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec

    def on_clock(self, msg):
        self.sim_ns = msg.clock.sec * 1_000_000_000 + msg.clock.nanosec

    def now_ns(self):
        """Return the graph's time (sim time in lockstep, else the wall clock). [ns]."""
        return self.sim_ns if self.lockstep else time.time_ns()

    def spin(self, seconds=0.0):
        """Spin; publish the wind samples that are due (also while waiting for a reply)."""
        deadline = time.monotonic() + seconds
        self.executor.spin_once(timeout_sec=0.002)
        self.publish_due_wind()
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.002)
            self.publish_due_wind()

    def publish_due_wind(self):
        """
        Publish the samples stamped up to WIND_LEAD_S after the graph's time.

        The supervisor applies each at its stamp, so this process's and the network's delays
        do not change which sample a supervisor tick sees.
        """
        if self.speeds is None or self.t0_ns is None:
            return
        if not self.wind_matched:
            # The first samples go out before the plant starts the clock, once the
            # supervisor's subscription is matched (discovery takes a few hundred ms).
            self.wind_matched = any(
                info.node_name == 'supervisor'
                for info in self.node.get_subscriptions_info_by_topic('/solartrack/wind_speed'))
            if not self.wind_matched:
                return
        now = self.now_ns()
        t = 0.0 if now is None or now < self.t0_ns else (now - self.t0_ns) / 1e9
        while (self.next_wind < len(self.speeds)
               and self.next_wind * WIND_PERIOD_S <= t + WIND_LEAD_S):
            self.publish_wind(self.t0_ns + round(self.next_wind * WIND_PERIOD_S * 1e9),
                              self.speeds[self.next_wind])
            self.next_wind += 1

    def call(self, name, request, timeout_s=20.0):
        client = self.clients[name]
        deadline = time.monotonic() + timeout_s
        while not client.wait_for_service(timeout_sec=0.05):
            self.spin()
            if time.monotonic() > deadline:
                raise TimeoutError(f'service {name} not available')
        while True:
            future = client.call_async(request)
            while not future.done():
                self.spin()
                if time.monotonic() > deadline:
                    raise TimeoutError(f'service {name} did not answer')
            reply = future.result()
            # The supervisor refuses while it catches up after a pause of its own: try
            # again, as its message says (an operator would).
            if 'catching up' not in getattr(reply, 'message', '') \
                    or time.monotonic() > deadline:
                return reply
            self.spin(0.1)

    def wait_mode(self, name, since, timeout_s=30.0):
        """Spin until a mode message named ``name`` arrived after the first ``since``."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if any(m.mode_name == name for m in self.modes[since:]):
                return True
            self.spin()
        raise TimeoutError(f'no {name} mode message')

    def wait_sim(self, seconds, timeout_s=30.0):
        """Spin until the graph's time advanced by ``seconds``."""
        start = self.now_ns()
        deadline = time.monotonic() + timeout_s
        while self.now_ns() - start < seconds * 1e9:
            self.spin()
            if time.monotonic() > deadline:
                raise TimeoutError('the graph did not advance')

    def publish_wind(self, t_ns, speed):
        msg = WindSpeed()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(t_ns), 1_000_000_000)
        msg.speed_m_s = float(speed)
        msg.direction_rad = math.nan
        self.wind.publish(msg)

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()


def set_mode(mode):
    request = SetMode.Request()
    request.mode = mode
    return request


def goto(azimuth_rad, elevation_rad):
    request = Goto.Request()
    request.azimuth_rad, request.elevation_rad = azimuth_rad, elevation_rad
    return request


def jog(rates, duration_s):
    request = Goto.Request()
    request.jog = True
    request.rate_rad_s = [float(r) for r in rates]
    request.duration_s = duration_s
    return request


def controller_limits(min_rad):
    """Set the controller's lowest accepted angles (a fault while the mount is below)."""
    request = SetParameters.Request()
    request.parameters = [Parameter(name='position_min_rad', value=ParameterValue(
        type=ParameterType.PARAMETER_DOUBLE_ARRAY, double_array_value=list(min_rad)))]
    return request


def after_mode(name, count, action):
    """
    Return an action that first waits for the count-th mode message named ``name``.

    The operator's and the supervisor's views of the graph's time differ by the delivery
    of /clock; waiting for the mode makes the request meet the state it is meant for.
    """
    def wrapped(operator):
        deadline = time.monotonic() + 30.0
        while sum(m.mode_name == name for m in operator.modes) < count:
            operator.spin()
            if time.monotonic() > deadline:
                raise TimeoutError(f'no {name} mode message number {count}')
        return action(operator)
    return wrapped


def after_settled(count, settle_s, action):
    """
    Return an action that first waits for the count-th TRACK message and its bridge's end.

    It acts once the graph's time is ``settle_s`` past the end of that TRACK's bridge, so
    the tracking error there can be checked whatever the timing of the graph (the bridge
    back from a fall under the safe command is as long as the fall).
    """
    def wrapped(operator):
        deadline = time.monotonic() + 60.0
        while True:
            tracks = [m for m in operator.modes if m.mode_name == 'TRACK']
            if len(tracks) >= count and operator.now_ns() is not None and operator.now_ns() \
                    >= tracks[count - 1].bridge_end_s * 1e9 + settle_s * 1e9:
                return action(operator)
            operator.spin()
            if time.monotonic() > deadline:
                raise TimeoutError(f'TRACK number {count} did not settle')
    return wrapped


def controller_fault_and_reset(operator):
    """
    Raise the controller's lowest accepted elevation above the mount; FAULT; restore; reset.

    Under the safe command (zero torque) the mount falls away from the accepted range, so
    the controller's fault persists (narrowing the highest angle instead, the falling mount
    re-entered the range and the flag flickered).
    """
    since = len(operator.modes)
    narrowed = operator.call('param', controller_limits([-8 * math.pi, 1.45]))
    operator.wait_mode('FAULT', since)
    # The fault lasts a while, as a dead sensor would: the supervisor's expired reference
    # reaches the controller before its own fault ends.
    operator.wait_sim(0.3)
    restored = operator.call('param', controller_limits([-8 * math.pi, -math.pi / 2 - 0.2]))
    operator.spin(0.2)
    return narrowed, restored, operator.call('reset', Trigger.Request())


def controller_fault_frozen(process, module='solartrack_sim.nodes.plant'):
    """
    Return an action: a controller fault with the lockstep plant stopped meanwhile.

    As controller_fault_and_reset, but the plant is stopped (SIGSTOP) while the operator
    restores the range, and the reset follows promptly.

    Under the safe command (zero torque) the paper's mount falls freely, and on a loaded
    machine the operator's service calls take seconds of sim time: measured in CI, 2.5 s of
    fall, the mount swinging through -pi/2, and after the reset the plant's integration
    diverged under the saturated command. Stopping the plant stops sim time (for less than
    the lockstep /joint_states timeout), so the fall lasts from the fault to the reset only.
    """
    def action(operator):
        since = len(operator.modes)
        narrowed = operator.call('param', controller_limits([-8 * math.pi, 1.45]))
        operator.wait_mode('FAULT', since)
        pid = child_pid(process.pid, module)
        os.kill(pid, signal.SIGSTOP)
        try:
            restored = operator.call('param', controller_limits(
                [-8 * math.pi, -math.pi / 2 - 0.2]))
        finally:
            os.kill(pid, signal.SIGCONT)
        # The reset is refused until the controller's state shows the range restored.
        deadline = time.monotonic() + 15.0
        while True:
            reply = operator.call('reset', Trigger.Request())
            if reply.success or time.monotonic() > deadline:
                return narrowed, restored, reply
            operator.spin(0.005)
    return action


def stall_and_reset(process, module, seconds=2.6):
    """Return an action: stall the plant past the timeout; FAULT; reset once it runs."""
    def action(operator):
        since = len(operator.modes)
        stall(process, seconds, module)
        operator.wait_mode('FAULT', since)
        # A reset is refused while /joint_states are still stale: retry, as an operator would.
        # Promptly: the mount falls under the safe command until the reset.
        deadline = time.monotonic() + 15.0
        while True:
            operator.spin(0.02)
            reply = operator.call('reset', Trigger.Request())
            if reply.success or time.monotonic() > deadline:
                return reply
    return action


def child_pid(parent_pid, module):
    """Return the pid of the child process running a module."""
    for task in os.listdir(f'/proc/{parent_pid}/task'):
        with open(f'/proc/{parent_pid}/task/{task}/children') as f:
            for pid in f.read().split():
                with open(f'/proc/{pid}/cmdline', 'rb') as c:
                    if module.encode() in c.read():
                        return int(pid)
    raise LookupError(module)


def start_graph(env, bag, mode, duration_s, extra=(), start='12:00', run=None):
    """Start solartrack up with the supervisor; return the Popen."""
    controller, case = run or (LOCKSTEP if mode == 'lockstep' else REALTIME)
    command = [os.path.join(os.path.dirname(sys.executable), 'solartrack'), 'up', '--quiet',
               '--supervisor', '--mode', mode, '--controller', controller, '--case', case,
               '--start', start, '--duration', str(duration_s), '--record', str(bag)]
    for name, value in SUPERVISOR.items():
        command += ['--param', f'supervisor.{name}={value}']
    command += list(extra)
    return subprocess.Popen(command, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)


def play(operator, process, events, speeds, stop_s, timeout_s=240.0):
    """
    Play the timeline until the graph ends; return what each event got.

    ``events`` is a list of ``(t_s, name, action)`` in table time of the sun reference,
    actions called with the operator and returning what to keep.
    """
    done = []
    pending = sorted(events, key=lambda e: e[0])
    operator.speeds = speeds
    deadline = time.monotonic() + timeout_s
    while process.poll() is None and time.monotonic() < deadline:
        operator.spin(0.01)
        now = operator.now_ns()
        t0_ns = operator.t0_ns
        if now is None or t0_ns is None or now < t0_ns:
            continue
        t = (now - t0_ns) / 1e9
        while pending and pending[0][0] <= t:
            when, name, action = pending.pop(0)
            done.append((name, (operator.now_ns() - t0_ns) / 1e9, action(operator)))
        if t >= stop_s:
            break
    return done


def run_day(operator, process, events, speeds, duration_s):
    """
    Play the events, let the graph finish, and check that it ended well.

    Returns ``(replies, t0_ns)``: what each event got, by name, and the sun trajectory's
    stamp (table time 0).
    """
    try:
        done = play(operator, process, events, speeds, duration_s)
        t0_ns = operator.t0_ns
    finally:
        operator.close()
    out, _ = process.communicate(timeout=120)
    assert process.returncode == 0, out
    return {name: reply for name, _, reply in done}, t0_ns


def stall(process, seconds, module='solartrack_sim.nodes.plant', operator=None):
    """
    Stop a node's process for a while (SIGSTOP, SIGCONT); return the stall's wall time.

    With ``operator`` the test's node spins meanwhile (the graph goes on without the stopped
    node: the wind and the clock keep coming); else it sleeps.
    """
    pid = child_pid(process.pid, module)
    os.kill(pid, signal.SIGSTOP)
    try:
        if operator is not None:
            operator.spin(seconds)
        else:
            time.sleep(seconds)
    finally:
        os.kill(pid, signal.SIGCONT)
    return seconds
