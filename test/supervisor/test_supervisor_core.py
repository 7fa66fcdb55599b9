"""
The supervisor's core (solartrack_supervisor.core, solartrack_supervisor.shaping), no ROS.

Reference values come from outside the code under test: the wind stow and release ticks
from running means computed here with numpy's cumulative sums over a gust series of the
plant's wind model; continuity from evaluating the reference a tenth of a microsecond on
either side of every segment boundary; rates from finite differences; goto and jog end poses
and the cable-wrap turn computed by hand.
"""

import math
import re
import subprocess
import sys

import numpy as np
import pytest
from solartrack_msgs.msg import ControllerState
from solartrack_sim import wind as sw
from solartrack_supervisor import core as sv
from solartrack_supervisor import shaping
from sup_harness import synthetic_sun

CFG = {'tick_s': 0.1, 'wind_gust_window_s': 3.0, 'wind_mean_window_s': 30.0,
       'wind_stow_gust_m_s': 15.0, 'wind_stow_mean_m_s': 12.0, 'wind_release_mean_m_s': 8.0,
       'wind_release_dwell_s': 20.0, 'night_stow': False}


def config(**overrides):
    return sv.SupervisorConfig(**dict(CFG, **overrides))


#: ControllerState's FAULT_* codes, from the generated message class (not the core's table).
NAN, OUT_OF_RANGE, STALE, NO_MEASUREMENT, EXPIRED, NO_REFERENCE, KERNEL = (
    ControllerState.FAULT_NAN_MEASUREMENT, ControllerState.FAULT_OUT_OF_RANGE,
    ControllerState.FAULT_STALE_MEASUREMENT, ControllerState.FAULT_NO_MEASUREMENT,
    ControllerState.FAULT_REFERENCE_EXPIRED, ControllerState.FAULT_NO_REFERENCE,
    ControllerState.FAULT_KERNEL)


def inputs(t_s, sun, wind=2.0, js_age=0.001, code=0, q=(1.8, 0.6), devices=()):
    return sv.Inputs(t_s=t_s, wind_m_s=wind, wind_age_s=0.05, joint_states_age_s=js_age,
                     q_meas_rad=q, controller_fault_code=code, sun=sun, device_faults=devices)


def reference(plan, t_s, sun):
    return shaping.evaluate(plan, t_s, sun)


def assert_c2_and_limits(cfg, plan, sun, t_from, t_to):
    """No step in q*, q*', q*'' at any boundary; rates, accelerations, positions in limits."""
    eps = 1e-7
    boundaries = [s.t0_s for s in plan.segments if t_from <= s.t0_s <= t_to]
    for t in boundaries:
        left, right = reference(plan, t - eps, sun), reference(plan, t + eps, sun)
        if left is None or right is None:
            continue        # into or out of FAULT: no reference on one side
        jump = np.abs(right - left)
        assert np.all(jump[:, 0] < 1e-7), (t, jump)
        assert np.all(jump[:, 1] < 1e-6), (t, jump)
        assert np.all(jump[:, 2] < 1e-5), (t, jump)
    dt = 1e-3
    times = np.arange(t_from, t_to, dt)
    states = [reference(plan, t, sun) for t in times]
    keep = [i for i, s in enumerate(states) if s is not None]
    if len(keep) < 3:
        return
    x = np.array([states[i] for i in keep])
    assert np.all(np.abs(x[:, :, 1]) <= np.array(cfg.rate_limit_rad_s) + 1e-9)
    assert np.all(np.abs(x[:, :, 2]) <= np.array(cfg.accel_limit_rad_s2) + 1e-9)
    assert np.all(x[:, :, 0] >= np.array(cfg.q_min_rad) - 1e-9)
    assert np.all(x[:, :, 0] <= np.array(cfg.q_max_rad) + 1e-9)
    # The reported rate is the derivative of the reported position (finite differences).
    contiguous = np.diff(np.array(keep)) == 1
    fd = (x[2:, :, 0] - x[:-2, :, 0]) / (2 * dt)
    ok = contiguous[1:] & contiguous[:-1]
    assert np.allclose(fd[ok], x[1:-1, :, 1][ok], atol=1e-6)
    fd2 = (x[2:, :, 1] - x[:-2, :, 1]) / (2 * dt)
    assert np.allclose(fd2[ok], x[1:-1, :, 2][ok], atol=2e-4)


