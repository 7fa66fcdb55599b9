"""
The adaptive ADRC of the paper (AADRC) and its ASSC variant: configuration, state, kernel.

One kernel serves both: the AADRC approximates the generalised disturbance by
Lambda-hat [x_hat; 1] (Eq. (6), 2 x 5), the ASSC (the paper's reference [49]) by
Lambda-hat x_hat (2 x 4, no offset column). Per control sample of length h the kernel

1. builds G(x_a) = D(q)^-1 from the measured elevation (Eqs. (38), (40), remark after (7));
2. evaluates xi_hat = Lambda-hat X-hat (Eq. (6)) at the sample start, clamped to
   +-xi_max, and holds it over the sample like the input;
3. computes the control law, Eq. (13) with the feed-forward of Eq. (12):
   u = D(q) [q*'' - K^T (x_hat - x*) - xi_hat], then saturates it to +-u_max;
4. propagates the observer, Eq. (7), by one RK4 step with the saturated u, the measurement y
   and xi_hat held (zero-order hold) over the sample: structural anti-windup;
5. forms the regressand w of Eq. (17) from the observer increment, appends (X, w) to the
   window and solves Eq. (18) with a ridge (module :mod:`windowed_ls`);
6. advances the gain adaptation, the Riccati ODE (10) and Eq. (8), by one RK4 step.

The paper's gains are per-axis decoupled; the kernel exploits it: S and L are stored and
integrated as two 2 x 2 / 2 x 1 blocks (axis i couples rows q_i and qdot_i only). A
configuration whose K^T, L*, L(0), N1, N2 or Q2 couples the axes is refused at construction
(:class:`~solartrack_control.errors.ConfigError`). Lambda-hat is a full 2 x 5 matrix.

``state`` and ``state_out`` may be the same array (the in-place update is O(1) per call); if
they differ, the whole state, including the window ring buffer, is copied first (O(window)).

Reference: Palomino-Resendiz et al., Mathematics 9 (2021) 2871, doi:10.3390/math9222871.
"""

from dataclasses import dataclass, field
import math
from typing import ClassVar

import numpy as np
import scipy.integrate
import scipy.linalg
from solartrack_control import _checks, gains, layout, windowed_ls
from solartrack_control.errors import ConfigError, GainError
from solartrack_control.model import (
    inertia,
    MODEL_DAMPING,
    N_MODEL_PARAMS,
    NominalModel,
    U_MAX_DEFAULT_NM,
)
from solartrack_core import jit

# ----------------------------------------------------------------------------------------------
# Params layout (float64), packed once from the configuration.
P_KP = 0          # K^T[i, i], position gains [1/s^2], 2
P_KD = 2          # K^T[i, i + 2], velocity gains [1/s], 2
P_LSTAR = 4       # L* per axis (l_a, l_b), 4
P_L1 = 8          # adaptation gain l1 of Eq. (8)
P_R = 9           # N2^-1 per axis (qq, qv, vv), 6
P_Q = 15          # A^T N1 A + Q2 per axis (qq, qv, vv), 6
P_UMAX = 21       # saturation [N m], 2
P_SAFE = 23       # safe command [N m], 2
P_XIMAX = 25      # bound on |xi_hat| [rad/s^2], 2
P_SIGMA = 27      # ridge scales (sigma_q, sigma_q, sigma_qd, sigma_qd), 4
P_NWIN = 31       # window length [samples]
P_OFFSET = 32     # 1.0: regressor [x; 1] (AADRC), 0.0: x (ASSC)
P_COND_EVERY = 33  # condition number every so many solves
P_REINIT = 34     # consecutive faults after which the next good sample re-initialises x_hat
P_GAIN_EXACT = 35  # 1.0: S(t) = S_plus exactly, L advanced by the exact exponential update
P_DT_NOM = 36     # nominal dt_s of that exponential [s]
P_EXP = 37        # per axis exp(-l1 S_plus dt_s), 2 x 2 row-major, 8
P_MODEL = 45      # NominalModel.params(), N_MODEL_PARAMS
P_DT_MAX = P_MODEL + N_MODEL_PARAMS  # largest dt_s the RK4 steps stay stable for [s]
P_GATE = P_DT_MAX + 1   # innovation beyond which x_hat restarts at the measurement [rad], 2
P_VMAX = P_GATE + 2     # approach-rate limit of the position term [rad/s] (0: off), 2
P_RATE = P_VMAX + 2     # slew limit of the command [N m/s] (0: off), 2
N_PARAMS = P_RATE + 2

# RK4's stability interval on the negative real axis is about 2.785 / |lambda|; keep a margin.
RK4_STABLE_LAMBDA_H = 2.5

# State layout (float64). The least-squares block (24 .. ST_RING + 6 n) is in windowed_ls.
ST_X_HAT = 0      # x_hat = [q1, q2, q1dot, q2dot], 4
ST_S = 4          # S per axis (qq, qv, vv), 6
ST_L = 10         # L per axis (l_a, l_b), 4
ST_LAMBDA = 14    # Lambda-hat, 2 x ncols row-major, 10
ST_COND_DUE = 26  # samples until the condition number is recomputed
ST_COND = 27      # last condition number
ST_FAULTS = 28    # consecutive fault steps
ST_U_PREV = windowed_ls.ST_EXTRA       # command applied over the previous sample [N m], 2
ST_INNOV_RESETS = ST_U_PREV + 2        # samples on which the innovation gate restarted x_hat

