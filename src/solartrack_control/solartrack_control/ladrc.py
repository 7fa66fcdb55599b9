"""
Linear ADRC with a third-order linear extended state observer per axis (Section 4.2, [47]).

Per axis i, with b0 = G_ii(x_a) = 1 / d_ii(q2_meas) from the nominal inertia model, the ESO

    q_hat'   = qd_hat + beta1 (y - q_hat)
    qd_hat'  = xi_hat + b0 u + beta2 (y - q_hat)
    xi_hat'  = beta3 (y - q_hat)

estimates the position, the velocity and the generalised disturbance xi (Eq. (6)); its error
dynamics have the characteristic polynomial s^3 + beta1 s^2 + beta2 s + beta3, placed at
(s^2 + 2 zeta wn s + wn^2)(s + p). The control law cancels the estimate:

    u = d_ii [q*'' - kp (q_hat - q*) - kd (qd_hat - q*') - xi_hat],

saturated to +-u_max; the saturated u drives the ESO (structural anti-windup) and xi_hat is
clamped to +-xi_max. Discretisation: one RK4 step per sample with y, u and b0 held (zero-order
hold), the method the paper's test bed used at 1 ms.

Reference: Palomino-Resendiz et al., Mathematics 9 (2021) 2871, doi:10.3390/math9222871.
"""

from dataclasses import dataclass, field
import math
from typing import ClassVar

import numpy as np
from solartrack_control import _checks, gains, layout
from solartrack_control.adaptive import _check_decoupled_gain
from solartrack_control.errors import ConfigError, GainError
from solartrack_control.model import inertia, N_MODEL_PARAMS, NominalModel, U_MAX_DEFAULT_NM
from solartrack_core import jit

P_KP = 0
P_KD = 2
P_BETA = 4        # per axis (beta1, beta2, beta3), 6
P_UMAX = 10
P_SAFE = 12
P_XIMAX = 14
P_REINIT = 16
P_MODEL = 17
P_DT_MAX = P_MODEL + N_MODEL_PARAMS  # largest dt_s the ESO's RK4 step stays stable for [s]
N_PARAMS = P_DT_MAX + 1

ST_X_HAT = 0      # [q1, q2, q1dot, q2dot] estimates, 4
ST_XI = 4         # xi_hat per axis, 2
ST_FAULTS = 6
N_STATE = 7

# Section 4.2: observer (s^2 + 2 zeta wn s + wn^2)(s + p) with zeta = 1 (printed
# "zeta_a1 = zeta_a2 1"), wn = 14 rad/s, p = 0.5 rad/s; controller s^2 + 2 zeta wn s + wn^2 with
# zeta = 0.08, wn = 120 rad/s.
ESO_ZETA_PAPER = 1.0
ESO_WN_PAPER_RAD_S = 14.0
ESO_P_PAPER_RAD_S = 0.5
CTRL_ZETA_PAPER = 0.08
CTRL_WN_PAPER_RAD_S = 120.0
BETA_PAPER = gains.eso_gains(ESO_ZETA_PAPER, ESO_WN_PAPER_RAD_S, ESO_P_PAPER_RAD_S)
K_T_PAPER = gains.model_reference_k_t((CTRL_ZETA_PAPER,) * 2, (CTRL_WN_PAPER_RAD_S,) * 2,
                                      'model')
K_T_PRINTED_LAYOUT = gains.model_reference_k_t((CTRL_ZETA_PAPER,) * 2,
                                               (CTRL_WN_PAPER_RAD_S,) * 2, 'printed')


