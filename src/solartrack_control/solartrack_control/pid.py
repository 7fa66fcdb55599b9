"""
PID per axis on the measured position, the baseline of Section 4.3.

Per axis, with e = q* - y:

    u = kp e + ki I + kd (q*' - v_f) [+ d_ii(q2) q*'' if feedforward],

where v_f is the derivative of the measurement through the first-order filter s / (tf s + 1)
(derivative on the measurement, so the reference derivative enters as q*' without kicks) and I
the integral of e. The filter is discretised exactly (zero-order hold of y): its state w obeys
w' = (y - w) / tf, so w_next = w + (1 - exp(-h / tf)) (y - w) and v_f = (y - w) / tf.
Anti-windup by clamping (conditional integration): I is frozen while the command saturates and
e pushes it further into saturation. The paper gives no PID gains ("tuned such that it reached
similar tracking results"); :meth:`PidConfig.paper` holds the tuning of docs/control.md.

Reference: Palomino-Resendiz et al., Mathematics 9 (2021) 2871, doi:10.3390/math9222871.
"""

from dataclasses import dataclass, field
import math
from typing import ClassVar

import numpy as np
from solartrack_control import _checks, gains, layout
from solartrack_control.errors import ConfigError, GainError
from solartrack_control.model import inertia, N_MODEL_PARAMS, NominalModel, U_MAX_DEFAULT_NM
from solartrack_core import jit

P_KP = 0
P_KI = 2
P_KD = 4
P_TF = 6
P_ALPHA = 8       # 1 - exp(-dt_s / tf) at the nominal dt_s
P_FF = 10
P_UMAX = 11
P_SAFE = 13
P_REINIT = 15
P_DT_NOM = 16
P_MODEL = 17
N_PARAMS = P_MODEL + N_MODEL_PARAMS

ST_INTEGRAL = 0   # integral of e per axis [rad s], 2
ST_FILTER = 2     # derivative filter state w per axis [rad], 2
ST_FAULTS = 4
N_STATE = 5


def pole_placement_gains(inertia_kg_m2, wn_rad_s):
    """
    Return PID gains placing the nominal loop d s^3 + kd s^2 + kp s + ki at d (s + wn)^3.

    Parameters
    ----------
    inertia_kg_m2 : float
        Design inertia of the axis. [kg m^2]
    wn_rad_s : float
        Triple pole. [rad/s]

    Returns
    -------
    tuple of float
        (kp [N m/rad], ki [N m/(rad s)], kd [N m s/rad]).

    """
    return (3.0 * inertia_kg_m2 * wn_rad_s ** 2, inertia_kg_m2 * wn_rad_s ** 3,
            3.0 * inertia_kg_m2 * wn_rad_s)


# Tuning (docs/control.md, "PID"): triple pole at wn per axis, designed on the geometric mean of
# the azimuth inertia range (so the loop stays stable from d11_min to d11_max, a 63:1 range) and
# on d22; derivative filter tf = 1 / (10 wn).
PID_WN_PAPER_RAD_S = (10.0, 10.0)


def design_inertias(model):
    """
    Return the inertias the PID gains are designed on.

    Parameters
    ----------
    model : NominalModel
        Inertia model.

    Returns
    -------
    tuple of float
        (sqrt(d11_min d11_max), d22). [kg m^2]

    """
    return (math.sqrt(model.d11_min_kg_m2 * model.d11_max_kg_m2), model.d22_kg_m2)


def _paper_gains(model, wn_rad_s=PID_WN_PAPER_RAD_S):
    """Return the PID fields of the recorded tuning for an inertia model."""
    d = design_inertias(model)
    kp, ki, kd = zip(*(pole_placement_gains(d[i], wn_rad_s[i]) for i in range(2)))
    tf = tuple(0.1 / w for w in wn_rad_s)
    return {'kp_nm_rad': kp, 'ki_nm_rad_s': ki, 'kd_nm_s_rad': kd, 'derivative_filter_s': tf}