# ----------------------------------------------------------------------------------------------
# The paper's values (Section 4.1) and this project's decisions (docs/control.md).
L1_PAPER = 0.1
ZETA_C_PAPER = 36.3662
WN_C_PAPER_RAD_S = 0.9487
# Printed K^T (69 in the position column). On x = [q1, q2, q1dot, q2dot] this is
# s^2 + 0.9 s + 69; the stated model reference with zeta = 36.37, wn = 0.9487 is s^2 + 69 s + 0.9.
K_T_PRINTED = ((69.0, 0.0, 0.9, 0.0), (0.0, 69.0, 0.0, 0.9))
# Decision: the stated model reference, the only assignment under which A - B K^T has the
# characteristic polynomial the text gives. Printed numbers, swapped columns.
K_T_MODEL = ((0.9, 0.0, 69.0, 0.0), (0.0, 0.9, 0.0, 69.0))
# Printed (L*)^T, transposed to L* (4 x 2): [400, 1.4e4] azimuth, [400, 4.5e4] elevation.
L_STAR_PRINTED = ((400.0, 0.0), (0.0, 400.0), (1.4e4, 0.0), (0.0, 4.5e4))
# The printed formula l1 [2 zeta wn, wn^2] with zeta = 0.5345, wn = 37.4166 (both axes).
L_STAR_FORMULA = ((4.0, 0.0), (0.0, 4.0), (140.0, 0.0), (0.0, 140.0))
# Decision: the stated model reference s^2 + 2 zeta wn s + wn^2 = s^2 + 40 s + 1400 on both axes
# (the text gives both axes the same zeta and wn), without the formula's l1 factor, which makes
# the loop unstable. The printed numbers become the initial gain L(0) (high-gain start that
# captures the unknown gravity quickly; Eq. (8) then relaxes L to the low-noise L*).
L_STAR_MODEL = ((40.0, 0.0), (0.0, 40.0), (1400.0, 0.0), (0.0, 1400.0))
L0_DEFAULT = L_STAR_PRINTED
# Riccati weights (not given by the paper): N2 heavy on the position rows makes S_plus close to
# 2 Kd n2_qd diag(Kp, 1) per axis, i.e. well conditioned (l1 eig(S_plus) ~ 1.2-1.4 1/s for
# the default K); N1 and Q2 small keep the equilibrium well inside the solvable region.
N1_DEFAULT = tuple(tuple(1e-4 if i == j else 0.0 for j in range(4)) for i in range(4))
N2_DEFAULT = ((1e4, 0.0, 0.0, 0.0), (0.0, 1e4, 0.0, 0.0), (0.0, 0.0, 0.1, 0.0),
              (0.0, 0.0, 0.0, 0.1))
Q2_DEFAULT = N1_DEFAULT
# Ridge scales of the windowed least squares (docs/control.md, "Regularisation"): about 4.6
# encoder counts of position spread and 2 rad/s of velocity spread. With 0.25-degree quantisation
# the velocity estimate jumps at every count change; fitting the velocity columns to that noise
# (ridge 0.05 rad/s) drives the loop unstable in simulation. The ASSC, whose position columns
# must also carry the offset, uses a smaller position ridge (its shrinkage biases xi_hat).
RIDGE_Q_DEFAULT_RAD = 0.02
RIDGE_Q_ASSC_DEFAULT_RAD = 0.01
RIDGE_QD_DEFAULT_RAD_S = 2.0
# Innovation gate (docs/control.md section 5.1): in every tracking run |y - x_hat_a| stays
# below 0.0049 rad (1.1 encoder counts, the cold start included); 0.02 rad is 4.6 counts.
INNOVATION_RESET_DEFAULT_RAD = 0.02

# The service design (docs/control.md, "The service design"): the same scheme, gains from
# bandwidths. K^T places (s + w_c)^2 per axis: kp = w_c^2 = 400 s^-2 clears the largest
# gravity gradient of the elevation, m2 gr lcm2 / d22 = 72.4 s^-2, 5.5 times. L* places
# (s + w_o)^2, w_o = 6 w_c; L(0) starts at 200 rad/s, for a fast capture of the weight at a
# start, and Eq. (10) carries it down to L* (less encoder noise in steady state).
SERVICE_BANDWIDTH_RAD_S = 20.0
SERVICE_OBSERVER_BANDWIDTH_RAD_S = 120.0
SERVICE_OBSERVER_START_RAD_S = 200.0
SERVICE_WINDOW_S = 0.1
SERVICE_APPROACH_RATE_RAD_S = 1.0
SERVICE_XI_MAX_RAD_S2 = 150.0


def bandwidth_k_t(w_c):
    """K^T (2 x 4) placing both closed-loop poles of each axis at -w_c [rad/s] (Gao's rule)."""
    return ((w_c * w_c, 0.0, 2.0 * w_c, 0.0), (0.0, w_c * w_c, 0.0, 2.0 * w_c))


def bandwidth_l(w_o):
    """L (4 x 2) placing both observer poles of each axis at -w_o [rad/s] (Gao's rule)."""
    return ((2.0 * w_o, 0.0), (0.0, 2.0 * w_o), (w_o * w_o, 0.0), (0.0, w_o * w_o))


def service_fields():
    """Return the fields of the service preset that differ from the paper's configuration."""
    return {'k_t': bandwidth_k_t(SERVICE_BANDWIDTH_RAD_S),
            'l_star': bandwidth_l(SERVICE_OBSERVER_BANDWIDTH_RAD_S),
            'l0': bandwidth_l(SERVICE_OBSERVER_START_RAD_S),
            'window_s': SERVICE_WINDOW_S,
            'approach_rate_max_rad_s': (SERVICE_APPROACH_RATE_RAD_S,) * 2,
            'xi_max_rad_s2': (SERVICE_XI_MAX_RAD_S2,) * 2}


def _axis_block(matrix, axis):
    """Extract the 2 x 2 block of a 4 x 4 matrix on rows/columns (axis, axis + 2)."""
    idx = (axis, axis + 2)
    return matrix[np.ix_(idx, idx)]


def _check_decoupled_square(name, matrix):
    """Refuse a 4 x 4 weight with entries between the azimuth and elevation rows."""
    for i in range(4):
        for j in range(4):
            if (i % 2) != (j % 2) and matrix[i, j] != 0.0:
                raise ConfigError(
                    f'{name}[{i}][{j}]={float(matrix[i, j])!r} couples the azimuth and '
                    'elevation axes; the kernel integrates S and L per axis and supports only '
                    'per-axis block-diagonal weights')


def _check_decoupled_gain(name, matrix, transposed):
    """Refuse a gain that couples the axes: K^T (2 x 4, transposed) or L (4 x 2)."""
    rows, cols = matrix.shape
    for i in range(rows):
        for j in range(cols):
            # State index j (K^T) or i (L) belongs to axis index % 2.
            coupled = (j % 2) != i if transposed else (i % 2) != j
            if coupled and matrix[i, j] != 0.0:
                raise ConfigError(f'{name}[{i}][{j}]={float(matrix[i, j])!r} couples the axes; '
                                  'only per-axis decoupled gains are supported')


def _symmetric_pd(name, matrix):
    """Refuse a weight that is not symmetric positive definite."""
    if not np.allclose(matrix, matrix.T, rtol=0.0, atol=1e-12 * max(1.0, np.abs(matrix).max())):
        raise ConfigError(f'{name}={matrix.tolist()!r} must be symmetric')
    eig = np.linalg.eigvalsh(0.5 * (matrix + matrix.T))
    if eig.min() <= 0.0:
        raise ConfigError(f'{name}={matrix.tolist()!r} must be positive definite '
                          f'(eigenvalues {eig.tolist()})')


