"""
The two-axis azimuth/elevation tracker, Eq. (38) of the paper, integrated by RK4.

Model (Eq. (38), joint convention of docs/design.md: q1 azimuth, q2 elevation above the
horizontal, x = [q1, q2, q1dot, q2dot])::

    D(q2) qdd + C(q2, qd) qd + g(q2) = u + eta_tau
    d11 = (m2 lcm2^2 + Iy2) cos^2 q2 + Ix2 sin^2 q2 + Iy1,   d22 = m2 lcm2^2 + Iz2
    g2  = m2 gr lcm2 cos q2

Decisions (reasons and numbers in docs/sim.md):

- Table 1's inertias are printed in "g mm^2"; they are read as g m^2 (1e-3 kg m^2). The literal
  reading stays available as ``PlantConfig.paper(inertia_reading='g_mm2')``.
- Eq. (38)'s printed c11 has the wrong sign: with it, the azimuth row's Coriolis terms
  c11 q1dot + c12 q2dot cancel exactly, D-dot - 2C is not skew-symmetric and the free motion
  does not conserve energy. The default ``coriolis='lagrangian'`` uses the Christoffel symbols
  of the printed D (c11 = -(m2 lcm2^2 + Iy2 - Ix2) cos q2 sin q2 q2dot, c12 and c21 as printed);
  ``coriolis='printed'`` reproduces the printed matrix.
- ``eta_level='acceleration'`` adds eta to qdd (Eqs. (2), (4)), ``'torque'`` to the torque
  (Eq. (1)). The paper's simulation is taken to be the acceleration level.

Added effects, all off in :meth:`PlantConfig.paper` (exactly Eq. (38)): an end-effector point
mass, reflected rotor inertia, viscous friction (integrated inside RK4) and Coulomb friction
(an implicit, set-valued Euler projection after the RK4 step, so that sticking is exact and
the step stays stable at 1 ms; a smooth tanh law would need either a velocity scale far above
the tracking speed or ~50 substeps).

Kernels take float64 arrays and allocate nothing; ``x`` and ``x_out`` may be the same array.

Reference: S. I. Palomino-Resendiz et al., "Adaptive Active Disturbance Rejection Control of
Solar Tracking Systems with Partially Known Model", Mathematics 9 (2021) 2871, Eqs. (1), (2),
(38)-(40) and Table 1, doi:10.3390/math9222871.
"""

import dataclasses
import math
from typing import NamedTuple

import numpy as np
from solartrack_core import jit
from solartrack_sim import _validate
from solartrack_sim.errors import InputError, IntegrationError
from solartrack_sim.motor import TEST_BED_MOTOR

# Table 1 of the paper, lengths converted from mm and masses in kg.
TABLE1_L1_M = 0.100
TABLE1_L2_M = 0.120
TABLE1_LCM1_M = 0.061
TABLE1_LCM2_M = 0.104
TABLE1_M1_KG = 0.908
TABLE1_M2_KG = 0.290
TABLE1_GRAVITY_M_S2 = 9.81
# Table 1's inertia numbers as printed (unit "g mm^2", garbled; see INERTIA_READINGS).
TABLE1_IY1 = 0.01
TABLE1_IX2 = 0.04
TABLE1_IY2 = 0.01
TABLE1_IZ2 = 0.95
#: Factor from Table 1's printed inertia numbers to kg m^2 for each reading.
INERTIA_READINGS = {'g_m2': 1.0e-3, 'g_mm2': 1.0e-9}

#: Mass of the experiment's end effector, a luminosity sensor (Section 4.3). [kg]
END_EFFECTOR_MASS_KG = 0.12

#: Number of plant states, x = [q1, q2, q1dot, q2dot].
N_STATE = 4
#: Number of plant inputs, [tau1, tau2, eta1, eta2].
N_INPUT = 4
# Indices into the state and input arrays.
X_Q1 = 0
X_Q2 = 1
X_QD1 = 2
X_QD2 = 3
U_TAU1 = 0
U_TAU2 = 1
U_ETA1 = 2
U_ETA2 = 3

# Parameter layout (float64[N_PARAMS]) packed by PlantConfig.params().
P_A = 0          # m2 lcm2^2 + Iy2 + mp lp^2: the cos^2 coefficient of d11 [kg m^2]
P_IX2 = 1        # Ix2: the sin^2 coefficient of d11 [kg m^2]
P_C0 = 2         # Iy1 + azimuth rotor inertia: the constant part of d11 [kg m^2]
P_D22 = 3        # d22 including payload and elevation rotor inertia [kg m^2]
P_MGL = 4        # (m2 lcm2 + mp lp) gr: peak gravity torque [N m]
P_SIGMA = 5      # 2 for the Lagrangian Coriolis row 1, 0 for the printed one
P_LEVEL = 6      # 0: eta is an acceleration [rad/s^2], 1: eta is a torque [N m]
P_B1 = 7         # viscous friction, azimuth [N m s/rad]
P_B2 = 8         # viscous friction, elevation [N m s/rad]
P_FC1 = 9        # Coulomb friction, azimuth [N m]
P_FC2 = 10       # Coulomb friction, elevation [N m]
P_RATE_MAX = 11  # largest damping rate b_i / d_ii over all q2 [1/s]
P_STOP_LO1 = 12  # azimuth end stops, lower and upper (-inf, inf: none) [rad]
P_STOP_HI1 = 13
P_STOP_LO2 = 14  # elevation end stops [rad]
P_STOP_HI2 = 15
N_PARAMS = 16

