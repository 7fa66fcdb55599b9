"""
Closed-loop stability of the paper's gains: an independent linearisation, eigenvalues.

The AADRC loop is linearised by hand at an operating point of the sun path: plant Eq. (38) at
rest with the gravity gradient gamma = m2 gr lcm2 sin(q2) / d22 on the elevation axis, the
observer Eq. (7) discretised exactly (matrix exponential, not the kernel's RK4), and the
windowed least squares linearised about constant data. With window-centred regression and
Lambda_1 = 0 at the equilibrium, the first-order perturbation of xi_hat is the window mean of
the perturbation of w (Eq. (17)), so the estimator is a moving average of N samples of
w_k = (x_hat_b,k+1 - x_hat_b,k) / h - G u_k. The state is [x (2), x_hat (2), xi_hat,
w_{k-1} .. w_{k-N+1}] per axis.
"""

import math

import numba
import numpy as np
import pytest
import scipy.linalg
import solartrack_control as sc
from solartrack_control import adaptive, layout

M2, LCM2, GR = 0.290, 0.104, 9.81
D22 = M2 * LCM2 ** 2 + 9.5e-4
H = 1e-3


def _d11(q2):
    return (M2 * LCM2 ** 2 + 1e-5) * math.cos(q2) ** 2 + 4e-5 * math.sin(q2) ** 2 + 1e-5


def _gamma(q2):
    return M2 * GR * LCM2 * math.sin(q2) / D22


def _zoh(a, b, h=H):
    n, m = b.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n] = a
    block[:n, n:] = b
    e = scipy.linalg.expm(block * h)
    return e[:n, :n], e[:n, n:]


def aadrc_loop(kp, kd, la, lb, n_window, gamma, d):
    """Return the one-sample transition matrix of the linearised AADRC loop of one axis."""
    return service_loop(kp, kd, la, lb, n_window, d, 0.0, d, 0.0, gamma * d)


def rho(matrix):
    return float(np.max(np.abs(np.linalg.eigvals(matrix))))


NOON_Q2 = math.radians(75.7)
PAPER = sc.AadrcConfig.paper()
N_WINDOW = PAPER.window_samples
L_AZ = (PAPER.l_star[0][0], PAPER.l_star[2][0])
L_EL = (PAPER.l_star[1][1], PAPER.l_star[3][1])


def _gains(config):
    return config.k_t[0][0], config.k_t[0][2]


@pytest.mark.parametrize('q2_deg', [0.0, 30.0, 60.0, 75.7, 90.0])
def test_paper_configuration_is_stable_along_the_sun_path(q2_deg):
    q2 = math.radians(q2_deg)
    kp, kd = _gains(PAPER)
    assert rho(aadrc_loop(kp, kd, *L_AZ, N_WINDOW, 0.0, _d11(q2))) < 1.0
    assert rho(aadrc_loop(kp, kd, *L_EL, N_WINDOW, _gamma(q2), D22)) < 1.0


def test_printed_k_is_unstable_at_noon():
    kp, kd = _gains(sc.AadrcConfig.preset('printed_k'))
    assert (kp, kd) == (69.0, 0.9)
    assert rho(aadrc_loop(kp, kd, *L_EL, N_WINDOW, _gamma(NOON_Q2), D22)) > 1.0
    # ... and already at 30 degrees of elevation.
    assert rho(aadrc_loop(kp, kd, *L_EL, N_WINDOW, _gamma(math.radians(30.0)), D22)) > 1.0
    # The azimuth axis (no gravity) would be stable with it.
    assert rho(aadrc_loop(kp, kd, *L_AZ, N_WINDOW, 0.0, _d11(NOON_Q2))) < 1.0


def test_frozen_disturbance_estimate_is_unstable_at_noon_for_both_orderings():
    # Continuous time, Lambda-hat frozen: s^2 + kd s + kp - gamma with kp < gamma = 70.2.
    gamma = _gamma(NOON_Q2)
    for kp, kd in ((0.9, 69.0), (69.0, 0.9)):
        la, lb = L_EL
        a = np.array([[0.0, 1.0, 0.0, 0.0],
                      [gamma, 0.0, -kp, -kd],
                      [la, 0.0, -la, 1.0],
                      [lb, 0.0, -lb - kp, -kd]])
        assert np.max(np.linalg.eigvals(a).real) > 0.0