@dataclass(frozen=True)
class AadrcConfig:
    """
    Configuration of the adaptive ADRC, validated at construction.

    Matrices are given as nested tuples in the paper's orientation, on the state
    x = [q1, q2, q1dot, q2dot] (Eq. (5)). The defaults are the paper's configuration with the
    project's decisions (docs/control.md); :meth:`preset` builds the alternatives.

    Parameters
    ----------
    k_t : tuple of tuple of float
        Control gain K^T of Eq. (13), 2 x 4. A - B K^T must be Hurwitz. [1/s^2, 1/s]
    l_star : tuple of tuple of float
        Target injection gain L* of Eq. (8), 4 x 2 (column i = axis i). A - L* C Hurwitz.
    l0 : tuple of tuple of float
        Initial injection gain L(0), 4 x 2; A - L(0) C Hurwitz, and A - L(t) C must stay
        Hurwitz along the adaptation (checked).
    l1 : float
        Adaptation gain l1 of Eq. (8).
    n1, n2, q2 : tuple of tuple of float
        Weights N1, N2, Q2 of the Riccati equation (10), 4 x 4 symmetric positive definite,
        per-axis block diagonal.
    s0_scale : float
        S(0) = s0_scale * S_plus, S_plus the attracting equilibrium of Eq. (10); >= 1 keeps
        S(t) >= S_plus > 0 for all t.
    window_s : float
        Length nu of the least-squares window of Eqs. (16)-(18), rounded to whole samples of
        ``dt_s``; must exceed one sample. [s]
    ridge_q_rad : float
        Ridge scale for the position columns of Lambda_1 (excitation floor). [rad]
    ridge_qd_rad_s : float
        Ridge scale for the velocity columns of Lambda_1. [rad/s]
    xi_max_rad_s2 : tuple of float
        Bound on |xi_hat| per axis, applied in the control law and the observer. [rad/s^2]
    innovation_reset_rad : tuple of float
        Innovation gate per axis: when |y - x_hat_a| exceeds it at a sample, the observer's
        position restarts at the measurement and the sample is kept out of the window (the
        fix of the run-away, docs/control.md section 5.1); 0 turns the gate off. [rad]
    approach_rate_max_rad_s : tuple of float
        Bound on the approach rate the position term of Eq. (13) asks for: kp e is limited to
        (kd + b/d) times it, so a large error closes at about this rate instead of saturating
        the actuator; 0 (the paper) leaves Eq. (13) linear. [rad/s]
    u_rate_max_nm_s : tuple of float
        Slew limit of the command per axis, applied after the saturation; the observer and the
        window take the limited command, the torque applied. 0: no limit. [N m/s]
    cond_every_steps : int
        The condition number is recomputed every so many samples (held in between).
    u_max_nm : tuple of float
        Saturation of the command per axis. [N m]
    safe_effort_nm : tuple of float
        Command output on a fault (non-finite input). [N m]
    fault_reinit_steps : int
        After this many consecutive faults, the next finite sample re-initialises x_hat from the
        measurement; shorter outages continue from the held state.
    dt_s : float
        Nominal sample time, sets the window length in samples and the sampled-loop checks. [s]
    model : NominalModel
        The known inertia model.

    """

    offset_column: ClassVar[bool] = True
    name: ClassVar[str] = 'aadrc'

    k_t: tuple = K_T_MODEL
    l_star: tuple = L_STAR_MODEL
    l0: tuple = L0_DEFAULT
    l1: float = L1_PAPER
    n1: tuple = N1_DEFAULT
    n2: tuple = N2_DEFAULT
    q2: tuple = Q2_DEFAULT
    s0_scale: float = 1.0
    window_s: float = 0.25
    ridge_q_rad: float = RIDGE_Q_DEFAULT_RAD
    ridge_qd_rad_s: float = RIDGE_QD_DEFAULT_RAD_S
    xi_max_rad_s2: tuple = (1.0e3, 1.0e3)
    innovation_reset_rad: tuple = (INNOVATION_RESET_DEFAULT_RAD, INNOVATION_RESET_DEFAULT_RAD)
    approach_rate_max_rad_s: tuple = (0.0, 0.0)
    u_rate_max_nm_s: tuple = (0.0, 0.0)
    cond_every_steps: int = 100
    u_max_nm: tuple = (U_MAX_DEFAULT_NM, U_MAX_DEFAULT_NM)
    safe_effort_nm: tuple = (0.0, 0.0)
    fault_reinit_steps: int = 100
    dt_s: float = 1.0e-3
    model: NominalModel = field(default_factory=NominalModel)

    _params: np.ndarray = field(init=False, repr=False, compare=False)
    _s_plus: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        """Validate every field and derive the kernel parameters."""
        k_t = _checks.matrix('k_t', self.k_t, (2, 4))
        l_star = _checks.matrix('l_star', self.l_star, (4, 2))
        l0 = _checks.matrix('l0', self.l0, (4, 2))
        n1 = _checks.matrix('n1', self.n1, (4, 4))
        n2 = _checks.matrix('n2', self.n2, (4, 4))
        q2 = _checks.matrix('q2', self.q2, (4, 4))
        _check_decoupled_gain('k_t', k_t, transposed=True)
        _check_decoupled_gain('l_star', l_star, transposed=False)
        _check_decoupled_gain('l0', l0, transposed=False)
        for name, matrix in (('n1', n1), ('n2', n2), ('q2', q2)):
            _check_decoupled_square(name, matrix)
            _symmetric_pd(name, matrix)
        set_ = object.__setattr__
        for name, matrix in (('k_t', k_t), ('l_star', l_star), ('l0', l0), ('n1', n1),
                             ('n2', n2), ('q2', q2)):
            set_(self, name, _checks.as_nested_tuple(matrix))
        set_(self, 'l1', _checks.positive('l1', self.l1))
        s0_scale = _checks.finite('s0_scale', self.s0_scale)
        if s0_scale < 1.0:
            raise ConfigError(f's0_scale={self.s0_scale!r} must be >= 1 (S(0) >= S_plus keeps '
                              'S(t) positive definite)')
        set_(self, 's0_scale', s0_scale)
        set_(self, 'dt_s', _checks.positive('dt_s', self.dt_s))
        set_(self, 'window_s', _checks.positive('window_s', self.window_s))
        if self.window_samples < 2:
            raise ConfigError(f'window_s={self.window_s!r} must be longer than one sample '
                              f'(dt_s={self.dt_s!r})')
        set_(self, 'ridge_q_rad', _checks.positive('ridge_q_rad', self.ridge_q_rad))
        set_(self, 'ridge_qd_rad_s', _checks.positive('ridge_qd_rad_s', self.ridge_qd_rad_s))
        set_(self, 'xi_max_rad_s2', _checks.pair('xi_max_rad_s2', self.xi_max_rad_s2,
                                                 _checks.positive))
        for name in ('innovation_reset_rad', 'approach_rate_max_rad_s', 'u_rate_max_nm_s'):
            set_(self, name, _checks.pair(name, getattr(self, name), _checks.non_negative))
        set_(self, 'cond_every_steps', _checks.count('cond_every_steps',
                                                     self.cond_every_steps, 1))
        set_(self, 'u_max_nm', _checks.pair('u_max_nm', self.u_max_nm, _checks.positive))
        safe = _checks.pair('safe_effort_nm', self.safe_effort_nm)
        for axis in range(2):
            if abs(safe[axis]) > self.u_max_nm[axis]:
                raise ConfigError(f'safe_effort_nm[{axis}]={safe[axis]!r} exceeds '
                                  f'u_max_nm[{axis}]={self.u_max_nm[axis]!r}')
        set_(self, 'safe_effort_nm', safe)
        set_(self, 'fault_reinit_steps', _checks.count('fault_reinit_steps',
                                                       self.fault_reinit_steps, 1))
        if not isinstance(self.model, NominalModel):
            raise ConfigError(f'model={self.model!r} must be a NominalModel')

        ac = gains.A_PLANT - gains.B_PLANT @ k_t
        if gains.spectral_abscissa(ac) >= 0.0:
            raise GainError(f'k_t={self.k_t!r}: A - B K^T is not Hurwitz (eigenvalues '
                            f'{np.linalg.eigvals(ac).tolist()})')
        for name, gain in (('l_star', l_star), ('l0', l0)):
            ao = gains.A_PLANT - gain @ gains.C_PLANT
            if gains.spectral_abscissa(ao) >= 0.0:
                raise GainError(f'{name}={getattr(self, name)!r}: A - L C is not Hurwitz '
                                f'(eigenvalues {np.linalg.eigvals(ao).tolist()})')
        r = np.linalg.inv(n2)
        q = gains.A_PLANT.T @ n1 @ gains.A_PLANT + q2
        s_plus = np.zeros((4, 4))
        for axis in range(2):
            try:
                sp, _ = gains.forward_riccati_equilibria(
                    _axis_block(ac, axis), _axis_block(r, axis), _axis_block(q, axis))
            except GainError as error:
                raise GainError(f'n1, n2, q2 with k_t={self.k_t!r}, axis {axis}: '
                                f'{error}') from None
            idx = (axis, axis + 2)
            s_plus[np.ix_(idx, idx)] = sp
        set_(self, '_s_plus', s_plus)
        if self.dt_s > self.dt_max_s:
            raise GainError(f'dt_s={self.dt_s!r} exceeds the RK4 stability bound of the '
                            f'observer and gain ODEs, dt_max_s={self.dt_max_s:.6g}')
        self._check_gain_path(ac, r, q, l_star, l0)
        self._check_sampled_loop(k_t, l_star, 'l_star')
        self._check_sampled_loop(k_t, l0, 'l0')
        set_(self, '_params', self._pack(k_t, l_star, r, q))
        self._params.setflags(write=False)

    # ------------------------------------------------------------------------------------------
    @property
    def dt_max_s(self):
        """
        Largest sample length the kernel accepts: RK4 stability of its observer and gain ODEs.

        The fastest rate is the largest |eigenvalue| of A - L C for L* and L(0) (L moves
        between them) and of the Riccati linearisation at S(0) (rates up to
        2 |eig(Ac + N2^-1 S(0))|). A longer sample makes the kernel output the safe command.
        """
        rates = []
        for gain in (np.array(self.l_star), np.array(self.l0)):
            rates.append(np.abs(np.linalg.eigvals(gains.A_PLANT - gain @ gains.C_PLANT)).max())
        ac, r, _ = self.riccati_matrices()
        rates.append(2.0 * np.abs(np.linalg.eigvals(ac + r @ (self.s0_scale * self._s_plus)))
                     .max())
        return RK4_STABLE_LAMBDA_H / float(max(rates))

    @property
    def window_samples(self):
        """Window length nu in samples of ``dt_s`` (rounded)."""
        return int(round(self.window_s / self.dt_s))

    def state_size(self):
        """
        Return the length of this controller's state vector.

        Returns
        -------
        int
            Fixed part plus the ring buffer of the window (6 floats a sample).

        """
        return windowed_ls.ST_RING + windowed_ls.RING_STRIDE * self.window_samples

    def params(self):
        """
        Return the kernel parameter array (a fresh, writeable copy).

        Returns
        -------
        numpy.ndarray
            float64[N_PARAMS].

        """
        return self._params.copy()

    def s_plus(self):
        """
        Return the attracting equilibrium S_plus of the Riccati ODE (10).

        Returns
        -------
        numpy.ndarray
            4 x 4, per-axis block structure.

        """
        return self._s_plus.copy()

    def riccati_matrices(self):
        """
        Return (Ac, R, Q) of Eq. (10): A - B K^T, N2^-1 and A^T N1 A + Q2.

        Returns
        -------
        tuple of numpy.ndarray
            Three 4 x 4 matrices.

        """
        k_t = np.array(self.k_t)
        ac = gains.A_PLANT - gains.B_PLANT @ k_t
        return (ac, np.linalg.inv(np.array(self.n2)),
                gains.A_PLANT.T @ np.array(self.n1) @ gains.A_PLANT + np.array(self.q2))

    @classmethod
    def paper(cls, **overrides):
        """
        Build the paper's configuration (Section 4.1) with the project's decisions.

        Parameters
        ----------
        **overrides
            Fields to change.

        Returns
        -------
        AadrcConfig
            The configuration.

        """
        return cls(**overrides)

    @classmethod
    def preset(cls, name, **overrides):
        """
        Build a named variant of the paper's configuration.

        Parameters
        ----------
        name : str
            ``'paper'`` (the decisions of docs/control.md: K^T of the stated model reference,
            L* = [40, 1400], L(0) = the printed L* matrix), ``'printed_k'`` (K^T exactly as
            printed, 69 in the position column; unstable at noon, kept for the analysis),
            ``'l_star_printed'`` (L* = L(0) = the printed matrix, no adaptation) or
            ``'l_star_formula'`` (L* = l1 [2 zeta wn, wn^2] = [4, 140] as the printed formula
            says; unstable in the loop) or ``'service'`` (the service design of docs/control.md:
            K^T and L* from the bandwidths w_c = 20 and w_o = 120 rad/s, a 0.1 s window, the
            approach rate bounded at 1 rad/s; pass ``model=`` with what is known of the mount).
        **overrides
            Fields to change.

        Returns
        -------
        AadrcConfig
            The configuration.

        """
        if name == 'paper':
            fields = {}
        elif name == 'printed_k':
            fields = {'k_t': K_T_PRINTED}
        elif name == 'l_star_printed':
            fields = {'l_star': L_STAR_PRINTED, 'l0': L_STAR_PRINTED}
        elif name == 'l_star_formula':
            fields = {'l_star': L_STAR_FORMULA}
        elif name == 'service':
            fields = service_fields()
        else:
            raise ConfigError(f'name={name!r} is not a preset of {cls.__name__} (paper, '
                              'service, printed_k, l_star_printed, l_star_formula)')
        fields.update(overrides)
        return cls(**fields)

    # ------------------------------------------------------------------------------------------
    def _pack(self, k_t, l_star, r, q):
        p = np.zeros(N_PARAMS)
        for axis in range(2):
            p[P_KP + axis] = k_t[axis, axis]
            p[P_KD + axis] = k_t[axis, axis + 2]
            p[P_LSTAR + 2 * axis] = l_star[axis, axis]
            p[P_LSTAR + 2 * axis + 1] = l_star[axis + 2, axis]
            rb = _axis_block(r, axis)
            qb = _axis_block(q, axis)
            p[P_R + 3 * axis:P_R + 3 * axis + 3] = (rb[0, 0], rb[0, 1], rb[1, 1])
            p[P_Q + 3 * axis:P_Q + 3 * axis + 3] = (qb[0, 0], qb[0, 1], qb[1, 1])
            p[P_UMAX + axis] = self.u_max_nm[axis]
            p[P_SAFE + axis] = self.safe_effort_nm[axis]
            p[P_XIMAX + axis] = self.xi_max_rad_s2[axis]
            p[P_GATE + axis] = self.innovation_reset_rad[axis]
            p[P_VMAX + axis] = self.approach_rate_max_rad_s[axis]
            p[P_RATE + axis] = self.u_rate_max_nm_s[axis]
        p[P_L1] = self.l1
        p[P_SIGMA:P_SIGMA + 4] = (self.ridge_q_rad, self.ridge_q_rad, self.ridge_qd_rad_s,
                                  self.ridge_qd_rad_s)
        p[P_NWIN] = self.window_samples
        p[P_OFFSET] = 1.0 if self.offset_column else 0.0
        p[P_COND_EVERY] = self.cond_every_steps
        p[P_REINIT] = self.fault_reinit_steps
        p[P_MODEL:P_MODEL + N_MODEL_PARAMS] = self.model.params()
        # With S(0) = S_plus the Riccati solution is S(t) = S_plus for all t, and Eq. (8) is
        # linear with a constant matrix: L(t+h) - L* = exp(-l1 S_plus h) (L(t) - L*) exactly.
        p[P_GAIN_EXACT] = 1.0 if self.s0_scale == 1.0 else 0.0
        p[P_DT_NOM] = self.dt_s
        p[P_DT_MAX] = self.dt_max_s
        for axis in range(2):
            e = scipy.linalg.expm(-self.l1 * self.dt_s * _axis_block(self._s_plus, axis))
            p[P_EXP + 4 * axis:P_EXP + 4 * axis + 4] = e.ravel()
        return p

    def _check_gain_path(self, ac, r, q, l_star, l0):
        """Check that A - L(t) C stays Hurwitz while L(t) adapts from L(0) to L* (Eq. (8))."""
        for axis in range(2):
            acb = _axis_block(ac, axis)
            rb = _axis_block(r, axis)
            qb = _axis_block(q, axis)
            s0 = self.s0_scale * _axis_block(self._s_plus, axis)
            target = np.array([l_star[axis, axis], l_star[axis + 2, axis]])
            start = np.array([l0[axis, axis], l0[axis + 2, axis]])

            def rhs(_t, y, acb=acb, rb=rb, qb=qb, target=target):
                s = np.array([[y[0], y[1]], [y[1], y[2]]])
                ds = gains.riccati_rhs(s, acb, rb, qb)
                dl = self.l1 * s @ (target - y[3:5])
                return [ds[0, 0], ds[0, 1], ds[1, 1], dl[0], dl[1]]

            rate = self.l1 * float(np.linalg.eigvalsh(_axis_block(self._s_plus, axis)).min())
            t_end = 20.0 / rate
            y0 = [s0[0, 0], s0[0, 1], s0[1, 1], start[0], start[1]]
            sol = scipy.integrate.solve_ivp(rhs, (0.0, t_end), y0, method='LSODA', rtol=1e-8,
                                            atol=1e-10, dense_output=True)
            if not sol.success:
                raise GainError(f'l0, l_star: the gain adaptation of axis {axis} could not be '
                                f'integrated ({sol.message})')
            times = np.concatenate([np.linspace(0.0, t_end, 2001),
                                    np.geomspace(1e-6, t_end, 500)])
            path = sol.sol(times)
            if path[3].min() <= 0.0 or path[4].min() <= 0.0:
                raise GainError(f'l0={self.l0!r}: on axis {axis} the adapted gain L(t) of Eq. (8) '
                                'leaves the positive quadrant on its way to L*, so A - L(t) C '
                                'stops being Hurwitz')
            # A symmetric 2 x 2 matrix is positive definite iff s_qq > 0 and det > 0.
            if path[0].min() <= 0.0 or (path[0] * path[2] - path[1] ** 2).min() <= 0.0:
                raise GainError(f's0_scale={self.s0_scale!r}: S(t) of Eq. (10) loses positive '
                                f'definiteness on axis {axis}')

    def _check_sampled_loop(self, k_t, gain, name):
        """Check the sampled nominal loop (double integrator, RK4 observer, Eq. (13))."""
        h = self.dt_s
        ad, bd = gains.zoh(gains.A_PLANT, gains.B_PLANT, h)
        f = gains.A_PLANT - gain @ gains.C_PLANT
        p, qm = gains.rk4_affine_step(f, h)
        # State [x (4), x_hat (4)]; v = -K^T x_hat (reference 0, nominal plant, xi_hat = 0).
        m = np.zeros((8, 8))
        m[:4, :4] = ad
        m[:4, 4:] = -bd @ k_t
        m[4:, :4] = qm @ gain @ gains.C_PLANT
        m[4:, 4:] = p - qm @ gains.B_PLANT @ k_t
        rho = gains.spectral_radius(m)
        if rho >= 1.0:
            raise GainError(f'k_t={self.k_t!r} with {name}: the loop sampled at dt_s={h!r} is '
                            f'unstable (spectral radius {rho:.6f})')


