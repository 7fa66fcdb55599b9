"""
The paper's chaotic disturbance: the first state of a Chen system, normalised by 0.01.

Chen system (Chen & Ueta 1999), with a time scale s mapping its natural time to seconds::

    x' = s a (y - x),   y' = s ((c - a) x - x z + c y),   z' = s (x y - b z)
    eta_i = gain * weight_i * x,   a = 35, b = 3, c = 28, gain = 0.01

Decisions (docs/sim.md, "Chen disturbance"):

- "normalisation factor of 0.01" is read as eta = 0.01 x: x spans about +-26 on the attractor
  (standard deviation 8.5), so eta spans about +-0.26 (std 0.085).
- Natural time units are seconds (s = 1): the paper gives no scaling; x then has its power
  between 1 and 3 Hz (spectral peak 1.7 Hz, 3.4 zero crossings per second), inside the
  bandwidth of the observers it is meant to challenge.
- Initial state (-10, 0, 37), a common choice in the Chen-system literature (the paper gives
  none); it lies near the attractor, so there is no long transient.
- Both axes receive the same signal (weights 1, 1); the level (acceleration, Eq. (2), or
  torque, Eq. (1)) is the plant's ``eta_level``.

RK4 at the plant's step. The system is deterministic and chaotic: runs with the same initial
state and step are bit-identical, while trajectories that differ by 1e-12 separate within
about 12 s (largest Lyapunov exponent, fitted, 1.8 per time unit).

References
----------
G. Chen, T. Ueta, "Yet another chaotic attractor", Int. J. Bifurcation and Chaos 9 (1999)
1465-1466, doi:10.1142/S0218127499001024.
S. I. Palomino-Resendiz et al., Mathematics 9 (2021) 2871, Section 4.2,
doi:10.3390/math9222871.

"""

import dataclasses
import math
from typing import NamedTuple

import numpy as np
from solartrack_core import jit
from solartrack_sim import _validate
from solartrack_sim.errors import InputError

#: Number of Chen states [x, y, z].
N_STATE = 3

# Parameter layout (float64[N_PARAMS]).
C_A = 0
C_B = 1
C_C = 2
C_SCALE = 3      # natural time units per second
C_GAIN = 4       # normalisation factor
C_W1 = 5         # weight on the azimuth axis
C_W2 = 6         # weight on the elevation axis
N_PARAMS = 7

STATUS_OK = 0
STATUS_BAD_INPUT = 1     # non-finite state or dt_s <= 0; z_out = z


@dataclasses.dataclass(frozen=True)
class ChenConfig:
    """
    Chen system and its mapping to the per-axis disturbance eta.

    Attributes
    ----------
    a, b, c : float
        Chen parameters (35, 3, 28 give the chaotic attractor).
    time_scale : float
        Natural time units per second. [1/s]
    gain : float
        Normalisation factor from the first state to eta (0.01 in the paper).
    weights : float or (float, float)
        Per-axis weights (azimuth, elevation).
    initial_state : (float, float, float)
        Initial [x, y, z].

    """

    a: float = 35.0
    b: float = 3.0
    c: float = 28.0
    time_scale: float = 1.0
    gain: float = 0.01
    weights: tuple = (1.0, 1.0)
    initial_state: tuple = (-10.0, 0.0, 37.0)

    def __post_init__(self):
        for name in ('a', 'b', 'c', 'time_scale'):
            object.__setattr__(self, name, _validate.positive(name, getattr(self, name)))
        object.__setattr__(self, 'gain', _validate.real('gain', self.gain))
        object.__setattr__(self, 'weights', _validate.pair('weights', self.weights,
                                                           _validate.real))
        try:
            items = tuple(self.initial_state)
        except TypeError:
            items = ()
        if len(items) != N_STATE:
            _validate.fail('initial_state', self.initial_state, 'must have three entries')
        object.__setattr__(self, 'initial_state', tuple(
            _validate.real(f'initial_state[{i}]', v) for i, v in enumerate(items)))

    @classmethod
    def paper(cls):
        """
        Return the disturbance of Section 4.2 as decided in the module docstring.

        Returns
        -------
        ChenConfig
            The configuration.

        """
        return cls()

    def params(self):
        """
        Pack the configuration into the kernel's parameter array.

        Returns
        -------
        numpy.ndarray
            float64[N_PARAMS], layout ``C_*``.

        """
        p = np.zeros(N_PARAMS)
        p[C_A] = self.a
        p[C_B] = self.b
        p[C_C] = self.c
        p[C_SCALE] = self.time_scale
        p[C_GAIN] = self.gain
        p[C_W1], p[C_W2] = self.weights
        return p

    def initial(self):
        """
        Return the initial state as a fresh array.

        Returns
        -------
        numpy.ndarray
            float64[3].

        """
        return np.array(self.initial_state, dtype=np.float64)