# Return codes of plant_step_kernel.
STATUS_OK = 0
STATUS_BAD_INPUT = 1      # an input is NaN or infinite; x_out = x
STATUS_BAD_DT = 2         # dt_s is not finite and > 0; x_out = x
STATUS_STIFF = 3          # dt_s beyond the RK4 stability bound of the damping; x_out = x
STATUS_BAD_STATE = 4      # the state is NaN or infinite (on entry or after the step)

#: RK4's stability bound on the negative real axis, |lambda dt| <= 2.785.
RK4_REAL_STABILITY = 2.785
#: Sub-step criterion (docs/sim.md, "Stiff motion"): a step is split into n equal RK4
#: sub-steps so that h / n times the bound of the local Jacobian's spectral radius is at most
#: this: inside RK4's stability region with a 30 % margin (its limits are 2.785 on the
#: negative real axis and 2.83 on the imaginary one; |R(2i)| = 0.75, |R(-2)| = 0.33).
SUBSTEP_LAMBDA_H = 2.0
#: Most sub-steps of one step; beyond, the step is refused (STATUS_STIFF). At the speeds a
#: bounded torque can reach in a day (docs/sim.md) the count stays below 1000.
MAX_SUBSTEPS = 100000

_LEVELS = ('acceleration', 'torque')
_CORIOLIS = ('lagrangian', 'printed')