@numba.njit
def _iterate(m, w_row, n_window, steps, log_norms):
    ring = np.zeros(n_window)
    total = 0.0
    z = np.zeros(5)
    z[0] = 1e-3
    log_scale = 0.0
    for k in range(steps):
        nxt = m @ z
        w = np.dot(w_row, z)
        total += w - ring[k % n_window]
        ring[k % n_window] = w
        nxt[4] = total / n_window
        z = nxt
        norm = math.sqrt(np.dot(z, z) + np.dot(ring, ring))
        log_norms[k] = log_scale + math.log(norm)
        if norm > 1e100 or norm < 1e-100:
            # Renormalise (the system is linear) and keep the scale in the log.
            z /= norm
            ring /= norm
            total /= norm
            log_scale += math.log(norm)


def _growth_rate(kp, kd, la, lb, n_window, gamma, d, steps):
    """
    Return the per-sample growth factor of the linearised loop by iterating it.

    The same loop as :func:`aadrc_loop`, iterated with a ring buffer (O(1) per sample), so that
    long windows need no dense eigenproblem. The growth of the norm over the second half of the
    run approaches the spectral radius once the dominant mode has taken over.

    """
    m = aadrc_loop(kp, kd, la, lb, 1, gamma, d)[:5, :5]
    # Row 4 of the N = 1 matrix is w itself; the moving average is rebuilt around it.
    w_row = m[4].copy()
    log_norms = np.zeros(steps)
    _iterate(m, w_row, n_window, steps, log_norms)
    half = steps // 2
    return math.exp((log_norms[-1] - log_norms[-1 - half]) / half)


def test_window_choice_against_the_stability_range_at_noon():
    kp, kd = _gains(PAPER)
    gamma = _gamma(NOON_Q2)
    # Dense eigenvalues: the window must exceed 60 samples and stays stable to 600 (a scan
    # in docs/control.md: first stable at 70, last stable at 600, at every elevation).
    radius = {n: rho(aadrc_loop(kp, kd, *L_EL, n, gamma, D22))
              for n in (1, 60, 70, N_WINDOW, 600, 700)}
    stable = {n: r < 1.0 for n, r in radius.items()}
    assert stable == {1: False, 60: False, 70: True, N_WINDOW: True, 600: True, 700: False}
    # The O(1) iteration reproduces the dense spectral radius of the unstable 700 window ...
    dense = radius[700]
    assert _growth_rate(kp, kd, *L_EL, 700, gamma, D22, 400000) == pytest.approx(dense,
                                                                                 abs=5e-6)
    # ... and confirms that longer windows stay unstable.
    assert _growth_rate(kp, kd, *L_EL, 1300, gamma, D22, 400000) > 1.0


def test_stable_along_the_gain_adaptation():
    # L(t) moves from L(0) (the printed matrix) to L* = [40, 1400] (Eq. (8), S = S_plus): the
    # loop with L frozen at any point of that path is stable at noon.
    kp, kd = _gains(PAPER)
    s_plus = PAPER.s_plus()
    for axis, gamma, d in ((0, 0.0, _d11(NOON_Q2)), (1, _gamma(NOON_Q2), D22)):
        idx = (axis, axis + 2)
        s = s_plus[np.ix_(idx, idx)]
        target = np.array([PAPER.l_star[axis][axis], PAPER.l_star[axis + 2][axis]])
        start = np.array([PAPER.l0[axis][axis], PAPER.l0[axis + 2][axis]])
        for t in (0.0, 0.5, 1.0, 2.0, 5.0, 30.0):
            la, lb = target + scipy.linalg.expm(-PAPER.l1 * s * t) @ (start - target)
            assert rho(aadrc_loop(kp, kd, la, lb, N_WINDOW, gamma, d)) < 1.0


