"""
The player node: a bag's topics published again, with their recorded QoS and timing.

``ros2 run solartrack_bag player --ros-args -p bag:=runs/live [-p rate:=2.0] [-p clock:=true]``
(``solartrack play BAG`` runs it with ``ros2 bag play``'s options).

- Plays bags of the recorder, of ``solartrack simulate`` and of ``ros2 bag record`` (MCAP, and
  sqlite3 through rosbags), split bags, and a truncated bag to its last complete chunk with a
  warning (solartrack_bag.play).
- Every (or each of ``topics``) topic is published serialized, as recorded, with the QoS of
  solartrack_bag.play ``publisher_qos`` (the recorded reliability and durability); ``remap``
  renames topics (``OLD:=NEW``; ``--ros-args -r`` works too).
- Timing: message i goes out at ``w0 + (t_i - p0) / rate`` on the steady clock, where
  ``(w0, p0)`` is the last time the play position was set (start, resume, a rate change), so
  a late message never shifts the ones after it. ``rate`` is a live parameter
  (``ros2 param set /player rate 0.5``); ``start_offset_s`` skips the bag's first seconds;
  ``loop`` starts again at the end; ``clock`` publishes ``/clock`` at ``clock_hz`` with the
  play position (so nodes with ``use_sim_time`` follow the bag; frozen while paused).
- Services (std_srvs/Trigger, the names ``ros2 bag play`` uses): ``~/pause``, ``~/resume``,
  ``~/toggle_paused``, ``~/play_next`` (one message while paused), ``~/is_paused`` (answer in
  ``success``).
- Memory: a reader thread decompresses ahead into a queue of ``read_ahead`` messages, one
  chunk at a time (bounded whatever the bag's length).
- ``wait_for_subscribers``: before the first message, wait until every publisher has that
  many subscribers (at most ``wait_timeout_s``; a recorder that discovers topics needs a
  moment). At the end the player waits for its reliable subscribers to acknowledge
  everything, then exits 0.
"""

import collections
import queue
import threading
import time

import numpy as np
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from solartrack_bag import play as core
from solartrack_bag.errors import BagError
from solartrack_bag.nodes.recorder import get_message
from solartrack_node import diagnostics
from solartrack_node.params import declare, on_set, Param
from solartrack_node.qos import publish_waiting
from solartrack_node.spin import run
from std_srvs.srv import Trigger

PARAMS = [
    Param('bag', '', 'Bag directory or .mcap file to play.', read_only=True),
    Param('rate', 1.0, 'Playback speed factor.', low=0.001, high=1000.0),
    Param('start_offset_s', 0.0, 'Start this far into the bag. [s]', read_only=True,
          low=0.0, high=1e9),
    Param('loop', False, 'Play again from the start at the end.', read_only=True),
    Param('topics', [], 'Only these topics (default: all).', read_only=True,
          kind='string_array'),
    Param('remap', [], 'Topic renames, OLD:=NEW each.', read_only=True, kind='string_array'),
    Param('clock', False, 'Publish /clock with the play position.', read_only=True),
    Param('clock_hz', 40.0, 'Rate of /clock. [Hz]', read_only=True, low=0.1, high=10000.0),
    Param('read_ahead', 1000, 'Messages decompressed ahead of their time.', read_only=True,
          low=1, high=10_000_000),
    Param('delay_s', 0.0, 'Wait this long before playing. [s]', read_only=True, low=0.0,
          high=3600.0),
    Param('wait_for_subscribers', 0, 'Before playing, wait until every topic has this many '
          'subscribers.', read_only=True, low=0, high=64),
    Param('wait_timeout_s', 10.0, 'At most this long for wait_for_subscribers. [s]',
          read_only=True, low=0.0, high=3600.0),
    Param('start_paused', False, 'Start paused (play with ~/resume or ~/play_next).',
          read_only=True),
]

_END = object()


def parse_remap(rules):
    """Return {old: new} of ``OLD:=NEW`` rules (ValueError naming a bad rule)."""
    mapping = {}
    for rule in rules:
        old, sep, new = rule.partition(':=')
        if not sep or not old.startswith('/') or not new.startswith('/'):
            raise ValueError(f'remap {rule!r}: expected /OLD:=/NEW')
        mapping[old] = new
    return mapping