@dataclasses.dataclass(frozen=True)
class PlantConfig:
    """
    Physical parameters of the tracker and the options of the plant model.

    The defaults are the paper's plant, Eq. (38) with Table 1 read in g m^2: identical to
    :meth:`paper`. Every added effect defaults to off.

    Attributes
    ----------
    m1_kg, l1_m, lcm1_m : float
        Mass, length and centre-of-mass distance of the azimuth link (Table 1). They do not
        enter Eq. (38) and are kept for reference. [kg], [m], [m]
    m2_kg : float
        Mass of the elevation link. [kg]
    l2_m : float
        Length of the elevation link (default payload position). [m]
    lcm2_m : float
        Distance from the elevation axis to the link's centre of mass. [m]
    iy1_kg_m2 : float
        Inertia of the azimuth link about the vertical axis. [kg m^2]
    ix2_kg_m2, iy2_kg_m2, iz2_kg_m2 : float
        Principal inertias of the elevation link at its centre of mass; x2 along the link, z2
        the elevation axis. [kg m^2]
    gravity_m_s2 : float
        Gravitational acceleration gr. [m/s^2]
    coriolis : {'lagrangian', 'printed'}
        Coriolis matrix: the Christoffel symbols of D (default) or Eq. (38) as printed.
    eta_level : {'acceleration', 'torque'}
        Where the disturbance input eta enters: added to qdd (Eq. (2)) or to u (Eq. (1)).
    payload_kg : float
        End-effector point mass on the link axis, not part of Eq. (38). [kg]
    payload_distance_m : float or None
        Distance of the payload from the elevation axis; ``None`` means ``l2_m``, resolved at
        construction (``dataclasses.replace`` of ``l2_m`` keeps the resolved value). [m]
    rotor_inertia_kg_m2 : float or (float, float)
        Reflected motor rotor inertia ratio^2 J_rotor per axis (azimuth, elevation). [kg m^2]
    viscous_nm_s_rad : float or (float, float)
        Viscous friction per axis, also the place for a voltage drive's back-EMF damping
        (see :func:`solartrack_sim.actuator.with_back_emf`). [N m s/rad]
    coulomb_nm : float or (float, float)
        Coulomb friction per axis (set-valued, with exact sticking). [N m]
    end_stops_rad : ((float, float), (float, float))
        Mechanical end stops per axis (lower, upper), inelastic: a joint that reaches one
        stops there (its speed into the stop is lost). Default none (infinite); the
        simulation cases give the tracker's (solartrack_sim.cases.END_STOPS_RAD). [rad]

    """

    m1_kg: float = TABLE1_M1_KG
    l1_m: float = TABLE1_L1_M
    lcm1_m: float = TABLE1_LCM1_M
    m2_kg: float = TABLE1_M2_KG
    l2_m: float = TABLE1_L2_M
    lcm2_m: float = TABLE1_LCM2_M
    iy1_kg_m2: float = TABLE1_IY1 * INERTIA_READINGS['g_m2']
    ix2_kg_m2: float = TABLE1_IX2 * INERTIA_READINGS['g_m2']
    iy2_kg_m2: float = TABLE1_IY2 * INERTIA_READINGS['g_m2']
    iz2_kg_m2: float = TABLE1_IZ2 * INERTIA_READINGS['g_m2']
    gravity_m_s2: float = TABLE1_GRAVITY_M_S2
    coriolis: str = 'lagrangian'
    eta_level: str = 'acceleration'
    payload_kg: float = 0.0
    payload_distance_m: float = None
    rotor_inertia_kg_m2: tuple = (0.0, 0.0)
    viscous_nm_s_rad: tuple = (0.0, 0.0)
    coulomb_nm: tuple = (0.0, 0.0)
    end_stops_rad: tuple = ((-math.inf, math.inf), (-math.inf, math.inf))

    def __post_init__(self):
        for name in ('m1_kg', 'l1_m', 'lcm1_m', 'm2_kg', 'l2_m', 'lcm2_m', 'gravity_m_s2'):
            object.__setattr__(self, name, _validate.positive(name, getattr(self, name)))
        for name in ('iy1_kg_m2', 'ix2_kg_m2', 'iy2_kg_m2', 'iz2_kg_m2', 'payload_kg'):
            object.__setattr__(self, name, _validate.non_negative(name, getattr(self, name)))
        _validate.choice('coriolis', self.coriolis, _CORIOLIS)
        _validate.choice('eta_level', self.eta_level, _LEVELS)
        if self.payload_distance_m is None:
            object.__setattr__(self, 'payload_distance_m', self.l2_m)
        object.__setattr__(self, 'payload_distance_m', _validate.non_negative(
            'payload_distance_m', self.payload_distance_m))
        for name in ('rotor_inertia_kg_m2', 'viscous_nm_s_rad', 'coulomb_nm'):
            object.__setattr__(self, name, _validate.pair(
                name, getattr(self, name), _validate.non_negative))
        stops = self.end_stops_rad
        try:
            stops = tuple((float(lo), float(hi)) for lo, hi in stops)
        except (TypeError, ValueError):
            stops = None
        if (stops is None or len(stops) != 2
                or any(math.isnan(lo) or math.isnan(hi) or not lo < hi for lo, hi in stops)):
            _validate.fail('end_stops_rad', self.end_stops_rad,
                           'must be two (lower, upper) pairs with lower < upper')
        object.__setattr__(self, 'end_stops_rad', stops)
        # d11 = a cos^2 + Ix2 sin^2 + c0 ranges over [min(a, Ix2) + c0, max(a, Ix2) + c0].
        if self.d11_min_kg_m2 <= 0.0:
            _validate.fail('iy1_kg_m2', self.iy1_kg_m2,
                           'gives d11(q2) <= 0 for some q2 (with ix2_kg_m2 and the rotor '
                           f'inertia); d11_min={self.d11_min_kg_m2!r}')
        if self.d22_kg_m2 <= 0.0:
            _validate.fail('iz2_kg_m2', self.iz2_kg_m2, 'gives d22 <= 0')

    @classmethod
    def paper(cls, inertia_reading='g_m2', eta_level='acceleration'):
        """
        Return the paper's plant: Eq. (38) with Table 1, no friction, payload or motor.

        Parameters
        ----------
        inertia_reading : {'g_m2', 'g_mm2'}
            Unit of Table 1's inertia numbers: g m^2 (the project's decision) or the literal,
            physically impossible g mm^2.
        eta_level : {'acceleration', 'torque'}
            Level at which the disturbance input enters.

        Returns
        -------
        PlantConfig
            The configuration.

        """
        _validate.choice('inertia_reading', inertia_reading, tuple(INERTIA_READINGS))
        factor = INERTIA_READINGS[inertia_reading]
        return cls(iy1_kg_m2=TABLE1_IY1 * factor, ix2_kg_m2=TABLE1_IX2 * factor,
                   iy2_kg_m2=TABLE1_IY2 * factor, iz2_kg_m2=TABLE1_IZ2 * factor,
                   eta_level=eta_level)

    @classmethod
    def test_bed(cls, eta_level='acceleration', motor=TEST_BED_MOTOR):
        """
        Return the experiment's true plant (Section 4.3): Eq. (38) plus what it leaves out.

        Adds the 0.12 kg end effector at l2, the reflected rotor inertia of the gear motors
        and the motors' no-load friction seen through the gear, all from ``motor``
        (:data:`solartrack_sim.motor.TEST_BED_MOTOR`, whose assumptions docs/sim.md lists).

        Parameters
        ----------
        eta_level : {'acceleration', 'torque'}
            Level at which the disturbance input enters.
        motor : MotorConstants
            Constants of the gear motor on both axes.

        Returns
        -------
        PlantConfig
            The configuration.

        """
        return cls(eta_level=eta_level,
                   payload_kg=END_EFFECTOR_MASS_KG,
                   rotor_inertia_kg_m2=motor.reflected_rotor_inertia_kg_m2,
                   viscous_nm_s_rad=motor.joint_viscous_nm_s_rad,
                   coulomb_nm=motor.joint_coulomb_nm)

    # Derived quantities, computed from the fields (used by params() and characterise()).
    @property
    def a_kg_m2(self):
        """Cos^2 coefficient of d11: m2 lcm2^2 + Iy2 + mp lp^2. [kg m^2]."""
        return (self.m2_kg * self.lcm2_m ** 2 + self.iy2_kg_m2
                + self.payload_kg * self.payload_distance_m ** 2)

    @property
    def d11_const_kg_m2(self):
        """Constant part of d11: Iy1 plus the azimuth rotor inertia. [kg m^2]."""
        return self.iy1_kg_m2 + self.rotor_inertia_kg_m2[0]

    @property
    def d11_min_kg_m2(self):
        """Smallest d11 over all elevations. [kg m^2]."""
        return min(self.a_kg_m2, self.ix2_kg_m2) + self.d11_const_kg_m2

    @property
    def d22_kg_m2(self):
        """Elevation inertia d22 = m2 lcm2^2 + Iz2 (+ payload, rotor). [kg m^2]."""
        return (self.m2_kg * self.lcm2_m ** 2 + self.iz2_kg_m2
                + self.payload_kg * self.payload_distance_m ** 2 + self.rotor_inertia_kg_m2[1])

    @property
    def gravity_torque_nm(self):
        """Peak gravity torque (link horizontal), (m2 lcm2 + mp lp) gr. [N m]."""
        return (self.m2_kg * self.lcm2_m
                + self.payload_kg * self.payload_distance_m) * self.gravity_m_s2

    def params(self):
        """
        Pack the configuration into the kernel's parameter array.

        Returns
        -------
        numpy.ndarray
            float64[N_PARAMS], layout ``P_*``.

        """
        p = np.zeros(N_PARAMS)
        p[P_A] = self.a_kg_m2
        p[P_IX2] = self.ix2_kg_m2
        p[P_C0] = self.d11_const_kg_m2
        p[P_D22] = self.d22_kg_m2
        p[P_MGL] = self.gravity_torque_nm
        p[P_SIGMA] = 2.0 if self.coriolis == 'lagrangian' else 0.0
        p[P_LEVEL] = 1.0 if self.eta_level == 'torque' else 0.0
        p[P_B1], p[P_B2] = self.viscous_nm_s_rad
        p[P_FC1], p[P_FC2] = self.coulomb_nm
        p[P_RATE_MAX] = max(self.viscous_nm_s_rad[0] / self.d11_min_kg_m2,
                            self.viscous_nm_s_rad[1] / self.d22_kg_m2)
        (p[P_STOP_LO1], p[P_STOP_HI1]), (p[P_STOP_LO2], p[P_STOP_HI2]) = self.end_stops_rad
        return p

    def max_stable_dt_s(self):
        """
        Return the largest step for which RK4 stays stable on the viscous damping.

        Returns
        -------
        float
            2.785 / max_i(b_i / d_ii), ``inf`` without viscous friction. [s]

        """
        rate = self.params()[P_RATE_MAX]
        return math.inf if rate == 0.0 else RK4_REAL_STABILITY / rate