def test_formula_l_star_is_unstable_in_the_loop():
    kp, kd = _gains(PAPER)
    la, lb = 4.0, 140.0  # l1 [2 zeta wn, wn^2], as the printed formula says
    assert rho(aadrc_loop(kp, kd, la, lb, N_WINDOW, _gamma(NOON_Q2), D22)) > 1.0


def test_linear_model_agrees_with_the_kernel():
    # Drive the kernel with the linear plant's measurement sequence (no gravity, azimuth
    # inertia fixed by the measured q2) and compare x_hat and xi_hat with the linear model.
    config = sc.AadrcConfig.paper(l0=PAPER.l_star)
    kp, kd = _gains(config)
    q2 = 0.3
    d = _d11(q2)
    m = aadrc_loop(kp, kd, *L_AZ, N_WINDOW, 0.0, d)
    z = np.zeros(m.shape[0])
    z[0] = 1e-3  # plant displaced from the reference by 1 mrad
    state = adaptive.init_state(config, [0.0, q2])
    out = np.zeros(layout.N_OUT)
    params = config.params()
    # Fill the window at the equilibrium first (the linear model has a full window of zeros).
    for _ in range(N_WINDOW):
        adaptive.adaptive_kernel(params, state, np.array([0.0, q2, 0.0, q2, 0, 0, 0, 0.0]), H,
                                 state, out)
    peak = 0.0
    for _ in range(600):
        inputs = np.array([z[0], q2, 0.0, q2, 0.0, 0.0, 0.0, 0.0])
        adaptive.adaptive_kernel(params, state, inputs, H, state, out)
        # RK4 (kernel) against the exact exponential (model): ~1e-4 relative per sample.
        assert out[layout.OUT_X_HAT] == pytest.approx(z[2], abs=1e-9, rel=3e-3)
        assert out[layout.OUT_XI_HAT] == pytest.approx(z[4], abs=1e-3 * max(peak, 1e-6),
                                                       rel=1e-2)
        peak = max(peak, abs(z[4]))
        z = m @ z


def ladrc_loop(kp, kd, beta, h=H):
    """Return the sampled nominal LADRC loop, ESO discretised exactly (independent of RK4)."""
    b1, b2, b3 = beta
    pa, pb = _zoh(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]]), h)
    eso = np.array([[-b1, 1.0, 0.0], [-b2, 0.0, 1.0], [-b3, 0.0, 0.0]])
    ea, eb = _zoh(eso, np.array([[b1, 0.0], [b2, 1.0], [b3, 0.0]]), h)
    v = np.array([0.0, 0.0, -kp, -kd, -1.0])
    m = np.zeros((5, 5))
    m[0:2, 0:2] = pa
    m[0:2, :] += np.outer(pb[:, 0], v)
    m[2:5, 2:5] = ea
    m[2:5, 0] += eb[:, 0]
    m[2:5, :] += np.outer(eb[:, 1], v)
    return m


def test_ladrc_paper_gains_stable_and_printed_layout_unstable_at_1ms():
    beta = (28.5, 210.0, 98.0)
    assert rho(ladrc_loop(14400.0, 19.2, beta)) < 1.0
    assert rho(ladrc_loop(19.2, 14400.0, beta)) > 1.0
    # Continuous time the swapped gains are Hurwitz (s^2 + 14400 s + 19.2): only sampling
    # breaks them, which is why the configuration checks the sampled loop.
    assert np.all(np.roots([1.0, 14400.0, 19.2]).real < 0.0)
    with pytest.raises(sc.GainError, match='sampled'):
        sc.LadrcConfig.preset('printed_k')
    config = sc.LadrcConfig.paper()
    np.testing.assert_allclose(rho(config.sampled_nominal_loop(0)),
                               rho(ladrc_loop(14400.0, 19.2, beta)), atol=1e-6)


