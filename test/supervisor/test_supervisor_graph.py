"""
The supervisor in the live graph: a scripted day in lockstep, a shortened one in realtime.

``solartrack up --supervisor`` runs the sun reference, the supervisor, the controller, the
plant, the metrics node and the recorder as processes on the test's private domain; the
test process plays wind, operator and faults (scenario.py) and then reads the recorded bag:
the supervisor's transitions (decoded by rclpy, not by our reader) against the times
computed here from the gust series, the controller's reference at every tick (continuity of
q*, q*', q*'' through its first three differences, the soft limits), the safe command in
FAULT, and the tracking error after each return to TRACK.
"""

import math
import os
import types

import numpy as np
import pytest
from rclpy.serialization import deserialize_message
import scenario as sc
from solartrack_bag import reader
from solartrack_bringup.graph import LOCKSTEP_STALE_S
from solartrack_msgs.msg import ControllerState, SupervisorMode

pytestmark = [pytest.mark.graph, pytest.mark.slow]

RATE = 0.2                 # the scenario's bridge rate and acceleration limits
DT = 1e-3
#: Tracking band after a return to TRACK: the paper's 0.5 deg, SETTLE_AFTER_S after the
#: bridge ended (the LADRC on the undisturbed plant, scenario.py; measured 0.19-0.44 deg). [deg]
BAND_DEG = 0.5
SETTLE_AFTER_S = 3.0
#: The scripted day's window: the last reset's bridge back from where the mount fell in
#: FAULT, and a few seconds of tracking after it. [s]
DAY_S = 50.0
#: The controller's fault state to the supervisor's FAULT: on the wall clock delivery and
#: the supervisor's 10 ms callback batches (measured 2.9-48 ms in lockstep, 8.6 ms in
#: realtime), in sim time a lockstep graph that does not wait for the supervisor (measured
#: 0-1 ms). The bound leaves room for a loaded 2-core test machine. [s]
WALL_LAG_S = 0.25


def modes_of(bag):
    """Return the recorded SupervisorMode messages: mcap's reader, rclpy's decoding."""
    from mcap.reader import make_reader

    out = []
    for name in sorted(os.listdir(bag)):
        if name.endswith('.mcap'):
            with open(os.path.join(bag, name), 'rb') as f:
                for _, _, message in make_reader(f).iter_messages(
                        topics=['/solartrack/supervisor/mode']):
                    msg = deserialize_message(message.data, SupervisorMode)
                    out.append(types.SimpleNamespace(
                        header=msg.header, mode_name=msg.mode_name, cause=msg.cause,
                        fault_cause=msg.fault_cause, bridge_end_s=msg.bridge_end_s,
                        stow_causes=list(msg.stow_causes),
                        publish_ns=message.publish_time))
    return out


def first_trajectory_stamp_ns(bag):
    """Return the stamp of the first recorded reference trajectory (mcap, rclpy)."""
    from mcap.reader import make_reader
    from trajectory_msgs.msg import JointTrajectory

    for name in sorted(os.listdir(bag)):
        if name.endswith('.mcap'):
            with open(os.path.join(bag, name), 'rb') as f:
                for _, _, message in make_reader(f).iter_messages(
                        topics=['/solartrack/reference_trajectory'], log_time_order=True):
                    stamp = deserialize_message(message.data, JointTrajectory).header.stamp
                    return stamp.sec * 1_000_000_000 + stamp.nanosec
    raise LookupError('no reference trajectory in the bag')


def states_of(bag):
    data = reader.read_bag(bag, topics=['/solartrack/controller_state'])
    s = data['/solartrack/controller_state']
    f = s.fields
    return {'t_ns': np.asarray(s.stamp_ns), 'publish_ns': np.asarray(s.publish_t_ns),
            'q_ref': np.asarray(f['q_ref_rad']),
            'e': np.asarray(f['tracking_error_rad']), 'effort': np.asarray(f['effort_nm']),
            'fault': np.asarray(f['fault']).astype(bool),
            'fault_code': np.asarray(f['fault_code'])}


def stamp_s(msg, t0_ns):
    return (msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec - t0_ns) / 1e9


