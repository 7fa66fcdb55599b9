"""
A plant that never diverges under bounded input (issue 18, item 3): a property test.

From random states inside the end stops, random piecewise-constant torque sequences within
the actuator's bounds, in every case (the paper's plant, the disturbed case with its
disturbance input, the test bed, and the paper's plant behind the voltage-mode drive with its
back-EMF damping, sub-stepped as the virtual board does) give:

- finite states, every step accepted (no STATUS_* error);
- energy never above the start's plus the work put in: E_k <= E_0 + sum u . dq (friction, the
  back-EMF damping and the inelastic end stops only take energy out), with eta = 0 where the
  energy is checked. The slack is RK4's truncation error, 1e-4 of the energy moved (seen:
  1e-6); a step outside RK4's stability region multiplies the energy instead;
- speeds within the bound that follows: the kinetic energy is at most E_0 + W + m g l
  (V = m g l sin q2 >= -m g l), so |q1'| <= sqrt(2 T_max / d11_min), |q2'| <= sqrt(2 T_max /
  d22);
- the joints inside their end stops.

Before the sub-steps and the stops, a 0.22 rad step under the saturated command made the
azimuth rate go -30, 319, -1959, 18660 rad/s in four ticks near the zenith (d11's minimum).
"""

import math

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
from solartrack_sim import cases
from solartrack_sim import plant as sp

# The suite's profile (test/conftest.py) is derandomized; this module's examples per test.
EXAMPLES = settings(max_examples=60)

DT_S = 1e-3
STEPS = 3000
CASE_DRIVES = [('undisturbed', 'case'), ('disturbed', 'case'), ('test_bed', 'case'),
               ('undisturbed', 'voltage')]


def _setup(case, drive):
    setup = cases.plant_setup(case, drive=drive)
    params = np.ascontiguousarray(setup.arrays['plant_p'])
    rate = params[sp.P_RATE_MAX]
    # The virtual board's rule for a stiff damping: equal sub-steps at half RK4's bound.
    substeps = max(1, math.ceil(DT_S * rate / (0.5 * sp.RK4_REAL_STABILITY))) if rate else 1
    tau_max = min(setup.actuator_config.torque_limit_nm, setup.actuator_config.stall_torque_nm)
    return setup, params, substeps, tau_max


@st.composite
def runs(draw):
    index = draw(st.integers(0, len(CASE_DRIVES) - 1))
    (lo1, hi1), (lo2, hi2) = cases.END_STOPS_RAD
    x0 = [draw(st.floats(lo1, hi1)), draw(st.floats(lo2, hi2)),
          draw(st.floats(-5.0, 5.0)), draw(st.floats(-5.0, 5.0))]
    segments = draw(st.lists(st.tuples(st.integers(1, 1500), st.floats(-1.0, 1.0),
                                       st.floats(-1.0, 1.0)), min_size=1, max_size=8))
    eta = draw(st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0)))
    return index, x0, segments, eta


@EXAMPLES
@given(runs())
def test_bounded_torque_gives_finite_bounded_states_and_no_energy_from_nowhere(run):
    index, x0, segments, eta = run
    case, drive = CASE_DRIVES[index]
    setup, params, substeps, tau_max = _setup(case, drive)
    with_eta = case == 'disturbed'
    x = np.array(x0, dtype=np.float64)
    e0 = sp.energy_kernel(params, x)
    work = 0.0
    moved = abs(e0)
    d11_min = setup.plant_config.d11_min_kg_m2
    d22 = params[sp.P_D22]
    mgl = params[sp.P_MGL]
    (lo1, hi1), (lo2, hi2) = cases.END_STOPS_RAD
    u = np.zeros(4)
    x_new = np.empty(4)
    k = 0
    for length, s1, s2 in segments:
        u[0], u[1] = s1 * tau_max, s2 * tau_max
        if with_eta:
            u[2], u[3] = eta               # the disturbance input (acceleration level)
        for _ in range(length):
            if k >= STEPS:
                break
            for _ in range(substeps):
                status = sp.plant_step_kernel(params, x, u, DT_S / substeps, x_new)
                assert status == sp.STATUS_OK, (case, drive, k, x, status)
                dw = u[0] * (x_new[0] - x[0]) + u[1] * (x_new[1] - x[1])
                work += dw
                moved += abs(dw)
                x[:] = x_new
            k += 1
            assert np.all(np.isfinite(x)), (case, k, x)
            assert lo1 <= x[0] <= hi1 and lo2 <= x[1] <= hi2, (case, k, x)
            if not with_eta:
                energy = sp.energy_kernel(params, x)
                slack = 1e-4 * (moved + mgl) + 1e-9
                assert energy <= e0 + work + slack, (case, k, energy, e0 + work)
                t_max = e0 + work + mgl + slack
                assert abs(x[2]) <= math.sqrt(2.0 * t_max / d11_min) * (1 + 1e-6) + 1e-9
                assert abs(x[3]) <= math.sqrt(2.0 * t_max / d22) * (1 + 1e-6) + 1e-9
            else:
                # The disturbance's work is not counted: a looser, physical bound on the rates
                # (speed after STEPS of the largest acceleration the inputs can give).
                accel = (2 * tau_max + mgl) / min(d11_min, d22) + 2.0
                assert np.all(np.abs(x[2:]) <= 10.0 + accel * (k + 1) * DT_S), (case, k, x)