@dataclass(frozen=True)
class AsscConfig(AadrcConfig):
    """
    Configuration of the ASSC: the AADRC scheme with Lambda-hat x_hat (no offset column).

    Same fields and checks as :class:`AadrcConfig`; Section 4.2 uses the same gains. Only the
    default position ridge differs (0.01 rad instead of 0.02 rad): without the offset column the
    position columns must carry the gravity offset, and the ridge's shrinkage of that fit is a
    steady bias of xi_hat that the weak position gain turns into tracking error.

    """

    offset_column: ClassVar[bool] = False
    name: ClassVar[str] = 'assc'

    ridge_q_rad: float = RIDGE_Q_ASSC_DEFAULT_RAD


# ----------------------------------------------------------------------------------------------
def init_state(config, q_meas_rad):
    """
    Return the initial state: bumpless start from the first measurement.

    x_hat = [q_meas, 0, 0], S = s0_scale S_plus, L = L(0), Lambda-hat = 0 (the window is empty,
    so the first samples fit the disturbance from scratch), window anchored at x_hat. The
    same function implements ``reset``.

    Parameters
    ----------
    config : AadrcConfig or AsscConfig
        Configuration.
    q_meas_rad : sequence of float
        Measured joint positions (azimuth, elevation). [rad]

    Returns
    -------
    numpy.ndarray
        float64[config.state_size()].

    Raises
    ------
    MeasurementError
        If the measurement is not two finite numbers.

    """
    q = _checks.start_pose(q_meas_rad)
    state = np.zeros(config.state_size())
    state[ST_X_HAT:ST_X_HAT + 2] = q
    s_plus = config.s_plus()
    l0 = np.array(config.l0)
    for axis in range(2):
        s = config.s0_scale * _axis_block(s_plus, axis)
        state[ST_S + 3 * axis:ST_S + 3 * axis + 3] = (s[0, 0], s[0, 1], s[1, 1])
        state[ST_L + 2 * axis] = l0[axis, axis]
        state[ST_L + 2 * axis + 1] = l0[axis + 2, axis]
    state[ST_COND] = 1.0
    state[windowed_ls.ST_ANCHOR:windowed_ls.ST_ANCHOR + 4] = state[ST_X_HAT:ST_X_HAT + 4]
    return state


