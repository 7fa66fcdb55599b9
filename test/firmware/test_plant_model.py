"""
Compare the QEMU build's C plant model (firmware/src/plant_model.c) with the Python kernels.

The C code is built for the host as libsolartrack_plant.so (-O2, no fused multiply-adds) and
called through ctypes with the very parameter arrays the Python configurations pack:
plant_step_kernel, actuator_kernel and encoder_kernel for random states and inputs, and the
board's period sequence (sample, setpoint -> torque in both drive modes, RK4 sub-steps)
against the same sequence composed from the Python kernels. Tolerance: 1e-12 relative
(observed: identical bits).
"""

import ctypes
import dataclasses
import math
import os

import numpy as np
import pytest
from solartrack_sim import actuator as sa
from solartrack_sim import cases
from solartrack_sim import encoder as se
from solartrack_sim import plant as sp
from solartrack_sim import tick as tk

RTOL = 1e-12
DOUBLE_P = ctypes.POINTER(ctypes.c_double)
INT16_P = ctypes.POINTER(ctypes.c_int16)
UINT8_P = ctypes.POINTER(ctypes.c_uint8)


@pytest.fixture(scope='module')
def lib(host_build):
    library = ctypes.CDLL(os.path.join(host_build, 'libsolartrack_plant.so'))
    library.sim_plant_step.argtypes = [DOUBLE_P, DOUBLE_P, DOUBLE_P, ctypes.c_double, DOUBLE_P]
    library.sim_plant_step.restype = ctypes.c_int
    library.sim_actuator.argtypes = [DOUBLE_P, DOUBLE_P, DOUBLE_P, DOUBLE_P]
    library.sim_actuator.restype = ctypes.c_int
    library.sim_encoder.argtypes = [DOUBLE_P, DOUBLE_P, DOUBLE_P, DOUBLE_P]
    library.sim_encoder.restype = ctypes.c_int
    library.sim_substeps.argtypes = [DOUBLE_P, ctypes.c_double]
    library.sim_substeps.restype = ctypes.c_int
    library.sim_stiffness_bound.argtypes = [DOUBLE_P] + [ctypes.c_double] * 7
    library.sim_stiffness_bound.restype = ctypes.c_double
    library.sim_duty_to_torque.argtypes = [DOUBLE_P, ctypes.c_int16]
    library.sim_duty_to_torque.restype = ctypes.c_double
    library.sim_current_to_torque.argtypes = [DOUBLE_P, ctypes.c_int16]
    library.sim_current_to_torque.restype = ctypes.c_double
    library.st_board_run.argtypes = [DOUBLE_P, DOUBLE_P, DOUBLE_P, DOUBLE_P, DOUBLE_P,
                                     ctypes.c_double, ctypes.c_double, INT16_P, UINT8_P,
                                     ctypes.c_int, ctypes.c_double, DOUBLE_P]
    library.st_board_run.restype = ctypes.c_int
    library.st_trace_columns.restype = ctypes.c_int
    return library


def ptr(array):
    return array.ctypes.data_as(DOUBLE_P)


def f64(values):
    return np.ascontiguousarray(values, dtype=np.float64)


def assert_close(c_value, py_value, what):
    c_value = np.asarray(c_value, dtype=np.float64)
    py_value = np.asarray(py_value, dtype=np.float64)
    same_nan = np.isnan(c_value) == np.isnan(py_value)
    assert same_nan.all(), f'{what}: NaN pattern differs'
    finite = ~np.isnan(py_value)
    scale = np.maximum(np.abs(py_value[finite]), 1e-300)
    error = np.abs(c_value[finite] - py_value[finite]) / scale
    assert (error <= RTOL).all(), f'{what}: relative error {error.max():.3g}'
    return float(error.max()) if error.size else 0.0


def setups():
    """Return the plant sides a board can drive: each case behind the voltage-mode driver."""
    return {case: cases.plant_setup(case, 'encoder', drive='voltage') for case in cases.CASES}


