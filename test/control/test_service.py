"""
The service preset's kernel paths, each against a hand computation.

The slew limit and saturation seen by the observer, the known damping, the approach-rate bound,
the innovation gate (docs/control.md sections 5.1 to 5.3): the equations computed here, not
recorded output.
"""

import math

import numpy as np
import pytest
import solartrack_control as sc
from solartrack_control import adaptive, layout

H = 1e-3


def _rk4(a, b, y, w, la, lb, beta, h=H):
    # Eq. (7) for one axis, y and w held:
    # x_a' = x_b + la (y - x_a), x_b' = w - beta x_b + lb (y - x_a).
    def f(xa, xb):
        return xb + la * (y - xa), w - beta * xb + lb * (y - xa)
    k1 = f(a, b)
    k2 = f(a + 0.5 * h * k1[0], b + 0.5 * h * k1[1])
    k3 = f(a + 0.5 * h * k2[0], b + 0.5 * h * k2[1])
    k4 = f(a + h * k3[0], b + h * k3[1])
    return (a + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]),
            b + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]))


def _step(config, state, q_meas, q_ref, qd_ref=(0.0, 0.0)):
    inputs = np.array([*q_meas, *q_ref, *qd_ref, 0.0, 0.0])
    out = np.zeros(layout.N_OUT)
    adaptive.adaptive_kernel(config.params(), state, inputs, H, state, out)
    return out


def test_the_preset_is_the_bandwidth_design():
    config = sc.configure('aadrc:service')
    assert config.k_t == adaptive.bandwidth_k_t(20.0)
    assert config.l_star == adaptive.bandwidth_l(120.0)
    assert config.l0 == adaptive.bandwidth_l(200.0)
    assert config.window_s == 0.1
    assert sc.configure('aadrc') == sc.AadrcConfig.paper() == sc.configure('aadrc:paper')
    with pytest.raises(sc.ConfigError, match="'fast' is not a preset of aadrc"):
        sc.configure('aadrc:fast')
    with pytest.raises(sc.ConfigError, match="'mpc' is not one of"):
        sc.configure('mpc')
    assert sc.service_name('aadrc') == 'aadrc:service'
    assert sc.service_name('pid') == 'pid:paper'


@pytest.mark.parametrize('name', ['innovation_reset_rad', 'approach_rate_max_rad_s',
                                  'u_rate_max_nm_s'])
def test_the_new_fields_refuse_bad_values_by_name(name):
    with pytest.raises(sc.ConfigError, match=name):
        sc.configure('aadrc:service', **{name: (-1.0, 0.0)})
    with pytest.raises(sc.ConfigError, match=name):
        sc.configure('aadrc:service', **{name: (math.nan, 0.0)})


def test_the_observer_takes_the_slew_limited_torque():
    # Paper model (no damping), slew limit 10 N m/s: from rest the command may move 0.01 N m.
    config = sc.configure('aadrc:service', u_rate_max_nm_s=(10.0, 10.0),
                          approach_rate_max_rad_s=(0.0, 0.0))
    q = (1.0, 0.5)
    state = sc.init_state(config, q)
    out = _step(config, state, (1.0, 0.5), (1.0, 0.51))
    # The law asks for d22 kp 0.01 = 0.016 N m on the elevation; the limit gives 0.01.
    d22 = config.model.d22_kg_m2
    assert out[layout.OUT_EFFORT_UNSAT + 1] == pytest.approx(d22 * 400.0 * 0.01, rel=1e-9)
    assert out[layout.OUT_EFFORT + 1] == pytest.approx(0.01, abs=1e-15)
    assert out[layout.OUT_SATURATED + 1] == 1.0
    la, lb = config.l0[1][1], config.l0[3][1]
    a, b = _rk4(0.5, 0.0, 0.5, 0.01 / d22, la, lb, 0.0)
    assert state[adaptive.ST_X_HAT + 1] == pytest.approx(a, abs=1e-15)
    assert state[adaptive.ST_X_HAT + 3] == pytest.approx(b, rel=1e-12)
    # Next sample: up to 0.02 N m may be applied, and the law's 0.016 N m is.
    out = _step(config, state, (1.0, 0.5), (1.0, 0.51))
    assert 0.01 < out[layout.OUT_EFFORT_UNSAT + 1] < 0.02
    assert out[layout.OUT_EFFORT + 1] == out[layout.OUT_EFFORT_UNSAT + 1]
    assert out[layout.OUT_SATURATED + 1] == 0.0


def test_known_damping_is_fed_forward_and_counted_in_the_loop():
    model = sc.NominalModel(rotor_inertia_kg_m2=(0.01, 0.01), damping_nm_s_rad=(0.2, 0.3))
    config = sc.configure('aadrc:service', model=model, approach_rate_max_rad_s=(0.0, 0.0))
    assert config.model.d22_kg_m2 == pytest.approx(0.290 * 0.104 ** 2 + 9.5e-4 + 0.01)
    state = sc.init_state(config, (1.0, 0.5))
    out = _step(config, state, (1.0, 0.5), (1.0, 0.5), qd_ref=(0.0, 0.02))
    d = config.model.d22_kg_m2
    beta = 0.3 / d
    kd_c = max(40.0 - beta, 0.0)
    # e = 0, x_hat_b = 0, xi = 0, q*'' = 0: u = d kd_c q*' + damping q*' (the damping the
    # mount has is not asked of the velocity feedback again).
    u = d * kd_c * 0.02 + 0.3 * 0.02
    assert 0.0 < kd_c < 40.0
    assert out[layout.OUT_EFFORT + 1] == pytest.approx(u, rel=1e-12)
    la, lb = config.l0[1][1], config.l0[3][1]
    a, b = _rk4(0.5, 0.0, 0.5, u / d, la, lb, beta)
    assert state[adaptive.ST_X_HAT + 1] == pytest.approx(a, abs=1e-15)
    assert state[adaptive.ST_X_HAT + 3] == pytest.approx(b, rel=1e-12)


def test_the_approach_rate_bounds_the_position_term():
    config = sc.configure('aadrc:service')
    state = sc.init_state(config, (1.0, 0.5))
    out = _step(config, state, (1.0, 0.5), (1.0, 1.5))
    # kp e = 400 rad/s^2 bounded at kd x 1 rad/s = 40 rad/s^2.
    assert out[layout.OUT_EFFORT_UNSAT + 1] == pytest.approx(config.model.d22_kg_m2 * 40.0,
                                                             rel=1e-9)


def test_the_gate_restarts_the_estimate_and_keeps_the_window():
    config = sc.configure('aadrc')
    state = sc.init_state(config, (1.0, 0.5))
    before = state.copy()
    _step(config, state, (1.0, 0.53), (1.0, 0.5))   # 0.03 rad > the 0.02 rad gate
    assert state[adaptive.ST_INNOV_RESETS] == 1.0
    # x_hat restarted at 0.53 and advanced from there: the innovation is zero at the restart.
    assert abs(state[adaptive.ST_X_HAT + 1] - 0.53) < 1e-4
    # The window saw nothing: its sample count is what it was.
    from solartrack_control import windowed_ls as wls
    assert state[wls.ST_COUNT] == before[wls.ST_COUNT]
    _step(config, state, (1.0, 0.53), (1.0, 0.5))
    assert state[adaptive.ST_INNOV_RESETS] == 1.0
    assert state[wls.ST_COUNT] == before[wls.ST_COUNT] + 1
