"""
Check the offline engine against an independent tick-by-tick composition and its own log.

The reference loop below is written separately from ``run_chunk_kernel``: it calls each
package's Python-level wrapper (ephemeris ``evaluate``, encoder ``measure``, controller
``step``, actuator ``actuate``, Chen/wind/plant steps) in the order docs/sim.md prescribes, so
a wiring mistake in the jitted loop (wrong order, wrong slice, missed ZOH) shows up as a
trajectory mismatch.
"""

import math

import numpy as np
import pytest
from solartrack_cli.errors import ScenarioError
import solartrack_control as sctl
from solartrack_control import layout as cl
from solartrack_engine import engine as E
from solartrack_engine import metrics as mt
from solartrack_ephemeris import evaluate
from solartrack_sim import actuator, chen, encoder, plant, wind

SHORT = {'start_h': 10.0, 'end_h': 10.0 + 3.0 / 3600.0, 'log_rate_hz': None}


def _reference_loop(assembly, n_steps, enc_normals=None, wind_normals=None):
    """Step the closed loop with the packages' Python wrappers; return per-tick records."""
    sc = assembly.scenario
    dt = sc.dt_s
    plant_cfg = actuator.with_back_emf(assembly.plant_config, assembly.actuator_config)
    ref0 = evaluate(assembly.table, 0.0)
    x = np.array([ref0.q_rad[0], ref0.q_rad[1], 0.0, 0.0])
    # Bumpless start from the first tick's reading, its noise sample included.
    noise0 = enc_normals[0] if enc_normals is not None else (0.0, 0.0)
    q0 = encoder.measure(assembly.encoder_config, x[:2], noise0).q_rad
    ctl = sctl.init_state(assembly.controller_config, q0)
    z = (assembly.chen_config.initial() if assembly.chen_config is not None else None)
    w = np.zeros(2)
    rec = {'x': [], 'u': [], 'q_meas': [], 'tau': []}
    dt_ns = int(round(dt * 1e9))
    for k in range(n_steps):
        # Time is integer nanoseconds, as ROS stamps are; table time from the stamp.
        t = float(k * dt_ns) / 1e9
        ref = evaluate(assembly.table, t)
        noise = enc_normals[k] if enc_normals is not None else (0.0, 0.0)
        q_meas = encoder.measure(assembly.encoder_config, x[:2], noise).q_rad
        inputs = np.concatenate([q_meas, ref.q_rad, ref.qd_rad_s, ref.qdd_rad_s2])
        ctl, out = sctl.step(assembly.controller_config, ctl, inputs, dt)
        act = actuator.actuate(assembly.actuator_config, out.effort_nm, x[2:4])
        tau_wind = np.zeros(2)
        if assembly.wind_config is not None:
            wout = np.zeros(wind.N_OUT)
            wind.wind_torque_kernel(assembly.wind_config.params(), w, x[:2].copy(), wout)
            tau_wind = wout[0:2]
        eta = np.zeros(2)
        if z is not None:
            chen.chen_output_kernel(assembly.chen_config.params(), z, eta)
        rec['x'].append(x.copy())
        rec['u'].append(out.effort_nm)
        rec['q_meas'].append(q_meas)
        rec['tau'].append(act.tau_nm)
        new, _ = plant.step(plant_cfg, x, np.concatenate([act.tau_drive_nm + tau_wind, eta]), dt)
        x = new
        if z is not None:
            z, _ = chen.step(assembly.chen_config, z, dt)
        if assembly.wind_config is not None:
            w, _ = wind.step(assembly.wind_config, w, wind_normals[k], x[:2], dt)
    return {key: np.array(v) for key, v in rec.items()}


@pytest.mark.parametrize('controller,case', [
    ('aadrc', 'undisturbed'), ('assc', 'disturbed'), ('ladrc', 'disturbed'),
    ('pid', 'undisturbed'), ('aadrc', 'test_bed')])
