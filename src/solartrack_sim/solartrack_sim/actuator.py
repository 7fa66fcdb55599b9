"""
DC gear motors behind a PWM H-bridge: applied joint torque, electrical state and supply power.

One permanent-magnet DC gear motor per axis (Section 4.3: 12 V, 0.24 A, 1:139, driven by a
Pololu VNH5019 with PWM), quasi-static electrical model (the electrical time constant, about
0.1-0.4 ms for this size of motor, is below the 1 ms sample, and the PWM period, at most
50 us, is averaged)::

    V = R i + Ke w_m,   w_m = N qdot,   tau = N eta Kt i,   Ke = Kt (SI)

Two drive modes:

- ``'torque'`` (default, the paper's simulation: Eq. (38) takes torque): an ideal current
  loop applies the commanded torque, limited by the torque limit, a current limit and the
  supply voltage (the voltage needed, R i + Ke w_m, cannot exceed the supply).
- ``'voltage'`` (the test bed: the control law sets the PWM duty): the duty is calibrated so
  that the command is the torque at standstill, V = R u / (N eta Kt); back-EMF then takes
  N^2 eta Kt Ke / R qdot off the torque. That damping is stiff, so it belongs inside the RK4
  step: the kernel's ``OUT_TAU_DRIVE`` is the torque at zero speed, to be fed to a plant
  configured by :func:`with_back_emf`. ``OUT_TAU`` reports the torque at the sampled speed.

When the current loop runs out of voltage (R i + Ke w_m beyond the supply), the torque follows
the same torque-speed line, N eta Kt (V_s - Ke w_m) / R. Held over the sample at the sampled
speed, its damping N^2 eta Kt Ke / R = 3.2 N m s/rad is unstable on a small inertia: measured,
a joint spun up near the zenith (d11 63 times smaller) went 2.4 -> -23 -> 1341 rad/s -> 1e68
in three samples. So ``OUT_TAU_DRIVE`` is then the torque at zero speed and ``OUT_DAMP`` the
damping, which solartrack_sim.tick adds to the plant's viscous friction for that sample; the
plant's sub-steps (docs/sim.md 2.5) integrate it stably. Elsewhere ``OUT_DAMP`` is 0.

Supply power per axis, as a meter on the 12 V supply of one driver sees it::

    P = V i + R_bridge i^2 (regeneration credited by regen_fraction) + V_s I_q + P_overhead

The model cannot explain a supply-side figure dominated by fixed consumers (the paper's
95 Wh per axis over 12 h is 7.9 W, 2.7 times the motor's rated input): ``overhead_power_w``
holds whatever the user attributes to them (docs/sim.md, "Energy").

Reference: S. I. Palomino-Resendiz et al., Mathematics 9 (2021) 2871, Section 4.3,
doi:10.3390/math9222871.
"""

import dataclasses
import math
from typing import NamedTuple

import numpy as np
from solartrack_core import jit
from solartrack_sim import _validate
from solartrack_sim.errors import InputError
from solartrack_sim.motor import GEARBOX_TORQUE_LIMIT_NM, TEST_BED_MOTOR

#: One watt hour in joules (energies are J inside, Wh only at the human edge).
J_PER_WH = 3600.0

#: Assumed on-resistance in the current path of the VNH5019 (two switches of about 18 mOhm,
#: the figure Pololu quotes per leg). [ohm]
ASSUMED_BRIDGE_RESISTANCE_OHM = 0.036
#: Assumed supply current of one VNH5019 while enabled (order of magnitude of the VNH family's
#: on-state supply current; not checked against the datasheet here). [A]
ASSUMED_QUIESCENT_CURRENT_A = 0.005

# Parameter layout (float64[N_PARAMS]).
A_MODE = 0            # 0 torque (current loop), 1 voltage (PWM duty)
A_VS = 1              # supply voltage [V]
A_N = 2               # gear ratio
A_ETA = 3             # gear efficiency
A_KT = 4              # torque constant = back-EMF constant [N m/A]
A_R = 5               # armature resistance [ohm]
A_TAU_LIM = 6         # joint torque limit [N m]
A_I_LIM = 7           # current limit (torque mode) [A]
A_RB = 8              # bridge resistance [ohm]
A_IQ = 9              # driver quiescent current [A]
A_P_OVERHEAD = 10     # fixed supply-side overhead per axis [W]
A_REGEN = 11          # share of negative electrical power returned to the supply
N_PARAMS = 12