def test_the_zenith_spin_that_diverged_stays_finite():
    # The failure, rebuilt: the paper's plant near the zenith with the azimuth
    # spinning, under the saturated command. Sub-steps keep it finite, the energy bounded.
    setup, params, substeps, tau_max = _setup('undisturbed', 'case')
    x = np.array([1.0, 0.5 * math.pi - 0.02, 30.0, 2.0])
    u = np.array([tau_max, tau_max, 0.0, 0.0])
    e0 = sp.energy_kernel(params, x)
    work = moved = 0.0
    x_new = np.empty(4)
    most = 0
    for _ in range(2000):
        bound = sp.stiffness_bound(params, x[1], x[2], x[3], u[0], u[1], 0.0, 0.0)
        most = max(most, math.ceil(bound * DT_S / sp.SUBSTEP_LAMBDA_H))
        assert sp.plant_step_kernel(params, x, u, DT_S, x_new) == sp.STATUS_OK
        dw = u[0] * (x_new[0] - x[0]) + u[1] * (x_new[1] - x[1])
        work += dw
        moved += abs(dw)
        x[:] = x_new
    assert np.all(np.isfinite(x))
    assert sp.energy_kernel(params, x) <= e0 + work + 1e-4 * (abs(e0) + moved)
    assert most > 1, 'the step never needed sub-steps: the test lost its point'


def test_the_ladrc_start_that_diverged_runs_to_the_end():
    # bench_recovery's failure: the LADRC started 1 rad off in azimuth at 12:00 drove the
    # paper's plant to a state of 1e90 within the first chunk ("the plant integration
    # failed"). It swings wide (the LADRC's paper gains are not made for such a start) and
    # now comes back: a result, not a crash.
    from solartrack_engine import recovery
    r = recovery.run('ladrc', 'undisturbed', 12.0, (1.0, 0.0), duration_s=20.0,
                     at_s=(1.0, 20.0))
    assert np.all(np.isfinite(r.max_error_after_rad))
    assert max(abs(v) for v in r.error_at_rad[20.0]) < math.radians(0.5)


@st.composite
def driven_runs(draw):
    case = draw(st.sampled_from(['undisturbed', 'test_bed']))
    (lo1, hi1), (lo2, hi2) = cases.END_STOPS_RAD
    # Half the draws near the zenith, where d11 is smallest.
    near_zenith = draw(st.booleans())
    q2 = draw(st.floats(0.5 * math.pi - 0.05, 0.5 * math.pi + 0.05)) if near_zenith \
        else draw(st.floats(lo2, hi2))
    x0 = [draw(st.floats(lo1, hi1)), q2, draw(st.floats(-5.0, 5.0)),
          draw(st.floats(-5.0, 5.0))]
    # Commands up to twice the torque limit: the actuator clips them, and the current loop
    # runs out of voltage above about 2 rad/s.
    segments = draw(st.lists(st.tuples(st.integers(1, 300), st.floats(-2.0, 2.0),
                                       st.floats(-2.0, 2.0)), min_size=1, max_size=8))
    return case, x0, segments