def test_jitted_loop_matches_tick_by_tick_composition(controller, case):
    sc = E.Scenario(controller=controller, case=case, **SHORT)
    assembly = E.assemble(sc)
    n = 400
    wind_normals = None
    if case == 'test_bed':
        # The engine draws wind samples from Generator([seed, 2]); draw the same here.
        wind_normals = np.random.default_rng([sc.seed, 2]).standard_normal((sc.n_steps, 2))
    ref = _reference_loop(assembly, n, wind_normals=wind_normals)
    log = E.run(assembly).log[:n]
    np.testing.assert_allclose(log[:, E.L_X:E.L_X + 4], ref['x'], rtol=0, atol=1e-12)
    np.testing.assert_allclose(log[:, E.L_Q_MEAS:E.L_Q_MEAS + 2], ref['q_meas'], atol=0)
    np.testing.assert_allclose(log[:, E.L_CTRL + cl.OUT_EFFORT:E.L_CTRL + cl.OUT_EFFORT + 2],
                               ref['u'], rtol=0, atol=1e-12)
    np.testing.assert_allclose(log[:, E.L_ACT:E.L_ACT + 2], ref['tau'], rtol=0, atol=1e-12)
    # The loop really moved: the controller acted and the plant left its initial state.
    assert np.abs(ref['u']).max() > 1e-3
    assert np.abs(ref['x'][-1, 2:] - ref['x'][0, 2:]).max() > 0.0


def test_noise_stream_is_the_seeded_generator():
    sc = E.Scenario(controller='pid', case='undisturbed', noise_std_rad=math.radians(0.1),
                    **SHORT)
    assembly = E.assemble(sc)
    n = 300
    normals = np.random.default_rng([sc.seed, 1]).standard_normal((sc.n_steps, 2))
    ref = _reference_loop(assembly, n, enc_normals=normals)
    log = E.run(assembly).log[:n]
    np.testing.assert_array_equal(log[:, E.L_Q_MEAS:E.L_Q_MEAS + 2], ref['q_meas'])


def test_full_rate_metrics_equal_sums_over_the_full_log():
    sc = E.Scenario(controller='aadrc', case='disturbed', start_h=12.0,
                    end_h=12.0 + 20.0 / 3600.0, log_rate_hz=None, chunk_s=7.0)
    result = E.run(sc)
    log = result.log
    dt = sc.dt_s
    assert len(log) == sc.n_steps == result.steps
    e = log[:, E.L_X:E.L_X + 2] - log[:, E.L_REF:E.L_REF + 2]
    m = result.metrics
    np.testing.assert_allclose(m.error_rms_rad, np.sqrt((e ** 2).mean(axis=0)), rtol=1e-9)
    np.testing.assert_allclose(m.error_max_abs_rad, np.abs(e).max(axis=0), rtol=0)
    tau = log[:, E.L_ACT:E.L_ACT + 2]
    qd = log[:, E.L_X + 2:E.L_X + 4]
    np.testing.assert_allclose(m.control_effort_nm2_s, (tau ** 2).sum(axis=0) * dt, rtol=1e-9)
    np.testing.assert_allclose(m.mechanical_energy_j, np.abs(tau * qd).sum(axis=0) * dt,
                               rtol=1e-9)
    p = log[:, E.L_ACT + 8:E.L_ACT + 10]
    np.testing.assert_allclose(m.electrical_energy_j, p.sum(axis=0) * dt, rtol=1e-9)
    xhat = log[:, E.L_CTRL + cl.OUT_X_HAT:E.L_CTRL + cl.OUT_X_HAT + 4]
    d = log[:, E.L_X:E.L_X + 4] - xhat
    np.testing.assert_allclose(m.estimation_index, (d ** 2).sum() * dt, rtol=1e-9)
    # Great-circle angle by the dot product of unit vectors (an independent formula).

    def unit(az, el):
        return np.stack([np.cos(el) * np.sin(az), np.cos(el) * np.cos(az), np.sin(el)], -1)
    a = unit(log[:, E.L_X], log[:, E.L_X + 1])
    b = unit(log[:, E.L_REF], log[:, E.L_REF + 1])
    cross = np.linalg.norm(np.cross(a, b), axis=1)
    angle = np.arctan2(cross, (a * b).sum(axis=1))
    np.testing.assert_allclose(m.pointing_error_max_rad, angle.max(), rtol=1e-7)
    np.testing.assert_allclose(m.pointing_error_rms_rad, np.sqrt((angle ** 2).mean()), rtol=1e-6)
    # The accumulator column of each row is the running integral up to that row.
    running = mt.decode(log[:, E.L_ACC:E.L_ACC + mt.N_ACC])
    np.testing.assert_allclose(running.control_effort_nm2_s[-1], m.control_effort_nm2_s)
    assert np.all(np.diff(running.samples) == 1)