def test_pid_sampled_loop_matrix_reproduces_the_kernel():
    config = sc.PidConfig.paper()
    for axis, d in ((0, config.model.d11_min_kg_m2), (0, config.model.d11_max_kg_m2),
                    (1, config.model.d22_kg_m2)):
        m = config.sampled_nominal_loop(axis, d)
        assert rho(m) < 1.0
        ad, bd = _zoh(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0 / d]]))
        state = sc.init_state(config, [0.0, 0.0])
        x = np.array([0.01, 0.0])
        z = np.array([0.01, 0.0, 0.0, 0.0])
        params = config.params()
        out = np.zeros(layout.N_OUT)
        for _ in range(200):
            inputs = np.zeros(8)
            inputs[axis] = x[0]
            sc.CONTROLLERS['pid'].kernel(params, state, inputs, H, state, out)
            x = ad @ x + bd[:, 0] * out[axis]
            z = m @ z
            assert x[0] == pytest.approx(z[0], abs=1e-12)


# ----------------------------------------------------------------------------------------------
# The service design (docs/control.md 5.3) is linearised the same way, with what the paper's
# loop leaves out: the mount's damping (known to the nominal model, or wrong by 30 %), an
# inertia the model does not know (the test bed's payload), the window's lag (its moving
# average) and the encoder (its quantisation as a bounded measurement error). aadrc_loop above
# is its special case: no damping, the model's inertia.

def service_loop(kp, kd, la, lb, n_window, d_model, beta_model, d_plant, c_plant, g_plant):
    """
    One-sample transition of one axis of the service loop (reference 0, velocity clamp off).

    Plant q'' = (g_plant q - c_plant q' + u) / d_plant with g_plant the gravity gradient
    [N m/rad]; observer x_a' = x_b + la (y - x_a), x_b' = xi + u / d - beta x_b + lb (y - x_a);
    control u = d (-kp x_a - kd_c x_b - xi) with kd_c = max(kd - beta, 0) (the kernel's law);
    w = (x_b,k+1 - x_b,k) / h - u / d + beta (x_b,k + x_b,k+1) / 2 (Eq. (17) as a rate, the
    known damping taken out). State [q, q', x_a, x_b, xi, w_k-1 .. w_k-N+1].
    """
    n = 5 + n_window - 1
    pa, pb = _zoh(np.array([[0.0, 1.0], [g_plant / d_plant, -c_plant / d_plant]]),
                  np.array([[0.0], [1.0 / d_plant]]))
    oa, ob = _zoh(np.array([[-la, 1.0], [-lb, -beta_model]]),
                  np.array([[la, 0.0, 0.0], [lb, 1.0, 1.0 / d_model]]))
    kd_c = max(kd - beta_model, 0.0)
    u = np.zeros(n)
    u[2], u[3], u[4] = -d_model * kp, -d_model * kd_c, -d_model
    y = np.zeros(n)
    y[0] = 1.0
    xi = np.zeros(n)
    xi[4] = 1.0
    xh = np.zeros((2, n))
    xh[0, 2] = xh[1, 3] = 1.0
    m = np.zeros((n, n))
    m[0:2, 0:2] = pa
    m[0:2, :] += np.outer(pb[:, 0], u)
    xh_next = oa @ xh + np.outer(ob[:, 0], y) + np.outer(ob[:, 1], xi) + np.outer(ob[:, 2], u)
    m[2:4, :] = xh_next
    w = (xh_next[1] - xh[1]) / H - u / d_model + beta_model * 0.5 * (xh_next[1] + xh[1])
    m[4, :] = w / n_window
    m[4, 5:] += 1.0 / n_window
    if n_window > 1:
        m[5, :] = w
        for j in range(1, n_window - 1):
            m[5 + j, 4 + j] = 1.0
    return m


SERVICE = sc.AadrcConfig.preset('service')
SERVICE_N = SERVICE.window_samples
S_L = (SERVICE.l_star[1][1], SERVICE.l_star[3][1])
S_L0 = (SERVICE.l0[1][1], SERVICE.l0[3][1])
GRAVITY_NM = M2 * GR * LCM2       # the paper plant's weight moment [N m]
SUN_PATH_DEG = (-30.0, 0.0, 15.0, 30.0, 45.0, 60.0, 75.7, 90.0)


