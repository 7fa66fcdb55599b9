"""
The metrics node: the offline engine's full-rate metrics, computed live.

``ros2 run solartrack_engine metrics``

Subscribes ``/solartrack/sim/ground_truth`` (or ``/joint_states`` on hardware,
``source:=joint_states``), ``/solartrack/energy``, ``/solartrack/controller_state`` and the
latched reference trajectory; integrates every sample with the engine's kernel
(:class:`solartrack_engine.live_metrics.LiveMetrics`); publishes ``/solartrack/metrics`` (since
the window's start) and ``/solartrack/metrics_settled`` (from ``settle_s`` on) every
``publish_period_s`` of sample time and at the run's last sample, so ``solartrack compare``
reads a bag of the graph as it reads one of ``solartrack simulate``.
"""

import math

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import JointState
from solartrack_bag import CdrError, topics, wire
from solartrack_engine.live_metrics import JOINS, LiveMetrics
from solartrack_ephemeris import trajectory
from solartrack_msgs.msg import ControllerState, Energy, TrackingMetrics
from solartrack_node import diagnostics, qos, readiness
from solartrack_node.params import declare, Param
from solartrack_node.spin import run, settle_memory
from trajectory_msgs.msg import JointTrajectory

PARAMS = [
    Param('dt_s', 0.001, 'Sample time of the loop. [s]', read_only=True, low=1e-4, high=0.1),
    Param('settle_s', 300.0, 'The settled metrics leave out the first settle_s. [s]',
          read_only=True, low=0.0, high=1e6),
    Param('join', 'latest', 'stamp: wait for the controller state of each sample (lockstep); '
          'latest: use the latest estimate (realtime).', read_only=True, choices=JOINS),
    Param('source', 'ground_truth', 'True state from the simulation, or the measured angles.',
          read_only=True, choices=('ground_truth', 'joint_states')),
    Param('publish_period_s', 1.0, 'Metrics are published every this much sample time. [s]',
          read_only=True, low=0.001, high=3600.0),
    Param('duration_s', 0.0, 'Length of the run: the last sample publishes and ends the node '
          '(0: open-ended). [s]', read_only=True, low=0.0, high=1e6),
    Param('dni_table', [], "The window's clear-sky DNI table for the collector loss: "
          '[step_s, DNI every step_s from the window start...] (solartrack up passes the '
          "engine's; solartrack_engine.irradiance.clear_sky_dni_table); empty: the loss is "
          'NaN. [s, W/m^2]', read_only=True, kind='double_array'),
    *readiness.params({'metrics': (0, '', 'the metrics')}),
]