def run(cfg, state, sun, t0, t1, **kw):
    """Step from t0 to t1; return (state, [transitions], {t: reference})."""
    changes = []
    n = int(round((t1 - t0) / cfg.tick_s))
    for k in range(n):
        t = t0 + k * cfg.tick_s
        state, out = sv.step(cfg, state, inputs(t, sun, **kw), cfg.tick_s)
        changes.extend(out.transitions)
    return state, changes


# ------------------------------------------------------------------ configuration
@pytest.mark.parametrize('field, value, text, shown', [
    ('tick_s', 0.0, 'tick_s', '0.0'),
    ('wind_release_mean_m_s', 15.0, 'wind_release_mean_m_s', '15.0'),
    ('wind_stow_gust_m_s', math.nan, 'wind_stow_gust_m_s', 'nan'),
    ('q_max_rad', (0.0, 1.0), 'q_max_rad[0]', 'got 0.0'),
    ('rate_limit_rad_s', (0.1,), 'rate_limit_rad_s', '(0.1,)'),
    ('stow_elevation_rad', 2.0, 'stow_elevation_rad', '2.0'),
    ('night_stow', 1, 'night_stow', '1'),
    ('knot_step_s', -1.0, 'knot_step_s', '-1.0'),
])
def test_bad_configuration_names_field_and_value(field, value, text, shown):
    with pytest.raises(ValueError, match=re.escape(text)) as info:
        config(**{field: value})
    assert shown in str(info.value)


def test_step_refuses_another_period():
    cfg = config()
    state = sv.initial_state(cfg, 0.0)
    with pytest.raises(sv.SupervisorError, match='dt_s'):
        sv.step(cfg, state, inputs(0.0, synthetic_sun()), 0.2)


def test_core_imports_no_ros():
    code = ('import sys, solartrack_supervisor.core, solartrack_supervisor.shaping; '
            'bad = [m for m in sys.modules if m.startswith(("rclpy", "solartrack_msgs", '
            '"std_msgs", "trajectory_msgs"))]; print(bad); sys.exit(1 if bad else 0)')
    result = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                            timeout=60)
    assert result.returncode == 0, result.stdout + result.stderr


# ------------------------------------------------------------------ wind stow
def gust_series(cfg, phases, seed=3):
    """Speeds per tick from the plant's wind model, phase by phase (mean m/s, seconds)."""
    rng = np.random.default_rng(seed)
    w = np.zeros(sw.N_STATE)
    speeds = []
    for mean, seconds in phases:
        wc = sw.WindConfig(mean_speed_m_s=mean)
        for _ in range(int(round(seconds / cfg.tick_s))):
            w, out = sw.step(wc, w, rng.standard_normal(2), (1.0, 0.5), cfg.tick_s)
            speeds.append(out.speed_m_s)
    return np.array(speeds)


def expected_stow_release(cfg, speeds):
    """Tick indices of stow and release, from running means computed here."""
    c = np.concatenate([[0.0], np.cumsum(speeds)])
    k = np.arange(1, speeds.size + 1)
    ng, nm = cfg.gust_samples, cfg.mean_samples
    gust = (c[k] - c[np.maximum(k - ng, 0)]) / np.minimum(k, ng)
    mean = (c[k] - c[np.maximum(k - nm, 0)]) / np.minimum(k, nm)
    events = []
    stowed, calm = False, 0
    need = int(round(cfg.wind_release_dwell_s / cfg.tick_s))
    for i in range(speeds.size):
        if not stowed and (gust[i] >= cfg.wind_stow_gust_m_s
                           or mean[i] >= cfg.wind_stow_mean_m_s):
            stowed, calm = True, 0
            events.append(('stow', i))
        elif stowed:
            calm = calm + 1 if (mean[i] < cfg.wind_release_mean_m_s
                                and gust[i] < cfg.wind_stow_gust_m_s) else 0
            if calm >= need:
                stowed = False
                events.append(('release', i))
    return events