_DEFAULT = _paper_gains(NominalModel())


@dataclass(frozen=True)
class PidConfig:
    """
    Configuration of the PID baseline, validated at construction.

    Parameters
    ----------
    kp_nm_rad : tuple of float
        Proportional gain per axis. [N m/rad]
    ki_nm_rad_s : tuple of float
        Integral gain per axis (>= 0). [N m/(rad s)]
    kd_nm_s_rad : tuple of float
        Derivative gain per axis (>= 0). [N m s/rad]
    derivative_filter_s : tuple of float
        Time constant tf of the derivative filter s / (tf s + 1). [s]
    feedforward : bool
        Add the inertial feed-forward d_ii(q2) q*'' (Eq. (12) with the nominal model).
    u_max_nm : tuple of float
        Saturation per axis. [N m]
    safe_effort_nm : tuple of float
        Command output on a fault. [N m]
    fault_reinit_steps : int
        After this many consecutive faults the next finite sample re-initialises the
        derivative filter at the measurement (no derivative kick); the integral is kept.
    dt_s : float
        Nominal sample time (filter coefficient and sampled-loop check). [s]
    model : NominalModel
        Inertia model, for the feed-forward, the disturbance-estimate diagnostic and the
        sampled-loop check over the inertia range.

    """

    name: ClassVar[str] = 'pid'

    kp_nm_rad: tuple = _DEFAULT['kp_nm_rad']
    ki_nm_rad_s: tuple = _DEFAULT['ki_nm_rad_s']
    kd_nm_s_rad: tuple = _DEFAULT['kd_nm_s_rad']
    derivative_filter_s: tuple = _DEFAULT['derivative_filter_s']
    feedforward: bool = False
    u_max_nm: tuple = (U_MAX_DEFAULT_NM, U_MAX_DEFAULT_NM)
    safe_effort_nm: tuple = (0.0, 0.0)
    fault_reinit_steps: int = 100
    dt_s: float = 1.0e-3
    model: NominalModel = field(default_factory=NominalModel)

    _params: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        """Validate every field and derive the kernel parameters."""
        set_ = object.__setattr__
        set_(self, 'kp_nm_rad', _checks.pair('kp_nm_rad', self.kp_nm_rad, _checks.positive))
        set_(self, 'ki_nm_rad_s', _checks.pair('ki_nm_rad_s', self.ki_nm_rad_s,
                                               _checks.non_negative))
        set_(self, 'kd_nm_s_rad', _checks.pair('kd_nm_s_rad', self.kd_nm_s_rad,
                                               _checks.non_negative))
        set_(self, 'derivative_filter_s', _checks.pair('derivative_filter_s',
                                                       self.derivative_filter_s,
                                                       _checks.positive))
        if not isinstance(self.feedforward, bool):
            raise ConfigError(f'feedforward={self.feedforward!r} must be a bool')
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
        inertias = ((self.model.d11_min_kg_m2, self.model.d11_max_kg_m2),
                    (self.model.d22_kg_m2,))
        for axis in range(2):
            for d in inertias[axis]:
                rho = gains.spectral_radius(self.sampled_nominal_loop(axis, d))
                if rho >= 1.0:
                    raise GainError(
                        f'kp_nm_rad[{axis}]={self.kp_nm_rad[axis]!r}, ki, kd, tf: the loop '
                        f'sampled at dt_s={self.dt_s!r} with inertia {d:.4g} kg m^2 is '
                        f'unstable (spectral radius {rho:.6f})')
        p = np.zeros(N_PARAMS)
        for axis in range(2):
            p[P_KP + axis] = self.kp_nm_rad[axis]
            p[P_KI + axis] = self.ki_nm_rad_s[axis]
            p[P_KD + axis] = self.kd_nm_s_rad[axis]
            p[P_TF + axis] = self.derivative_filter_s[axis]
            p[P_ALPHA + axis] = -math.expm1(-self.dt_s / self.derivative_filter_s[axis])
            p[P_UMAX + axis] = self.u_max_nm[axis]
            p[P_SAFE + axis] = self.safe_effort_nm[axis]
        p[P_FF] = 1.0 if self.feedforward else 0.0
        p[P_REINIT] = self.fault_reinit_steps
        p[P_DT_NOM] = self.dt_s
        p[P_MODEL:P_MODEL + N_MODEL_PARAMS] = self.model.params()
        p.setflags(write=False)
        set_(self, '_params', p)

    def state_size(self):
        """
        Return the length of the state vector.

        Returns
        -------
        int
            5: integral (2), derivative filter (2), fault counter.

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

    def sampled_nominal_loop(self, axis, inertia_kg_m2):
        """
        Return the one-sample transition matrix of the nominal loop of one axis.

        Plant d q'' = u sampled with a zero-order hold at ``dt_s``, the PID as in the kernel
        (reference zero, no saturation). State [q, qdot, I, w].

        Parameters
        ----------
        axis : int
            0 azimuth, 1 elevation.
        inertia_kg_m2 : float
            Plant inertia. [kg m^2]

        Returns
        -------
        numpy.ndarray
            4 x 4 matrix; stable iff its spectral radius is < 1.

        """
        h = self.dt_s
        kp = self.kp_nm_rad[axis]
        ki = self.ki_nm_rad_s[axis]
        kd = self.kd_nm_s_rad[axis]
        tf = self.derivative_filter_s[axis]
        alpha = -math.expm1(-h / tf)
        ad, bd = gains.zoh(np.array([[0.0, 1.0], [0.0, 0.0]]),
                           np.array([[0.0], [1.0 / inertia_kg_m2]]), h)
        # u = kp (-q) + ki I + kd (-(q - w) / tf)
        u = np.array([-kp - kd / tf, 0.0, ki, kd / tf])
        m = np.zeros((4, 4))
        m[0:2, 0:2] = ad
        m[0:2, :] += np.outer(bd[:, 0], u)
        m[2, :] = (-h, 0.0, 1.0, 0.0)
        m[3, :] = (alpha, 0.0, 0.0, 1.0 - alpha)
        return m

    @classmethod
    def paper(cls, **overrides):
        """
        Build the PID tuned as recorded in docs/control.md (the paper gives no gains).

        Parameters
        ----------
        **overrides
            Fields to change.

        Returns
        -------
        PidConfig
            The configuration.

        """
        fields = _paper_gains(overrides.get('model', NominalModel()))
        fields.update(overrides)
        return cls(**fields)

    @classmethod
    def preset(cls, name, **overrides):
        """
        Build a named variant (only ``'paper'``).

        Parameters
        ----------
        name : str
            ``'paper'``.
        **overrides
            Fields to change.

        Returns
        -------
        PidConfig
            The configuration.

        """
        if name != 'paper':
            raise ConfigError(f'name={name!r} is not a preset of {cls.__name__} (paper)')
        return cls.paper(**overrides)


def init_state(config, q_meas_rad):
    """
    Return the initial state: zero integral, derivative filter at the measurement.

    Parameters
    ----------
    config : PidConfig
        Configuration.
    q_meas_rad : sequence of float
        Measured joint positions. [rad]

    Returns
    -------
    numpy.ndarray
        float64[5].

    """
    q = _checks.start_pose(q_meas_rad)
    state = np.zeros(N_STATE)
    state[ST_FILTER:ST_FILTER + 2] = q
    return state


@jit.njit(cache=True, error_model='numpy')
def pid_kernel(params, state, inputs, dt_s, state_out, out):
    """
    Advance the PID by one control sample (see the module docstring).

    Parameters
    ----------
    params : numpy.ndarray
        float64[N_PARAMS] from ``config.params()``.
    state : numpy.ndarray
        float64[5].
    inputs : numpy.ndarray
        float64[8]: q_meas (2), q* (2), q*' (2), q*'' (2).
    dt_s : float
        Sample length; the filter coefficient is recomputed if it differs from the nominal. [s]
    state_out : numpy.ndarray
        Receives the next state; may be ``state``.
    out : numpy.ndarray
        float64[layout.N_OUT].

    """
    for i in range(N_STATE):
        state_out[i] = state[i]
    st = state_out
    for i in range(layout.OUT_X_HAT, layout.N_OUT):
        out[i] = 0.0
    ok = math.isfinite(dt_s) and dt_s > 0.0
    for i in range(layout.N_IN):
        if not math.isfinite(inputs[i]):
            ok = False
    d11, d22 = inertia(params, P_MODEL, inputs[layout.IN_Q_MEAS + 1] if ok else 0.0)
    if not ok:
        st[ST_FAULTS] += 1.0
        for axis in range(2):
            out[layout.OUT_EFFORT + axis] = params[P_SAFE + axis]
            out[layout.OUT_EFFORT_UNSAT + axis] = params[P_SAFE + axis]
            out[layout.OUT_SATURATED + axis] = 0.0
            out[layout.OUT_X_HAT + axis] = st[ST_FILTER + axis]
            d = d11 if axis == 0 else d22
            out[layout.OUT_XI_HAT + axis] = -params[P_KI + axis] * st[ST_INTEGRAL + axis] / d
            out[layout.OUT_TRACKING_ERROR + axis] = (inputs[layout.IN_Q_MEAS + axis]
                                                     - inputs[layout.IN_Q_REF + axis])
        out[layout.OUT_FAULT] = 1.0
        return
    h = dt_s
    if st[ST_FAULTS] >= params[P_REINIT]:
        for axis in range(2):
            st[ST_FILTER + axis] = inputs[layout.IN_Q_MEAS + axis]
    st[ST_FAULTS] = 0.0
    for axis in range(2):
        d = d11 if axis == 0 else d22
        y = inputs[layout.IN_Q_MEAS + axis]
        e = inputs[layout.IN_Q_REF + axis] - y
        tf = params[P_TF + axis]
        w = st[ST_FILTER + axis]
        v_f = (y - w) / tf
        integral = st[ST_INTEGRAL + axis]
        u_unsat = (params[P_KP + axis] * e + params[P_KI + axis] * integral
                   + params[P_KD + axis] * (inputs[layout.IN_QD_REF + axis] - v_f))
        if params[P_FF] > 0.5:
            u_unsat += d * inputs[layout.IN_QDD_REF + axis]
        u_max = params[P_UMAX + axis]
        u = min(max(u_unsat, -u_max), u_max)
        out[layout.OUT_EFFORT + axis] = u
        out[layout.OUT_EFFORT_UNSAT + axis] = u_unsat
        out[layout.OUT_SATURATED + axis] = 1.0 if u != u_unsat else 0.0
        out[layout.OUT_X_HAT + axis] = y
        out[layout.OUT_X_HAT + 2 + axis] = v_f
        # Disturbance the integral action cancels, in acceleration units (diagnostic).
        out[layout.OUT_XI_HAT + axis] = -params[P_KI + axis] * integral / d
        out[layout.OUT_TRACKING_ERROR + axis] = y - inputs[layout.IN_Q_REF + axis]
        # Clamping anti-windup: freeze I while saturated and e drives further into it.
        if not (u != u_unsat and e * u_unsat > 0.0):
            st[ST_INTEGRAL + axis] = integral + e * h
        alpha = params[P_ALPHA + axis]
        if h != params[P_DT_NOM]:
            alpha = -math.expm1(-h / tf)
        st[ST_FILTER + axis] = w + alpha * (y - w)
    out[layout.OUT_FAULT] = 0.0