class MetricsNode(Node):
    """Shell around LiveMetrics: subscriptions, publication schedule, diagnostics."""

    #: A passive consumer: callbacks in batches every 10 ms (solartrack_node.spin).
    batch_period_s = 0.01
    nice_increment = 10

    def __init__(self):
        super().__init__('metrics')
        self.values = v = declare(self, PARAMS)
        if v['join'] == 'stamp':
            # Lockstep: the run's numbers wait for this node, so it is not a background
            # consumer there: no nice, no batching (a niced, batched metrics node stalled for
            # over 60 s behind a CPU-bound neighbour once in a fresh-clone CI run).
            self.batch_period_s = 0.0
            self.nice_increment = 0
        try:
            self.live = LiveMetrics(v['dt_s'], v['settle_s'], v['join'],
                                    dni_table=v['dni_table'])
        except ValueError as error:
            raise ValueError(f'parameter {error}') from None
        self.decimation = max(1, int(round(v['publish_period_s'] / v['dt_s'])))
        self.k_last = (int(round(v['duration_s'] / v['dt_s'])) - 1) if v['duration_s'] else None
        self.truth = wire.Decoder('sensor_msgs/msg/JointState',
                                  ('header.stamp.sec', 'header.stamp.nanosec', 'position',
                                   'velocity'))
        self.energy = wire.Decoder('solartrack_msgs/msg/Energy', (
            'header.stamp.sec', 'header.stamp.nanosec', 'effort_squared_nm2',
            'mechanical_power_w', 'electrical_power_w'))
        self.estimate = wire.Decoder('solartrack_msgs/msg/ControllerState', (
            'header.stamp.sec', 'header.stamp.nanosec', 'x_hat'))
        self.problems = diagnostics.Problems(self.get_logger())
        self.pub = self.create_publisher(TrackingMetrics, topics.METRICS, qos.STATUS)
        self.pub_settled = self.create_publisher(TrackingMetrics, topics.METRICS_SETTLED,
                                                 qos.STATUS)
        self.create_subscription(JointTrajectory, topics.REFERENCE_TRAJECTORY,
                                 self.on_trajectory, qos.LATCHED, raw=True)
        self.gate = readiness.from_values(self, v, {'metrics': self.pub})
        self.waiting_for = ''
        self.subscribed = False
        self.finished = False
        self.published = 0
        self.last_published = None
        # Readiness is checked on the steady clock: a sim-time timer waits for /clock, which the
        # plant publishes only once everyone is ready.
        self.ready_timer = self.create_timer(0.05, self.check_ready,
                                             clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.diag = diagnostics.Diagnostics(self)
        self.diag.add('metrics', self.status)
        self.get_logger().info(f'metrics every {v["publish_period_s"]:g} s of sample time, '
                               f'join {v["join"]}, settled from {v["settle_s"]:g} s; waiting '
                               'for the reference trajectory')

    def on_trajectory(self, data):
        """Take the reference the controller follows (the window's start is its stamp)."""
        try:
            self.live.set_knots(trajectory.knots_from_message(data))
            settle_memory()
        except ValueError as error:
            self.problems.report('bad_trajectory', f'reference trajectory refused: {error}',
                                 diagnostics.ERROR)

    def check_ready(self):
        """Subscribe to the samples once the reference and the metrics' subscribers are in."""
        if self.subscribed or self.live.follower.table is None:
            return
        ready, self.waiting_for = self.gate.check()
        if not ready:
            return
        self.ready_timer.cancel()
        self.subscribed = True
        truth_topic = (topics.GROUND_TRUTH if self.values['source'] == 'ground_truth'
                       else topics.JOINT_STATES)
        self.create_subscription(JointState, truth_topic, self.on_truth, qos.LOOP, raw=True)
        self.create_subscription(Energy, topics.ENERGY, self.on_energy, qos.LOOP, raw=True)
        self.create_subscription(ControllerState, topics.CONTROLLER_STATE, self.on_estimate,
                                 qos.LOOP, raw=True)

    def _decode(self, decoder, data, what):
        try:
            return decoder.decode(data)
        except CdrError as error:
            self.problems.report('malformed_' + what, f'malformed {what}: {error}')
            return None

    def on_truth(self, data):
        """Take a true (or measured) state."""
        values = self._decode(self.truth, data, 'state')
        if values is None:
            return
        sec, nsec, position, velocity = values
        if len(position) < 2:
            self.problems.report('short_state', f'{len(position)} positions: sample skipped')
            return
        x = (position[0], position[1], *(velocity[:2] if len(velocity) >= 2
                                         else (math.nan, math.nan)))
        self.after(self.live.add_truth(sec * 1_000_000_000 + nsec, x))

    def on_energy(self, data):
        """Take the energy terms of a sample."""
        values = self._decode(self.energy, data, 'energy')
        if values is not None:
            sec, nsec, sq, mech, elec = values
            self.after(self.live.add_energy(sec * 1_000_000_000 + nsec, (*sq, *mech, *elec)))

    def on_estimate(self, data):
        """Take the controller's estimate of a sample."""
        values = self._decode(self.estimate, data, 'controller_state')
        if values is not None:
            sec, nsec, x_hat = values
            self.after(self.live.add_estimate(sec * 1_000_000_000 + nsec, x_hat))

    def after(self, stamps):
        """Publish at the samples the schedule names (every decimation, and the last)."""
        for t_ns in stamps:
            k = self.live.sample_index(t_ns)
            last = self.k_last is not None and k >= self.k_last
            if k % self.decimation == 0 or last:
                self.publish(t_ns)
            if last:
                self.finished = True
                self.get_logger().info(self.summary())
                return

    def publish(self, t_ns):
        """Publish both metrics messages with the sample's stamp."""
        for publisher, block in ((self.pub, 0), (self.pub_settled, 1)):
            m = self.live.metrics(block)
            msg = TrackingMetrics()
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
            msg.samples = int(m.samples)
            msg.duration_s = float(m.duration_s)
            msg.error_rms_rad = np.asarray(m.error_rms_rad, dtype=float).tolist()
            msg.error_max_abs_rad = np.asarray(m.error_max_abs_rad, dtype=float).tolist()
            msg.pointing_error_rms_rad = float(m.pointing_error_rms_rad)
            msg.pointing_error_max_rad = float(m.pointing_error_max_rad)
            msg.estimation_index = float(m.estimation_index)
            msg.dni_loss_wh_m2 = self.live.dni_loss_wh_m2(block)
            publisher.publish(msg)
        self.published += 1
        self.last_published = t_ns

    def summary(self):
        """Return one line with the run's metrics (errors in degrees, at the human edge)."""
        m = self.live.metrics(0)
        ms = self.live.metrics(1)
        deg = math.degrees
        return (f'{int(m.samples)} samples: rms error az/el {deg(m.error_rms_rad[0]):.6f}/'
                f'{deg(m.error_rms_rad[1]):.6f} deg, max {deg(m.error_max_abs_rad[0]):.6f}/'
                f'{deg(m.error_max_abs_rad[1]):.6f} deg, settled max '
                f'{deg(ms.error_max_abs_rad[0]):.6f}/{deg(ms.error_max_abs_rad[1]):.6f} deg, '
                f'J {float(m.estimation_index):.6g}')

    def status(self):
        """Diagnostics: samples integrated, incomplete or skipped samples."""
        level, message, values = self.problems.status('integrating')
        if not self.subscribed:
            level = diagnostics.WARN
            message = ('waiting for the reference trajectory' if self.live.follower.table is None
                       else f'waiting: {self.waiting_for or "starting"}')
        live = self.live
        values.update({'join': live.join, 'samples': live.samples,
                       'dropped incomplete': live.dropped, 'before the window': live.before_start,
                       'without reference': live.no_reference,
                       'out of order': live.out_of_order, 'published': self.published})
        if live.dropped or live.out_of_order:
            level = max(level, diagnostics.WARN)
        return level, message, values

    def shutdown(self):
        """Publish the metrics of the last sample integrated; let them reach the recorder."""
        from rclpy.duration import Duration
        last = self.live.last_t_ns
        if not self.finished and last is not None and last != self.last_published:
            self.publish(last)
        for publisher in (self.pub, self.pub_settled):
            publisher.wait_for_all_acked(Duration(seconds=10))


def main(args=None):
    """Run the metrics node."""
    raise SystemExit(run(MetricsNode, args))


if __name__ == '__main__':
    main()