def check_reference(states, t0_ns, missing_ticks=False):
    """
    q* continuous with rate, acceleration and jerk bounded, wherever it exists.

    With ``missing_ticks`` (realtime: the controller may skip measurements that came late)
    a run of ticks is also split where a tick is missing; else that is an error.
    """
    q = states['q_ref']
    t = (states['t_ns'] - t0_ns) / 1e9
    # Within the window: before it (the realtime warm-up) the controller holds the first
    # knot at rest, and the sun's rate starts at the window's start (the graph's warm-up
    # convention, docs/graph.md), not a transition of the supervisor.
    ok = np.all(np.isfinite(q), axis=1) & (t >= 0.0)
    if missing_ticks:
        ok[1:] &= np.abs(np.diff(t) - DT) < 1e-9     # a gap ends a run (the tick after it
        ok[:-1] &= np.abs(np.diff(t) - DT) < 1e-9    # starts none)
    runs = np.flatnonzero(np.diff(np.concatenate([[0], ok.astype(int), [0]])))
    worst = np.zeros(3)
    for a, b in zip(runs[::2], runs[1::2]):
        seg = q[a:b]
        if len(seg) < 4:
            continue
        assert np.allclose(np.diff(t[a:b]), DT, atol=1e-9), 'ticks missing in a run'
        d1 = np.abs(np.diff(seg, axis=0)).max()
        d2 = np.abs(np.diff(seg, 2, axis=0)).max()
        d3 = np.abs(np.diff(seg, 3, axis=0)).max()
        worst = np.maximum(worst, [d1 / DT, d2 / DT ** 2, d3 / DT ** 3])
        # Soft limits; a run that starts outside them (out of FAULT: the mount fell under
        # the safe command, zero torque) may not go further out than its start.
        low = np.minimum([0.0, -0.1], seg[0])
        high = np.maximum([2 * math.pi, math.pi / 2 + 0.05], seg[0])
        assert np.all(seg >= low - 1e-9) and np.all(seg <= high + 1e-9), (t[a], seg[0])
    # A step of 1e-3 rad/s in q*' gives d2 / dt^2 = 1 rad/s^2, one of 0.01 rad/s^2 in q*''
    # gives d3 / dt^3 = 10 rad/s^3: far above the bounds below.
    assert worst[0] <= RATE * 1.01, worst
    assert worst[1] <= RATE * 1.05, worst
    assert worst[2] <= 3.0, worst
    return worst


def check_safe_in_fault(states, modes, t0_ns):
    """
    From the first tick after FAULT was published until the reset: the safe command.

    Ticks are ordered by the wall time the controller published them: in lockstep the
    supervisor sees a stalled plant only on the wall clock, while sim time stands still.
    Returns the number of ticks between the FAULT message and the first safe command.
    """
    t = (states['t_ns'] - t0_ns) / 1e9
    late = []
    for i, m in enumerate(modes):
        if m.mode_name != 'FAULT':
            continue
        end = stamp_s(modes[i + 1], t0_ns) if i + 1 < len(modes) else t[-1]
        after = np.flatnonzero((states['publish_ns'] > m.publish_ns) & (t <= end))
        assert after.size, m.cause
        safe = (states['effort'][after] == 0.0).all(axis=1) & states['fault'][after]
        first = int(np.argmax(safe))
        assert safe[first] and np.all(safe[first:]), m.cause
        late.append(first)
    return late


def check_recovery(states, modes, t0_ns, until_s):
    """After each return to TRACK the error is inside the band once the bridge ended."""
    t = (states['t_ns'] - t0_ns) / 1e9
    worst = []
    for i, m in enumerate(modes):
        if m.mode_name != 'TRACK' or m.cause == 'start':
            continue
        end = m.bridge_end_s - t0_ns / 1e9
        stop = stamp_s(modes[i + 1], t0_ns) if i + 1 < len(modes) else until_s
        # Until the next transition, or a fault of the controller's (it flags it before
        # the supervisor's FAULT).
        window = (t >= end + SETTLE_AFTER_S) & (t < stop)
        faulty = np.flatnonzero(window & states['fault'])
        if faulty.size:
            window &= t < t[faulty[0]]
        if not window.any():
            continue
        e = np.degrees(np.abs(states['e'][window])).max()
        worst.append((round(end, 3), round(float(e), 3)))
        assert e < BAND_DEG, (m.cause, e)
    return worst