def random_plant_params(rng):
    """Random but valid parameter arrays (both Coriolis forms and eta levels, Coulomb on/off)."""
    p = np.zeros(sp.N_PARAMS)
    p[sp.P_A] = rng.uniform(1e-4, 1e-2)
    p[sp.P_IX2] = rng.uniform(1e-5, 1e-2)
    p[sp.P_C0] = rng.uniform(1e-5, 1e-2)
    p[sp.P_D22] = rng.uniform(1e-3, 2e-2)
    p[sp.P_MGL] = rng.uniform(0.0, 1.0)
    p[sp.P_SIGMA] = rng.choice([0.0, 2.0])
    p[sp.P_LEVEL] = rng.choice([0.0, 1.0])
    p[sp.P_B1], p[sp.P_B2] = rng.uniform(0.0, 0.5, 2)
    p[sp.P_FC1], p[sp.P_FC2] = rng.uniform(0.0, 0.5, 2) * rng.integers(0, 2, 2)
    d11_min = min(p[sp.P_A], p[sp.P_IX2]) + p[sp.P_C0]
    p[sp.P_RATE_MAX] = max(p[sp.P_B1] / d11_min, p[sp.P_B2] / p[sp.P_D22])
    # End stops: none, or somewhere in the states drawn (both sides of each axis).
    for lo, hi in ((sp.P_STOP_LO1, sp.P_STOP_HI1), (sp.P_STOP_LO2, sp.P_STOP_HI2)):
        p[lo], p[hi] = ((-math.inf, math.inf) if rng.integers(0, 2) else
                        (rng.uniform(-3.5, -0.5), rng.uniform(0.5, 3.5)))
    return p


def test_plant_step_matches_plant_step_kernel(lib):
    rng = np.random.default_rng(20261217)
    arrays = [s.arrays['plant_p'] for s in setups().values()]
    worst = 0.0
    n = 0
    for k in range(3000):
        params = f64(arrays[k % len(arrays)] if k < 1500 else random_plant_params(rng))
        x = f64(np.concatenate([rng.uniform(-3.5, 3.5, 2), rng.normal(0.0, 1.0, 2)
                                * rng.choice([1e-4, 1e-2, 1.0])]))
        u = f64(np.concatenate([rng.uniform(-2.5, 2.5, 2), rng.normal(0.0, 0.5, 2)]))
        max_dt = 2.785 / params[sp.P_RATE_MAX] if params[sp.P_RATE_MAX] > 0 else 1e-2
        dt = float(min(rng.uniform(1e-5, 1e-2), 0.99 * max_dt) if k % 7 else
                   rng.uniform(1.0, 3.0) * max_dt)  # some beyond the bound: STIFF
        x_py = np.empty(4)
        x_c = np.empty(4)
        status_py = sp.plant_step_kernel(params, x, u, dt, x_py)
        status_c = lib.sim_plant_step(ptr(params), ptr(x), ptr(u), dt, ptr(x_c))
        assert status_c == status_py, (k, status_c, status_py)
        worst = max(worst, assert_close(x_c, x_py, f'step {k}'))
        n += 1
    # Stiff motion: a fast spin near d11's minimum (q2 near +-pi/2), where the step splits into
    # sub-steps (plant.stiffness_bound), and states past the end stops.
    substepped = 0
    stiff_arrays = [cases.plant_setup(case).arrays['plant_p'] for case in cases.CASES]
    for k in range(600):
        params = f64(stiff_arrays[k % len(stiff_arrays)])
        q2 = rng.choice([-1.0, 1.0]) * (0.5 * math.pi - rng.uniform(0.0, 0.3))
        x = f64([rng.uniform(-3.0, 9.0), q2, *rng.uniform(-500.0, 500.0, 2)])
        u = f64([*rng.uniform(-2.5, 2.5, 2), 0.0, 0.0])
        dt = 1e-3
        x_py, x_c = np.empty(4), np.empty(4)
        status_py = sp.plant_step_kernel(params, x, u, dt, x_py)
        assert lib.sim_plant_step(ptr(params), ptr(x), ptr(u), dt, ptr(x_c)) == status_py
        assert status_py == sp.STATUS_OK and np.all(np.isfinite(x_py))
        worst = max(worst, assert_close(x_c, x_py, f'stiff step {k}'))
        bound = sp.stiffness_bound(params, x[1], x[2], x[3], u[0], u[1], 0.0, 0.0)
        assert lib.sim_stiffness_bound(ptr(params), x[1], x[2], x[3], u[0], u[1], 0.0, 0.0) \
            == pytest.approx(bound, rel=1e-14)
        substepped += bound * dt > sp.SUBSTEP_LAMBDA_H
    assert substepped > 200, substepped
    # Non-finite inputs and a bad step size: the same status, the state unchanged.
    params = f64(arrays[0])
    for x, u, dt in [([math.nan, 0, 0, 0], [0, 0, 0, 0], 1e-3),
                     ([0, 0, 0, 0], [math.inf, 0, 0, 0], 1e-3),
                     ([0, 0, 0, 0], [0, 0, 0, 0], -1e-3), ([0, 0, 0, 0], [0, 0, 0, 0], math.nan)]:
        x, u = f64(x), f64(u)
        x_py, x_c = np.empty(4), np.empty(4)
        assert lib.sim_plant_step(ptr(params), ptr(x), ptr(u), dt, ptr(x_c)) == \
            sp.plant_step_kernel(params, x, u, dt, x_py)
        assert_close(x_c, x_py, 'bad input')
    print(f'\nplant_step: {n} random steps, worst relative difference {worst:.3g}')


