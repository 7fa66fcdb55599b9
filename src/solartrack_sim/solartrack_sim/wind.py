"""
Gusty wind and its torque on the collector about both joints.

Wind (horizontal, constant mean direction)::

    V = (U + u') e_w + v' e_l,   e_w = -[sin psi, cos psi, 0] (psi: direction it comes from)

u' (along the mean wind) and v' (lateral) are first-order Gauss-Markov (Ornstein-Uhlenbeck)
processes: the first-order (Dryden longitudinal) spectrum S(f) = 4 sigma^2 T / (1 + (2 pi f
T)^2) with standard deviation sigma and integral time scale T = L / U. Defaults follow the
surface-layer rules of thumb used by IEC 61400-1 for the length scale (L = 8.1 * 0.7 z, the
Kaimal integral scale) and the log law for the turbulence intensity (I_u = 1 / ln(z / z0)),
sigma_v = 0.8 sigma_u. The update is the exact discretisation

    u'_{k+1} = phi u'_k + sigma sqrt(1 - phi^2) n_k,   phi = exp(-dt / T),

driven by standard normal samples n_k that the engine passes in, so the kernel is
deterministic and the statistics are exact for any step size.

Load (flat-plate model of the collector, area A, chord c, centre on the pointing axis): the
wind pushes along the collector normal n with F = rho/2 C_N90 A |V| (V . n) (the "sine law"
C_N = C_N90 sin(alpha), alpha the angle between wind and plate), acting at the centre of
pressure, which moves from 0.2 c behind the windward edge (grazing wind) to the plate centre
(normal wind): x_cp / c = 0.2 + 0.3 alpha / (pi/2) (the classical empirical flat-plate law).
A force along n through a point of the pointing axis has no moment about either joint (both
axes meet on the pointing axis in Eq. (38)'s geometry), so the whole load torque comes from
the centre-of-pressure offset: tau = (p_cp x F) . axis, with the azimuth axis pointing down
(q1 is clockwise seen from above) and the elevation axis [cos q1, -sin q1, 0].

Drag on the links, skin friction and the vertical wind component are neglected.

Reference: S. I. Palomino-Resendiz et al., Mathematics 9 (2021) 2871, Section 4.3 ("wind
load which presented variations from 0 to 12 Km/h"), doi:10.3390/math9222871.
"""

import dataclasses
import math
from typing import NamedTuple

import numpy as np
from solartrack_core import jit
from solartrack_sim import _validate
from solartrack_sim.errors import InputError

#: Number of gust states [u', v'].
N_STATE = 2

#: Kilometres per hour in metres per second.
KM_H_M_S = 1.0 / 3.6

# Parameter layout (float64[N_PARAMS]).
W_U = 0            # mean wind speed [m/s]
W_DIR = 1          # direction the wind comes from, clockwise from north [rad]
W_SIGMA_U = 2      # longitudinal gust std [m/s]
W_SIGMA_V = 3      # lateral gust std [m/s]
W_T_U = 4          # longitudinal integral time scale [s]
W_T_V = 5          # lateral integral time scale [s]
W_RHO = 6          # air density [kg/m^3]
W_CN = 7           # normal-force coefficient of the plate facing the wind
W_AREA = 8         # collector area [m^2]
W_CHORD = 9        # collector chord (side of a square plate) [m]
N_PARAMS = 10

# Output layout of wind_torque_kernel (float64[N_OUT]).
OUT_TAU = 0        # 2: load torque about the joints [N m]
OUT_SPEED = 2      # horizontal wind speed |V| [m/s]
OUT_ALPHA = 3      # angle between the wind and the collector plane [rad]
N_OUT = 4

STATUS_OK = 0
STATUS_BAD_INPUT = 1