def test_wind_gusts_stow_and_release_at_the_running_means_ticks():
    cfg = config()
    sun = synthetic_sun()
    speeds = gust_series(cfg, [(4.0, 60.0), (14.0, 40.0), (3.0, 120.0)])
    expected = expected_stow_release(cfg, speeds)
    assert [e[0] for e in expected] == ['stow', 'release'], expected
    state = sv.initial_state(cfg, 100.0)
    got = []
    plans = []
    for i, v in enumerate(speeds):
        t = 100.0 + i * cfg.tick_s
        state, out = sv.step(cfg, state, inputs(t, sun, wind=v), cfg.tick_s)
        for change in out.transitions:
            got.append((change, i))
            plans.append(state.plan)
    modes = [(sv.MODE_NAMES[c.mode], i) for c, i in got]
    assert modes == [('STOW', expected[0][1]), ('TRACK', expected[1][1])]
    assert 'gust' in got[0][0].cause or 'mean' in got[0][0].cause
    assert got[1][0].cause.startswith('wind released')
    for plan, (change, _) in zip(plans, got):
        assert_c2_and_limits(cfg, plan, sun, change.t_s, change.t_s + 60.0)
    # After the release the reference is on the sun again once the bridge ended.
    end = state.plan.settled_s
    assert np.allclose(reference(state.plan, end + 1.0, sun), sun.state(end + 1.0))


def test_stow_reaches_the_stow_pose_and_rests_there():
    cfg = config()
    sun = synthetic_sun()
    state = sv.initial_state(cfg, 10.0)
    state, changes = run(cfg, state, sun, 10.0, 12.0, wind=20.0)
    assert [sv.MODE_NAMES[c.mode] for c in changes] == ['STOW']
    end = state.plan.settled_s
    at = reference(state.plan, end, sun)
    assert np.allclose(at[:, 0], [cfg.stow_azimuth_rad, cfg.stow_elevation_rad])
    assert np.allclose(at[:, 1:], 0.0)
    assert_c2_and_limits(cfg, state.plan, sun, 10.0, end + 1.0)
    # The bridge starts on the lattice at least lead_s after the decision.
    bridge = [s for s in state.plan.segments if s.kind == 'poly'][0]
    assert bridge.t0_s >= changes[0].t_s + cfg.lead_s - 1e-9
    assert abs(bridge.t0_s / cfg.knot_step_s - round(bridge.t0_s / cfg.knot_step_s)) < 1e-6


# ------------------------------------------------------------------ operator
def test_manual_refused_while_wind_stowed_names_the_wind():
    cfg = config()
    sun = synthetic_sun()
    state = sv.initial_state(cfg, 0.0)
    state, _ = run(cfg, state, sun, 0.0, 1.0, wind=20.0)
    for what in (('set_mode', 'MANUAL'), ('goto', 2.0, 0.5, False), ('jog', (0.01, 0.0), 1.0),
                 ('set_mode', 'TRACK')):
        new, reply, _ = sv.request(cfg, state, what, inputs(1.0, sun, wind=20.0))
        assert not reply.accepted and 'wind' in reply.message, (what, reply)
        assert new.mode == sv.STOW


def test_goto_picks_the_turn_inside_the_cable_wrap():
    # Hand-computed: compass 0.1 rad from the joint at 6.0 rad. With limits [0, 2 pi] only
    # 0.1 is inside (6.383 is not); with [-pi, 3 pi] 6.383 is nearer.
    assert shaping.nearest_turn(0.1, 6.0, 0.0, 2 * math.pi) == pytest.approx(0.1)
    assert shaping.nearest_turn(0.1, 6.0, -math.pi, 3 * math.pi) == pytest.approx(
        0.1 + 2 * math.pi)
    assert shaping.nearest_turn(-0.5, 0.0, -math.pi, math.pi) == pytest.approx(-0.5)
    assert shaping.nearest_turn(3.5, 0.0, -1.0, 1.0) is None


def test_goto_arrives_at_rest_and_refuses_outside_limits():
    cfg = config()
    sun = synthetic_sun()
    state = sv.initial_state(cfg, 50.0)
    state, reply, out = sv.request(cfg, state, ('goto', 2.4, 0.9, False), inputs(50.0, sun))
    assert reply.accepted, reply
    assert out.mode == sv.MANUAL
    end = state.plan.settled_s
    assert reply.arrival_s == pytest.approx(end)
    at = reference(state.plan, end + 5.0, sun)
    assert np.allclose(at, [[2.4, 0, 0], [0.9, 0, 0]])
    assert_c2_and_limits(cfg, state.plan, sun, 50.0, end + 1.0)
    _, reply, _ = sv.request(cfg, state, ('goto', 2.4, 1.7, False), inputs(51.0, sun))
    assert not reply.accepted and 'soft limits' in reply.message