def test_actuator_and_encoder_match_the_kernels(lib):
    rng = np.random.default_rng(7)
    act_params = [f64(sa.ActuatorConfig.test_bed().params()),
                  f64(sa.ActuatorConfig.paper().params()),
                  f64(sa.ActuatorConfig(current_limit_a=0.5).params())]
    worst = 0.0
    for k in range(3000):
        params = act_params[k % 3]
        u = f64(rng.uniform(-3.0, 3.0, 2))
        qd = f64(rng.normal(0.0, 1.0, 2))
        if k % 50 == 0:
            u[k % 2] = math.nan
        out_py, out_c = np.empty(sa.N_OUT), np.empty(sa.N_OUT)
        assert lib.sim_actuator(ptr(params), ptr(u), ptr(qd), ptr(out_c)) == \
            sa.actuator_kernel(params, u, qd, out_py)
        worst = max(worst, assert_close(out_c, out_py, f'actuator {k}'))
    enc_params = [f64(se.EncoderConfig.test_bed().params()),
                  f64(se.EncoderConfig(offset_rad=(0.001, -0.002), centre_counts=True,
                                       noise_std_rad=1e-3).params()),
                  f64(se.EncoderConfig(noise_std_rad=1e-3, noise_stage='post').params()),
                  f64(se.EncoderConfig.ideal().params())]
    for k in range(3000):
        params = enc_params[k % 4]
        q = f64(rng.uniform(-10.0, 10.0, 2))
        quantum = params[se.E_QUANTUM]
        if k % 3 == 0 and quantum > 0.0:   # on count edges
            q = f64(np.round(q / quantum) * quantum)
        noise = f64(rng.normal(0.0, 1.0, 2))
        out_py, out_c = np.empty(se.N_OUT), np.empty(se.N_OUT)
        assert lib.sim_encoder(ptr(params), ptr(q), ptr(noise), ptr(out_c)) == \
            se.encoder_kernel(params, q, noise, out_py)
        worst = max(worst, assert_close(out_c, out_py, f'encoder {k}'))
    print(f'\nactuator and encoder: 6000 random calls, worst relative difference {worst:.3g}')


def drives(setup):
    """Return the two drives, actuator and plant parameters, as solartrack_sim.link.board does."""
    torque = dataclasses.replace(setup.actuator_config, mode='torque')
    return {False: (setup.arrays['act_p'], setup.arrays['plant_p']),
            True: (f64(torque.params()), f64(setup.plant_config.params()))}


def python_board_run(setup, q0, setpoints, modes, dt_s):
    """Run the board's period sequence with the Python kernels, written out independently."""
    enc_p = setup.arrays['enc_p']
    duty_scale = setup.actuator_config.stall_torque_nm / 10000.0
    current_scale = setup.actuator_config.joint_torque_per_amp_nm_a * 1e-4
    supply_v = setup.actuator_config.supply_voltage_v
    x = f64([q0[0], q0[1], 0.0, 0.0])
    u_prev, v_prev, mode_prev = f64([0.0, 0.0]), [0.0, 0.0], False
    enc_out, act_out = np.empty(se.N_OUT), np.empty(sa.N_OUT)
    rows = []
    for (s0, s1), mode in zip(setpoints, modes):
        se.encoder_kernel(enc_p, x[0:2].copy(), f64([0.0, 0.0]), enc_out)
        sa.actuator_kernel(drives(setup)[mode_prev][0], u_prev, x[2:4].copy(), act_out)
        current = [round(1000.0 * act_out[sa.OUT_I + k]) for k in range(2)]
        duty = [round(v_prev[k] / supply_v * 10000.0) for k in range(2)]
        row = [*x, enc_out[se.OUT_COUNT], enc_out[se.OUT_COUNT + 1], *current]
        act_p, plant_p = drives(setup)[bool(mode)]
        scale = current_scale if mode else duty_scale
        u = f64([s0 * scale, s1 * scale])
        sa.actuator_kernel(act_p, u, x[2:4].copy(), act_out)
        max_dt = 2.785 / plant_p[sp.P_RATE_MAX] if plant_p[sp.P_RATE_MAX] > 0 else math.inf
        substeps = max(1, math.ceil(dt_s / (0.5 * max_dt)))
        row += [act_out[sa.OUT_TAU_DRIVE], act_out[sa.OUT_TAU_DRIVE + 1],
                act_out[sa.OUT_TAU], act_out[sa.OUT_TAU + 1], substeps, *duty]
        plant_in = f64([act_out[sa.OUT_TAU_DRIVE], act_out[sa.OUT_TAU_DRIVE + 1], 0.0, 0.0,
                        act_out[sa.OUT_DAMP], act_out[sa.OUT_DAMP + 1]])
        for _ in range(substeps):
            assert tk.plant_step_damped_kernel(plant_p, x, plant_in, dt_s / substeps, x) == 0
        u_prev, mode_prev = u, bool(mode)
        v_prev = [act_out[sa.OUT_V], act_out[sa.OUT_V + 1]]
        rows.append(row)
    return np.array(rows)