@dataclass(frozen=True)
class LadrcConfig:
    """
    Configuration of the LADRC, validated at construction.

    Parameters
    ----------
    k_t : tuple of tuple of float
        Control gain K^T, 2 x 4 on x = [q1, q2, q1dot, q2dot], per-axis decoupled; A - B K^T
        Hurwitz and the sampled loop stable at ``dt_s``. [1/s^2, 1/s]
    beta : tuple of tuple of float
        ESO gains per axis (beta1 [1/s], beta2 [1/s^2], beta3 [1/s^3]);
        s^3 + beta1 s^2 + beta2 s + beta3 must be Hurwitz.
    xi_max_rad_s2 : tuple of float
        Clamp of the extended state per axis. [rad/s^2]
    u_max_nm : tuple of float
        Saturation per axis. [N m]
    safe_effort_nm : tuple of float
        Command output on a fault. [N m]
    fault_reinit_steps : int
        After this many consecutive faults the next finite sample re-initialises the position
        and velocity estimates from the measurement (xi_hat is kept).
    dt_s : float
        Nominal sample time of the sampled-loop check. [s]
    model : NominalModel
        The known inertia model (b0 = 1 / d_ii).

    """

    name: ClassVar[str] = 'ladrc'

    k_t: tuple = _checks.as_nested_tuple(K_T_PAPER)
    beta: tuple = (BETA_PAPER, BETA_PAPER)
    xi_max_rad_s2: tuple = (1.0e3, 1.0e3)
    u_max_nm: tuple = (U_MAX_DEFAULT_NM, U_MAX_DEFAULT_NM)
    safe_effort_nm: tuple = (0.0, 0.0)
    fault_reinit_steps: int = 100
    dt_s: float = 1.0e-3
    model: NominalModel = field(default_factory=NominalModel)

    _params: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        """Validate every field and derive the kernel parameters."""
        set_ = object.__setattr__
        k_t = _checks.matrix('k_t', self.k_t, (2, 4))
        _check_decoupled_gain('k_t', k_t, transposed=True)
        set_(self, 'k_t', _checks.as_nested_tuple(k_t))
        beta = _checks.matrix('beta', self.beta, (2, 3))
        set_(self, 'beta', _checks.as_nested_tuple(beta))
        set_(self, 'xi_max_rad_s2', _checks.pair('xi_max_rad_s2', self.xi_max_rad_s2,
                                                 _checks.positive))
        set_(self, 'u_max_nm', _checks.pair('u_max_nm', self.u_max_nm, _checks.positive))
        safe = _checks.pair('safe_effort_nm', self.safe_effort_nm)
        for axis in range(2):
            if abs(safe[axis]) > self.u_max_nm[axis]:
                raise ConfigError(f'safe_effort_nm[{axis}]={safe[axis]!r} exceeds '
                                  f'u_max_nm[{axis}]={self.u_max_nm[axis]!r}')
        set_(self, 'safe_effort_nm', safe)
        set_(self, 'fault_reinit_steps', _checks.count('fault_reinit_steps',
                                                       self.fault_reinit_steps, 1))
        set_(self, 'dt_s', _checks.positive('dt_s', self.dt_s))
        if not isinstance(self.model, NominalModel):
            raise ConfigError(f'model={self.model!r} must be a NominalModel')
        ac = gains.A_PLANT - gains.B_PLANT @ k_t
        if gains.spectral_abscissa(ac) >= 0.0:
            raise GainError(f'k_t={self.k_t!r}: A - B K^T is not Hurwitz (eigenvalues '
                            f'{np.linalg.eigvals(ac).tolist()})')
        for axis in range(2):
            if gains.spectral_abscissa(self.eso_matrix(axis)) >= 0.0:
                raise GainError(f'beta[{axis}]={self.beta[axis]!r}: the ESO error dynamics '
                                's^3 + beta1 s^2 + beta2 s + beta3 are not Hurwitz')
            rho = gains.spectral_radius(self.sampled_nominal_loop(axis))
            if rho >= 1.0:
                raise GainError(f'k_t={self.k_t!r}, beta[{axis}]={self.beta[axis]!r}: the loop '
                                f'sampled at dt_s={self.dt_s!r} is unstable (spectral radius '
                                f'{rho:.6f})')
        if self.dt_s > self.dt_max_s:
            raise GainError(f'dt_s={self.dt_s!r} exceeds the RK4 stability bound of the ESO, '
                            f'dt_max_s={self.dt_max_s:.6g}')
        p = np.zeros(N_PARAMS)
        for axis in range(2):
            p[P_KP + axis] = k_t[axis, axis]
            p[P_KD + axis] = k_t[axis, axis + 2]
            p[P_BETA + 3 * axis:P_BETA + 3 * axis + 3] = beta[axis]
            p[P_UMAX + axis] = self.u_max_nm[axis]
            p[P_SAFE + axis] = self.safe_effort_nm[axis]
            p[P_XIMAX + axis] = self.xi_max_rad_s2[axis]
        p[P_REINIT] = self.fault_reinit_steps
        p[P_MODEL:P_MODEL + N_MODEL_PARAMS] = self.model.params()
        p[P_DT_MAX] = self.dt_max_s
        p.setflags(write=False)
        set_(self, '_params', p)

    @property
    def dt_max_s(self):
        """
        Largest sample length the kernel accepts: RK4 stability of the ESO (2.5 / |fastest pole|).

        A longer sample makes the kernel output the safe command.
        """
        fastest = max(np.abs(np.linalg.eigvals(self.eso_matrix(axis))).max() for axis in range(2))
        return 2.5 / float(fastest)

    def state_size(self):
        """
        Return the length of the state vector.

        Returns
        -------
        int
            7: x_hat (4), xi_hat (2), fault counter.

        """
        return N_STATE

    def params(self):
        """
        Return the kernel parameter array (a fresh, writeable copy).

        Returns
        -------
        numpy.ndarray
            float64[N_PARAMS].

        """
        return self._params.copy()

    def eso_matrix(self, axis):
        """
        Return the ESO error matrix of one axis (eigenvalues: the observer poles).

        Parameters
        ----------
        axis : int
            0 azimuth, 1 elevation.

        Returns
        -------
        numpy.ndarray
            3 x 3 matrix [[-b1, 1, 0], [-b2, 0, 1], [-b3, 0, 0]].

        """
        b1, b2, b3 = self.beta[axis]
        return np.array([[-b1, 1.0, 0.0], [-b2, 0.0, 1.0], [-b3, 0.0, 0.0]])

    def sampled_nominal_loop(self, axis):
        """
        Return the one-sample transition matrix of the nominal loop of one axis.

        Nominal plant q'' = b0 u with the exact b0 (the inertia cancels), sampled with a
        zero-order hold at ``dt_s``; the ESO advanced by RK4 as in the kernel; the reference
        zero. State [q, qdot, q_hat, qd_hat, xi_hat].

        Parameters
        ----------
        axis : int
            0 azimuth, 1 elevation.

        Returns
        -------
        numpy.ndarray
            5 x 5 matrix; the loop is stable iff its spectral radius is < 1.

        """
        h = self.dt_s
        kp = self.k_t[axis][axis]
        kd = self.k_t[axis][axis + 2]
        b1, b2, b3 = self.beta[axis]
        ad, bd = gains.zoh(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]]), h)
        f = self.eso_matrix(axis)
        p, q = gains.rk4_affine_step(f, h)
        # v = b0 u = -kp q_hat - kd qd_hat - xi_hat; ESO input g = [b1 y, b2 y + v, b3 y].
        v = np.array([0.0, 0.0, -kp, -kd, -1.0])
        m = np.zeros((5, 5))
        m[0:2, :] = np.outer(bd[:, 0], v)
        m[0:2, 0:2] += ad
        g_of_state = np.zeros((3, 5))
        g_of_state[:, 0] = (b1, b2, b3)
        g_of_state[1, :] += v
        m[2:5, :] = q @ g_of_state
        m[2:5, 2:5] += p
        return m

    @classmethod
    def paper(cls, **overrides):
        """
        Build the LADRC of Section 4.2: beta = [28.5, 210, 98], kp = 14400, kd = 19.2.

        Parameters
        ----------
        **overrides
            Fields to change.

        Returns
        -------
        LadrcConfig
            The configuration.

        """
        return cls(**overrides)

    @classmethod
    def preset(cls, name, **overrides):
        """
        Build a named variant.

        Parameters
        ----------
        name : str
            ``'paper'``, or ``'printed_k'``: the controller gains assembled like the printed
            K of Section 4.1 (kp = 19.2, kd = 14400), which the sampled-loop check refuses at
            1 ms (:class:`~solartrack_control.errors.GainError`).
        **overrides
            Fields to change.

        Returns
        -------
        LadrcConfig
            The configuration.

        """
        if name == 'paper':
            fields = {}
        elif name == 'printed_k':
            fields = {'k_t': _checks.as_nested_tuple(K_T_PRINTED_LAYOUT)}
        else:
            raise ConfigError(f'name={name!r} is not a preset of {cls.__name__} (paper, '
                              'printed_k)')
        fields.update(overrides)
        return cls(**fields)


