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

settings.register_profile('solartrack_plant', max_examples=60, deadline=None)
settings.load_profile('solartrack_plant')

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
    from solartrack_tools import recovery
    r = recovery.run('ladrc', 'undisturbed', 12.0, (1.0, 0.0), duration_s=20.0,
                     at_s=(1.0, 20.0))
    assert np.all(np.isfinite(r.max_error_after_rad))
    assert max(abs(v) for v in r.error_at_rad[20.0]) < math.radians(0.5)
