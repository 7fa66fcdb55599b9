"""
The controller node's tick, without ROS: checks, reference, kernel, in the offline engine's order.

One call of :meth:`ControlLoop.step` is the controller's part of a tick of the offline engine
(``solartrack_engine.engine.run_chunk_kernel``): the reference q*, q*', q*'' at the
measurement's stamp (:class:`solartrack_ephemeris.trajectory.ReferenceFollower`, the engine's
table rebuilt bit for bit from the trajectory's knots), then the same controller kernel with
the same inputs ``[q_meas, q*, q*', q*'']`` and the same nominal ``dt_s``. Nothing here reads a
clock: the node passes the stamp and, where it has one, the current time.

Bad input never reaches the law: a non-finite, out-of-range or stale measurement, or no valid
reference, is fed to the kernel as NaN, and the kernel itself outputs its configured safe
command with the fault flag set (one source of truth for the safe command). Before the first
good measurement there is no controller state yet; the safe command is then written directly.
"""

import math

import numpy as np
from solartrack_control import layout
from solartrack_control.api import spec_for
from solartrack_control.errors import ConfigError
from solartrack_ephemeris import trajectory

# Problems step() reports (None when the tick was good).
NAN_MEASUREMENT = 'nan_measurement'
OUT_OF_RANGE = 'out_of_range_measurement'
STALE_MEASUREMENT = 'stale_measurement'
NO_REFERENCE = 'no_reference'
REFERENCE_EXPIRED = 'reference_expired'
# Problems the controller node reports outside step() (its reader and its watchdog).
NO_MEASUREMENT = 'no_measurement'
MALFORMED_MEASUREMENT = 'malformed_measurement'
BAD_JOINT_NAMES = 'bad_joint_names'

#: ControllerState.fault_code of each problem (the message's FAULT_* constants; a fault the
#: kernel raised on its own, with no problem named, is FAULT_KERNEL).
FAULT_NONE = 0
FAULT_KERNEL = 8
FAULT_CODES = {NAN_MEASUREMENT: 1, OUT_OF_RANGE: 2, STALE_MEASUREMENT: 3, NO_MEASUREMENT: 4,
               MALFORMED_MEASUREMENT: 5, BAD_JOINT_NAMES: 5, NO_REFERENCE: 6,
               REFERENCE_EXPIRED: 7}


def fault_code(problem, fault):
    """
    Return the ControllerState.fault_code of a tick.

    Parameters
    ----------
    problem : str or None
        The problem the tick reported (step()'s return, or the node's own).
    fault : bool
        Whether the tick sent the safe command (the output's fault flag).

    """
    if problem is not None:
        return FAULT_CODES[problem]
    return FAULT_KERNEL if fault else FAULT_NONE


#: Default restart_after_ns of ControlLoop: 100 periods of the 1 kHz loop. [ns]
RESTART_AFTER_NS = 100_000_000

#: Default position limits of the joints (a wide sanity range, not the mount's soft limits):
#: the unwrapped azimuth within four turns, the elevation within [-pi/2, pi/2] plus margin.
DEFAULT_LIMITS_RAD = ((-8.0 * math.pi, 8.0 * math.pi), (-0.5 * math.pi - 0.2, 0.5 * math.pi + 0.2))