def init_state(config, q_meas_rad):
    """
    Return the initial state: q_hat = q_meas, qd_hat = 0, xi_hat = 0 (bumpless start).

    Parameters
    ----------
    config : LadrcConfig
        Configuration.
    q_meas_rad : sequence of float
        Measured joint positions. [rad]

    Returns
    -------
    numpy.ndarray
        float64[7].

    """
    q = _checks.start_pose(q_meas_rad)
    state = np.zeros(N_STATE)
    state[ST_X_HAT:ST_X_HAT + 2] = q
    return state


@jit.njit(cache=True, error_model='numpy')
def _eso_rhs(q, v, xi, y, bu, b1, b2, b3):
    """Right-hand side of the ESO of one axis with y and b0 u held."""
    e = y - q
    return v + b1 * e, xi + bu + b2 * e, b3 * e


@jit.njit(cache=True, error_model='numpy')
def _write_common(params, st, out):
    """Write the estimate, ESO gain and (empty) Lambda-hat fields of ``out``."""
    for i in range(4):
        out[layout.OUT_X_HAT + i] = st[ST_X_HAT + i]
    for i in range(2 * layout.OBSERVER_GAIN_MAX_ROWS):
        out[layout.OUT_OBSERVER_GAIN + i] = 0.0
    for axis in range(2):
        # Rows [q1, q2, q1dot, q2dot, xi1, xi2], column = axis.
        for j in range(3):
            row = axis + 2 * j
            out[layout.OUT_OBSERVER_GAIN + 2 * row + axis] = params[P_BETA + 3 * axis + j]
        out[layout.OUT_XI_HAT + axis] = st[ST_XI + axis]
    out[layout.OUT_OBSERVER_ROWS] = 6.0
    for i in range(2 * layout.LAMBDA_HAT_MAX_COLS):
        out[layout.OUT_LAMBDA_HAT + i] = 0.0
    out[layout.OUT_LAMBDA_COLS] = 0.0
    out[layout.OUT_GRAM_COND] = 0.0


