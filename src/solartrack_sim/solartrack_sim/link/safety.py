"""
The bridge's judgements, without I/O and without a clock: when the board gets the safe command.

The STM32 bridge node (``solartrack_sim.nodes.stm32_bridge``) holds the link; what it decides
from each sample lives here, as plain state and functions of times given in nanoseconds, so
that it is tested directly (test/protocol/test_bridge_safety.py):

- :class:`Homing`: the zero offsets, homing on the first frame or on ``~/home``, and a board
  reset that loses the home (``homing: first_frame``);
- :class:`EncoderCheck`: the stuck-encoder detector: the back-EMF says a joint turns faster
  than ``limit_rad_s`` while its count stands still for ``check_s``;
- :func:`unsafe_reason`: the safe-command policy, why a controller's command must not reach
  the motors now;
- :func:`recover_watchdog`: when a watchdog trip is cleared by the next command.
"""

import dataclasses

from solartrack_sim.link import protocol as p


@dataclasses.dataclass
class Homing:
    """
    The encoders' zero offsets and whether they are known.

    Attributes
    ----------
    zero : list of int
        The count at joint angle 0, per axis.
    homed : bool
        The zero offsets hold (``homing: absolute`` starts homed).
    lost : bool
        A board reset lost them; only ``~/home`` restores them.

    """

    zero: list
    homed: bool
    lost: bool = False

    def home(self, config, counts, home_position_rad):
        """Take ``counts`` (one per axis) as the pose ``home_position_rad``."""
        for axis, c in enumerate(counts):
            self.zero[axis] = config.zero_offset_for(axis, c, home_position_rad[axis])
        self.homed = True
        self.lost = False

    def on_status(self, status, first_frame, commands_sent, clear_pending):
        """
        Take a board status; return True if it just lost the home (a reset mid-run).

        A board reset (``ST_RESET``) after commands were sent, with ``homing: first_frame``,
        means the board's counts restarted from zero: the offsets no longer hold. A reset
        answered by a clear already on its way (``clear_pending``) is the bridge's own.
        """
        if status & p.ST_RESET and first_frame and self.homed and commands_sent > 0 \
                and not clear_pending:
            self.homed = False
            self.lost = True
            return True
        return False


@dataclasses.dataclass
class EncoderCheck:
    """
    The stuck-encoder detector.

    The board's duty and current give the motor's back-EMF, so the joint's speed, without the
    encoder. A joint that turns faster than ``limit_rad_s`` by that measure while its count
    stands still for ``check_s`` has a stuck (or unplugged) encoder.

    Attributes
    ----------
    limit_rad_s : float
        Implied speed above which a still count is suspect; 0 turns the check off. [rad/s]
    check_s : float
        How long a count may stand still while the joint turns. [s]
    faulted : bool
        Latched until :meth:`clear` (the operator's ``~/clear_faults``).

    """

    limit_rad_s: float
    check_s: float
    faulted: bool = False
    suspect_since_ns: object = None
    seen: dict = dataclasses.field(default_factory=dict)

    def update(self, actuator, supply_v, duties, currents_a, counts, board_ns):
        """
        Take one sample; return True when the fault is declared (once, until cleared).

        Parameters
        ----------
        actuator : solartrack_sim.actuator.ActuatorConfig
            Motor constants (resistance, torque constant, gear ratio).
        supply_v : float
            The supply voltage. [V]
        duties : sequence of int
            The board's duty per axis (``p.DUTY_FULL`` is 100 %).
        currents_a : sequence of float
            The measured motor currents. [A]
        counts : sequence of int
            The encoder counts.
        board_ns : int
            The sample's board time. [ns]

        """
        if self.limit_rad_s <= 0.0:
            return False
        moving = False
        for axis, (duty, current, c) in enumerate(zip(duties, currents_a, counts)):
            emf = duty / p.DUTY_FULL * supply_v - actuator.resistance_ohm * current
            implied = abs(emf / (actuator.torque_constant_nm_a * actuator.gear_ratio))
            last = self.seen.get(axis, (None,))[0]
            if implied > self.limit_rad_s and last == c:
                moving = True
            if last != c:
                self.seen[axis] = (c, board_ns)
        if not moving:
            self.suspect_since_ns = None
            return False
        if self.suspect_since_ns is None:
            self.suspect_since_ns = board_ns
        elif (board_ns - self.suspect_since_ns) / 1e9 >= self.check_s and not self.faulted:
            self.faulted = True
            return True
        return False

    def clear(self):
        """Clear the latched fault (the operator's ``~/clear_faults``)."""
        self.faulted = False


def unsafe_reason(encoder_faulted, homing, status, clear_pending, lockstep, stale_after_s,
                  rx_age_ns, sample_age_ns):
    """
    Return why a command must become the safe command now, or None.

    Parameters
    ----------
    encoder_faulted : bool
        The stuck-encoder fault is latched.
    homing : Homing
        The zero offsets.
    status : int
        The board's latest status bits.
    clear_pending : bool
        A CLEAR_FAULTS goes out with the next command.
    lockstep : bool
        The board steps on commands: no wall-clock staleness.
    stale_after_s : float
        How old the board's state may be. [s]
    rx_age_ns : int or None
        Time since the last frame arrived (None: none yet). [ns]
    sample_age_ns : int or None
        Age of the latest sample's stamp (realtime; None: none yet). [ns]

    Returns
    -------
    str or None
        ``'encoder fault'``, ``'not homed'``, ``'stale'`` (no frame, or frames too late),
        ``'stale sample'`` or ``'board fault latched'``.

    """
    if encoder_faulted:
        return 'encoder fault'
    if homing.lost or not homing.homed:
        return 'not homed'
    stale_ns = stale_after_s * 1e9
    if rx_age_ns is None or (not lockstep and rx_age_ns > stale_ns):
        return 'stale'
    if not lockstep and sample_age_ns is not None and sample_age_ns > stale_ns:
        return 'stale sample'
    if status & p.ST_FAULTS and not clear_pending:
        return 'board fault latched'
    return None


def recover_watchdog(status, rx_age_ns, link_age_ns, recover_after_s, clear_pending,
                     encoder_faulted):
    """
    Return whether a watchdog trip is to be cleared with the next command.

    Only a trip of the watchdog alone (no overcurrent, no driver fault), once the board's
    frames flow again (one within 50 ms) and the link has held for ``recover_after_s``, and
    never over an encoder fault.
    """
    fresh = rx_age_ns is not None and rx_age_ns < 50_000_000
    return bool(status & p.ST_WATCHDOG and not status & (p.ST_OVERCURRENT | p.ST_DRIVER_FAULT)
                and fresh and link_age_ns is not None
                and link_age_ns >= recover_after_s * 1e9
                and not clear_pending and not encoder_faulted)
