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

Samples before the trajectory's start (a warm-up) are not integrated, as in the engine.

Each topic has one publisher and DDS delivers a topic in order, so a stream whose newest stamp
has passed a sample will never deliver that sample: the sample is incomplete for good (a
message lost in realtime, or on a best-effort link) and is dropped and counted. A sample that
is only late (one topic's messages queued behind the others', as when this node is busy) waits,
however late: in lockstep nothing is lost, so nothing is dropped. ``max_pending`` bounds the
memory of the waiting samples (a topic that stops altogether); it drops the oldest beyond it.
"""

import math

import numpy as np
from solartrack_engine import metrics as mt
from solartrack_ephemeris import trajectory

JOINS = ('stamp', 'latest')
#: Earlier trajectories kept for samples still queued when a new one arrives.
MAX_TRAJECTORIES = 8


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
        Waiting messages kept per topic before the oldest sample is dropped (600000: ten
        minutes at 1 kHz, about 150 MB).
    dni_table : array_like, optional
        The window's clear-sky DNI table (``[step_s, DNI...]`` from the window's start,
        solartrack_engine.irradiance.clear_sky_dni_table: the engine's ``dni_p``) for the
        collector loss; None or empty: the loss is unknown (NaN). [s, W/m^2]

    Attributes
    ----------
    acc : numpy.ndarray
        The engine's accumulator (solartrack_engine.metrics layout).
    last_t_ns : int or None
        Stamp of the last integrated sample.

    """

    def __init__(self, dt_s=1e-3, settle_s=300.0, join='stamp', max_pending=600_000,
                 dni_table=None):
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
        self._older = []           # earlier followers, newest first (a supervisor's)
        self._t0_ns = None
        self.acc = np.zeros(mt.N_ACC)
        dni = np.asarray(dni_table if dni_table is not None else (), dtype=np.float64)
        if dni.size and (dni.size < 2 or not np.all(np.isfinite(dni)) or dni[0] <= 0.0):
            raise ValueError(f'dni_table must be [step_s > 0, DNI...], finite; got {dni.size} '
                             'values')
        self.dni_p = dni if dni.size else None
        self.loss = np.zeros(mt.N_LOSS)     # collector loss, the engine's accumulator [J/m^2]
        self.truth = {}
        self.energy = {}
        self.estimate = {}
        self._latest_estimate = (None, np.full(4, math.nan))
        self.last_t_ns = None
        self.samples = 0
        self.dropped = 0
        self.out_of_order = 0
        self._newest = [None, None, None]
        self._dropped_stamps = {}
        self.before_start = 0
        self.no_reference = 0
        self._x = np.zeros(4)
        self._q_ref = np.zeros(2)
        self._terms = np.zeros(6)

    def set_knots(self, knots):
        """
        Take a new reference trajectory, keeping the earlier ones for samples still queued.

        A supervisor replaces the trajectory at every mode change (docs/operations.md); a
        sample is measured against the newest trajectory that covers its stamp, so samples
        that were queued here when a new one came keep the reference that was in force.
        """
        if self.follower.table is not None:
            self._older = ([self.follower] + self._older)[:MAX_TRAJECTORIES]
            self.follower = trajectory.ReferenceFollower()
        self.follower.set_knots(knots)

    def _evaluate(self, t_ns):
        """Return (status, follower) of the newest trajectory that covers t_ns."""
        status = self.follower.evaluate(t_ns)
        if status == trajectory.REF_OK or not self._older:
            return status, self.follower
        for follower in self._older:
            older = follower.evaluate(t_ns)
            if older == trajectory.REF_OK:
                return older, follower
        return status, self.follower

    @property
    def t0_ns(self):
        """
        Return the window's start (the first trajectory's stamp), or None. [ns].

        The first trajectory is the sun reference's; a supervisor's later ones (bridges that
        start where a mode changes, docs/operations.md) do not move the window's start.
        """
        table = self.follower.table
        if table is None:
            return None
        if self._t0_ns is None:
            self._t0_ns = table.t0_ns
        return self._t0_ns

    def add_truth(self, t_ns, x):
        """Add a true state (or measured angles with NaN rates). Return integrated stamps."""
        return self._put(0, self.truth, t_ns, x)

    def add_energy(self, t_ns, terms):
        """Add the energy terms u^2 (2), u qdot (2), P (2) of a sample."""
        return self._put(1, self.energy, t_ns, terms)

    def _put(self, index, stream, t_ns, value):
        newest = self._newest[index]
        if newest is not None and t_ns <= newest:
            # A repeated or out-of-order stamp: its sample has been integrated or dropped.
            self.out_of_order += 1
            return []
        self._newest[index] = t_ns
        if t_ns in self._dropped_stamps:
            # The late part of a sample already dropped (another topic lost its part).
            return []
        stream[t_ns] = value
        return self._drain()

    def add_estimate(self, t_ns, x_hat):
        """Add the controller's estimate x-hat of a sample."""
        if self.join == 'latest':
            if self._latest_estimate[0] is None or t_ns >= self._latest_estimate[0]:
                self._latest_estimate = (t_ns, x_hat)
            return []
        return self._put(2, self.estimate, t_ns, x_hat)

    def _streams(self):
        if self.join == 'stamp':
            return (self.truth, self.energy, self.estimate)
        return (self.truth, self.energy)

    def _drain(self):
        done = []
        streams = self._streams()
        newest = self._newest
        while all(streams):
            # Each stream's dict is in arrival order, which is stamp order (one publisher per
            # topic, in-order delivery; an out-of-order stamp is refused in _put).
            heads = [next(iter(s)) for s in streams]
            t = min(heads)
            if all(h == t for h in heads):
                x = self.truth.pop(t)
                terms = self.energy.pop(t)
                x_hat = (self.estimate.pop(t) if self.join == 'stamp'
                         else self._latest_estimate[1])
                if self._integrate(t, x, x_hat, terms):
                    done.append(t)
                continue
            # Some stream's oldest message is newer than t: that stream has passed t.
            self._drop(t)
        # A stream that has passed the oldest waiting sample of another: lost for good.
        for s in streams:
            while s:
                t = next(iter(s))
                if not any(n is not None and n > t and t not in other
                           for other, n in zip(streams, newest)):
                    break
                self._drop(t)
        for s in streams:
            while len(s) > self.max_pending:
                self._drop(next(iter(s)))
        return done

    def _drop(self, t_ns):
        for other in (self.truth, self.energy, self.estimate):
            other.pop(t_ns, None)
        self.dropped += 1
        dropped = self._dropped_stamps
        dropped[t_ns] = None
        if len(dropped) > 10_000:
            del dropped[next(iter(dropped))]

    def _integrate(self, t_ns, x, x_hat, terms):
        t0 = self.t0_ns
        if t0 is None:
            self.no_reference += 1
            return False
        t_s = trajectory.table_time_s(t_ns, t0)
        if t_s < 0.0:
            self.before_start += 1
            return False
        status, follower = self._evaluate(t_ns)
        if status < 0:
            self.no_reference += 1
            return False
        q_ref = self._q_ref
        q_ref[0] = follower.out[0]
        q_ref[1] = follower.out[1]
        self._x[:] = x
        self._terms[:] = terms
        mt.accumulate_kernel(self.acc, self.dt_s, t_s, self.settle_s, self._x, q_ref,
                             np.asarray(x_hat, dtype=float), self._terms)
        if self.dni_p is not None:
            mt.dni_loss_kernel(self.loss, self.dt_s, t_s, self.settle_s, self._x, q_ref,
                               mt.dni_at_kernel(self.dni_p, t_s))
        self.last_t_ns = t_ns
        self.samples += 1
        return True

    def sample_index(self, t_ns):
        """Return the tick index k of a stamp since the window's start (nearest)."""
        return int(round((t_ns - self.t0_ns) / self.dt_ns))

    def metrics(self, block=0):
        """Decode the accumulator: block 0 is the whole window, block 1 the settled part."""
        return mt.decode(self.acc, block)

    def dni_loss_wh_m2(self, block=0):
        """Return the collector loss of a block (the engine's decode), NaN if unknown."""
        if self.dni_p is None:
            return math.nan
        return mt.decode_loss(self.loss)[block]
