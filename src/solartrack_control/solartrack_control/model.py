"""
Nominal inertia model of the azimuth/elevation tracker, Eq. (38) of the paper.

The controllers know the inertia matrix D(q) (the "partially known model": G(x_a) = D(q)^-1,
Eq. (40)) but not the Coriolis and gravity terms f(x), which they lump into the generalised
disturbance. Table 1 prints the inertias in "g mm^2", which would make them physically
impossible (a 0.29 kg link 104 mm from the axis has m l^2 = 3.1e-3 kg m^2, and 0.95 g mm^2 is
9.5e-10 kg m^2); the project reads them as g m^2, i.e. 1e-3 kg m^2 (docs/control.md).

Reference: Palomino-Resendiz et al., Mathematics 9 (2021) 2871, doi:10.3390/math9222871.
"""

from dataclasses import dataclass
import math

import numpy as np
from solartrack_control import _checks
from solartrack_core import jit


@dataclass(frozen=True)
class NominalModel:
    """
    Inertia parameters of Table 1 in SI units.

    Parameters
    ----------
    iy1_kg_m2 : float
        Azimuth link inertia about its (vertical) axis. [kg m^2]
    ix2_kg_m2 : float
        Elevation link inertia about its x axis. [kg m^2]
    iy2_kg_m2 : float
        Elevation link inertia about its y axis. [kg m^2]
    iz2_kg_m2 : float
        Elevation link inertia about its z (elevation) axis. [kg m^2]
    m1_kg : float
        Azimuth link mass (not used by D(q); kept for completeness of Table 1). [kg]
    m2_kg : float
        Elevation link mass. [kg]
    l1_m : float
        Azimuth link length (not used by D(q)). [m]
    l2_m : float
        Elevation link length (not used by D(q)). [m]
    lcm1_m : float
        Distance to the azimuth link's centre of mass (not used by D(q)). [m]
    lcm2_m : float
        Distance from the elevation axis to the elevation link's centre of mass. [m]
    gr_m_s2 : float
        Gravitational acceleration (the controllers do not use it; f is unknown to them). [m/s^2]
    rotor_inertia_kg_m2 : tuple of float
        Reflected rotor inertia per joint (azimuth, elevation), N^2 J_rotor of a geared motor,
        added to d11 and d22. What a tracker builder knows from the motor's datasheet; not in
        Eq. (38), zero for the paper's model. [kg m^2]
    damping_nm_s_rad : tuple of float
        Known linear damping per joint: viscous friction plus, for a voltage-driven motor, the
        back-EMF damping N^2 eta Kt Ke / R. The observer and the control law of the adaptive
        ADRC treat it as a known part of f(x) (docs/control.md, "The service design"); zero for
        the paper's model. [N m s/rad]

    """

    iy1_kg_m2: float = 1.0e-5
    ix2_kg_m2: float = 4.0e-5
    iy2_kg_m2: float = 1.0e-5
    iz2_kg_m2: float = 9.5e-4
    m1_kg: float = 0.908
    m2_kg: float = 0.290
    l1_m: float = 0.100
    l2_m: float = 0.120
    lcm1_m: float = 0.061
    lcm2_m: float = 0.104
    gr_m_s2: float = 9.81
    rotor_inertia_kg_m2: tuple = (0.0, 0.0)
    damping_nm_s_rad: tuple = (0.0, 0.0)

    def __post_init__(self):
        """Check that every parameter is finite and positive (the added terms >= 0)."""
        for name in ('iy1_kg_m2', 'ix2_kg_m2', 'iy2_kg_m2', 'iz2_kg_m2', 'm1_kg', 'm2_kg',
                     'l1_m', 'l2_m', 'lcm1_m', 'lcm2_m', 'gr_m_s2'):
            object.__setattr__(self, name, _checks.positive(name, getattr(self, name)))
        for name in ('rotor_inertia_kg_m2', 'damping_nm_s_rad'):
            object.__setattr__(self, name, _checks.pair(name, getattr(self, name),
                                                        _checks.non_negative))

    @property
    def is_paper(self):
        """Return True when nothing beyond Table 1 is known (no rotor inertia, no damping)."""
        return not any(self.rotor_inertia_kg_m2) and not any(self.damping_nm_s_rad)

    @property
    def d11_cos2_kg_m2(self):
        """Coefficient of cos^2(q2) in d11 of Eq. (38): m2 lcm2^2 + Iy2, in kg m^2."""
        return self.m2_kg * self.lcm2_m ** 2 + self.iy2_kg_m2

    @property
    def d22_kg_m2(self):
        """Elevation inertia d22 = m2 lcm2^2 + Iz2 of Eq. (38) plus the rotor's, in kg m^2."""
        return self.m2_kg * self.lcm2_m ** 2 + self.iz2_kg_m2 + self.rotor_inertia_kg_m2[1]

    @property
    def _d11_const_kg_m2(self):
        """Constant part of d11: Iy1 plus the azimuth rotor's reflected inertia, in kg m^2."""
        return self.iy1_kg_m2 + self.rotor_inertia_kg_m2[0]

    @property
    def d11_min_kg_m2(self):
        """Smallest d11 over all elevations (a convex combination plus Iy1), in kg m^2."""
        return self._d11_const_kg_m2 + min(self.d11_cos2_kg_m2, self.ix2_kg_m2)

    @property
    def d11_max_kg_m2(self):
        """Largest d11 over all elevations, in kg m^2."""
        return self._d11_const_kg_m2 + max(self.d11_cos2_kg_m2, self.ix2_kg_m2)

    def d11_kg_m2(self, q2_rad):
        """
        Evaluate the azimuth inertia d11(q2) of Eq. (38).

        Parameters
        ----------
        q2_rad : float or numpy.ndarray
            Elevation. [rad]

        Returns
        -------
        float or numpy.ndarray
            d11 = (m2 lcm2^2 + Iy2) cos^2 q2 + Ix2 sin^2 q2 + Iy1 (NaN where q2 is NaN).
            [kg m^2]

        """
        c = np.cos(q2_rad)
        s = np.sin(q2_rad)
        d11 = self.d11_cos2_kg_m2 * c * c + self.ix2_kg_m2 * s * s + self._d11_const_kg_m2
        return float(d11) if np.ndim(d11) == 0 else d11

    def params(self):
        """
        Pack the quantities the kernels need, in the order :func:`inertia` expects.

        Returns
        -------
        tuple of float
            (m2 lcm2^2 + Iy2, Ix2, Iy1 + rotor_1, d22 + rotor_2, d11_min, d11_max,
            damping_1, damping_2).

        """
        return (self.d11_cos2_kg_m2, self.ix2_kg_m2, self._d11_const_kg_m2, self.d22_kg_m2,
                self.d11_min_kg_m2, self.d11_max_kg_m2, *self.damping_nm_s_rad)