@jit.njit(cache=True, error_model='numpy')
def ladrc_kernel(params, state, inputs, dt_s, state_out, out):
    """
    Advance the LADRC by one control sample (see the module docstring).

    Parameters
    ----------
    params : numpy.ndarray
        float64[N_PARAMS] from ``config.params()``.
    state : numpy.ndarray
        float64[7].
    inputs : numpy.ndarray
        float64[8]: q_meas (2), q* (2), q*' (2), q*'' (2).
    dt_s : float
        Sample length; non-finite, non-positive or longer than ``config.dt_max_s`` is a fault.
        [s]
    state_out : numpy.ndarray
        Receives the next state; may be ``state``.
    out : numpy.ndarray
        float64[layout.N_OUT].

    """
    for i in range(N_STATE):
        state_out[i] = state[i]
    st = state_out
    ok = math.isfinite(dt_s) and 0.0 < dt_s <= params[P_DT_MAX]
    for i in range(layout.N_IN):
        if not math.isfinite(inputs[i]):
            ok = False
    if not ok:
        st[ST_FAULTS] += 1.0
        for axis in range(2):
            out[layout.OUT_EFFORT + axis] = params[P_SAFE + axis]
            out[layout.OUT_EFFORT_UNSAT + axis] = params[P_SAFE + axis]
            out[layout.OUT_SATURATED + axis] = 0.0
            out[layout.OUT_TRACKING_ERROR + axis] = (inputs[layout.IN_Q_MEAS + axis]
                                                     - inputs[layout.IN_Q_REF + axis])
        _write_common(params, st, out)
        out[layout.OUT_FAULT] = 1.0
        return
    h = dt_s
    if st[ST_FAULTS] >= params[P_REINIT]:
        for axis in range(2):
            st[ST_X_HAT + axis] = inputs[layout.IN_Q_MEAS + axis]
            st[ST_X_HAT + 2 + axis] = 0.0
    st[ST_FAULTS] = 0.0
    # The estimates reported are those this sample's control law uses (at the measurement
    # instant, before the update).
    _write_common(params, st, out)
    d11, d22 = inertia(params, P_MODEL, inputs[layout.IN_Q_MEAS + 1])
    for axis in range(2):
        d = d11 if axis == 0 else d22
        q = st[ST_X_HAT + axis]
        v = st[ST_X_HAT + 2 + axis]
        xi = st[ST_XI + axis]
        u_unsat = d * (inputs[layout.IN_QDD_REF + axis]
                       - params[P_KP + axis] * (q - inputs[layout.IN_Q_REF + axis])
                       - params[P_KD + axis] * (v - inputs[layout.IN_QD_REF + axis]) - xi)
        u_max = params[P_UMAX + axis]
        u = min(max(u_unsat, -u_max), u_max)
        out[layout.OUT_EFFORT + axis] = u
        out[layout.OUT_EFFORT_UNSAT + axis] = u_unsat
        out[layout.OUT_SATURATED + axis] = 1.0 if u != u_unsat else 0.0
        out[layout.OUT_TRACKING_ERROR + axis] = (inputs[layout.IN_Q_MEAS + axis]
                                                 - inputs[layout.IN_Q_REF + axis])
        y = inputs[layout.IN_Q_MEAS + axis]
        bu = u / d
        b1 = params[P_BETA + 3 * axis]
        b2 = params[P_BETA + 3 * axis + 1]
        b3 = params[P_BETA + 3 * axis + 2]
        k1q, k1v, k1x = _eso_rhs(q, v, xi, y, bu, b1, b2, b3)
        k2q, k2v, k2x = _eso_rhs(q + 0.5 * h * k1q, v + 0.5 * h * k1v, xi + 0.5 * h * k1x, y, bu,
                                 b1, b2, b3)
        k3q, k3v, k3x = _eso_rhs(q + 0.5 * h * k2q, v + 0.5 * h * k2v, xi + 0.5 * h * k2x, y, bu,
                                 b1, b2, b3)
        k4q, k4v, k4x = _eso_rhs(q + h * k3q, v + h * k3v, xi + h * k3x, y, bu, b1, b2, b3)
        h6 = h / 6.0
        q_new = q + h6 * (k1q + 2.0 * (k2q + k3q) + k4q)
        v_new = v + h6 * (k1v + 2.0 * (k2v + k3v) + k4v)
        xi_new = xi + h6 * (k1x + 2.0 * (k2x + k3x) + k4x)
        bound = params[P_XIMAX + axis]
        xi_new = min(max(xi_new, -bound), bound)
        if not (math.isfinite(q_new) and math.isfinite(v_new) and math.isfinite(xi_new)):
            q_new = y
            v_new = 0.0
            xi_new = 0.0
        st[ST_X_HAT + axis] = q_new
        st[ST_X_HAT + 2 + axis] = v_new
        st[ST_XI + axis] = xi_new
    out[layout.OUT_FAULT] = 0.0