# ---------------------------------------------------------------------------------------------
# Scalar pieces of Eq. (38), shared by every kernel and vectorised function below.

@jit.njit(cache=True, error_model='numpy')
def _d11(p, q2):
    c = math.cos(q2)
    s = math.sin(q2)
    return p[P_A] * c * c + p[P_IX2] * s * s + p[P_C0]


@jit.njit(cache=True, error_model='numpy')
def _accel(p, q2, v1, v2, f1, f2, e1, e2):
    # Eq. (38) solved for qdd (D is diagonal), with Eq. (1) or Eq. (2) for eta.
    c = math.cos(q2)
    s = math.sin(q2)
    a = p[P_A]
    ix2 = p[P_IX2]
    k = (a - ix2) * c * s
    d11 = a * c * c + ix2 * s * s + p[P_C0]           # Eq. (38), d11
    d22 = p[P_D22]                                     # Eq. (38), d22
    # Row 1: -(c11 q1dot + c12 q2dot) = sigma k q1dot q2dot (sigma = 2 Lagrangian, 0 printed).
    n1 = f1 + p[P_SIGMA] * k * v1 * v2 - p[P_B1] * v1
    # Row 2: c21 q1dot = k q1dot^2 and g2 = m2 gr lcm2 cos q2 (Eq. (38)).
    n2 = f2 - k * v1 * v1 - p[P_MGL] * c - p[P_B2] * v2
    if p[P_LEVEL] != 0.0:
        return (n1 + e1) / d11, (n2 + e2) / d22        # Eq. (1): eta is a torque
    return n1 / d11 + e1, n2 / d22 + e2                # Eq. (2): eta is an acceleration


@jit.njit(cache=True, error_model='numpy')
def _coulomb(fc, d, h, v_old, v_new):
    # Implicit Euler for d v' = -fc sgn(v) applied after the smooth step: stick when the
    # friction impulse can stop the axis within the step, else slide against the motion.
    # Returns the new velocity, the position increment relative to q_old (stuck) or to the
    # RK4 position (sliding), and whether the axis stuck. A sticking axis travels
    # v_old t_stop / 2, with t_stop from the (linearised) deceleration over the step, so that
    # the stop never overshoots the turning point.
    dv = h * fc / d
    if abs(v_new) <= dv:
        if v_old == 0.0:
            return 0.0, 0.0, True
        decel = v_old - v_new + math.copysign(dv, v_old)
        frac = min(max(v_old / decel, 0.0), 1.0)
        return 0.0, 0.5 * h * v_old * frac, True
    v = v_new - math.copysign(dv, v_new)
    return v, 0.5 * h * (v - v_new), False


@jit.njit(cache=True, error_model='numpy')
def _rk4(params, q1, q2, v1, v2, f1, f2, e1, e2, h):
    # Classical RK4 on x' = [qd, qdd(q2, qd)] (Eqs. (39)-(40)); q1 does not enter.
    a1, b1 = _accel(params, q2, v1, v2, f1, f2, e1, e2)
    k1q1 = v1
    k1q2 = v2
    a2, b2 = _accel(params, q2 + 0.5 * h * k1q2, v1 + 0.5 * h * a1, v2 + 0.5 * h * b1,
                    f1, f2, e1, e2)
    k2q1 = v1 + 0.5 * h * a1
    k2q2 = v2 + 0.5 * h * b1
    a3, b3 = _accel(params, q2 + 0.5 * h * k2q2, v1 + 0.5 * h * a2, v2 + 0.5 * h * b2,
                    f1, f2, e1, e2)
    k3q1 = v1 + 0.5 * h * a2
    k3q2 = v2 + 0.5 * h * b2
    a4, b4 = _accel(params, q2 + h * k3q2, v1 + h * a3, v2 + h * b3, f1, f2, e1, e2)
    k4q1 = v1 + h * a3
    k4q2 = v2 + h * b3
    w = h / 6.0
    return (q1 + w * (k1q1 + 2.0 * k2q1 + 2.0 * k3q1 + k4q1),
            q2 + w * (k1q2 + 2.0 * k2q2 + 2.0 * k3q2 + k4q2),
            v1 + w * (a1 + 2.0 * a2 + 2.0 * a3 + a4),
            v2 + w * (b1 + 2.0 * b2 + 2.0 * b3 + b4))