# Output layout (float64[N_OUT]); each entry holds two values (azimuth, elevation).
OUT_TAU = 0           # applied joint torque at the sampled speed [N m]
OUT_TAU_DRIVE = 2     # torque to feed the plant (see module docstring) [N m]
OUT_V = 4             # motor terminal voltage (PWM average) [V]
OUT_I = 6             # motor current [A]
OUT_P_SUPPLY = 8      # power drawn from the supply [W]
OUT_P_MECH = 10       # mechanical power at the joint, tau qdot [W]
OUT_P_COPPER = 12     # copper loss R i^2 [W]
OUT_SAT = 14          # saturation flags: 1 torque limit, 2 voltage limit, 4 current limit
OUT_FAULT = 16        # 1 if a command or rate was non-finite (that axis gets zero torque)
OUT_DAMP = 18         # back-EMF damping the plant adds over the sample (see below) [N m s/rad]
N_OUT = 20

SAT_TORQUE = 1.0
SAT_VOLTAGE = 2.0
SAT_CURRENT = 4.0

_MODES = ('torque', 'voltage')


@dataclasses.dataclass(frozen=True)
class ActuatorConfig:
    """
    Gear motor, driver and supply of one axis (both axes use the same configuration).

    Defaults are the test bed's motor (:data:`solartrack_sim.motor.TEST_BED_MOTOR`) in
    torque mode, which is :meth:`paper`.

    Attributes
    ----------
    mode : {'torque', 'voltage'}
        Drive mode (module docstring).
    supply_voltage_v : float
        Supply voltage of the H-bridge. [V]
    gear_ratio : float
        Motor speed / joint speed.
    gear_efficiency : float
        Joint torque / (ratio * motor torque), applied in every quadrant.
    torque_constant_nm_a : float
        Kt = Ke at the motor shaft. [N m/A]
    resistance_ohm : float
        Armature resistance. [ohm]
    torque_limit_nm : float
        Limit on the commanded joint torque (the gearbox's 20 kgf cm). [N m]
    current_limit_a : float
        Current limit of the torque mode's current loop (``math.inf``: none). [A]
    bridge_resistance_ohm : float
        On-resistance in the H-bridge's current path. [ohm]
    quiescent_current_a : float
        Supply current of the driver itself. [A]
    overhead_power_w : float
        Fixed supply-side power per axis not modelled otherwise (supply losses, logic). [W]
    regen_fraction : float
        Share of negative electrical power (braking) credited to the supply, in [0, 1].

    """

    mode: str = 'torque'
    supply_voltage_v: float = 12.0
    gear_ratio: float = TEST_BED_MOTOR.gear_ratio
    gear_efficiency: float = TEST_BED_MOTOR.gear_efficiency
    torque_constant_nm_a: float = TEST_BED_MOTOR.torque_constant_nm_a
    resistance_ohm: float = TEST_BED_MOTOR.resistance_ohm
    torque_limit_nm: float = GEARBOX_TORQUE_LIMIT_NM
    current_limit_a: float = math.inf
    bridge_resistance_ohm: float = ASSUMED_BRIDGE_RESISTANCE_OHM
    quiescent_current_a: float = ASSUMED_QUIESCENT_CURRENT_A
    overhead_power_w: float = 0.0
    regen_fraction: float = 0.0

    def __post_init__(self):
        _validate.choice('mode', self.mode, _MODES)
        for name in ('supply_voltage_v', 'gear_ratio', 'torque_constant_nm_a',
                     'resistance_ohm', 'torque_limit_nm'):
            object.__setattr__(self, name, _validate.positive(name, getattr(self, name)))
        object.__setattr__(self, 'gear_efficiency', _validate.in_range(
            'gear_efficiency', self.gear_efficiency, 1e-3, 1.0))
        object.__setattr__(self, 'current_limit_a', _validate.positive_or_inf(
            'current_limit_a', self.current_limit_a))
        for name in ('bridge_resistance_ohm', 'quiescent_current_a', 'overhead_power_w'):
            object.__setattr__(self, name, _validate.non_negative(name, getattr(self, name)))
        object.__setattr__(self, 'regen_fraction', _validate.in_range(
            'regen_fraction', self.regen_fraction, 0.0, 1.0))

    @classmethod
    def paper(cls):
        """
        Return the drive of the paper's simulation: an ideal torque source with limits.

        Returns
        -------
        ActuatorConfig
            The configuration.

        """
        return cls(mode='torque')

    @classmethod
    def test_bed(cls, motor=TEST_BED_MOTOR):
        """
        Return the test bed's drive: PWM duty set by the control law (voltage mode).

        Parameters
        ----------
        motor : MotorConstants
            Constants of the gear motor.

        Returns
        -------
        ActuatorConfig
            The configuration.

        """
        return cls(mode='voltage', gear_ratio=motor.gear_ratio,
                   gear_efficiency=motor.gear_efficiency,
                   torque_constant_nm_a=motor.torque_constant_nm_a,
                   resistance_ohm=motor.resistance_ohm)

    @property
    def joint_torque_per_amp_nm_a(self):
        """Joint torque per ampere, N eta Kt. [N m/A]."""
        return self.gear_ratio * self.gear_efficiency * self.torque_constant_nm_a

    @property
    def back_emf_damping_nm_s_rad(self):
        """Joint damping of the voltage mode, N^2 eta Kt Ke / R. [N m s/rad]."""
        return (self.joint_torque_per_amp_nm_a * self.torque_constant_nm_a * self.gear_ratio
                / self.resistance_ohm)

    @property
    def stall_torque_nm(self):
        """Joint torque at full supply voltage and standstill, N eta Kt V_s / R. [N m]."""
        return self.joint_torque_per_amp_nm_a * self.supply_voltage_v / self.resistance_ohm

    @property
    def no_load_rate_rad_s(self):
        """Joint rate at full supply voltage without load, V_s / (Ke N). [rad/s]."""
        return self.supply_voltage_v / (self.torque_constant_nm_a * self.gear_ratio)

    def params(self):
        """
        Pack the configuration into the kernel's parameter array.

        Returns
        -------
        numpy.ndarray
            float64[N_PARAMS], layout ``A_*``.

        """
        p = np.zeros(N_PARAMS)
        p[A_MODE] = 1.0 if self.mode == 'voltage' else 0.0
        p[A_VS] = self.supply_voltage_v
        p[A_N] = self.gear_ratio
        p[A_ETA] = self.gear_efficiency
        p[A_KT] = self.torque_constant_nm_a
        p[A_R] = self.resistance_ohm
        p[A_TAU_LIM] = self.torque_limit_nm
        p[A_I_LIM] = self.current_limit_a
        p[A_RB] = self.bridge_resistance_ohm
        p[A_IQ] = self.quiescent_current_a
        p[A_P_OVERHEAD] = self.overhead_power_w
        p[A_REGEN] = self.regen_fraction
        return p