def test_decimated_log_takes_every_nth_sample_and_same_metrics():
    full = E.run(E.Scenario(controller='ladrc', case='undisturbed', start_h=9.0,
                            end_h=9.0 + 10.0 / 3600.0, log_rate_hz=None, chunk_s=3.3))
    dec = E.run(E.Scenario(controller='ladrc', case='undisturbed', start_h=9.0,
                           end_h=9.0 + 10.0 / 3600.0, log_rate_hz=10.0, chunk_s=3.3))
    # Every 100th tick, and the last tick so that the last row's metrics cover every sample.
    assert len(dec.log) == 101
    np.testing.assert_array_equal(dec.log[:, E.L_STEP], list(range(0, 10000, 100)) + [9999])
    np.testing.assert_array_equal(dec.log, full.log[list(range(0, 10000, 100)) + [9999]])
    assert dec.log[-1, E.L_ACC + mt.ACC_SAMPLES] == 10000
    np.testing.assert_array_equal(dec.acc, full.acc)


def test_same_seed_same_numbers_other_seed_other_numbers():
    kw = {'controller': 'aadrc', 'case': 'test_bed', 'start_h': 11.0,
          'end_h': 11.0 + 5.0 / 3600.0, 'log_rate_hz': 50.0,
          'noise_std_rad': math.radians(0.05)}
    a = E.run(E.Scenario(seed=3, **kw))
    b = E.run(E.Scenario(seed=3, **kw))
    c = E.run(E.Scenario(seed=4, **kw))
    np.testing.assert_array_equal(a.log, b.log)
    assert not np.array_equal(a.log[:, E.L_Q_MEAS:E.L_Q_MEAS + 2],
                              c.log[:, E.L_Q_MEAS:E.L_Q_MEAS + 2])


@pytest.mark.parametrize('field,value', [
    ('controller', 'mpc'), ('case', 'windy'), ('start_h', 25.0), ('end_h', 7.0),
    ('dt_s', 0.0), ('dt_s', float('nan')), ('seed', -1), ('log_rate_hz', 0.0),
    ('log_rate_hz', 5000.0), ('noise_std_rad', -1.0), ('sensor', 'laser'),
    ('algorithm', 'psa'), ('night', 'sleep')])
def test_bad_scenario_field_is_named(field, value):
    with pytest.raises(ScenarioError, match=field):
        E.Scenario(**{field: value})
    assert issubclass(ScenarioError, ValueError)


def test_plant_failure_is_an_error_not_garbage():
    sc = E.Scenario(controller='pid', case='undisturbed', **SHORT)
    assembly = E.assemble(sc)
    bad = dict(assembly.arrays)
    bad['plant_p'] = assembly.arrays['plant_p'].copy()
    bad['plant_p'][:] = np.nan
    with pytest.raises(E.EngineError, match='plant'):
        E.run(assembly._replace(arrays=bad))


def test_settled_metrics_integrate_from_settle_s_only():
    sc = E.Scenario(controller='pid', case='undisturbed', start_h=9.0,
                    end_h=9.0 + 12.0 / 3600.0, log_rate_hz=None, settle_s=8.0)
    result = E.run(sc)
    log = result.log
    t = log[:, E.L_STEP] * sc.dt_s
    late = t >= 8.0
    e = (log[:, E.L_X:E.L_X + 2] - log[:, E.L_REF:E.L_REF + 2])[late]
    ms = result.metrics_settled
    assert ms.samples == late.sum() == 4000
    np.testing.assert_allclose(ms.error_rms_rad, np.sqrt((e ** 2).mean(axis=0)), rtol=1e-9)
    np.testing.assert_allclose(ms.error_max_abs_rad, np.abs(e).max(axis=0), rtol=0)
    # The cold start's sag is in the whole-window maximum, not in the settled one.
    assert result.metrics.error_max_abs_rad[1] > 2.0 * ms.error_max_abs_rad[1]


def test_warmup_settles_the_loop_before_the_window():
    kw = {'controller': 'pid', 'case': 'undisturbed', 'start_h': 9.0,
          'end_h': 9.0 + 2.0 / 3600.0, 'log_rate_hz': None}
    cold = E.run(E.Scenario(**kw))
    warm = E.run(E.Scenario(warmup_s=120.0, **kw))
    # Cold: the window starts at rest on the reference; warm: after 2 min of closed loop on
    # the held reference, so the elevation is already held against gravity.
    np.testing.assert_array_equal(cold.log[0, E.L_X + 2:E.L_X + 4], 0.0)
    assert warm.metrics.error_max_abs_rad[1] < 0.2 * cold.metrics.error_max_abs_rad[1]
    assert warm.metrics.samples == cold.metrics.samples == 2000
    assert warm.log[0, E.L_STEP] == 0