@jit.njit(cache=True, error_model='numpy')
def stiffness_bound(params, q2, v1, v2, f1, f2, e1, e2):
    """
    Return a bound of the spectral radius of Eq. (38)'s Jacobian at a state. [1/s].

    For x' = [v, a(q2, v)] the eigenvalues of [[0, I], [A_q, A_v]] are bounded by
    ||A_v|| + sqrt(||A_q||) (infinity norms; for a scalar q'' = alpha q' + beta q,
    |lambda| <= |alpha| + sqrt(|beta|)). With k = (a - Ix2) cos q2 sin q2, d11' = -2 k and
    |k'| <= |a - Ix2| (docs/sim.md, "Stiff motion"):

    - row 1: A_v = (sigma k v2 - b1, sigma k v1) / d11,
      A_q = sigma k' v1 v2 / d11 + 2 k n1 / d11^2;
    - row 2: A_v = (-2 k v1, -b2) / d22, A_q = (-k' v1^2 + m g l sin q2) / d22.
    """
    c = math.cos(q2)
    s = math.sin(q2)
    a = params[P_A]
    ix2 = params[P_IX2]
    k = abs((a - ix2) * c * s)
    kp = abs(a - ix2)
    d11 = a * c * c + ix2 * s * s + params[P_C0]
    d22 = params[P_D22]
    sigma = params[P_SIGMA]
    n1 = abs(f1) + sigma * k * abs(v1 * v2) + params[P_B1] * abs(v1)
    if params[P_LEVEL] != 0.0:
        n1 += abs(e1)
    av = max((sigma * k * (abs(v1) + abs(v2)) + params[P_B1]) / d11,
             (2.0 * k * abs(v1) + params[P_B2]) / d22)
    aq = max((sigma * kp * abs(v1 * v2) + 2.0 * k * n1 / d11) / d11,
             (kp * v1 * v1 + params[P_MGL] * abs(s)) / d22)
    return av + math.sqrt(aq)


@jit.njit(cache=True, error_model='numpy')
def _substeps(params, q2, v1, v2, f1, f2, e1, e2, h):
    lam_h = h * stiffness_bound(params, q2, v1, v2, f1, f2, e1, e2)
    if not lam_h > SUBSTEP_LAMBDA_H:
        return 1
    if lam_h > MAX_SUBSTEPS * SUBSTEP_LAMBDA_H:
        return MAX_SUBSTEPS + 1
    return int(math.ceil(lam_h / SUBSTEP_LAMBDA_H))


@jit.njit(cache=True, error_model='numpy')
def plant_step_kernel(params, x, inputs, dt_s, x_out):
    """
    Advance the plant by one RK4 step of Eq. (38) with the inputs held (ZOH).

    Coulomb friction, if configured, is applied after the RK4 step as an implicit Euler
    projection (exact sticking). ``x`` and ``x_out`` may be the same array. On any status
    other than ``STATUS_OK`` the state is copied unchanged to ``x_out``.

    Parameters
    ----------
    params : numpy.ndarray
        float64[N_PARAMS] from :meth:`PlantConfig.params`.
    x : numpy.ndarray
        float64[N_STATE] state [q1, q2, q1dot, q2dot]. [rad], [rad/s]
    inputs : numpy.ndarray
        float64[N_INPUT] [tau1, tau2, eta1, eta2]: joint torques [N m] and the disturbance at
        the configured level [rad/s^2] or [N m].
    dt_s : float
        Step size. [s]
    x_out : numpy.ndarray
        float64[N_STATE] receiving the new state.

    Returns
    -------
    int
        ``STATUS_OK`` or one of the ``STATUS_*`` error codes; the caller must check it.

    """
    q1 = x[0]
    q2 = x[1]
    v1 = x[2]
    v2 = x[3]
    f1 = inputs[0]
    f2 = inputs[1]
    e1 = inputs[2]
    e2 = inputs[3]
    status = STATUS_OK
    if not (math.isfinite(q1) and math.isfinite(q2) and math.isfinite(v1)
            and math.isfinite(v2)):
        status = STATUS_BAD_STATE
    elif not (math.isfinite(f1) and math.isfinite(f2) and math.isfinite(e1)
              and math.isfinite(e2)):
        status = STATUS_BAD_INPUT
    elif not (math.isfinite(dt_s) and dt_s > 0.0):
        status = STATUS_BAD_DT
    elif dt_s * params[P_RATE_MAX] > RK4_REAL_STABILITY:
        status = STATUS_STIFF
    if status != STATUS_OK:
        x_out[0] = q1
        x_out[1] = q2
        x_out[2] = v1
        x_out[3] = v2
        return status

    h = dt_s
    n = _substeps(params, q2, v1, v2, f1, f2, e1, e2, h)
    if n == 1:
        nq1, nq2, nv1, nv2 = _rk4(params, q1, q2, v1, v2, f1, f2, e1, e2, h)
    elif n > MAX_SUBSTEPS:
        x_out[0] = q1
        x_out[1] = q2
        x_out[2] = v1
        x_out[3] = v2
        return STATUS_STIFF
    else:
        # Stiff motion (a fast spin near d11's minimum): n equal sub-steps, inputs held.
        hs = h / n
        nq1, nq2, nv1, nv2 = q1, q2, v1, v2
        for _ in range(n):
            nq1, nq2, nv1, nv2 = _rk4(params, nq1, nq2, nv1, nv2, f1, f2, e1, e2, hs)

    if params[P_FC1] > 0.0:
        nv1, dq, stuck = _coulomb(params[P_FC1], _d11(params, nq2), h, v1, nv1)
        nq1 = q1 + dq if stuck else nq1 + dq
    if params[P_FC2] > 0.0:
        nv2, dq, stuck = _coulomb(params[P_FC2], params[P_D22], h, v2, nv2)
        nq2 = q2 + dq if stuck else nq2 + dq

    # Inelastic end stops: a joint past one rests on it, its speed into it lost.
    if nq1 < params[P_STOP_LO1]:
        nq1 = params[P_STOP_LO1]
        nv1 = max(nv1, 0.0)
    elif nq1 > params[P_STOP_HI1]:
        nq1 = params[P_STOP_HI1]
        nv1 = min(nv1, 0.0)
    if nq2 < params[P_STOP_LO2]:
        nq2 = params[P_STOP_LO2]
        nv2 = max(nv2, 0.0)
    elif nq2 > params[P_STOP_HI2]:
        nq2 = params[P_STOP_HI2]
        nv2 = min(nv2, 0.0)

    if not (math.isfinite(nq1) and math.isfinite(nq2) and math.isfinite(nv1)
            and math.isfinite(nv2)):
        x_out[0] = q1
        x_out[1] = q2
        x_out[2] = v1
        x_out[3] = v2
        return STATUS_BAD_STATE
    x_out[0] = nq1
    x_out[1] = nq2
    x_out[2] = nv1
    x_out[3] = nv2
    return STATUS_OK