@pytest.mark.parametrize('run', [
    pytest.param(run, marks=[pytest.mark.solo] if run[0] != 'ladrc' else [])
    for run in sc.LOCKSTEP_DAYS], ids=lambda r: '-'.join(r))
def test_scripted_day_in_lockstep(ros_env, rclpy_context, tmp_path, run):
    phases = [(3.0, 1.0), (17.0, 2.0), (2.0, 50.0)]
    duration_s = DAY_S
    speeds = sc.gust_series(phases)
    bag = str(tmp_path / 'bag')
    process = sc.start_graph(ros_env, bag, 'lockstep', duration_s, run=run)
    operator = sc.Operator(rclpy_context, True)
    events = [
        (3.0, 'manual_while_stowed', sc.after_mode('STOW', 1, lambda op: op.call(
            'set_mode', sc.set_mode('MANUAL')))),
        # The supervisor itself paused for more than half the lockstep /joint_states
        # timeout (a loaded machine): no FAULT, the plant kept publishing (measured in CI: a
        # 2.2 s pause of the supervisor's callbacks was taken for a stale plant, with the
        # timeout then 2 s). Not longer: a subscriber of the lockstep loop stopped for 5.5 s
        # left the plant blocked in its publication for 60 s after it resumed.
        (10.5, 'supervisor_pause', lambda op: (sc.stall(
            process, 0.6 * LOCKSTEP_STALE_S, 'solartrack_supervisor.nodes.supervisor', op),
            op.spin(0.5))),
        (13.5, 'goto', sc.after_mode('TRACK', 2, lambda op: op.call(
            'goto', sc.goto(3.0, 1.1)))),
        (16.0, 'jog', lambda op: op.call('goto', sc.jog((0.03, 0.02), 1.0))),
        (18.5, 'track', lambda op: op.call('set_mode', sc.set_mode('TRACK'))),
        # Each fault once the previous return to TRACK had its SETTLE_AFTER_S and a little
        # more, so that every recovery is checked.
        (24.0, 'stall', sc.after_settled(3, SETTLE_AFTER_S + 0.5, sc.stall_and_reset(
            process, 'solartrack_sim.nodes.plant', LOCKSTEP_STALE_S + 0.6))),
        (30.0, 'controller_fault', sc.after_settled(4, SETTLE_AFTER_S + 0.5,
                                                    sc.controller_fault_frozen(process))),
    ]
    replies, t0_ns = sc.run_day(operator, process, events, speeds, duration_s)
    assert not replies['manual_while_stowed'].accepted
    assert 'wind' in replies['manual_while_stowed'].message
    for name in ('goto', 'jog', 'track'):
        assert replies[name].accepted, (name, replies[name])
    assert replies['controller_fault'][2].success, replies['controller_fault']
    assert replies['stall'].success, replies['stall']
    # The plant's end is a stale /joint_states too: that FAULT comes after the window.
    modes = [m for m in modes_of(bag) if stamp_s(m, t0_ns) < duration_s - 0.5]
    names = [m.mode_name for m in modes]
    assert names == ['TRACK', 'STOW', 'TRACK', 'MANUAL', 'MANUAL', 'TRACK', 'FAULT', 'TRACK',
                     'FAULT', 'TRACK'], [(m.mode_name, m.cause) for m in modes]
    stall_fault, controller_fault = modes[6], modes[8]
    expected = sc.expected_wind_events(speeds, sc.SUPERVISOR['supervisor.tick_s'])
    assert [e[0] for e in expected[:2]] == ['STOW', 'TRACK']
    got = [round(stamp_s(m, t0_ns), 3) for m in modes[1:3]]
    for t_got, (name, t_expected) in zip(got, expected[:2]):
        assert abs(t_got - t_expected) <= 0.1, (name, t_expected, t_got)
    assert 'gust' in modes[1].cause and modes[2].cause.startswith('wind released')
    assert 'stale /joint_states' in stall_fault.fault_cause
    log = open(bag + '.run/logs/supervisor.log').read()
    assert 'this node ran no callback for' in log, 'the supervisor did not pause'
    assert 'out of range' in controller_fault.fault_cause, controller_fault.fault_cause
    states = states_of(bag)
    worst = check_reference(states, t0_ns)
    late = check_safe_in_fault(states, modes, t0_ns)
    assert len(late) == 2 and max(late) <= 1, late
    # The controller's first faulty state (its measurement out of the narrowed range) to the
    # FAULT transition: the supervisor latches it the moment it takes that state. On the
    # wall clock that is the middleware's delivery and the supervisor's 10 ms batches; in
    # sim time the lockstep graph does not wait for the supervisor, so it may be further.
    t = (states['t_ns'] - t0_ns) / 1e9
    first = np.flatnonzero(states['fault_code'] == ControllerState.FAULT_OUT_OF_RANGE)[0]
    lag_wall = (controller_fault.publish_ns - states['publish_ns'][first]) / 1e9
    lag_sim = stamp_s(controller_fault, t0_ns) - t[first]
    assert lag_wall <= WALL_LAG_S and lag_sim <= WALL_LAG_S, (lag_wall, lag_sim)
    until = np.flatnonzero(t >= stamp_s(modes[9], t0_ns))[0]
    assert np.all(states['effort'][first:until] == 0.0)
    # After every return to TRACK (the wind release, the operator's TRACK, both resets)
    # the error is back in the band once the bridge ended.
    recovery = check_recovery(states, modes, t0_ns, duration_s)
    assert len(recovery) == 4, recovery
    log = open(bag + '.run/logs/supervisor.log').read()
    for m in modes[1:]:
        assert m.cause in log
    print(f'ticks from FAULT to the safe command {late}; '
          f'wind expected {[(n, round(x, 3)) for n, x in expected[:2]]}, got {got}; '
          f'fault lag {lag_wall * 1e3:.1f} ms wall, {lag_sim * 1e3:.1f} ms sim; '
          f'reference max |d1|, |d2|, |d3| / dt^k {worst.round(4)}; '
          f'recovery (bridge end s, max error deg) {recovery}')


