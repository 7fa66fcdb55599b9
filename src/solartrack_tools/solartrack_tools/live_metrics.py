"""
The offline engine's full-rate metrics, computed live from the graph's messages.

Per sample (stamp t_k) the engine integrates the true state x, the reference q*, the
controller's estimate x-hat and the energy terms u^2, u qdot, P (``metrics.accumulate_kernel``).
In the graph these arrive on three topics, in any order:

- the plant's ``/solartrack/sim/ground_truth`` (x; on hardware the measured ``/joint_states``
  angles, without rates),
- the plant's ``/solartrack/energy`` (the terms, bit for bit the engine's),
- the controller's ``/solartrack/controller_state`` (x-hat),

and q* is evaluated here from the reference trajectory at t_k, with the follower the
controller uses. :class:`LiveMetrics` joins the three by stamp and integrates complete samples
in stamp order with the engine's kernel, so a lockstep graph gives the engine's numbers.

Two joins:

- ``'stamp'`` (lockstep): a sample is integrated when all three parts with its stamp are in;
- ``'latest'`` (realtime, hardware): ground truth and energy (one publisher, the same stamps)
  make a sample; x-hat is the latest estimate at or before it (the controller runs on its own
  timing), NaN before the first.

Samples before the trajectory's start (a warm-up) are not integrated, as in the engine. A part
that never completes (a message lost in realtime) is dropped after ``max_pending`` newer
samples and counted.
"""

import math

import numpy as np
from solartrack_ephemeris import trajectory
from solartrack_tools import metrics as mt

JOINS = ('stamp', 'latest')


class LiveMetrics:
    """
    Join and integrate the graph's per-sample messages.

    Parameters
    ----------
    dt_s : float
        Sample time. [s]
    settle_s : float
        Start of the settled block. [s]
    join : str
        ``'stamp'`` or ``'latest'``.
    max_pending : int
        Incomplete samples kept before the oldest is dropped.

    Attributes
    ----------
    acc : numpy.ndarray
        The engine's accumulator (solartrack_tools.metrics layout).
    last_t_ns : int or None
        Stamp of the last integrated sample.

    """

    def __init__(self, dt_s=1e-3, settle_s=300.0, join='stamp', max_pending=5000):
        if join not in JOINS:
            raise ValueError(f'join={join!r} must be one of {list(JOINS)}')
        if not (math.isfinite(dt_s) and dt_s > 0.0):
            raise ValueError(f'dt_s={dt_s!r} must be positive')
        if not (math.isfinite(settle_s) and settle_s >= 0.0):
            raise ValueError(f'settle_s={settle_s!r} must be >= 0')
        self.dt_s = float(dt_s)
        self.dt_ns = int(round(dt_s * 1e9))
        self.settle_s = float(settle_s)
        self.join = join
        self.max_pending = int(max_pending)
        self.follower = trajectory.ReferenceFollower()
        self.acc = np.zeros(mt.N_ACC)
        self.truth = {}
        self.energy = {}
        self.estimate = {}
        self._latest_estimate = (None, np.full(4, math.nan))
        self.last_t_ns = None
        self.samples = 0
        self.dropped = 0
        self.before_start = 0
        self.no_reference = 0
        self._x = np.zeros(4)
        self._q_ref = np.zeros(2)
        self._terms = np.zeros(6)

    @property
    def t0_ns(self):
        """Return the window's start (the trajectory's stamp), or None. [ns]."""
        table = self.follower.table
        return None if table is None else table.t0_ns

    def add_truth(self, t_ns, x):
        """Add a true state (or measured angles with NaN rates). Return integrated stamps."""
        self.truth[t_ns] = x
        return self._drain()

    def add_energy(self, t_ns, terms):
        """Add the energy terms u^2 (2), u qdot (2), P (2) of a sample."""
        self.energy[t_ns] = terms
        return self._drain()

    def add_estimate(self, t_ns, x_hat):
        """Add the controller's estimate x-hat of a sample."""
        if self.join == 'latest':
            if self._latest_estimate[0] is None or t_ns >= self._latest_estimate[0]:
                self._latest_estimate = (t_ns, x_hat)
            return []
        self.estimate[t_ns] = x_hat
        return self._drain()

    def _ready(self):
        if not self.truth or not self.energy:
            return None
        t = min(self.truth)
        if t not in self.energy:
            return None
        if self.join == 'stamp' and t not in self.estimate:
            return None
        return t

    def _drain(self):
        done = []
        while True:
            t = self._ready()
            if t is None:
                break
            x = self.truth.pop(t)
            terms = self.energy.pop(t)
            if self.join == 'stamp':
                x_hat = self.estimate.pop(t)
            else:
                x_hat = self._latest_estimate[1]
            if self._integrate(t, x, x_hat, terms):
                done.append(t)
        self._drop_stale()
        return done

    def _drop_stale(self):
        for parts in (self.truth, self.energy, self.estimate):
            while len(parts) > self.max_pending:
                oldest = min(parts)
                for other in (self.truth, self.energy, self.estimate):
                    other.pop(oldest, None)
                self.dropped += 1

    def _integrate(self, t_ns, x, x_hat, terms):
        t0 = self.t0_ns
        if t0 is None:
            self.no_reference += 1
            return False
        t_s = trajectory.table_time_s(t_ns, t0)
        if t_s < 0.0:
            self.before_start += 1
            return False
        status = self.follower.evaluate(t_ns)
        if status < 0:
            self.no_reference += 1
            return False
        q_ref = self._q_ref
        q_ref[0] = self.follower.out[0]
        q_ref[1] = self.follower.out[1]
        self._x[:] = x
        self._terms[:] = terms
        mt.accumulate_kernel(self.acc, self.dt_s, t_s, self.settle_s, self._x, q_ref,
                             np.asarray(x_hat, dtype=float), self._terms)
        self.last_t_ns = t_ns
        self.samples += 1
        return True

    def sample_index(self, t_ns):
        """Return the tick index k of a stamp since the window's start (nearest)."""
        return int(round((t_ns - self.t0_ns) / self.dt_ns))

    def metrics(self, block=0):
        """Decode the accumulator: block 0 is the whole window, block 1 the settled part."""
        return mt.decode(self.acc, block)
