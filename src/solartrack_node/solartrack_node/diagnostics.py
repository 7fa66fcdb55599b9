"""
A node's own health on ``/diagnostics``, as diagnostic_updater publishes it.

Each node registers tasks (``add(name, fn)``); once a period every task reports
``(level, message, values)`` and one DiagnosticArray goes out with a DiagnosticStatus per
task, named ``<node>: <task>`` and with the node's name as hardware_id. :class:`Problems`
counts named problems (a NaN measurement, a bad frame, a missing reference), logs each kind at
most once a second, and shows the counts and the last message in diagnostics.
"""

import math
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from solartrack_node import qos

OK = 0
WARN = 1
ERROR = 2
STALE = 3
_LEVEL_BYTES = {OK: DiagnosticStatus.OK, WARN: DiagnosticStatus.WARN,
                ERROR: DiagnosticStatus.ERROR, STALE: DiagnosticStatus.STALE}


def _text(value):
    if isinstance(value, float):
        return f'{value:.6g}'
    return str(value)


class Diagnostics:
    """
    Publish the registered tasks' status on ``/diagnostics`` every ``period_s``.

    Parameters
    ----------
    node : rclpy.node.Node
        The node. The period is on the steady clock, not the node's: in a lockstep graph sim
        time stands still until the plant starts, and a node that waits for something must
        still say so (``solartrack up`` names who waits for what).
    period_s : float
        Publication period. [s]

    """

    def __init__(self, node, period_s=1.0):
        self.node = node
        self.tasks = []
        self.publisher = node.create_publisher(DiagnosticArray, '/diagnostics', qos.DIAGNOSTICS)
        self.timer = node.create_timer(period_s, self.publish,
                                       clock=Clock(clock_type=ClockType.STEADY_TIME))

    def add(self, name, fn):
        """
        Register a task.

        Parameters
        ----------
        name : str
            Task name.
        fn : callable
            ``fn() -> (level, message, dict)`` with a level OK, WARN, ERROR or STALE.

        """
        self.tasks.append((name, fn))

    def statuses(self):
        """Return the current DiagnosticStatus of every task."""
        node_name = self.node.get_name()
        out = []
        for name, fn in self.tasks:
            try:
                level, message, values = fn()
            except Exception as error:  # a broken task must not silence the others
                level, message, values = ERROR, f'diagnostic task failed: {error}', {}
            out.append(DiagnosticStatus(
                level=_LEVEL_BYTES[level], name=f'{node_name}: {name}', message=str(message),
                hardware_id=node_name,
                values=[KeyValue(key=str(k), value=_text(v)) for k, v in values.items()]))
        return out

    def publish_on_errors(self, problems):
        """
        Publish at once whenever a problem of ERROR level becomes present.

        As diagnostic_updater's ``force_update``, not only at the next period: a supervisor
        that latches FAULT on a device's ERROR then sees it within the middleware's delivery
        instead of up to ``period_s`` later. A problem that stays present does not publish
        again; one that was cleared and comes back does.
        """
        problems.on_error = self.publish

    def publish(self):
        """Publish one DiagnosticArray now."""
        array = DiagnosticArray(status=self.statuses())
        array.header.stamp = self.node.get_clock().now().to_msg()
        self.publisher.publish(array)


class Problems:
    """
    Count named problems; log each kind at most once a second; report them as diagnostics.

    Parameters
    ----------
    logger : rclpy logger
        The node's logger.
    throttle_s : float
        Shortest interval between two log lines of one kind. [s]

    """

    def __init__(self, logger, throttle_s=1.0):
        self.logger = logger
        self.throttle_s = throttle_s
        self._logged = {}
        self.counts = {}
        self.last = {}
        self.active = set()
        #: Called (no arguments) when a problem of ERROR level becomes present.
        self.on_error = None

    def report(self, kind, message, level=WARN):
        """
        Record one occurrence of a problem and log it (throttled per kind).

        Parameters
        ----------
        kind : str
            Short name, e.g. ``'nan_measurement'``.
        message : str
            What happened, one line.
        level : int
            WARN or ERROR.

        """
        self.counts[kind] = self.counts.get(kind, 0) + 1
        new_error = level >= ERROR and (kind not in self.active
                                        or self.last[kind][0] < ERROR)
        self.last[kind] = (level, message)
        self.active.add(kind)
        if new_error and self.on_error is not None:
            self.on_error()
        # Throttled per kind (rclpy's throttle is per call site: one kind would hide another).
        now = time.monotonic()
        if now - self._logged.get(kind, -math.inf) >= self.throttle_s:
            self._logged[kind] = now
            line = f'{message} ({kind}, {self.counts[kind]} so far)'
            # One call site per severity: rclpy refuses a severity change at a call site.
            if level >= ERROR:
                self.logger.error(line)
            else:
                self.logger.warning(line)

    def clear(self, kind):
        """Mark a problem kind as no longer present (its count stays)."""
        self.active.discard(kind)

    def status(self, ok_message='ok'):
        """
        Return ``(level, message, values)`` for a Diagnostics task.

        The level is the worst of the problems still present; the values hold every count.
        """
        values = {f'count {kind}': n for kind, n in sorted(self.counts.items())}
        if not self.active:
            return OK, ok_message, values
        worst = max(self.last[kind][0] for kind in self.active)
        text = '; '.join(self.last[kind][1] for kind in sorted(self.active))
        return worst, text, values