def test_night_stow_at_sunset_in_lockstep(ros_env, tmp_path):
    """
    At sunset the supervisor stows (cause: night) at the first tick after the crossing.

    The stow moves along a C2 bridge that ends at rest at the stow pose. The crossing is
    computed here from the table the sun reference builds (the supervisor sees only its knots).
    The window starts at 18:06:36 solar time, in the afternoon when the sun's azimuth (272 deg)
    is nearer -90 deg than 90 deg: the sun's azimuth branch follows the supervisor's stow
    azimuth (pi), inside its cable wrap [0, 2 pi], not the table's default (pi / 2), which
    would put q1* at -1.48 rad and hold the mount.
    """
    from solartrack_ephemeris.paper import paper_reference_table

    # Sunset at 18:06:41.2; the bridge to the stow pose, one quintic within 0.2 rad/s, lasts
    # 16 s.
    start_h, duration_s = 18.0 + 6.6 / 60.0, 24.0
    table = paper_reference_table('cooper', 'follow', start_h, start_h + 0.05,
                                  stow_azimuth_rad=math.pi)
    t = np.arange(0.0, duration_s, 1e-4)
    q = table.evaluate(t).q_rad
    crossing = t[np.flatnonzero(q[:, 1] < 0.0)[0]]
    assert 0.0 <= q[0, 0] <= 2 * math.pi and 3.0 < crossing < 8.0, (q[0], crossing)
    tick = sc.SUPERVISOR['supervisor.tick_s']
    expected = math.ceil(crossing / tick - 1e-9) * tick
    bag = str(tmp_path / 'bag')
    process = sc.start_graph(ros_env, bag, 'lockstep', duration_s, start='18:06.6')
    out, _ = process.communicate(timeout=180)
    assert process.returncode == 0, out
    t0_ns = first_trajectory_stamp_ns(bag)     # the sun's, passed through at the start
    modes = [m for m in modes_of(bag) if stamp_s(m, t0_ns) < duration_s - 0.5]
    names = [m.mode_name for m in modes]
    assert names == ['TRACK', 'STOW'], [(m.mode_name, m.cause) for m in modes]
    stow = modes[1]
    assert 'night' in stow.cause and list(stow.stow_causes) == ['night'], stow.cause
    got = stamp_s(stow, t0_ns)
    assert abs(got - expected) <= 1e-6 + 0.05, (got, expected, crossing)
    states = states_of(bag)
    worst = check_reference(states, t0_ns)
    end = stow.bridge_end_s - t0_ns / 1e9
    ts = (states['t_ns'] - t0_ns) / 1e9
    assert end < duration_s - 1.0, end
    rest = states['q_ref'][ts > end + 0.1]
    assert np.allclose(rest, [math.pi, math.pi / 2], atol=1e-9), rest[[0, -1]]
    print(f'sunset crossing {crossing:.4f} s, STOW at {got:.3f} s (expected {expected:.3f}); '
          f'bridge to the stow pose ends at {end:.2f} s; reference max |d1|, |d2|, |d3| / '
          f'dt^k {worst.round(4)}')