# ----------------------------------------------------------------------------------------------
@jit.njit(cache=True, error_model='numpy')
def _gain_rhs(kp, kd, rqq, rqv, rvv, qqq, qqv, qvv, l1, la_star, lb_star,
              sqq, sqv, svv, la, lb):
    """Right-hand sides of Eq. (10) and Eq. (8) for one axis block."""
    # Eq. (10): dS/dt = -(Ac^T S + S Ac + S N2^-1 S + A^T N1 A + Q2), Ac = [[0, 1], [-kp, -kd]].
    a00 = -2.0 * kp * sqv
    a01 = sqq - kd * sqv - kp * svv
    a11 = 2.0 * (sqv - kd * svv)
    sr00 = sqq * rqq + sqv * rqv
    sr01 = sqq * rqv + sqv * rvv
    sr10 = sqv * rqq + svv * rqv
    sr11 = sqv * rqv + svv * rvv
    dsqq = -(a00 + sr00 * sqq + sr01 * sqv + qqq)
    dsqv = -(a01 + sr00 * sqv + sr01 * svv + qqv)
    dsvv = -(a11 + sr10 * sqv + sr11 * svv + qvv)
    # Eq. (8): dL/dt = l1 S (L* - L).
    ea = la_star - la
    eb = lb_star - lb
    return dsqq, dsqv, dsvv, l1 * (sqq * ea + sqv * eb), l1 * (sqv * ea + svv * eb)


