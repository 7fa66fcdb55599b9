"""
The host side of the STM32 link, without I/O: counts to angles, torque to duty, power, time.

What the bridge node (``solartrack_sim.nodes.stm32_bridge``) computes per frame, as pure
functions and small state holders (docs/hardware.md, "The bridge"):

- joint angle from counts: ``q = sign (count - zero_offset) 2 pi / counts_per_rev``;
- duty from a torque command, through the driver model the simulation uses
  (solartrack_sim.actuator, voltage mode): the motor current that gives the torque,
  ``i = tau / (N eta Kt)``, needs ``V = R i + Ke N qdot`` at the terminals, and the duty is
  ``V / V_supply``. With ``back_emf_compensation`` the measured speed's back-EMF is added, so
  the torque applied is the commanded one (without it, the command is the torque at
  standstill, as the test_bed case of the simulation takes it);
- the speed, from the counts over a window of samples (a count is 0.25 deg: a difference over
  one period would be 4.4 rad/s or nothing);
- joint torque and supply power from the measured current, duty and supply voltage (the
  actuator model's supply power: V i + R_bridge i^2 + V_s I_q, regeneration credited by
  ``regen_fraction``);
- host time of a board sample: the board clock unwrapped past 2^32 us and offset by the least
  transport delay seen (:class:`ClockMap`).
"""

import collections
import dataclasses
import math

from solartrack_sim.actuator import ActuatorConfig
from solartrack_sim.errors import ConfigError
from solartrack_sim.link import protocol as p

TWO_PI = 2.0 * math.pi


@dataclasses.dataclass(frozen=True)
class BridgeConfig:
    """
    The mount, motors and drivers as the bridge sees them through the board.

    Attributes
    ----------
    counts_per_rev : tuple of int
        Encoder counts per joint revolution (x4 decoding), per axis.
    sign : tuple of int
        +1 when a positive count and a positive duty raise the joint angle, else -1.
    zero_offset_counts : tuple of int
        Count at joint angle 0 (absolute homing).
    actuator : ActuatorConfig
        The motor and driver model (the test bed's by default).
    back_emf_compensation : bool
        Add the measured speed's back-EMF to the duty (module docstring).
    speed_window : int
        Samples over which the speed is differenced.
    duty_limit : int
        Largest duty the bridge sends. [1e-4]

    """

    counts_per_rev: tuple = (1440, 1440)
    sign: tuple = (1, 1)
    zero_offset_counts: tuple = (0, 0)
    actuator: ActuatorConfig = dataclasses.field(default_factory=ActuatorConfig.test_bed)
    back_emf_compensation: bool = False
    speed_window: int = 20
    duty_limit: int = p.DUTY_FULL

    def __post_init__(self):
        for name in ('counts_per_rev', 'sign', 'zero_offset_counts'):
            value = getattr(self, name)
            if len(value) != 2 or not all(isinstance(v, int) and not isinstance(v, bool)
                                          for v in value):
                raise ConfigError(f'{name}={value!r} must be two integers')
        if min(self.counts_per_rev) <= 0:
            raise ConfigError(f'counts_per_rev={self.counts_per_rev!r} must be > 0')
        if any(s not in (-1, 1) for s in self.sign):
            raise ConfigError(f'sign={self.sign!r} must be +1 or -1 per axis')
        if self.actuator.mode != 'voltage':
            raise ConfigError('actuator.mode must be voltage: the board sets duties')
        if not (isinstance(self.speed_window, int) and 1 <= self.speed_window <= 1000):
            raise ConfigError(f'speed_window={self.speed_window!r} must be an '
                              'integer in [1, 1000]')
        if not (isinstance(self.duty_limit, int) and 0 <= self.duty_limit <= p.DUTY_FULL):
            raise ConfigError(f'duty_limit={self.duty_limit!r} must be in '
                              f'[0, {p.DUTY_FULL}]')

    def angle_rad(self, axis, counts, zero_offset_counts=None):
        """
        Return the joint angle of a count. [rad].

        ``zero_offset_counts``: the offset homing found (:meth:`zero_offset_for`), for the
        configured one. The bridge node reads every sample through here.
        """
        zero = self.zero_offset_counts[axis] if zero_offset_counts is None else zero_offset_counts
        return self.sign[axis] * (counts - zero) * TWO_PI / self.counts_per_rev[axis]

    def zero_offset_for(self, axis, counts, q_rad):
        """Return the zero offset that makes ``counts`` read as ``q_rad`` (homing)."""
        return int(round(counts - self.sign[axis] * q_rad * self.counts_per_rev[axis]
                         / TWO_PI))

    def duty(self, axis, tau_nm, qd_rad_s, supply_v):
        """
        Return (duty, saturated) for a joint torque command at the measured speed.

        Parameters
        ----------
        axis : int
            0 azimuth, 1 elevation.
        tau_nm : float
            Commanded joint torque (finite). [N m]
        qd_rad_s : float
            Measured joint speed. [rad/s]
        supply_v : float
            Supply voltage (measured, or the nominal one). [V]

        Returns
        -------
        tuple
            The duty in protocol units (1e-4, within +-duty_limit) and whether it was clipped.

        """
        a = self.actuator
        volts = a.resistance_ohm * tau_nm / a.joint_torque_per_amp_nm_a
        if self.back_emf_compensation and math.isfinite(qd_rad_s):
            volts += a.torque_constant_nm_a * a.gear_ratio * qd_rad_s
        value = self.sign[axis] * volts / supply_v * p.DUTY_FULL
        limit = self.duty_limit
        if not math.isfinite(value):
            return 0, True
        if abs(value) > limit:
            return int(math.copysign(limit, value)), True
        return int(round(value)), False

    def current(self, axis, tau_nm):
        """
        Return (setpoint, saturated) of a current-mode COMMAND for a joint torque.

        The board's current loop makes the joint torque N eta Kt i (docs/protocol.md, "Two
        drive modes"); the setpoint is i in 0.1 mA, within +-SETPOINT_FULL (1 A).
        """
        value = (self.sign[axis] * tau_nm / self.actuator.joint_torque_per_amp_nm_a
                 / p.CURRENT_UNIT_A)
        if not math.isfinite(value):
            return 0, True
        if abs(value) > p.SETPOINT_FULL:
            return int(math.copysign(p.SETPOINT_FULL, value)), True
        return int(round(value)), False

    def torque_nm(self, axis, current_a):
        """Return the joint torque of a measured motor current (signed by the drive). [N m]."""
        return self.sign[axis] * self.actuator.joint_torque_per_amp_nm_a * current_a

    def supply_power_w(self, supply_v, duty, current_a):
        """Return one axis's supply power from the measured duty (1e-4) and current. [W]."""
        a = self.actuator
        power = (supply_v * duty / p.DUTY_FULL * current_a
                 + a.bridge_resistance_ohm * current_a ** 2)
        if power < 0.0:
            power *= a.regen_fraction
        return power + supply_v * a.quiescent_current_a + a.overhead_power_w