def with_back_emf(plant_config, actuator_config):
    """
    Return the plant configuration that matches a drive mode.

    In voltage mode the back-EMF damping N^2 eta Kt Ke / R is added to the plant's viscous
    friction on both axes, so that RK4 integrates it; in torque mode the plant is returned
    unchanged.

    Parameters
    ----------
    plant_config : solartrack_sim.plant.PlantConfig
        Plant configuration.
    actuator_config : ActuatorConfig
        Drive configuration.

    Returns
    -------
    solartrack_sim.plant.PlantConfig
        The plant to integrate with ``OUT_TAU_DRIVE`` as its torque input.

    """
    if actuator_config.mode != 'voltage':
        return plant_config
    b = actuator_config.back_emf_damping_nm_s_rad
    viscous = tuple(v + b for v in plant_config.viscous_nm_s_rad)
    return dataclasses.replace(plant_config, viscous_nm_s_rad=viscous)


@jit.njit(cache=True, error_model='numpy')
def actuator_kernel(params, u_cmd_nm, qd_rad_s, out):
    """
    Convert torque commands into applied torques and electrical quantities, per axis.

    A non-finite command or rate disables that axis's bridge (zero torque, zero current)
    and sets ``OUT_FAULT``; only the quiescent and overhead power remain.

    Parameters
    ----------
    params : numpy.ndarray
        float64[N_PARAMS] from :meth:`ActuatorConfig.params`.
    u_cmd_nm : numpy.ndarray
        float64[2] commanded joint torques. [N m]
    qd_rad_s : numpy.ndarray
        float64[2] joint rates at the sample. [rad/s]
    out : numpy.ndarray
        float64[N_OUT] receiving the outputs (layout ``OUT_*``).

    Returns
    -------
    int
        Number of axes in fault (0 when both commands were valid).

    """
    voltage_mode = params[A_MODE] != 0.0
    vs = params[A_VS]
    ratio = params[A_N]
    kt = params[A_KT]
    r = params[A_R]
    kt_joint = ratio * params[A_ETA] * kt
    tau_lim = params[A_TAU_LIM]
    i_lim = params[A_I_LIM]
    p_fixed = vs * params[A_IQ] + params[A_P_OVERHEAD]
    faults = 0
    for k in range(2):
        u = u_cmd_nm[k]
        qd = qd_rad_s[k]
        sat = 0.0
        if not (math.isfinite(u) and math.isfinite(qd)):
            faults += 1
            out[OUT_TAU + k] = 0.0
            out[OUT_TAU_DRIVE + k] = 0.0
            out[OUT_V + k] = 0.0
            out[OUT_I + k] = 0.0
            out[OUT_P_SUPPLY + k] = p_fixed
            out[OUT_P_MECH + k] = 0.0
            out[OUT_P_COPPER + k] = 0.0
            out[OUT_SAT + k] = 0.0
            out[OUT_FAULT + k] = 1.0
            out[OUT_DAMP + k] = 0.0
            continue
        if abs(u) > tau_lim:
            u = math.copysign(tau_lim, u)
            sat += SAT_TORQUE
        w_m = ratio * qd
        emf = kt * w_m
        damp = 0.0
        if voltage_mode:
            # Duty calibrated so that the command is the torque at standstill.
            v = r * u / kt_joint
            if abs(v) > vs:
                v = math.copysign(vs, v)
                sat += SAT_VOLTAGE
            i = (v - emf) / r
            tau_drive = kt_joint * v / r
        else:
            i = u / kt_joint
            if abs(i) > i_lim:
                i = math.copysign(i_lim, i)
                sat += SAT_CURRENT
            v = r * i + emf
            if abs(v) > vs:
                # The loop is out of voltage: the motor's torque-speed line, as in voltage
                # mode. Its back-EMF part is stiff, so the plant integrates it (OUT_DAMP).
                v = math.copysign(vs, v)
                i = (v - emf) / r
                sat += SAT_VOLTAGE
                tau_drive = kt_joint * v / r
                damp = kt_joint * kt * ratio / r
            else:
                tau_drive = kt_joint * i
        tau = kt_joint * i
        p_elec = v * i + params[A_RB] * i * i
        if p_elec < 0.0:
            p_elec *= params[A_REGEN]
        out[OUT_TAU + k] = tau
        out[OUT_TAU_DRIVE + k] = tau_drive
        out[OUT_V + k] = v
        out[OUT_I + k] = i
        out[OUT_P_SUPPLY + k] = p_elec + p_fixed
        out[OUT_P_MECH + k] = tau * qd
        out[OUT_P_COPPER + k] = r * i * i
        out[OUT_SAT + k] = sat
        out[OUT_FAULT + k] = 0.0
        out[OUT_DAMP + k] = damp
    return faults