@jit.njit(cache=True, error_model='numpy')
def _advance_gains(params, st, axis, h):
    """Advance S and L of one axis by one RK4 step of Eqs. (10) and (8)."""
    kp = params[P_KP + axis]
    kd = params[P_KD + axis]
    rqq = params[P_R + 3 * axis]
    rqv = params[P_R + 3 * axis + 1]
    rvv = params[P_R + 3 * axis + 2]
    qqq = params[P_Q + 3 * axis]
    qqv = params[P_Q + 3 * axis + 1]
    qvv = params[P_Q + 3 * axis + 2]
    l1 = params[P_L1]
    las = params[P_LSTAR + 2 * axis]
    lbs = params[P_LSTAR + 2 * axis + 1]
    s0 = st[ST_S + 3 * axis]
    s1 = st[ST_S + 3 * axis + 1]
    s2 = st[ST_S + 3 * axis + 2]
    g0 = st[ST_L + 2 * axis]
    g1 = st[ST_L + 2 * axis + 1]
    a0, a1, a2, a3, a4 = _gain_rhs(kp, kd, rqq, rqv, rvv, qqq, qqv, qvv, l1, las, lbs,
                                   s0, s1, s2, g0, g1)
    hh = 0.5 * h
    b0, b1, b2, b3, b4 = _gain_rhs(kp, kd, rqq, rqv, rvv, qqq, qqv, qvv, l1, las, lbs,
                                   s0 + hh * a0, s1 + hh * a1, s2 + hh * a2, g0 + hh * a3,
                                   g1 + hh * a4)
    c0, c1, c2, c3, c4 = _gain_rhs(kp, kd, rqq, rqv, rvv, qqq, qqv, qvv, l1, las, lbs,
                                   s0 + hh * b0, s1 + hh * b1, s2 + hh * b2, g0 + hh * b3,
                                   g1 + hh * b4)
    d0, d1, d2, d3, d4 = _gain_rhs(kp, kd, rqq, rqv, rvv, qqq, qqv, qvv, l1, las, lbs,
                                   s0 + h * c0, s1 + h * c1, s2 + h * c2, g0 + h * c3,
                                   g1 + h * c4)
    h6 = h / 6.0
    st[ST_S + 3 * axis] = s0 + h6 * (a0 + 2.0 * (b0 + c0) + d0)
    st[ST_S + 3 * axis + 1] = s1 + h6 * (a1 + 2.0 * (b1 + c1) + d1)
    st[ST_S + 3 * axis + 2] = s2 + h6 * (a2 + 2.0 * (b2 + c2) + d2)
    st[ST_L + 2 * axis] = g0 + h6 * (a3 + 2.0 * (b3 + c3) + d3)
    st[ST_L + 2 * axis + 1] = g1 + h6 * (a4 + 2.0 * (b4 + c4) + d4)