@jit.njit(cache=True, error_model='numpy')
def energy_kernel(params, x):
    """
    Return the kinetic plus potential energy of the plant.

    T = (d11 q1dot^2 + d22 q2dot^2) / 2 and V = m gr l sin q2, zero with the link horizontal
    (g2 = dV/dq2, Eq. (38)).

    Parameters
    ----------
    params : numpy.ndarray
        float64[N_PARAMS] from :meth:`PlantConfig.params`.
    x : numpy.ndarray
        float64[N_STATE] state. [rad], [rad/s]

    Returns
    -------
    float
        Energy. [J]

    """
    q2 = x[1]
    return (0.5 * _d11(params, q2) * x[2] * x[2] + 0.5 * params[P_D22] * x[3] * x[3]
            + params[P_MGL] * math.sin(q2))


@jit.njit(cache=True, error_model='numpy')
def _jacobian(p, x, u, a_out, b_out):
    # Analytic partial derivatives of Eqs. (39)-(40) (viscous friction included, Coulomb not).
    q2 = x[1]
    v1 = x[2]
    v2 = x[3]
    c = math.cos(q2)
    s = math.sin(q2)
    ap = p[P_A] - p[P_IX2]
    k = ap * c * s
    dk = ap * (c * c - s * s)                  # dk/dq2
    d11 = p[P_A] * c * c + p[P_IX2] * s * s + p[P_C0]
    dd11 = -2.0 * k                            # dd11/dq2
    d22 = p[P_D22]
    sigma = p[P_SIGMA]
    torque_level = p[P_LEVEL] != 0.0
    f1 = u[0] + (u[2] if torque_level else 0.0)
    n1 = f1 + sigma * k * v1 * v2 - p[P_B1] * v1
    for i in range(4):
        for j in range(4):
            a_out[i, j] = 0.0
        for j in range(b_out.shape[1]):
            b_out[i, j] = 0.0
    a_out[0, 2] = 1.0
    a_out[1, 3] = 1.0
    a_out[2, 1] = sigma * dk * v1 * v2 / d11 - n1 * dd11 / (d11 * d11)
    a_out[2, 2] = (sigma * k * v2 - p[P_B1]) / d11
    a_out[2, 3] = sigma * k * v1 / d11
    a_out[3, 1] = (-dk * v1 * v1 + p[P_MGL] * s) / d22
    a_out[3, 2] = -2.0 * k * v1 / d22
    a_out[3, 3] = -p[P_B2] / d22
    b_out[2, 0] = 1.0 / d11
    b_out[3, 1] = 1.0 / d22


@jit.njit(cache=True, error_model='numpy')
def _pieces_many(p, q2, v1, v2, d_out, c_out, g_out, f_out):
    # Eq. (38) matrices and Eq. (40) f, G for arrays of (q2, q1dot, q2dot).
    for n in range(q2.shape[0]):
        c = math.cos(q2[n])
        s = math.sin(q2[n])
        k = (p[P_A] - p[P_IX2]) * c * s
        d11 = _d11(p, q2[n])
        d22 = p[P_D22]
        d_out[n, 0, 0] = d11
        d_out[n, 0, 1] = 0.0
        d_out[n, 1, 0] = 0.0
        d_out[n, 1, 1] = d22
        # Lagrangian c11 = -k q2dot; printed c11 = +k q2dot (sigma = 0 makes row 1 cancel).
        c_out[n, 0, 0] = (1.0 - p[P_SIGMA]) * k * v2[n]
        c_out[n, 0, 1] = -k * v1[n]
        c_out[n, 1, 0] = k * v1[n]
        c_out[n, 1, 1] = 0.0
        g_out[n, 0] = 0.0
        g_out[n, 1] = p[P_MGL] * c
        a1, a2 = _accel(p, q2[n], v1[n], v2[n], 0.0, 0.0, 0.0, 0.0)
        f_out[n, 0] = a1
        f_out[n, 1] = a2


# ---------------------------------------------------------------------------------------------
# Python-level functions (allocate; for tests, analysis and the node shells).