def test_jog_moves_by_the_hand_computed_distance_and_stops_at_a_limit():
    cfg = config()
    sun = synthetic_sun()
    state = sv.initial_state(cfg, 0.0)
    state, reply, _ = sv.request(cfg, state, ('goto', 2.0, 0.5, False), inputs(0.0, sun))
    t = state.plan.settled_s + 1.0
    state, reply, out = sv.request(cfg, state, ('jog', (0.05, -0.02), 10.0), inputs(t, sun))
    assert reply.accepted, reply
    polys = [s for s in state.plan.segments if s.kind == 'poly' and s.t0_s > t]
    ramp, cruise, stop = polys
    # From rest: ramp ends at q0 + r D_ramp / 2, the cruise adds r T, the stop r D_stop / 2.
    r = np.array([0.05, -0.02])
    expected = np.array([2.0, 0.5]) + r * (ramp.h_s / 2 + cruise.h_s + stop.h_s / 2)
    assert cruise.h_s == pytest.approx(10.0)
    final = reference(state.plan, stop.t1_s + 1.0, sun)
    assert np.allclose(final[:, 0], expected, atol=1e-12)
    assert np.allclose(final[:, 1:], 0.0)
    assert_c2_and_limits(cfg, state.plan, sun, t, stop.t1_s + 1.0)
    # A long jog down stops inside the elevation's soft limit.
    t2 = stop.t1_s + 2.0
    state, reply, _ = sv.request(cfg, state, ('jog', (0.0, -0.08), 60.0), inputs(t2, sun))
    assert reply.accepted and 'soft limit' in reply.message, reply
    final = reference(state.plan, state.plan.settled_s + 1.0, sun)
    assert cfg.q_min_rad[1] <= final[1, 0] < cfg.q_min_rad[1] + 0.01
    assert_c2_and_limits(cfg, state.plan, sun, t2, state.plan.settled_s + 1.0)
    _, reply, _ = sv.request(cfg, state, ('jog', (0.2, 0.0), 1.0), inputs(t2 + 1, sun))
    assert not reply.accepted and 'rate limits' in reply.message


def test_hold_comes_to_rest_without_reversing():
    cfg = config()
    sun = synthetic_sun()
    state = sv.initial_state(cfg, 0.0)
    state, _, _ = sv.request(cfg, state, ('jog', (0.05, 0.0), 30.0), inputs(0.0, sun))
    state, reply, out = sv.request(cfg, state, ('set_mode', 'HOLD'), inputs(10.0, sun))
    assert reply.accepted and out.mode == sv.HOLD
    times = np.arange(10.0, state.plan.settled_s + 1.0, 0.01)
    rates = np.array([reference(state.plan, t, sun)[0, 1] for t in times])
    assert np.all(rates >= -1e-12) and rates[-1] == pytest.approx(0.0, abs=1e-12)
    assert_c2_and_limits(cfg, state.plan, sun, 10.0, state.plan.settled_s + 1.0)


# ------------------------------------------------------------------ faults
def test_stale_joint_states_fault_in_the_same_tick_and_reset_returns_to_track():
    cfg = config()
    sun = synthetic_sun()
    state = sv.initial_state(cfg, 0.0)
    state, _ = run(cfg, state, sun, 0.0, 1.0)
    state, out = sv.step(cfg, state, inputs(1.0, sun, js_age=0.6), cfg.tick_s)
    assert out.mode == sv.FAULT and out.reference is None
    assert 'stale /joint_states' in out.transitions[0].cause
    # Only a reset leaves FAULT; it is refused while the cause persists.
    _, reply, _ = sv.request(cfg, state, ('set_mode', 'TRACK'), inputs(1.1, sun, js_age=0.7))
    assert not reply.accepted and 'reset' in reply.message
    _, reply, _ = sv.request(cfg, state, ('reset',), inputs(1.1, sun, js_age=0.7))
    assert not reply.accepted and 'stale' in reply.message
    state, out = sv.step(cfg, state, inputs(1.1, sun, js_age=0.001), cfg.tick_s)
    assert out.mode == sv.FAULT        # latched although the measurements are back
    q = (1.75, 0.55)
    state, reply, out = sv.request(cfg, state, ('reset',), inputs(1.2, sun, q=q))
    assert reply.accepted and out.mode == sv.TRACK, reply
    # The new reference starts at rest at the measured pose and ends on the sun.
    start = [s for s in state.plan.segments if s.kind == 'hold'][-1]
    assert np.allclose(start.coeffs, q)
    end = state.plan.settled_s
    assert np.allclose(reference(state.plan, end + 0.5, sun), sun.state(end + 0.5))
    assert_c2_and_limits(cfg, state.plan, sun, 1.3, end + 1.0)