@dataclasses.dataclass(frozen=True)
class WindConfig:
    """
    Mean wind, turbulence and collector geometry.

    Attributes
    ----------
    mean_speed_m_s : float
        Mean wind speed U at the collector's height. [m/s]
    direction_rad : float
        Direction the wind comes from, clockwise from north. [rad]
    turbulence_intensity : float
        sigma_u / U.
    lateral_ratio : float
        sigma_v / sigma_u.
    length_scale_m : float
        Integral length scale L (time scale L / U). [m]
    min_speed_for_scale_m_s : float
        Lower bound on U when computing T = L / U, so that calm air has a finite time scale.
        [m/s]
    air_density_kg_m3 : float
        Air density. [kg/m^3]
    normal_force_coefficient : float
        C_N90 of the collector facing the wind (1.17 for a square flat plate).
    area_m2 : float
        Collector area. [m^2]
    chord_m : float
        Collector chord (side of a square plate). [m]

    """

    mean_speed_m_s: float = 6.0 * KM_H_M_S
    direction_rad: float = 0.0
    turbulence_intensity: float = 1.0 / math.log(1.0 / 0.05)
    lateral_ratio: float = 0.8
    length_scale_m: float = 8.1 * 0.7 * 1.0
    min_speed_for_scale_m_s: float = 0.5
    air_density_kg_m3: float = 1.225
    normal_force_coefficient: float = 1.17
    area_m2: float = 0.01
    chord_m: float = 0.1

    def __post_init__(self):
        for name in ('mean_speed_m_s', 'turbulence_intensity', 'lateral_ratio'):
            object.__setattr__(self, name, _validate.non_negative(name, getattr(self, name)))
        object.__setattr__(self, 'direction_rad', _validate.real('direction_rad',
                                                                 self.direction_rad))
        for name in ('length_scale_m', 'min_speed_for_scale_m_s', 'air_density_kg_m3',
                     'normal_force_coefficient', 'area_m2', 'chord_m'):
            object.__setattr__(self, name, _validate.positive(name, getattr(self, name)))

    @classmethod
    def test_bed(cls, direction_rad=0.0):
        """
        Return wind for the experiment's "0 to 12 km/h" at a Mexico City test bed.

        Mean 6 km/h with the log-law intensity at 1 m over open ground (z0 = 0.05 m,
        I_u = 0.33, sigma_u = 0.56 m/s), so that mean +- 3 sigma spans 0-12 km/h; air at
        2240 m (0.98 kg/m^3); a 100 mm x 100 mm collector (the luminosity sensor's head,
        assumed).

        Parameters
        ----------
        direction_rad : float
            Direction the wind comes from, clockwise from north. [rad]

        Returns
        -------
        WindConfig
            The configuration.

        """
        return cls(direction_rad=direction_rad, air_density_kg_m3=0.98)

    @classmethod
    def calm(cls):
        """
        Return still air (no load).

        Returns
        -------
        WindConfig
            The configuration.

        """
        return cls(mean_speed_m_s=0.0)

    @property
    def sigma_u_m_s(self):
        """Longitudinal gust standard deviation. [m/s]."""
        return self.turbulence_intensity * self.mean_speed_m_s

    @property
    def time_scale_s(self):
        """Longitudinal integral time scale L / max(U, U_min). [s]."""
        return self.length_scale_m / max(self.mean_speed_m_s, self.min_speed_for_scale_m_s)

    def params(self):
        """
        Pack the configuration into the kernel's parameter array.

        Returns
        -------
        numpy.ndarray
            float64[N_PARAMS], layout ``W_*``.

        """
        p = np.zeros(N_PARAMS)
        p[W_U] = self.mean_speed_m_s
        p[W_DIR] = self.direction_rad
        p[W_SIGMA_U] = self.sigma_u_m_s
        p[W_SIGMA_V] = self.lateral_ratio * self.sigma_u_m_s
        p[W_T_U] = self.time_scale_s
        # Lateral integral scale about a third of the longitudinal one (IEC 61400-1 ratio
        # 2.7 / 8.1 for the Kaimal model).
        p[W_T_V] = self.time_scale_s / 3.0
        p[W_RHO] = self.air_density_kg_m3
        p[W_CN] = self.normal_force_coefficient
        p[W_AREA] = self.area_m2
        p[W_CHORD] = self.chord_m
        return p


@jit.njit(cache=True, error_model='numpy')
def wind_step_kernel(params, w, normals, dt_s, w_out):
    """
    Advance the gust state [u', v'] by one exact Ornstein-Uhlenbeck step.

    ``w`` and ``w_out`` may be the same array.

    Parameters
    ----------
    params : numpy.ndarray
        float64[N_PARAMS] from :meth:`WindConfig.params`.
    w : numpy.ndarray
        float64[2] gust state. [m/s]
    normals : numpy.ndarray
        float64[2] standard normal samples. [-]
    dt_s : float
        Step size. [s]
    w_out : numpy.ndarray
        float64[2] receiving the new state. [m/s]

    Returns
    -------
    int
        ``STATUS_OK`` or ``STATUS_BAD_INPUT`` (non-finite input or dt_s <= 0; w_out = w).

    """
    u = w[0]
    v = w[1]
    if not (math.isfinite(u) and math.isfinite(v) and math.isfinite(normals[0])
            and math.isfinite(normals[1]) and math.isfinite(dt_s) and dt_s > 0.0):
        w_out[0] = u
        w_out[1] = v
        return STATUS_BAD_INPUT
    phi_u = math.exp(-dt_s / params[W_T_U])
    phi_v = math.exp(-dt_s / params[W_T_V])
    w_out[0] = phi_u * u + params[W_SIGMA_U] * math.sqrt(1.0 - phi_u * phi_u) * normals[0]
    w_out[1] = phi_v * v + params[W_SIGMA_V] * math.sqrt(1.0 - phi_v * phi_v) * normals[1]
    return STATUS_OK