class ActuatorOutput(NamedTuple):
    """Decoded outputs of :func:`actuate`, each a float64[2] (azimuth, elevation)."""

    tau_nm: np.ndarray              # applied joint torque at the sampled speed [N m]
    tau_drive_nm: np.ndarray        # torque input for the plant [N m]
    voltage_v: np.ndarray           # motor terminal voltage [V]
    current_a: np.ndarray           # motor current [A]
    supply_power_w: np.ndarray      # power drawn from the supply [W]
    mechanical_power_w: np.ndarray  # tau qdot at the joint [W]
    copper_loss_w: np.ndarray       # R i^2 [W]
    saturation: np.ndarray          # flags, see SAT_* [-]
    fault: np.ndarray               # 1 where the command or rate was non-finite [-]
    damping_nm_s_rad: np.ndarray    # back-EMF damping for the plant over the sample [N m s/rad]


def decode(out):
    """
    Decode a kernel output array.

    Parameters
    ----------
    out : numpy.ndarray
        float64[N_OUT] written by :func:`actuator_kernel`.

    Returns
    -------
    ActuatorOutput
        The named outputs (copies).

    """
    return ActuatorOutput(*(out[i:i + 2].copy() for i in range(0, N_OUT, 2)))


def actuate(config, u_cmd_nm, qd_rad_s):
    """
    Evaluate the actuator model (wrapper of :func:`actuator_kernel`).

    Parameters
    ----------
    config : ActuatorConfig
        Drive configuration.
    u_cmd_nm : array_like
        Two commanded joint torques. [N m]
    qd_rad_s : array_like
        Two joint rates. [rad/s]

    Returns
    -------
    ActuatorOutput
        The outputs; a non-finite command is reported there (``fault``), not raised, because
        the driver's safe reaction (bridge off) is part of the model.

    Raises
    ------
    InputError
        If the arrays do not hold two values each.

    """
    u = np.array(u_cmd_nm, dtype=np.float64).ravel()
    qd = np.array(qd_rad_s, dtype=np.float64).ravel()
    if u.shape != (2,) or qd.shape != (2,):
        message = f'u_cmd_nm and qd_rad_s need two values each, got {u.shape}, {qd.shape}'
        raise InputError(message)
    out = np.empty(N_OUT)
    actuator_kernel(config.params(), u, qd, out)
    return decode(out)


def energy_wh(energy_j):
    """
    Convert an energy from joules to watt hours (for reports only).

    Parameters
    ----------
    energy_j : float or array_like
        Energy. [J]

    Returns
    -------
    float or numpy.ndarray
        Energy. [Wh]

    """
    return np.asarray(energy_j, dtype=np.float64) / J_PER_WH