@pytest.mark.parametrize('code, words', [(NAN, 'NaN measurement'),
                                         (OUT_OF_RANGE, 'out of range'),
                                         (ControllerState.FAULT_MALFORMED_MEASUREMENT,
                                          'malformed'),
                                         (KERNEL, 'kernel')])
def test_a_measurement_fault_of_the_controller_latches_fault_in_its_tick(code, words):
    cfg = config()
    sun = synthetic_sun()
    state = sv.initial_state(cfg, 0.0)
    state, out = sv.step(cfg, state, inputs(0.0, sun), cfg.tick_s)
    assert out.mode == sv.TRACK
    # Seen between ticks (the node's watch on the controller's state): FAULT at once.
    state, out = sv.watch(cfg, state, inputs(0.03, sun, code=code))
    assert out.mode == sv.FAULT and out.reference is None
    assert out.transitions[0].t_s == 0.03 and words in out.transitions[0].cause
    # The reset is refused while the controller still reports it, accepted once it does not
    # (its reference expired in FAULT: not a fault of the mount).
    _, reply, _ = sv.request(cfg, state, ('reset',), inputs(0.1, sun, code=code))
    assert not reply.accepted and words in reply.message, reply
    state, reply, out = sv.request(cfg, state, ('reset',), inputs(0.2, sun, code=EXPIRED))
    assert reply.accepted and out.mode == sv.TRACK
    # After the reset the reference is on its way: missing or expired, never a FAULT.
    for k, c in enumerate([NO_REFERENCE, EXPIRED, EXPIRED, 0]):
        state, out = sv.step(cfg, state, inputs(0.3 + 0.1 * k, sun, code=c), cfg.tick_s)
        assert out.mode == sv.TRACK, c


def test_the_reference_faults_of_the_controller_never_latch_fault():
    cfg = config()
    sun = synthetic_sun()
    state = sv.initial_state(cfg, 0.0)
    for k in range(50):
        state, out = sv.step(cfg, state, inputs(0.1 * k, sun, code=(NO_REFERENCE, EXPIRED)[k % 2]),
                             cfg.tick_s)
        assert out.mode == sv.TRACK


def test_a_device_fault_latches_fault_until_it_clears():
    cfg = config()
    sun = synthetic_sun()
    state = sv.initial_state(cfg, 0.0)
    text = 'stm32_bridge: link: the back-EMF says a joint moves but its count stands still'
    state, out = sv.watch(cfg, state, inputs(0.05, sun, devices=(text,)))
    assert out.mode == sv.FAULT and out.transitions[0].cause == f'fault: {text}'
    _, reply, _ = sv.request(cfg, state, ('reset',), inputs(0.2, sun, devices=(text,)))
    assert not reply.accepted and 'still reported' in reply.message and text in reply.message
    state, out = sv.step(cfg, state, inputs(0.3, sun), cfg.tick_s)
    assert out.mode == sv.FAULT          # latched although the bridge's status is clear
    state, reply, out = sv.request(cfg, state, ('reset',), inputs(0.4, sun))
    assert reply.accepted and out.mode == sv.TRACK


def test_operator_stop_and_night_stow():
    cfg = config(night_stow=True, night_elevation_rad=0.0)
    sun = synthetic_sun(q0=(1.8, -0.01))     # the elevation rises through 0 at about 90 s
    state = sv.initial_state(cfg, 0.0)
    state, out = sv.step(cfg, state, inputs(0.0, sun), cfg.tick_s)
    assert out.mode == sv.STOW and 'night' in out.transitions[0].cause
    t_up = next(t for t in np.arange(0.0, 2000.0, 0.1) if sun.state(t)[1, 0] >= 0.0)
    state, changes = run(cfg, state, sun, 0.1, t_up + 1.0)
    assert [sv.MODE_NAMES[c.mode] for c in changes] == ['TRACK']
    assert changes[0].t_s == pytest.approx(t_up, abs=cfg.tick_s + 1e-9)
    state, reply, out = sv.request(cfg, state, ('set_mode', 'FAULT'), inputs(t_up + 1, sun))
    assert reply.accepted and out.mode == sv.FAULT and out.reference is None