@jit.njit(cache=True, error_model='numpy')
def _observer_rk4(a, b, y, w, la, lb, beta, h):
    """
    One RK4 step of one axis of Eq. (7) with y and w = xi_hat + G u held over the step.

    x_a' = x_b + l_a (y - x_a),  x_b' = w - beta x_b + l_b (y - x_a), where beta = b / d is the
    known damping of the nominal model (0 for the paper's model, which leaves Eq. (7) as
    printed).
    """
    k1a = b + la * (y - a)
    k1b = w + lb * (y - a) - beta * b
    a2 = a + 0.5 * h * k1a
    b2 = b + 0.5 * h * k1b
    k2a = b2 + la * (y - a2)
    k2b = w + lb * (y - a2) - beta * b2
    a3 = a + 0.5 * h * k2a
    b3 = b + 0.5 * h * k2b
    k3a = b3 + la * (y - a3)
    k3b = w + lb * (y - a3) - beta * b3
    a4 = a + h * k3a
    b4 = b + h * k3b
    k4a = b4 + la * (y - a4)
    k4b = w + lb * (y - a4) - beta * b4
    h6 = h / 6.0
    return (a + h6 * (k1a + 2.0 * (k2a + k3a) + k4a),
            b + h6 * (k1b + 2.0 * (k2b + k3b) + k4b))


@jit.njit(cache=True, error_model='numpy')
def _xi_hat(params, st, ncols, axis):
    """Evaluate xi_hat_i = Lambda-hat_i X-hat (Eq. (6)), clamped to +-xi_max."""
    base = ST_LAMBDA + ncols * axis
    xi = (st[base] * st[ST_X_HAT] + st[base + 1] * st[ST_X_HAT + 1]
          + st[base + 2] * st[ST_X_HAT + 2] + st[base + 3] * st[ST_X_HAT + 3])
    if ncols == 5:
        xi += st[base + 4]
    bound = params[P_XIMAX + axis]
    if not math.isfinite(xi):
        return 0.0
    return min(max(xi, -bound), bound)


@jit.njit(cache=True, error_model='numpy')
def _write_common(params, st, ncols, out):
    """Write the observer gain, Lambda-hat, condition number and x_hat fields of ``out``."""
    for i in range(4):
        out[layout.OUT_X_HAT + i] = st[ST_X_HAT + i]
    for i in range(2 * layout.OBSERVER_GAIN_MAX_ROWS):
        out[layout.OUT_OBSERVER_GAIN + i] = 0.0
    for axis in range(2):
        # L is 4 x 2, row-major, column = axis: rows axis (l_a) and axis + 2 (l_b).
        out[layout.OUT_OBSERVER_GAIN + 2 * axis + axis] = st[ST_L + 2 * axis]
        out[layout.OUT_OBSERVER_GAIN + 2 * (axis + 2) + axis] = st[ST_L + 2 * axis + 1]
    out[layout.OUT_OBSERVER_ROWS] = 4.0
    for i in range(2 * layout.LAMBDA_HAT_MAX_COLS):
        out[layout.OUT_LAMBDA_HAT + i] = st[ST_LAMBDA + i] if i < 2 * ncols else 0.0
    out[layout.OUT_LAMBDA_COLS] = ncols
    out[layout.OUT_GRAM_COND] = st[ST_COND]


@jit.njit(cache=True, error_model='numpy')
def _fault(params, st, inputs, ncols, out):
    """Output the safe command and hold the state (only the fault counter advances)."""
    st[ST_FAULTS] += 1.0
    for axis in range(2):
        out[layout.OUT_EFFORT + axis] = params[P_SAFE + axis]
        if params[P_RATE + axis] > 0.0:
            # The slew limit starts from what the actuator got: the safe command.
            st[ST_U_PREV + axis] = params[P_SAFE + axis]
        out[layout.OUT_EFFORT_UNSAT + axis] = params[P_SAFE + axis]
        out[layout.OUT_SATURATED + axis] = 0.0
        out[layout.OUT_XI_HAT + axis] = _xi_hat(params, st, ncols, axis)
        # NaN where the measurement or reference is not finite (the fault flag is set).
        out[layout.OUT_TRACKING_ERROR + axis] = (inputs[layout.IN_Q_MEAS + axis]
                                                 - inputs[layout.IN_Q_REF + axis])
    _write_common(params, st, ncols, out)
    out[layout.OUT_FAULT] = 1.0