def qos_profile(wanted):
    """Return the rclpy QoSProfile of a solartrack_bag.play PublisherQos."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_ALL if wanted.history == 'keep_all'
        else HistoryPolicy.KEEP_LAST, depth=wanted.depth,
        reliability=ReliabilityPolicy.RELIABLE if wanted.reliability == 'reliable'
        else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if wanted.durability == 'transient_local'
        else DurabilityPolicy.VOLATILE)


class PlayerNode(Node):
    """Shell around solartrack_bag.play: publishers, the timing thread, services."""

    def __init__(self, node_name='player', **kwargs):
        super().__init__(node_name, **kwargs)
        self.values = v = declare(self, PARAMS)
        if not v['bag']:
            raise ValueError("parameter bag='': name the bag to play")
        try:
            self.remap = parse_remap(v['remap'])
        except ValueError as error:
            raise ValueError(f'parameter {error}') from None
        self.problems = diagnostics.Problems(self.get_logger())
        import warnings
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter('always')
            try:
                self.playback = core.Playback(v['bag'], v['topics'] or None)
            except (BagError, OSError) as error:
                raise ValueError(f'parameter bag={v["bag"]!r}: {error}') from None
        for warning in caught:
            self.problems.report('truncated', str(warning.message), diagnostics.WARN)
        if self.playback.start_ns is None:
            raise ValueError(f'parameter bag={v["bag"]!r}: the bag holds no message')
        self.publishers_ = {}
        for topic in self.playback.topics.values():
            try:
                cls = get_message(topic.msgtype)
            except (AttributeError, ImportError, ValueError) as error:
                self.problems.report('unresolved_type', f'{topic.name}: type {topic.msgtype} '
                                     f'cannot be resolved ({error}); not played',
                                     diagnostics.ERROR)
                continue
            name = self.remap.get(topic.name, topic.name)
            self.publishers_[topic.name] = self.create_publisher(
                cls, name, qos_profile(core.publisher_qos(topic.offered)))
        self.clock_pub = self.create_publisher(Clock, '/clock', 10) if v['clock'] else None
        self.lock = threading.Lock()
        self.rate = v['rate']
        self.first_ns = self.playback.start_ns + int(round(v['start_offset_s'] * 1e9))
        self.p0_ns = self.first_ns
        self.w0 = None
        self.paused = bool(v['start_paused'])
        self.wake = threading.Event()
        self.step = 0
        self.stop = threading.Event()
        self.finished = False
        self.exit_code = 0
        self.published = 0
        self.loops = 0
        #: Lateness of the last publications against their times (the play's timing). [s]
        self.lateness = collections.deque(maxlen=5000)
        on_set(self, PARAMS, self._check_rate)
        for name, handler in (('pause', self._pause), ('resume', self._resume),
                              ('toggle_paused', self._toggle), ('play_next', self._play_next),
                              ('is_paused', self._is_paused)):
            self.create_service(Trigger, f'~/{name}', handler)
        if self.clock_pub is not None:
            self.create_timer(1.0 / v['clock_hz'], self._publish_clock)
        self.diag = diagnostics.Diagnostics(self)
        self.diag.add('player', self.status)
        duration = (self.playback.end_ns - self.first_ns) / 1e9
        self.get_logger().info(
            f'playing {len(self.publishers_)} topics of {self.playback.path} '
            f'({duration:.3f} s from offset {v["start_offset_s"]:g} s) at rate {self.rate:g}'
            + (', paused' if self.paused else '') + (', looping' if v['loop'] else ''))
        self.thread = threading.Thread(target=self._play, name='player', daemon=True)
        self.thread.start()

    # ---------------------------------------------------------------------------- position

    def position_ns(self, now=None):
        """Return the play position (bag time) now, never past the bag's end. [ns]."""
        with self.lock:
            if self.w0 is None or self.paused:
                return self.p0_ns
            now = time.monotonic() if now is None else now
            # Between the last message and the player's stop (a loaded machine: 28 ms in CI)
            # the wall clock runs on; the bag's time does not.
            return min(self.playback.end_ns, self.p0_ns + int((now - self.w0) * self.rate * 1e9))

    def _rebase(self):
        # Caller holds the lock: the position now becomes (w0, p0).
        now = time.monotonic()
        if self.w0 is not None and not self.paused:
            self.p0_ns += int((now - self.w0) * self.rate * 1e9)
        self.w0 = now

    def _check_rate(self, values):
        if 'rate' not in values:
            return None
        with self.lock:
            self._rebase()
            self.rate = values['rate']
        self.wake.set()
        return None

    # ------------------------------------------------------------------------------ services

    def _pause(self, request, response):
        with self.lock:
            if not self.paused:
                self._rebase()
                self.paused = True
        self.wake.set()
        response.success, response.message = True, 'paused'
        return response

    def _resume(self, request, response):
        with self.lock:
            if self.paused:
                self.paused = False
                self.w0 = time.monotonic()
        self.wake.set()
        response.success, response.message = True, 'playing'
        return response

    def _toggle(self, request, response):
        return (self._resume if self.paused else self._pause)(request, response)

    def _play_next(self, request, response):
        with self.lock:
            if not self.paused:
                response.success, response.message = False, 'not paused'
                return response
            self.step += 1
        self.wake.set()
        response.success, response.message = True, 'next message'
        return response

    def _is_paused(self, request, response):
        response.success = bool(self.paused)
        response.message = 'paused' if self.paused else 'playing'
        return response

    def _publish_clock(self):
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(self.position_ns(), 1_000_000_000)
        self.clock_pub.publish(msg)

    # -------------------------------------------------------------------------------- play

    def _read(self, out):
        try:
            while not self.stop.is_set():
                for item in self.playback.messages(self.first_ns):
                    while not self.stop.is_set():
                        try:
                            out.put(item, timeout=0.1)
                            break
                        except queue.Full:
                            continue
                    if self.stop.is_set():
                        return
                out.put(_END)
                if not self.values['loop']:
                    return
        except Exception as error:  # a corrupt chunk: report, end the play
            out.put(error)

    def _wait_for_subscribers(self):
        wanted = self.values['wait_for_subscribers']
        if not wanted:
            return
        deadline = time.monotonic() + self.values['wait_timeout_s']
        while not self.stop.is_set() and time.monotonic() < deadline:
            if all(p.get_subscription_count() >= wanted for p in self.publishers_.values()):
                return
            time.sleep(0.02)
        short = [self.remap.get(t, t) for t, p in self.publishers_.items()
                 if p.get_subscription_count() < wanted]
        if short:
            self.problems.report('subscribers', f'fewer than {wanted} subscribers on '
                                 f'{", ".join(short)} after {self.values["wait_timeout_s"]:g} '
                                 's; playing anyway', diagnostics.WARN)

    def _play(self):
        try:
            self._play_loop()
        except Exception as error:  # never die silently: report and end with status 1
            self.get_logger().error(f'playback stopped: {type(error).__name__}: {error}')
            self.exit_code = 1
        self.finished = True

    def _play_loop(self):
        if self.values['delay_s']:
            self.stop.wait(self.values['delay_s'])
        self._wait_for_subscribers()
        ahead = queue.Queue(maxsize=self.values['read_ahead'])
        reader = threading.Thread(target=self._read, args=(ahead,), name='player-read',
                                  daemon=True)
        reader.start()
        with self.lock:
            self.w0 = time.monotonic()
        publishers = self.publishers_
        while not self.stop.is_set():
            item = ahead.get()
            if item is _END:
                if not self.values['loop']:
                    break
                self.loops += 1
                with self.lock:
                    self.p0_ns = self.first_ns
                    self.w0 = time.monotonic()
                continue
            if isinstance(item, Exception):
                raise item
            t_ns, topic, data = item
            if not self._wait_until(t_ns):
                break
            publisher = publishers.get(topic)
            if publisher is not None:
                # Keep-last writers never block; publish_waiting covers a keep-all one.
                publish_waiting(publisher, bytes(data))
                self.published += 1
        self.stop.set()
        for publisher in publishers.values():
            publisher.wait_for_all_acked(Duration(seconds=10))
        self.get_logger().info(f'played {self.published} messages'
                               + (f' ({self.loops} loops)' if self.loops else ''))

    def _wait_until(self, t_ns):
        """Wait for a message's time (or a step while paused); False when stopping."""
        while not self.stop.is_set():
            with self.lock:
                if self.paused:
                    if self.step:
                        self.step -= 1
                        self.p0_ns = t_ns
                        return True
                    deadline = None
                else:
                    deadline = self.w0 + (t_ns - self.p0_ns) / (self.rate * 1e9)
            if deadline is None:
                self.wake.wait(0.1)
                self.wake.clear()
                continue
            delay = deadline - time.monotonic()
            if delay <= 0.0:
                self.lateness.append(-delay)
                return True
            if self.wake.wait(min(delay, 0.1)):
                self.wake.clear()
        return False

    # ---------------------------------------------------------------------------- status

    def status(self):
        """Diagnostics: position, messages published, lateness, paused."""
        level, message, values = self.problems.status('paused' if self.paused else 'playing')
        values.update({'position s': f'{(self.position_ns() - self.first_ns) / 1e9:.3f}',
                       'published': self.published, 'rate': self.rate, 'loops': self.loops})
        if self.lateness:
            late = np.asarray(self.lateness)
            values.update({'lateness p50 us': f'{np.percentile(late, 50) * 1e6:.0f}',
                           'lateness p99 us': f'{np.percentile(late, 99) * 1e6:.0f}',
                           'lateness max us': f'{late.max() * 1e6:.0f}'})
        return level, message, values

    def shutdown(self):
        """Stop the play thread."""
        self.stop.set()
        self.wake.set()
        self.thread.join(timeout=15.0)
        self.playback.close()


def main(args=None):
    """Run the player node."""
    raise SystemExit(run(PlayerNode, args))


if __name__ == '__main__':
    main()