#: Default command saturation per axis: the gearbox's allowable torque, 1.96 N m, which is the
#: torque limit of the actuator model (docs/sim.md, section 5); saturating at the same value
#: makes the command the controller feeds its observer the torque actually applied. [N m]
U_MAX_DEFAULT_NM = 1.96

# Number of floats NominalModel.params() contributes to a kernel's params array.
N_MODEL_PARAMS = 8
#: Offset of the known damping (azimuth, elevation) inside NominalModel.params(). [N m s/rad]
MODEL_DAMPING = 6


@jit.njit(cache=True, error_model='numpy')
def inertia(params, offset, q2_rad):
    """
    Evaluate the diagonal inertia D(q) = G(x_a)^-1 of Eqs. (38), (40) inside a kernel.

    d11 is clamped to its analytic range [d11_min, d11_max], so G = D^-1 stays bounded by
    1 / d11_min even if the measured elevation is outside the physical range.

    Parameters
    ----------
    params : numpy.ndarray
        A kernel's params array holding NominalModel.params() at ``offset``.
    offset : int
        Position of the model parameters in ``params``.
    q2_rad : float
        Measured elevation (the remark after Eq. (7): G uses the measured x_a). [rad]

    Returns
    -------
    tuple of float
        (d11, d22). [kg m^2]

    """
    # a cos^2 + b sin^2 = (a + b) / 2 + (a - b) / 2 cos(2 q2): one transcendental call.
    a = params[offset]
    b = params[offset + 1]
    d11 = 0.5 * (a + b) + 0.5 * (a - b) * math.cos(2.0 * q2_rad) + params[offset + 2]
    d11 = min(max(d11, params[offset + 4]), params[offset + 5])
    return d11, params[offset + 3]