class SpeedEstimator:
    """Joint speeds from the angles of the last ``window`` samples (a backward difference)."""

    def __init__(self, window):
        self.samples = collections.deque(maxlen=int(window) + 1)

    def update(self, t_us, q0, q1):
        """Add a sample; return the two speeds (0 until two samples are in). [rad/s]."""
        self.samples.append((t_us, q0, q1))
        t_first, a0, a1 = self.samples[0]
        dt_s = (t_us - t_first) * 1e-6
        if dt_s <= 0.0:
            return 0.0, 0.0
        return (q0 - a0) / dt_s, (q1 - a1) / dt_s

    def reset(self):
        """Forget the samples (after a reconnect or a stuck encoder)."""
        self.samples.clear()


class ClockMap:
    """
    Map the board's clock to host time: unwrap, then add the least transport delay seen.

    ``offset = min(host_receive - board_time)`` over the frames is the board clock's offset
    plus the shortest transport delay; allowing it to creep up by ``drift_ppm`` per unit of
    time follows a board crystal slower than the host's. The stamps are the sample instants
    in host time, late by at most the shortest transport delay.
    """

    def __init__(self, drift_ppm=200.0):
        self.drift = drift_ppm * 1e-6
        self.board_us = None
        self.offset_ns = None
        self.last_rx_ns = None

    def board_ns(self, t_us):
        """Return the unwrapped board time of a frame's t_us. [ns]."""
        self.board_us = p.unwrap_us(self.board_us, t_us)
        return self.board_us * 1000

    def host_ns(self, board_ns, rx_ns):
        """Return the host time of a board instant received at rx_ns (host clock). [ns]."""
        candidate = rx_ns - board_ns
        if self.offset_ns is None or candidate < self.offset_ns:
            self.offset_ns = candidate
        else:
            self.offset_ns += int(self.drift * (rx_ns - self.last_rx_ns))
            self.offset_ns = min(self.offset_ns, candidate)
        self.last_rx_ns = rx_ns
        return board_ns + self.offset_ns

    def reset(self):
        """Forget everything (a new board session)."""
        self.board_us = None
        self.offset_ns = None
        self.last_rx_ns = None