@jit.njit(cache=True, error_model='numpy')
def adaptive_kernel(params, state, inputs, dt_s, state_out, out):
    """
    Advance the AADRC or ASSC by one control sample (see the module docstring).

    Parameters
    ----------
    params : numpy.ndarray
        float64[N_PARAMS] from ``config.params()``.
    state : numpy.ndarray
        float64[config.state_size()], from :func:`init_state` or a previous call.
    inputs : numpy.ndarray
        float64[8]: q_meas (2) [rad], q* (2) [rad], q*' (2) [rad/s], q*'' (2) [rad/s^2].
    dt_s : float
        Sample length h; the window keeps its length in samples. A non-finite, non-positive or
        longer than ``config.dt_max_s`` sample is a fault. [s]
    state_out : numpy.ndarray
        Receives the next state; may be ``state`` itself.
    out : numpy.ndarray
        float64[layout.N_OUT], receives the outputs.

    """
    if state.ctypes.data != state_out.ctypes.data:
        for i in range(state.shape[0]):
            state_out[i] = state[i]
    st = state_out
    offset_column = params[P_OFFSET] > 0.5
    ncols = 5 if offset_column else 4
    ok = math.isfinite(dt_s) and 0.0 < dt_s <= params[P_DT_MAX]
    for i in range(layout.N_IN):
        if not math.isfinite(inputs[i]):
            ok = False
    if not ok:
        _fault(params, st, inputs, ncols, out)
        return
    h = dt_s
    if st[ST_FAULTS] >= params[P_REINIT]:
        # Long outage: restart the estimate from the measurement, keep the disturbance model.
        for axis in range(2):
            st[ST_X_HAT + axis] = inputs[layout.IN_Q_MEAS + axis]
            st[ST_X_HAT + 2 + axis] = 0.0
    st[ST_FAULTS] = 0.0
    # Innovation gate (docs/control.md 5.1): an estimate that is far from the measurement (a
    # state held while the mount moved, a start that was not bumpless) restarts at the
    # measurement, and the sample stays out of the window: the observer's convergence
    # transient, l_b eps of up to l_b times the gap, is not a disturbance to be fitted.
    gated = False
    for axis in range(2):
        gate = params[P_GATE + axis]
        if gate > 0.0 and abs(inputs[layout.IN_Q_MEAS + axis] - st[ST_X_HAT + axis]) > gate:
            st[ST_X_HAT + axis] = inputs[layout.IN_Q_MEAS + axis]
            gated = True
    if gated:
        st[ST_INNOV_RESETS] += 1.0
    # The estimates and gains reported are those this sample's control law uses (at the
    # measurement instant, before the updates below).
    _write_common(params, st, ncols, out)

    d11, d22 = inertia(params, P_MODEL, inputs[layout.IN_Q_MEAS + 1])
    x_old0 = st[ST_X_HAT]
    x_old1 = st[ST_X_HAT + 1]
    x_old2 = st[ST_X_HAT + 2]
    x_old3 = st[ST_X_HAT + 3]
    w0 = 0.0
    w1 = 0.0
    for axis in range(2):
        d = d11 if axis == 0 else d22
        g = 1.0 / d
        damping = params[P_MODEL + MODEL_DAMPING + axis]
        beta = damping * g
        xi = _xi_hat(params, st, ncols, axis)
        # Eq. (13) with the feed-forward Eq. (12): u = G^-1 [q*'' - K^T (x_hat - x*) - xi_hat].
        e_q = st[ST_X_HAT + axis] - inputs[layout.IN_Q_REF + axis]
        e_qd = st[ST_X_HAT + 2 + axis] - inputs[layout.IN_QD_REF + axis]
        kp = params[P_KP + axis]
        kd = params[P_KD + axis]
        vmax = params[P_VMAX + axis]
        if damping == 0.0 and vmax == 0.0:
            # The paper's Eq. (13), as printed (the paper preset runs exactly this).
            v = inputs[layout.IN_QDD_REF + axis] - kp * e_q - kd * e_qd - xi
            u_unsat = d * v
        else:
            # Known damping: fed forward at the reference rate, and counted in the loop's
            # damping (never cancelled through the noisy velocity estimate).
            kd_c = max(kd - beta, 0.0)
            p_term = kp * e_q
            if vmax > 0.0:
                bound = (kd_c + beta) * vmax
                p_term = min(max(p_term, -bound), bound)
            v = inputs[layout.IN_QDD_REF + axis] - p_term - kd_c * e_qd - xi
            u_unsat = d * v + damping * inputs[layout.IN_QD_REF + axis]
        u_max = params[P_UMAX + axis]
        u = min(max(u_unsat, -u_max), u_max)
        rate = params[P_RATE + axis]
        if rate > 0.0:
            step_max = rate * h
            u_prev = st[ST_U_PREV + axis]
            u = min(max(u, u_prev - step_max), u_prev + step_max)
            st[ST_U_PREV + axis] = u
        out[layout.OUT_EFFORT + axis] = u
        out[layout.OUT_EFFORT_UNSAT + axis] = u_unsat
        out[layout.OUT_SATURATED + axis] = 1.0 if u != u_unsat else 0.0
        out[layout.OUT_XI_HAT + axis] = xi
        out[layout.OUT_TRACKING_ERROR + axis] = (inputs[layout.IN_Q_MEAS + axis]
                                                 - inputs[layout.IN_Q_REF + axis])
        # Eq. (7) with the applied input (after saturation and slew limit): structural
        # anti-windup of the observer and of the window.
        a_old = st[ST_X_HAT + axis]
        b_old = st[ST_X_HAT + 2 + axis]
        a_new, b_new = _observer_rk4(a_old, b_old, inputs[layout.IN_Q_MEAS + axis], xi + g * u,
                                     st[ST_L + 2 * axis], st[ST_L + 2 * axis + 1], beta, h)
        st[ST_X_HAT + axis] = a_new
        st[ST_X_HAT + 2 + axis] = b_new
        # Eq. (17) over one sample, as a rate, keeping the innovation term; the known damping
        # is not part of the generalised disturbance.
        w = (b_new - b_old) / h - g * u
        if beta != 0.0:
            w += beta * 0.5 * (b_old + b_new)
        if axis == 0:
            w0 = w
        else:
            w1 = w
    finite = math.isfinite(w0) and math.isfinite(w1)
    for i in range(4):
        if not math.isfinite(st[ST_X_HAT + i]):
            finite = False
    if not finite:
        # Cannot happen with validated gains and bounded inputs; never let it reach the output.
        st[ST_X_HAT] = inputs[layout.IN_Q_MEAS]
        st[ST_X_HAT + 1] = inputs[layout.IN_Q_MEAS + 1]
        st[ST_X_HAT + 2] = 0.0
        st[ST_X_HAT + 3] = 0.0
        _fault(params, st, inputs, ncols, out)
        return
    if not gated:
        windowed_ls.push(st, int(params[P_NWIN]), 0.5 * (x_old0 + st[ST_X_HAT]),
                         0.5 * (x_old1 + st[ST_X_HAT + 1]), 0.5 * (x_old2 + st[ST_X_HAT + 2]),
                         0.5 * (x_old3 + st[ST_X_HAT + 3]), w0, w1)
    want_cond = st[ST_COND_DUE] <= 0.0
    ok, cond = windowed_ls.solve(st, params, P_SIGMA, offset_column, ST_LAMBDA, want_cond)
    if not ok:
        st[windowed_ls.ST_LS_REJECTED] += 1.0
    if want_cond:
        st[ST_COND_DUE] = params[P_COND_EVERY] - 1.0
        if cond > 0.0:
            st[ST_COND] = cond
    else:
        st[ST_COND_DUE] -= 1.0
    out[layout.OUT_GRAM_COND] = st[ST_COND]
    if params[P_GAIN_EXACT] > 0.5 and h == params[P_DT_NOM]:
        for axis in range(2):
            ea = st[ST_L + 2 * axis] - params[P_LSTAR + 2 * axis]
            eb = st[ST_L + 2 * axis + 1] - params[P_LSTAR + 2 * axis + 1]
            e = P_EXP + 4 * axis
            st[ST_L + 2 * axis] = params[P_LSTAR + 2 * axis] + params[e] * ea + params[e + 1] * eb
            st[ST_L + 2 * axis + 1] = (params[P_LSTAR + 2 * axis + 1] + params[e + 2] * ea
                                       + params[e + 3] * eb)
    else:
        _advance_gains(params, st, 0, h)
        _advance_gains(params, st, 1, h)
    out[layout.OUT_FAULT] = 0.0
