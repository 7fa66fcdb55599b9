"""
Per-tick timing statistics of a loop: period error, compute time, latency, overruns, misses.

Pure Python; the caller passes the times it measured (the node reads the clocks), so the
statistics are testable without a clock. The last ``window`` ticks are kept for percentiles;
the counts cover the whole run.

Definitions (docs/graph.md, "Timing"):

- period error: interval between the starts of consecutive ticks minus the nominal period;
- compute time: start of the tick to the command handed to the middleware;
- latency: from the measurement's stamp (the plant's sample instant) to the start of the tick;
- overrun: a tick whose compute time exceeds the nominal period;
- deadline miss: a tick whose command left later than one period after the measurement's
  stamp (latency + compute > period), so the plant's next sample could not use it.
"""

import math

import numpy as np


class TickStats:
    """
    Running statistics of a periodic loop.

    Parameters
    ----------
    period_ns : int
        Nominal period. [ns]
    window : int
        Ticks kept for the percentiles.

    """

    def __init__(self, period_ns, window=2000):
        self.period_ns = int(period_ns)
        self.window = int(window)
        self.ticks = 0
        self.overruns = 0
        self.deadline_misses = 0
        self.max_period_error_ns = 0
        self.max_compute_ns = 0
        self._period_err = np.zeros(self.window, dtype=np.int64)
        self._compute = np.zeros(self.window, dtype=np.int64)
        self._latency = np.zeros(self.window, dtype=np.int64)
        self._n_period = 0
        self._n_latency = 0

    def record(self, period_ns, compute_ns, latency_ns=None):
        """
        Add one tick.

        Parameters
        ----------
        period_ns : int or None
            Interval since the previous tick's start (None on the first tick). [ns]
        compute_ns : int
            Compute time of this tick. [ns]
        latency_ns : int, optional
            Measurement stamp to tick start, where the clocks are comparable. [ns]

        """
        i = self.ticks % self.window
        self.ticks += 1
        self._compute[i] = compute_ns
        if compute_ns > self.max_compute_ns:
            self.max_compute_ns = compute_ns
        if compute_ns > self.period_ns:
            self.overruns += 1
        if period_ns is not None:
            error = period_ns - self.period_ns
            self._period_err[self._n_period % self.window] = error
            self._n_period += 1
            if abs(error) > abs(self.max_period_error_ns):
                self.max_period_error_ns = error
        if latency_ns is not None:
            self._latency[self._n_latency % self.window] = latency_ns
            self._n_latency += 1
            if latency_ns + compute_ns > self.period_ns:
                self.deadline_misses += 1

    def summary(self):
        """
        Return the statistics as plain numbers (seconds), for diagnostics and benchmarks.

        Returns
        -------
        dict
            ticks, overruns, deadline_misses, and p50/p99/max of |period error|, compute
            time and latency over the window (NaN where nothing was recorded). [s]

        """
        out = {'ticks': self.ticks, 'overruns': self.overruns,
               'deadline_misses': self.deadline_misses}
        for name, values, count in (
                ('period_error', self._period_err, self._n_period),
                ('compute', self._compute, self.ticks),
                ('latency', self._latency, self._n_latency)):
            data = np.sort(np.abs(values[:min(count, self.window)]))
            out[f'{name}_p50_s'] = _percentile(data, 0.50)
            out[f'{name}_p99_s'] = _percentile(data, 0.99)
            out[f'{name}_max_s'] = float(data[-1]) / 1e9 if data.size else math.nan
        out['max_period_error_run_s'] = abs(self.max_period_error_ns) / 1e9
        out['max_compute_run_s'] = self.max_compute_ns / 1e9
        return out


def _percentile(sorted_values, q):
    # The nearest-rank percentile of sorted values (no interpolation). [ns -> s]
    n = sorted_values.size
    if not n:
        return math.nan
    index = min(n - 1, max(0, math.ceil(q * n) - 1))
    return float(sorted_values[index]) / 1e9