class ControlLoop:
    """
    A controller with its reference follower and input checks.

    Parameters
    ----------
    config : object
        AadrcConfig, AsscConfig, LadrcConfig or PidConfig.
    limits_rad : tuple of (low, high)
        Accepted range of each measured joint angle. [rad]
    stale_after_ns : int
        A measurement older than this (current time minus stamp) is stale. [ns]
    restart_after_ns : int
        A good tick more than this after the last good one (faulty ticks between, or none)
        restarts the controller state from the measurement, as at the start (bumpless:
        ``init_state``). The kernels hold their state through a fault; held over a long one
        (the mount moving under the safe command, e.g. a supervisor FAULT) it no longer
        describes the mount (measured in the supervisor's scripted day, docs/operations.md:
        the LADRC recovered into 0.5 deg 3 s after the bridge back with the restart, and was
        still 0.8 deg off 2.5 s after it without). Short gaps (one bad sample, a stall of the
        machine) keep the state. [ns]

    Attributes
    ----------
    out : numpy.ndarray
        float64[layout.N_OUT]: the last tick's outputs (layout of solartrack_control.layout).
    ref : numpy.ndarray
        The last tick's reference ``[q1*, q2*, qd1*, qd2*, qdd1*, qdd2*, sun_up, mode]``.
    follower : solartrack_ephemeris.trajectory.ReferenceFollower
        Holds the current trajectory.

    """

    def __init__(self, config, limits_rad=DEFAULT_LIMITS_RAD, stale_after_ns=10_000_000,
                 restart_after_ns=RESTART_AFTER_NS):
        self.spec = spec_for(config)
        self.config = config
        self.params = config.params()
        self.limits = tuple((float(lo), float(hi)) for lo, hi in limits_rad)
        if len(self.limits) != 2 or any(not lo < hi for lo, hi in self.limits):
            raise ConfigError(f'limits_rad={limits_rad!r} must be two (low, high) pairs')
        self.stale_after_ns = int(stale_after_ns)
        if self.stale_after_ns <= 0:
            raise ConfigError(f'stale_after_ns={stale_after_ns!r} must be positive')
        self.restart_after_ns = int(restart_after_ns)
        if self.restart_after_ns <= 0:
            raise ConfigError(f'restart_after_ns={restart_after_ns!r} must be positive')
        #: Stamp of the last good tick (None before the first); restarts counted.
        self.last_good_ns = None
        self.restarts = 0
        self.follower = trajectory.ReferenceFollower()
        self.ref = self.follower.out
        self.state = None
        self.inputs = np.zeros(layout.N_IN)
        self.out = np.zeros(layout.N_OUT)
        self.ref_status = trajectory.REF_NONE

    def set_config(self, config):
        """
        Swap in a new configuration of the same controller (live gain change).

        Parameters
        ----------
        config : object
            A validated configuration of the same class and state size.

        Raises
        ------
        ConfigError
            If the class or the state size differs (those need a restart).

        """
        if type(config) is not type(self.config):
            raise ConfigError(f'cannot switch from {self.spec.name} to {type(config).__name__} '
                              'while running')
        if config.state_size() != self.config.state_size():
            raise ConfigError('this change alters the controller state (e.g. window_s); it '
                              'needs a restart')
        self.config = config
        self.params = config.params()

    def reset(self):
        """Forget the controller state: the next good measurement starts it bumplessly."""
        self.state = None

    def check_measurement(self, t_ns, q1, q2, now_ns=None):
        """
        Return the problem with a measurement, or None.

        Parameters
        ----------
        t_ns : int
            The measurement's stamp. [ns]
        q1, q2 : float
            Measured joint angles. [rad]
        now_ns : int, optional
            The current time on the stamp's clock (no staleness check without it). [ns]

        Returns
        -------
        str or None
            NAN_MEASUREMENT, OUT_OF_RANGE or STALE_MEASUREMENT.

        """
        if not (math.isfinite(q1) and math.isfinite(q2)):
            return NAN_MEASUREMENT
        (lo1, hi1), (lo2, hi2) = self.limits
        if not (lo1 <= q1 <= hi1 and lo2 <= q2 <= hi2):
            return OUT_OF_RANGE
        if now_ns is not None and now_ns - t_ns > self.stale_after_ns:
            return STALE_MEASUREMENT
        return None

    def step(self, t_ns, q1, q2, dt_s, now_ns=None):
        """
        Run one tick on a measurement; the command is ``out[OUT_EFFORT:+2]``.

        Parameters
        ----------
        t_ns : int
            The measurement's stamp: the reference is evaluated there. [ns]
        q1, q2 : float
            Measured joint angles. [rad]
        dt_s : float
            Sample length passed to the kernel (the nominal period, as the engine). [s]
        now_ns : int, optional
            Current time, for the staleness check. [ns]

        Returns
        -------
        str or None
            The problem that made this tick send the safe command, or None.

        """
        problem = self.check_measurement(t_ns, q1, q2, now_ns)
        self.ref_status = self.follower.evaluate(t_ns)
        if self.ref_status == trajectory.REF_NONE or self.ref_status == trajectory.REF_BAD_TIME:
            problem = problem or NO_REFERENCE
        elif self.ref_status == trajectory.REF_EXPIRED:
            problem = problem or REFERENCE_EXPIRED
        if self.state is None:
            if problem is not None:
                self.write_safe()
                return problem
            self.state = self.spec.init_state(self.config, (q1, q2))
        elif problem is None and self.last_good_ns is not None \
                and t_ns - self.last_good_ns > self.restart_after_ns:
            self.state = self.spec.init_state(self.config, (q1, q2))
            self.restarts += 1
        if problem is None:
            self.last_good_ns = t_ns
        inputs = self.inputs
        if problem is None:
            inputs[0] = q1
            inputs[1] = q2
        else:
            inputs[0] = math.nan
            inputs[1] = math.nan
        ref = self.ref
        for i in range(6):
            inputs[2 + i] = ref[i]
        self.spec.kernel(self.params, self.state, inputs, dt_s, self.state, self.out)
        return problem

    def write_safe(self):
        """Write the configured safe command with the fault flag (no state to step)."""
        out = self.out
        out[:] = 0.0
        safe = self.config.safe_effort_nm
        out[layout.OUT_EFFORT] = safe[0]
        out[layout.OUT_EFFORT + 1] = safe[1]
        out[layout.OUT_EFFORT_UNSAT] = safe[0]
        out[layout.OUT_EFFORT_UNSAT + 1] = safe[1]
        out[layout.OUT_X_HAT:layout.OUT_X_HAT + 4] = math.nan
        out[layout.OUT_TRACKING_ERROR:layout.OUT_TRACKING_ERROR + 2] = math.nan
        out[layout.OUT_FAULT] = 1.0

    @property
    def effort(self):
        """Return the last command (two floats). [N m]."""
        return self.out[layout.OUT_EFFORT], self.out[layout.OUT_EFFORT + 1]