@jit.njit(cache=True, error_model='numpy')
def wind_torque_kernel(params, w, q_rad, out):
    """
    Write the wind's load torque about both joints for the current gusts and pose.

    Parameters
    ----------
    params : numpy.ndarray
        float64[N_PARAMS] from :meth:`WindConfig.params`.
    w : numpy.ndarray
        float64[2] gust state [u', v']. [m/s]
    q_rad : numpy.ndarray
        float64[2] joint angles [q1, q2]. [rad]
    out : numpy.ndarray
        float64[N_OUT] receiving the outputs (layout ``OUT_*``).

    Returns
    -------
    int
        ``STATUS_OK`` or ``STATUS_BAD_INPUT`` (non-finite input: zero torque, NaN speed).

    """
    u = w[0]
    v = w[1]
    q1 = q_rad[0]
    q2 = q_rad[1]
    if not (math.isfinite(u) and math.isfinite(v) and math.isfinite(q1)
            and math.isfinite(q2)):
        out[OUT_TAU] = 0.0
        out[OUT_TAU + 1] = 0.0
        out[OUT_SPEED] = math.nan
        out[OUT_ALPHA] = math.nan
        return STATUS_BAD_INPUT
    # Wind vector in (east, north, up): mean plus gusts, blowing towards -[sin psi, cos psi].
    sp = math.sin(params[W_DIR])
    cp = math.cos(params[W_DIR])
    along = params[W_U] + u
    ve = -along * sp + v * cp
    vn = -along * cp - v * sp
    speed = math.sqrt(ve * ve + vn * vn)
    # Collector normal (pointing direction) for azimuth q1 clockwise from north.
    s1 = math.sin(q1)
    c1 = math.cos(q1)
    s2 = math.sin(q2)
    c2 = math.cos(q2)
    ne = s1 * c2
    nn = c1 * c2
    nu = s2
    vdotn = ve * ne + vn * nn
    out[OUT_SPEED] = speed
    if speed <= 0.0:
        out[OUT_TAU] = 0.0
        out[OUT_TAU + 1] = 0.0
        out[OUT_ALPHA] = 0.0
        return STATUS_OK
    sin_alpha = min(abs(vdotn) / speed, 1.0)
    alpha = math.asin(sin_alpha)
    out[OUT_ALPHA] = alpha
    # In-plane wind component; the centre of pressure moves towards its upwind side.
    te = ve - vdotn * ne
    tn = vn - vdotn * nn
    tu = -vdotn * nu
    t_norm = math.sqrt(te * te + tn * tn + tu * tu)
    offset = params[W_CHORD] * 0.3 * (1.0 - alpha / (0.5 * math.pi))
    if t_norm <= 1e-12 * speed or offset <= 0.0:
        out[OUT_TAU] = 0.0
        out[OUT_TAU + 1] = 0.0
        return STATUS_OK
    force = 0.5 * params[W_RHO] * params[W_CN] * params[W_AREA] * speed * vdotn
    # Lever from the plate centre to the centre of pressure: offset * (-t / |t|) (upwind).
    scale = -offset / t_norm
    re = scale * te
    rn = scale * tn
    ru = scale * tu
    # Moment (r x F n); the plate centre's own lever is parallel to n and drops out.
    me = force * (rn * nu - ru * nn)
    mn = force * (ru * ne - re * nu)
    mu = force * (re * nn - rn * ne)
    out[OUT_TAU] = -mu                       # azimuth axis points down (q1 clockwise)
    out[OUT_TAU + 1] = me * c1 - mn * s1     # elevation axis [cos q1, -sin q1, 0]
    return STATUS_OK


class WindOutput(NamedTuple):
    """Decoded outputs of :func:`step`."""

    tau_nm: np.ndarray       # float64[2] load torque about the joints [N m]
    speed_m_s: float         # horizontal wind speed [m/s]
    alpha_rad: float         # angle between wind and collector plane [rad]


def step(config, state, normals, q_rad, dt_s):
    """
    Advance the gusts by one step and evaluate the load at the given pose.

    Parameters
    ----------
    config : WindConfig
        Configuration.
    state : array_like
        Gust state [u', v']. [m/s]
    normals : array_like
        Two standard normal samples. [-]
    q_rad : array_like
        Joint angles [q1, q2]. [rad]
    dt_s : float
        Step size. [s]

    Returns
    -------
    numpy.ndarray
        New gust state float64[2].
    WindOutput
        Load after the step.

    Raises
    ------
    InputError
        If an input is non-finite or ``dt_s`` is not positive.

    """
    w = np.array(state, dtype=np.float64).reshape(N_STATE)
    n = np.array(normals, dtype=np.float64).reshape(2)
    q = np.array(q_rad, dtype=np.float64).reshape(2)
    params = config.params()
    w_new = np.empty(N_STATE)
    out = np.empty(N_OUT)
    if (wind_step_kernel(params, w, n, float(dt_s), w_new) != STATUS_OK
            or wind_torque_kernel(params, w_new, q, out) != STATUS_OK):
        message = f'wind step rejected: state={w!r}, normals={n!r}, q_rad={q!r}, dt_s={dt_s!r}'
        raise InputError(message)
    return w_new, WindOutput(tau_nm=out[0:2].copy(), speed_m_s=float(out[OUT_SPEED]),
                             alpha_rad=float(out[OUT_ALPHA]))