@pytest.mark.parametrize('case', ['test_bed', 'undisturbed'])
@pytest.mark.parametrize('period_us', [1000, 250, 10000])
def test_board_sequence_matches_the_python_kernels(lib, case, period_us):
    setup = setups()[case]
    rng = np.random.default_rng(period_us)
    n = 400 if period_us < 10000 or case == 'test_bed' else 60
    setpoints = rng.integers(-10000, 10001, size=(n, 2)).astype(np.int16)
    setpoints[: n // 4] = 0
    setpoints[n // 2: n // 2 + 20] = [[3000, -3000]]
    modes = np.zeros(n, dtype=np.uint8)
    modes[n // 3: 2 * n // 3] = 1        # a stretch in current mode, switching in and out
    modes[n - 10:] = rng.integers(0, 2, 10)
    # Currents of a few tens of mA: a full 1 A on the paper's undamped mount (d11 down to
    # 5e-5 kg m^2) spins it up past anything RK4 integrates at 10 ms.
    setpoints[modes == 1] //= 30
    dt_s = period_us * 1e-6
    columns = lib.st_trace_columns()
    trace = np.zeros((n, columns))
    q0 = (0.3, 0.6)
    (act_p, plant_p), (act_cur_p, plant_cur_p) = drives(setup)[False], drives(setup)[True]
    status = lib.st_board_run(ptr(f64(plant_p)), ptr(f64(act_p)), ptr(plant_cur_p),
                              ptr(act_cur_p), ptr(f64(setup.arrays['enc_p'])), q0[0], q0[1],
                              np.ascontiguousarray(setpoints).ctypes.data_as(INT16_P),
                              modes.ctypes.data_as(UINT8_P), n, dt_s, ptr(trace))
    assert status == 0
    expected = python_board_run(setup, q0, setpoints.tolist(), modes.tolist(), dt_s)
    exact = [4, 5, 6, 7, 12, 13, 14]     # counts, mA, substeps, duty: integers, exactly
    np.testing.assert_array_equal(trace[:, exact], expected[:, exact])
    worst = assert_close(trace[:, [0, 1, 2, 3, 8, 9, 10, 11]],
                         expected[:, [0, 1, 2, 3, 8, 9, 10, 11]], f'{case} at {period_us} us')
    assert np.ptp(trace[:, 0]) > 1e-4, 'the azimuth did not move'
    print(f'\nboard sequence {case} at {period_us} us: {n} periods, '
          f'{int(trace[0, 12])} RK4 steps a period in duty mode, worst relative difference '
          f'{worst:.3g}')


def test_setpoint_to_torque_is_the_virtual_boards_scale(lib):
    config = sa.ActuatorConfig.test_bed()
    act_p = f64(config.params())
    for setpoint in (-10000, -1, 0, 1, 2500, 10000):
        assert lib.sim_duty_to_torque(ptr(act_p), setpoint) == \
            setpoint * (config.stall_torque_nm / 10000.0)
        assert lib.sim_current_to_torque(ptr(act_p), setpoint) == \
            setpoint * (config.joint_torque_per_amp_nm_a * 1e-4)


def test_substeps_follow_the_rk4_bound(lib):
    for setup in setups().values():
        plant_p = f64(setup.arrays['plant_p'])
        max_dt = sa.with_back_emf(setup.plant_config, setup.actuator_config).max_stable_dt_s()
        for dt in (250e-6, 1e-3, 5e-3, 10e-3):
            assert lib.sim_substeps(ptr(plant_p), dt) == max(1, math.ceil(dt / (0.5 * max_dt)))