class PlantOutput(NamedTuple):
    """Decoded result of :func:`step`."""

    q_rad: np.ndarray          # joint angles after the step [rad]
    qd_rad_s: np.ndarray       # joint rates after the step [rad/s]
    energy_j: float            # kinetic + potential energy after the step [J]


_STATUS_MESSAGES = {
    STATUS_BAD_INPUT: 'non-finite plant input',
    STATUS_BAD_DT: 'dt_s must be finite and > 0',
    STATUS_STIFF: 'dt_s exceeds the RK4 stability bound of the configured viscous damping',
    STATUS_BAD_STATE: 'non-finite plant state',
}


def raise_for_status(status, context=''):
    """
    Raise the error matching a kernel status code (nothing for ``STATUS_OK``).

    Parameters
    ----------
    status : int
        A ``STATUS_*`` code returned by :func:`plant_step_kernel`.
    context : str
        Text appended to the message.

    Raises
    ------
    InputError
        For bad inputs, step sizes or states.
    IntegrationError
        For a step beyond the stability bound.

    """
    if status == STATUS_OK:
        return
    message = _STATUS_MESSAGES.get(status, f'unknown status {status}') + context
    if status == STATUS_STIFF:
        raise IntegrationError(message)
    raise InputError(message)


def _finite_array(name, value, last_dim=None):
    array = np.asarray(value, dtype=np.float64)
    if last_dim is not None and (array.ndim == 0 or array.shape[-1] != last_dim):
        message = f'{name} must have a last dimension of {last_dim}, got shape {array.shape}'
        raise InputError(message)
    if not np.all(np.isfinite(array)):
        message = f'{name} contains NaN or infinite values: {value!r}'
        raise InputError(message)
    return array


def step(config, state, inputs, dt_s):
    """
    Advance the plant by one RK4 step, wrapping :func:`plant_step_kernel`.

    Parameters
    ----------
    config : PlantConfig
        Plant configuration.
    state : array_like
        [q1, q2, q1dot, q2dot]. [rad], [rad/s]
    inputs : array_like
        [tau1, tau2, eta1, eta2]: joint torques [N m] and disturbance at the configured level.
    dt_s : float
        Step size. [s]

    Returns
    -------
    numpy.ndarray
        New state float64[4].
    PlantOutput
        Decoded outputs after the step.

    Raises
    ------
    InputError
        If the state, inputs or step size are invalid.
    IntegrationError
        If ``dt_s`` exceeds :meth:`PlantConfig.max_stable_dt_s`.

    """
    x = np.array(state, dtype=np.float64).reshape(N_STATE)
    u = np.array(inputs, dtype=np.float64).reshape(N_INPUT)
    params = config.params()
    x_new = np.empty(N_STATE)
    raise_for_status(plant_step_kernel(params, x, u, float(dt_s), x_new))
    return x_new, PlantOutput(q_rad=x_new[:2].copy(), qd_rad_s=x_new[2:].copy(),
                              energy_j=energy_kernel(params, x_new))


def _pieces(config, q2_rad, qd_rad_s=None):
    q2 = _finite_array('q2_rad', q2_rad)
    if qd_rad_s is None:
        qd = np.zeros(q2.shape + (2,))
    else:
        qd = _finite_array('qd_rad_s', qd_rad_s, last_dim=2)
    shape = np.broadcast_shapes(q2.shape, qd.shape[:-1])
    q2f = np.ascontiguousarray(np.broadcast_to(q2, shape)).ravel()
    qdf = np.ascontiguousarray(np.broadcast_to(qd, shape + (2,))).reshape(-1, 2)
    n = q2f.shape[0]
    d = np.empty((n, 2, 2))
    c = np.empty((n, 2, 2))
    g = np.empty((n, 2))
    f = np.empty((n, 2))
    _pieces_many(config.params(), q2f, np.ascontiguousarray(qdf[:, 0]),
                 np.ascontiguousarray(qdf[:, 1]), d, c, g, f)
    return shape, d, c, g, f


def inertia(config, q2_rad):
    """
    Return the inertia matrix D(q2) of Eq. (38).

    Parameters
    ----------
    config : PlantConfig
        Plant configuration.
    q2_rad : float or array_like
        Elevation. [rad]

    Returns
    -------
    numpy.ndarray
        Shape ``q2.shape + (2, 2)``. [kg m^2]

    Raises
    ------
    InputError
        If an input is NaN or infinite.

    """
    shape, d, _, _, _ = _pieces(config, q2_rad)
    return d.reshape(shape + (2, 2))


def coriolis(config, q2_rad, qd_rad_s):
    """
    Return the Coriolis matrix C(q2, qdot) of Eq. (38) for the configured variant.

    Parameters
    ----------
    config : PlantConfig
        Plant configuration (``coriolis`` selects the Lagrangian or printed c11).
    q2_rad : float or array_like
        Elevation. [rad]
    qd_rad_s : array_like
        Joint rates [q1dot, q2dot] in the last dimension. [rad/s]

    Returns
    -------
    numpy.ndarray
        Shape ``broadcast + (2, 2)``. [kg m^2/s]

    Raises
    ------
    InputError
        If an input is NaN or infinite.

    """
    shape, _, c, _, _ = _pieces(config, q2_rad, qd_rad_s)
    return c.reshape(shape + (2, 2))


