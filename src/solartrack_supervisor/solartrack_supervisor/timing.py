"""
The supervisor node's judgements of time, without a clock and without ROS.

The node (``solartrack_supervisor.nodes.supervisor``) reads the clocks and passes the times in
nanoseconds; what it concludes from them lives here and is tested directly
(test/supervisor/test_supervisor_timing.py):

- :class:`PauseWatch`: a pause of the node's own callbacks (a loaded machine), after which the
  age of ``/joint_states`` says nothing about the plant until a sample was taken again;
- :class:`WindQueue`: wind samples queued by stamp, each tick taking the newest one due;
- :func:`ticks_due`: the core's ticks a (possibly jumping) clock has passed;
- :func:`sun_slice`: which of the sun's knots the steady reference carries, and until when.
"""

import collections
import math

from solartrack_supervisor import shaping


class PauseWatch:
    """
    Notice a pause of the node's own callbacks, and hold the staleness judgement after it.

    A node whose callbacks stopped for a while finds every input old when it resumes, though
    the plant kept publishing. After a pause longer than half ``timeout_s``, staleness is not
    judged until a ``/joint_states`` sample was taken again, or for one more ``timeout_s``: a
    plant that is really silent is judged then (measured in CI: 35 ms after a 2.5 s pause the
    supervisor, working off its queue on a loaded machine, had taken none yet).

    Parameters
    ----------
    timeout_s : float
        The ``/joint_states`` timeout of the supervisor's configuration. [s]

    """

    def __init__(self, timeout_s):
        self.timeout_ns = int(timeout_s * 1e9)
        self.alive_ns = None
        self.judge_after_ns = 0
        self.longest_pause_s = 0.0

    def alive(self, now_ns):
        """
        Note a callback at ``now_ns``; return (holding, pause_s).

        ``holding``: staleness must not be judged now. ``pause_s``: the pause that just
        ended, if it was long enough to count (else None).
        """
        pause = 0 if self.alive_ns is None else now_ns - self.alive_ns
        self.alive_ns = now_ns
        paused = None
        if pause > self.timeout_ns / 2:
            paused = pause / 1e9
            self.longest_pause_s = max(self.longest_pause_s, paused)
            self.judge_after_ns = now_ns + self.timeout_ns
        return now_ns < self.judge_after_ns, paused

    def sample_taken(self):
        """Note that a ``/joint_states`` sample was taken: staleness can be judged again."""
        self.judge_after_ns = 0


class WindQueue:
    """
    Wind samples by stamp; a tick takes the newest one stamped at or before it.

    A sim clock that jumps makes several catch-up ticks in one go: each sees its own sample,
    not the newest.
    """

    def __init__(self):
        self.queue = collections.deque()
        #: The sample in force: (speed, stamp ns); (nan, None) before the first.
        self.current = (math.nan, None)

    def push(self, speed_m_s, stamp_ns):
        """Queue a sample; return False (dropped) if it is older than the last one queued."""
        if self.queue and stamp_ns < self.queue[-1][1]:
            return False
        self.queue.append((speed_m_s, stamp_ns))
        return True

    def take_due(self, t_ns):
        """Put the newest sample stamped at or before ``t_ns`` in force; return it."""
        while self.queue and self.queue[0][1] <= t_ns:
            self.current = self.queue.popleft()
        return self.current


def ticks_due(next_tick_s, t_s, dt_s):
    """
    Return the tick times a clock at ``t_s`` has passed, and the next tick after them.

    Parameters
    ----------
    next_tick_s : float or None
        The next tick not yet stepped (None: the first call; the ticks then start on the
        lattice of ``dt_s`` at or after ``t_s``). [s]
    t_s : float
        The clock's time now (table time). [s]
    dt_s : float
        The tick period. [s]

    Returns
    -------
    tuple
        (list of tick times, next tick time). [s]

    """
    if next_tick_s is None:
        next_tick_s = shaping.lattice_ceil(t_s, dt_s)
    due = []
    while next_tick_s <= t_s + 1e-9:
        due.append(next_tick_s)
        next_tick_s += dt_s
    return due, next_tick_s


def sun_slice(t_s, step_s, last, horizon_s):
    """
    Return the knots (first, end) of the sun's trajectory the steady reference carries.

    From a knot at least a second before ``t_s`` to ``horizon_s`` ahead, clamped to the sun's
    knots 0..``last`` and never fewer than two.

    Returns
    -------
    tuple
        (first, end, valid until: the table time to renew by, inf at the sun's last knot).

    """
    first = max(0, min(last - 1, int(math.floor((t_s - 1.0) / step_s))))
    end = max(first + 1, min(last, int(math.ceil((t_s + horizon_s) / step_s))))
    return first, end, math.inf if end == last else end * step_s


def steady_due(sent, tail_kind, t_s, steady_end_s, horizon_s, settled_s):
    """
    Return whether the steady reference (after the last bridge) is to be sent now.

    Sent once the plan has settled (half a second after its last bridge); on the sun it is
    renewed half-way through its slice.
    """
    renew = tail_kind == 'sun' and sent and t_s > steady_end_s - horizon_s / 2.0
    return not ((sent and not renew) or t_s < settled_s + 0.5)