@jit.njit(cache=True, error_model='numpy')
def _rhs(p, x, y, z):
    s = p[C_SCALE]
    a = p[C_A]
    c = p[C_C]
    return (s * a * (y - x),
            s * ((c - a) * x - x * z + c * y),
            s * (x * y - p[C_B] * z))


@jit.njit(cache=True, error_model='numpy')
def chen_step_kernel(params, z, dt_s, z_out):
    """
    Advance the Chen system by one RK4 step; ``z`` and ``z_out`` may be the same array.

    Parameters
    ----------
    params : numpy.ndarray
        float64[N_PARAMS] from :meth:`ChenConfig.params`.
    z : numpy.ndarray
        float64[3] state [x, y, z]. [-]
    dt_s : float
        Step size. [s]
    z_out : numpy.ndarray
        float64[3] receiving the new state.

    Returns
    -------
    int
        ``STATUS_OK`` or ``STATUS_BAD_INPUT``.

    """
    x0 = z[0]
    y0 = z[1]
    w0 = z[2]
    if not (math.isfinite(x0) and math.isfinite(y0) and math.isfinite(w0)
            and math.isfinite(dt_s) and dt_s > 0.0):
        z_out[0] = x0
        z_out[1] = y0
        z_out[2] = w0
        return STATUS_BAD_INPUT
    h = dt_s
    k1x, k1y, k1z = _rhs(params, x0, y0, w0)
    k2x, k2y, k2z = _rhs(params, x0 + 0.5 * h * k1x, y0 + 0.5 * h * k1y, w0 + 0.5 * h * k1z)
    k3x, k3y, k3z = _rhs(params, x0 + 0.5 * h * k2x, y0 + 0.5 * h * k2y, w0 + 0.5 * h * k2z)
    k4x, k4y, k4z = _rhs(params, x0 + h * k3x, y0 + h * k3y, w0 + h * k3z)
    w = h / 6.0
    nx = x0 + w * (k1x + 2.0 * k2x + 2.0 * k3x + k4x)
    ny = y0 + w * (k1y + 2.0 * k2y + 2.0 * k3y + k4y)
    nz = w0 + w * (k1z + 2.0 * k2z + 2.0 * k3z + k4z)
    if not (math.isfinite(nx) and math.isfinite(ny) and math.isfinite(nz)):
        z_out[0] = x0
        z_out[1] = y0
        z_out[2] = w0
        return STATUS_BAD_INPUT
    z_out[0] = nx
    z_out[1] = ny
    z_out[2] = nz
    return STATUS_OK


@jit.njit(cache=True, error_model='numpy')
def chen_output_kernel(params, z, eta_out):
    """
    Write the per-axis disturbance eta_i = gain * weight_i * x.

    Parameters
    ----------
    params : numpy.ndarray
        float64[N_PARAMS] from :meth:`ChenConfig.params`.
    z : numpy.ndarray
        float64[3] state. [-]
    eta_out : numpy.ndarray
        float64[2] receiving eta, in the unit of the plant's ``eta_level``
        ([rad/s^2] or [N m]).

    """
    g = params[C_GAIN] * z[0]
    eta_out[0] = g * params[C_W1]
    eta_out[1] = g * params[C_W2]


class ChenOutput(NamedTuple):
    """Decoded output of :func:`step`."""

    eta: np.ndarray          # float64[2] disturbance after the step (plant's eta unit)


def step(config, state, dt_s):
    """
    Advance the Chen system by one integration step, wrapping :func:`chen_step_kernel`.

    Parameters
    ----------
    config : ChenConfig
        Configuration.
    state : array_like
        [x, y, z].
    dt_s : float
        Step size. [s]

    Returns
    -------
    numpy.ndarray
        New state float64[3].
    ChenOutput
        The disturbance after the step.

    Raises
    ------
    InputError
        If the state is non-finite or ``dt_s`` is not positive.

    """
    z = np.array(state, dtype=np.float64).reshape(N_STATE)
    params = config.params()
    z_new = np.empty(N_STATE)
    if chen_step_kernel(params, z, float(dt_s), z_new) != STATUS_OK:
        message = f'Chen step rejected: state={z!r}, dt_s={dt_s!r}'
        raise InputError(message)
    eta = np.empty(2)
    chen_output_kernel(params, z_new, eta)
    return z_new, ChenOutput(eta=eta)