def gravity(config, q2_rad):
    """
    Return the gravity vector g(q2) = [0, m2 gr lcm2 cos q2] of Eq. (38).

    Parameters
    ----------
    config : PlantConfig
        Plant configuration.
    q2_rad : float or array_like
        Elevation. [rad]

    Returns
    -------
    numpy.ndarray
        Shape ``q2.shape + (2,)``. [N m]

    Raises
    ------
    InputError
        If an input is NaN or infinite.

    """
    shape, _, _, g, _ = _pieces(config, q2_rad)
    return g.reshape(shape + (2,))


def f_and_G(config, x):
    """
    Return f(x) and G(x_a) of Eq. (40): xb-dot = f(x) + G(x_a) u.

    f holds the Coriolis, gravity and viscous terms (Coulomb friction is set-valued and is
    not part of f); G = D^-1.

    Parameters
    ----------
    config : PlantConfig
        Plant configuration.
    x : array_like
        States [q1, q2, q1dot, q2dot] in the last dimension. [rad], [rad/s]

    Returns
    -------
    f : numpy.ndarray
        Shape ``x.shape[:-1] + (2,)``. [rad/s^2]
    G : numpy.ndarray
        Shape ``x.shape[:-1] + (2, 2)``. [1/(kg m^2)]

    Raises
    ------
    InputError
        If an input is NaN or infinite.

    """
    xa = _finite_array('x', x, last_dim=N_STATE)
    shape, d, _, _, f = _pieces(config, xa[..., 1], xa[..., 2:])
    g_matrix = np.zeros_like(d)
    g_matrix[:, 0, 0] = 1.0 / d[:, 0, 0]
    g_matrix[:, 1, 1] = 1.0 / d[:, 1, 1]
    return f.reshape(shape + (2,)), g_matrix.reshape(shape + (2, 2))


def energy(config, x):
    """
    Return kinetic plus potential energy, zero potential with the link horizontal.

    Parameters
    ----------
    config : PlantConfig
        Plant configuration.
    x : array_like
        States [q1, q2, q1dot, q2dot] in the last dimension. [rad], [rad/s]

    Returns
    -------
    float or numpy.ndarray
        Energy, shape ``x.shape[:-1]``. [J]

    Raises
    ------
    InputError
        If an input is NaN or infinite.

    """
    xa = _finite_array('x', x, last_dim=N_STATE)
    params = config.params()
    flat = np.ascontiguousarray(xa.reshape(-1, N_STATE))
    result = np.array([energy_kernel(params, row) for row in flat])
    return float(result[0]) if xa.ndim == 1 else result.reshape(xa.shape[:-1])


def linearise(config, x, u=(0.0, 0.0, 0.0, 0.0)):
    """
    Return A and B of the state equations linearised at (x, u).

    x-dot ~ A dx + B dtau, with tau the two joint torques. Viscous friction is included;
    Coulomb friction (non-smooth) is not.

    Parameters
    ----------
    config : PlantConfig
        Plant configuration.
    x : array_like
        Operating state [q1, q2, q1dot, q2dot]. [rad], [rad/s]
    u : array_like
        Operating inputs [tau1, tau2, eta1, eta2] (only the torque-level parts matter).

    Returns
    -------
    A : numpy.ndarray
        float64[4, 4].
    B : numpy.ndarray
        float64[4, 2]. [1/(kg m^2)]

    Raises
    ------
    InputError
        If an input is NaN or infinite.

    """
    xa = _finite_array('x', x, last_dim=N_STATE).reshape(N_STATE)
    ua = _finite_array('u', u, last_dim=N_INPUT).reshape(N_INPUT)
    a = np.empty((4, 4))
    b = np.empty((4, 2))
    _jacobian(config.params(), xa, ua, a, b)
    return a, b


def characterise(config, q2_rad=math.radians(75.7)):
    """
    Return derived numbers used to judge the plausibility of a configuration.

    Parameters
    ----------
    config : PlantConfig
        Plant configuration.
    q2_rad : float
        Elevation at which the gravity gradient is evaluated (default: the paper's noon
        elevation, about 75.7 deg). [rad]

    Returns
    -------
    dict
        ``d22_kg_m2``, ``d11_min_kg_m2``, ``d11_max_kg_m2``, ``gravity_torque_nm``,
        ``gravity_gradient_s2`` (m gr l sin q2 / d22 at ``q2_rad``, the divergence rate squared
        of the free elevation axis) [1/s^2], ``radius_of_gyration_m`` (dict per inertia),
        ``triangle_margin_kg_m2`` (Ix2 + Iy2 - Iz2, negative when no rigid body can have these
        principal inertias).

    """
    q2 = float(_finite_array('q2_rad', q2_rad))
    d11_max = max(config.a_kg_m2, config.ix2_kg_m2) + config.d11_const_kg_m2
    radii = {
        'iy1': math.sqrt(config.iy1_kg_m2 / config.m1_kg),
        'ix2': math.sqrt(config.ix2_kg_m2 / config.m2_kg),
        'iy2': math.sqrt(config.iy2_kg_m2 / config.m2_kg),
        'iz2': math.sqrt(config.iz2_kg_m2 / config.m2_kg),
    }
    return {
        'd22_kg_m2': config.d22_kg_m2,
        'd11_min_kg_m2': config.d11_min_kg_m2,
        'd11_max_kg_m2': d11_max,
        'gravity_torque_nm': config.gravity_torque_nm,
        'gravity_gradient_s2': config.gravity_torque_nm * math.sin(q2) / config.d22_kg_m2,
        'radius_of_gyration_m': radii,
        'triangle_margin_kg_m2': config.ix2_kg_m2 + config.iy2_kg_m2 - config.iz2_kg_m2,
    }