def _test_bed():
    from solartrack_sim import cases

    setup = cases.plant_setup('test_bed')
    known = setup.known_model()
    p = setup.plant_config
    d22 = (p.m2_kg * p.lcm2_m ** 2 + p.payload_kg * p.payload_distance_m ** 2 + p.iz2_kg_m2
           + p.rotor_inertia_kg_m2[1])
    weight = (p.m2_kg * p.lcm2_m + p.payload_kg * p.payload_distance_m) * p.gravity_m_s2
    model = sc.NominalModel(**known)
    return model, known['damping_nm_s_rad'][1], d22, weight


def test_service_gains_follow_the_bandwidth_rule_and_clear_the_gravity_gradient():
    kp, kd = SERVICE.k_t[1][1], SERVICE.k_t[1][3]
    assert np.roots([1.0, kd, kp]) == pytest.approx([-20.0, -20.0], abs=1e-3)
    assert np.roots([1.0, SERVICE.l_star[1][1], SERVICE.l_star[3][1]]) == pytest.approx(
        [-120.0, -120.0], abs=1e-2)
    # kp against the largest gravity gradient of the elevation, m2 gr lcm2 / d22 = 72.4 s^-2.
    assert kp / _gamma(math.pi / 2) > 5.0


@pytest.mark.parametrize('q2_deg', SUN_PATH_DEG)
@pytest.mark.parametrize('l_gain', ['l_star', 'l0'])
def test_service_design_is_stable_along_the_sun_path(q2_deg, l_gain):
    q2 = math.radians(q2_deg)
    kp, kd = _gains(SERVICE)
    la, lb = S_L if l_gain == 'l_star' else S_L0
    # Elevation with the gravity gradient; azimuth with its inertia at that elevation.
    el = service_loop(kp, kd, la, lb, SERVICE_N, D22, 0.0, D22, 0.0,
                      GRAVITY_NM * math.sin(q2))
    az = service_loop(kp, kd, la, lb, SERVICE_N, _d11(q2), 0.0, _d11(q2), 0.0, 0.0)
    for m in (el, az):
        r = rho(m)
        assert r < 1.0
        # Every mode settles at least as fast as 10 1/s (the paper's loop: 0.013 1/s).
        assert math.log(r) / H < -10.0


@pytest.mark.parametrize('q2_deg', SUN_PATH_DEG)
@pytest.mark.parametrize('damping_error', [0.7, 1.0, 1.3])
def test_service_design_on_the_test_bed_is_stable_with_the_model_it_does_not_know(
        q2_deg, damping_error):
    # The model knows the rotor inertia and the damping (voltage-mode back-EMF and viscous);
    # it does not know the payload's inertia and weight, and the damping may be 30 % off.
    model, damping, d22_plant, weight = _test_bed()
    kp, kd = _gains(SERVICE)
    d = model.d22_kg_m2
    m = service_loop(kp, kd, *S_L, SERVICE_N, d, damping / d, d22_plant,
                     damping * damping_error, weight * math.sin(math.radians(q2_deg)))
    assert rho(m) < 1.0


def _l1_gain_from_the_encoder(m, steps=20000):
    # Worst-case gain from a bounded measurement error to the true angle: the sum of |impulse
    # response|, the error entering where the measurement does (the observer and nothing else).
    # The measurement enters through column 0 (y = q): without the plant's own rows, that
    # column is the response of the next state to a unit measurement error.
    e = m[:, 0].copy()
    e[0:2] = 0.0
    total = 0.0
    for _ in range(steps):
        total += abs(e[0])
        e = m @ e
    return total


def test_the_encoder_alone_keeps_the_service_loop_inside_the_band():
    # Half a count of 1440 counts/rev, 0.125 deg, as a worst-case measurement error.
    kp, kd = _gains(SERVICE)
    half_count = math.pi / 1440.0
    for q2_deg in (0.0, 45.0, 75.7):
        q2 = math.radians(q2_deg)
        m = service_loop(kp, kd, *S_L, SERVICE_N, D22, 0.0, D22, 0.0, GRAVITY_NM * math.sin(q2))
        bound = _l1_gain_from_the_encoder(m) * half_count
        assert bound < math.radians(0.5), math.degrees(bound)