@pytest.mark.solo
def test_shortened_day_in_realtime(ros_env, rclpy_context, tmp_path):
    """The same scenario on the wall clock, shortened: no transition missed."""
    phases = [(3.0, 1.0), (17.0, 2.0), (2.0, 30.0)]
    duration_s = 21.0
    speeds = sc.gust_series(phases)
    bag = str(tmp_path / 'bag')
    process = sc.start_graph(ros_env, bag, 'realtime', duration_s)
    operator = sc.Operator(rclpy_context, False)
    events = [
        (3.0, 'manual_while_stowed', sc.after_mode('STOW', 1, lambda op: op.call(
            'set_mode', sc.set_mode('MANUAL')))),
        (7.0, 'goto', sc.after_mode('TRACK', 2, lambda op: op.call(
            'goto', sc.goto(3.0, 1.1)))),
        (8.5, 'jog', lambda op: op.call('goto', sc.jog((0.03, 0.02), 1.0))),
        (10.0, 'track', lambda op: op.call('set_mode', sc.set_mode('TRACK'))),
        (12.5, 'stop', lambda op: op.call('set_mode', sc.set_mode('FAULT'))),
        (13.0, 'reset', lambda op: op.call('reset', sc.Trigger.Request())),
        (15.0, 'stall', sc.stall_and_reset(process, 'solartrack_sim.nodes.plant', 1.2)),
        (18.0, 'controller_fault', sc.controller_fault_and_reset),
    ]
    replies, t0_ns = sc.run_day(operator, process, events, speeds, duration_s)
    assert not replies['manual_while_stowed'].accepted
    for name in ('goto', 'jog', 'track', 'stop'):
        assert replies[name].accepted, (name, replies[name])
    assert replies['reset'].success, replies['reset']
    assert replies['stall'].success, replies['stall']
    assert replies['controller_fault'][2].success, replies['controller_fault']
    modes = [m for m in modes_of(bag) if stamp_s(m, t0_ns) < duration_s - 0.3]
    names = [m.mode_name for m in modes]
    assert names == ['TRACK', 'STOW', 'TRACK', 'MANUAL', 'MANUAL', 'TRACK', 'FAULT', 'TRACK',
                     'FAULT', 'TRACK', 'FAULT', 'TRACK'], [(m.mode_name, m.cause) for m in modes]
    assert 'jog' in modes[4].cause, modes[4].cause
    assert 'operator stop' in modes[6].fault_cause
    assert 'stale' in modes[8].fault_cause, modes[8].fault_cause
    assert 'out of range' in modes[10].fault_cause, modes[10].fault_cause
    expected = sc.expected_wind_events(speeds, sc.SUPERVISOR['supervisor.tick_s'])
    got = [round(stamp_s(m, t0_ns), 3) for m in modes[1:3]]
    # On the wall clock the supervisor's ticks fall where its timer fires: within a tick
    # or two of the lockstep times.
    for t_got, (name, t_expected) in zip(got, expected[:2]):
        assert abs(t_got - t_expected) <= 0.1, (name, t_expected, t_got)
    states = states_of(bag)
    worst = check_reference(states, t0_ns, missing_ticks=True)
    late = check_safe_in_fault(states, modes, t0_ns)
    assert len(late) == 3 and max(late) <= 1, late
    first = np.flatnonzero(states['fault_code'] == ControllerState.FAULT_OUT_OF_RANGE)[0]
    lag_wall = (modes[10].publish_ns - states['publish_ns'][first]) / 1e9
    assert lag_wall <= WALL_LAG_S, lag_wall
    print(f'realtime: controller fault to FAULT {lag_wall * 1e3:.1f} ms; wind expected '
          f'{[(n, round(x, 3)) for n, x in expected[:2]]}, got {got}; '
          f'ticks from FAULT to the safe command {late}; reference max |d1|, |d2|, |d3| / '
          f'dt^k {worst.round(4)}')