def test_a_stale_measurement_fault_must_last_controller_stale_s():
    cfg = config(controller_stale_s=0.25)
    sun = synthetic_sun()
    state = sv.initial_state(cfg, 0.0)
    # Stale at 0.0 and 0.1, good at 0.2: no FAULT; stale (or none) again from 0.3: FAULT at
    # 0.6 (0.25 s after 0.3, on the 0.1 s ticks), not earlier. No measurement at all (the
    # controller's watchdog) counts as stale.
    codes = [STALE, STALE, 0, STALE, NO_MEASUREMENT, STALE, NO_MEASUREMENT, STALE]
    modes = []
    for k, code in enumerate(codes):
        state, out = sv.step(cfg, state, inputs(k * 0.1, sun, code=code), cfg.tick_s)
        modes.append(out.mode)
    assert modes == [sv.TRACK] * 6 + [sv.FAULT] * 2
    assert 'for 0.300 s' in state.fault_cause and 'stale' in state.fault_cause


def test_track_holds_before_the_sun_reference_leaves_the_cable_wrap():
    # Azimuth 6.0 rad moving at 0.01 rad/s reaches the 2 pi limit after 28.3 s: inside the
    # 30 s look-ahead from the start, so TRACK comes to rest (HOLD) inside the limits.
    cfg = config()
    sun = synthetic_sun(q0=(6.0, 0.6), rate=(0.01, 0.0), wobble_rad=0.0)
    state = sv.initial_state(cfg, 0.0)
    state, out = sv.step(cfg, state, inputs(0.0, sun), cfg.tick_s)
    assert out.mode == sv.HOLD and 'soft limit' in out.transitions[0].cause
    rest = reference(state.plan, state.plan.settled_s + 1.0, sun)
    assert rest[0, 0] < 2 * math.pi and np.allclose(rest[:, 1:], 0.0)
    assert_c2_and_limits(cfg, state.plan, sun, 0.0, state.plan.settled_s + 1.0)
    # The operator's TRACK is refused with the reason while the sun is about to leave.
    _, reply, out = sv.request(cfg, state, ('set_mode', 'TRACK'), inputs(1.0, sun))
    assert not reply.accepted and 'soft joint limits' in reply.message
    assert out.mode == sv.HOLD


def test_a_late_decision_bridges_from_the_graphs_time_not_its_own():
    # A tick stepped late (the supervisor behind the graph): the stow is decided at t_s = 10
    # while the graph is at 15; the bridge starts lead_s after 15, on the lattice, so the
    # reference before it is the sun's and the controller never gets a bridge already begun.
    cfg = config()
    sun = synthetic_sun()
    state = sv.initial_state(cfg, 0.0)
    late = sv.Inputs(t_s=10.0, wind_m_s=2.0, wind_age_s=0.05, joint_states_age_s=0.001,
                     q_meas_rad=(1.8, 0.6), sun=sun, now_s=15.0)
    state, reply, out = sv.request(cfg, state, ('set_mode', 'STOW'), late)
    assert reply.accepted and out.transitions[0].t_s == 10.0
    bridge = [s for s in state.plan.segments if s.kind not in ('sun', 'hold', 'none')][0]
    assert bridge.t0_s == pytest.approx(15.0 + cfg.lead_s, abs=1e-9)
    for t in (10.0, 12.0, 15.49):
        assert np.allclose(reference(state.plan, t, sun), sun.state(t), atol=0, rtol=0)
    assert_c2_and_limits(cfg, state.plan, sun, 14.0, state.plan.settled_s + 1.0)
    # Without now_s (or with one earlier than t_s) the bridge starts lead_s after t_s.
    state = sv.initial_state(cfg, 0.0)
    state, _, _ = sv.request(cfg, state, ('set_mode', 'STOW'), late._replace(now_s=math.nan))
    bridge = [s for s in state.plan.segments if s.kind not in ('sun', 'hold', 'none')][0]
    assert bridge.t0_s == pytest.approx(10.0 + cfg.lead_s, abs=1e-9)