@EXAMPLES
@given(driven_runs())
def test_any_command_through_the_drive_gives_finite_bounded_states(run):
    # The engine's and the plant node's path (solartrack_sim.tick): command -> actuator ->
    # plant. Out of voltage, the current loop's torque follows the motor's torque-speed line;
    # held over the sample at the sampled speed, its back-EMF damping (3.2 N m s/rad on d11
    # of 5e-5 kg m^2 near the zenith) made 2.4 -> -23 -> 1341 rad/s -> 1e68 in three samples
    # (7 of the 12 points of config/sweeps/aadrc-slow-observer.yaml). The plant integrates it
    # now.
    case, x0, segments = run
    commands = []
    for length, s1, s2 in segments:
        commands += [(s1, s2)] * length
    _drive(case, x0, commands)


def _drive(case, x0, commands):
    """
    Run commands (fractions of the torque limit) through the tick's drive and plant kernels.

    Checks every sample: accepted, finite, inside the stops, and no energy from nowhere. The
    back-EMF damping only takes energy out, so E_k <= E_0 + sum tau_drive . dq, and the
    speeds follow from it as in the test above. Returns the number of samples in which the
    current loop was out of voltage.
    """
    from solartrack_sim import actuator, tick
    setup = cases.plant_setup(case)
    a = setup.arrays
    act_p, plant_p = a['act_p'], np.ascontiguousarray(a['plant_p'])
    tau_lim = setup.actuator_config.torque_limit_nm
    x = np.array(x0, dtype=np.float64)
    e0 = sp.energy_kernel(plant_p, x)
    work = 0.0
    moved = abs(e0)
    mgl = plant_p[sp.P_MGL]
    d11_min = setup.plant_config.d11_min_kg_m2
    d22 = plant_p[sp.P_D22]
    (lo1, hi1), (lo2, hi2) = cases.END_STOPS_RAD
    act_out = np.empty(actuator.N_OUT)
    wind_out, eta, plant_in = np.zeros(4), np.zeros(2), np.zeros(tick.N_PLANT_IN)
    empty = np.zeros(0)
    out_of_voltage = 0
    for k, (s1, s2) in enumerate(commands):
        u = np.array([s1 * tau_lim, s2 * tau_lim])
        before = x.copy()
        assert tick.actuate_kernel(act_p, empty, empty, False, False, u, x, empty, empty,
                                   act_out, wind_out, eta, plant_in) == 0
        out_of_voltage += bool(plant_in[4] or plant_in[5])
        status = tick.advance_kernel(plant_p, empty, empty, False, False, x, plant_in,
                                     empty, empty, empty, DT_S)
        assert status == sp.STATUS_OK, (case, k, before, status)
        dw = plant_in[0] * (x[0] - before[0]) + plant_in[1] * (x[1] - before[1])
        work += dw
        moved += abs(dw)
        assert np.all(np.isfinite(x)), (case, k, x)
        assert lo1 <= x[0] <= hi1 and lo2 <= x[1] <= hi2, (case, k, x)
        energy = sp.energy_kernel(plant_p, x)
        slack = 1e-4 * (moved + mgl) + 1e-9
        assert energy <= e0 + work + slack, (case, k, energy, e0 + work)
        t_max = e0 + work + mgl + slack
        assert abs(x[2]) <= math.sqrt(2.0 * t_max / d11_min) * (1 + 1e-6) + 1e-9, (k, x)
        assert abs(x[3]) <= math.sqrt(2.0 * t_max / d22) * (1 + 1e-6) + 1e-9, (k, x)
    return out_of_voltage


def test_the_zenith_spin_out_of_voltage_that_diverged_stays_bounded():
    # The sweep's failure, rebuilt from its log (point 8c97425c71200ca3 of
    # aadrc-slow-observer.yaml at t = 15.455 s): the azimuth spinning at -2.05 rad/s at
    # 89.4 deg elevation, the command reversing at the torque limit's 2/3. Before, the azimuth
    # rate went 2.4, -23, 1341 rad/s and the state overflowed.
    x0 = [3.45317, 1.57862, -2.05461, -1.98415]
    commands = [(0.2227 / 1.96133, 0.0)] + [(0.655 * (-1) ** k, 0.0) for k in range(400)]
    assert _drive('disturbed', x0, commands) > 0, \
        'the current loop never ran out of voltage: the test lost its point'
