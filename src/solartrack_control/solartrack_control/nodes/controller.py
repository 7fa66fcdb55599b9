"""
The controller node: the adaptive ADRC (or ASSC, LADRC, PID) at 1 kHz on ``/joint_states``.

``ros2 run solartrack_control controller --ros-args -p algorithm:=aadrc:service`` (the
default; ``algorithm:=aadrc`` is the paper's configuration, docs/control.md)

Subscribes ``/joint_states`` (sensor_msgs/JointState, measured angles) and the latched
``/solartrack/reference_trajectory``; publishes ``/effort_controller/commands``
(std_msgs/Float64MultiArray, two torques, as ros2_control's forward_command_controller) and
``/solartrack/controller_state`` every tick, and ``/diagnostics``. Each tick is
:meth:`solartrack_control.loop.ControlLoop.step`, the offline engine's controller code.

Trigger (docs/graph.md, "Trigger"): ``measurement`` (default) runs a tick per received
measurement, as the plant or the board samples; ``timer`` runs on a 1 kHz timer on the latest
measurement. A watchdog sends the safe command when no measurement came for ``stale_after_s``.

Lockstep: the node subscribes to ``/joint_states`` only once it holds a trajectory and its
outputs have the subscribers ``min_subscribers.*`` asks for, so a plant waiting for its own
subscribers starts a run only when every consumer is ready and the run is deterministic.
"""

import time

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import JointState
from solartrack_bag import CdrError, topics, wire
from solartrack_control import controller_names, layout, parse_controller
from solartrack_control.loop import ControlLoop, DEFAULT_LIMITS_RAD, fault_code, RESTART_AFTER_NS
from solartrack_control.nodes.messages import CommandWriter, MeasurementReader, StateWriter
from solartrack_ephemeris import trajectory
from solartrack_msgs.msg import ControllerState
from solartrack_node import diagnostics, qos, readiness, realtime
from solartrack_node.params import build_dataclass, dataclass_params, declare, on_set, Param
from solartrack_node.spin import run, settle_memory
from solartrack_node.timing import TickStats
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

ALGORITHM = Param('algorithm', 'aadrc:service', 'Controller, named as on the command line: '
                  'algorithm or algorithm:preset; plain aadrc is the paper preset '
                  '(docs/control.md).', read_only=True, choices=controller_names())
PRESET = Param('preset', '', 'Preset of the algorithm (paper, service, ...), instead of '
               "the name's; empty: the name's. The gain parameters default to it.",
               read_only=True)
COMMON = [
    Param('trigger', 'measurement', 'Run a tick per measurement, or on a 1 kHz timer.',
          read_only=True, choices=('measurement', 'timer')),
    Param('stale_after_s', 0.05, 'A measurement older than this, or none for this long, '
          'gives the safe command. [s]', low=1e-4, high=60.0),
    Param('restart_after_s', RESTART_AFTER_NS / 1e9, 'A good measurement this long after the '
          'last good one (faults between, e.g. a supervisor FAULT) restarts the controller '
          'state from it, as at the start (docs/graph.md, "Bad input"). [s]', low=1e-3,
          high=3600.0),
    Param('position_min_rad', [lo for lo, _ in DEFAULT_LIMITS_RAD],
          'Lowest accepted measured angle per joint (azimuth, elevation). [rad]'),
    Param('position_max_rad', [hi for _, hi in DEFAULT_LIMITS_RAD],
          'Highest accepted measured angle per joint. [rad]'),
    *readiness.params({'commands': (0, '', 'the commands'),
                       'controller_state': (0, '', 'the controller state')}),
    *realtime.PARAMS,
]
STATE_CHANGING = ('dt_s', 'window_s')


def _describe(field):
    return f'Controller configuration field {field} (docs/control.md).'


class ControllerNode(Node):
    """Shell around ControlLoop: parameters, messages, timing, diagnostics."""

    def __init__(self):
        super().__init__('controller')
        chosen = declare(self, [ALGORITHM, PRESET])
        self.spec, preset = parse_controller(chosen['algorithm'])
        algorithm = self.spec.name
        if ':' in chosen['algorithm'] and chosen['preset'] and chosen['preset'] != preset:
            raise ValueError(f'parameter preset={chosen["preset"]!r} contradicts '
                             f'algorithm={chosen["algorithm"]!r}')
        preset = chosen['preset'] or preset
        self.preset = preset
        self.defaults = self.spec.configure(preset)
        self.gain_params = dataclass_params(self.defaults, algorithm, _describe, STATE_CHANGING)
        self.params = COMMON + self.gain_params
        self.values = declare(self, self.params)
        self.realtime_values = {spec.name: self.values[spec.name] for spec in realtime.PARAMS}
        # The outputs first: their discovery (and the gate's grace) runs while the
        # configuration is built and the kernels warmed (0.6 s for the AADRC).
        self.pub_cmd = self.create_publisher(Float64MultiArray, topics.EFFORT_COMMANDS, qos.LOOP)
        self.pub_state = self.create_publisher(ControllerState, topics.CONTROLLER_STATE,
                                               qos.LOOP)
        self.create_subscription(JointTrajectory, topics.REFERENCE_TRAJECTORY,
                                 self.on_trajectory, qos.LATCHED, raw=True)
        self.gate = readiness.from_values(self, self.values, {'commands': self.pub_cmd,
                                                              'controller_state': self.pub_state})
        config = build_dataclass(self.spec.config_class, self.defaults, self.values, algorithm)
        self.loop = ControlLoop(config, self._limits(self.values),
                                int(self.values['stale_after_s'] * 1e9),
                                int(self.values['restart_after_s'] * 1e9))
        self.dt_s = config.dt_s
        self.dt_ns = int(round(config.dt_s * 1e9))
        self.stats = TickStats(self.dt_ns)
        self.realtime = not self.get_parameter('use_sim_time').value
        self.problems = diagnostics.Problems(self.get_logger())
        self.reader = MeasurementReader()
        self.commands = CommandWriter()
        rows, cols = self._layout_sizes(config)
        self.states = StateWriter(algorithm, rows, cols)
        self.warm_up(config)
        self.waiting_for = ''
        self.sub_meas = None
        self.delayed = 0
        self.last_start_ns = None
        self.last_measurement_ns = None
        self.latest = None
        self.trigger = self.values['trigger']
        if self.trigger == 'timer' and not self.realtime:
            raise ValueError('trigger=timer needs the wall clock (use_sim_time false): a '
                             'lockstep run is driven by its measurements')
        # Readiness is checked on the steady clock: a sim-time timer waits for /clock, which the
        # plant publishes only once everyone is ready.
        self.ready_timer = self.create_timer(0.05, self.check_ready,
                                             clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.watchdog = self.create_timer(max(self.values['stale_after_s'] / 2.0, 1e-3),
                                          self.on_watchdog)
        self.tick_timer = None
        self.diag = diagnostics.Diagnostics(self)
        self.diag.add('control loop', self.loop_status)
        self.diag.add('timing', self.timing_status)
        on_set(self, self.params, self.accept)
        model = getattr(config, 'model', None)
        known = ('' if model is None or model.is_paper else
                 f'; known model: rotor inertia {model.rotor_inertia_kg_m2} kg m^2, damping '
                 f'{model.damping_nm_s_rad} N m s/rad')
        self.get_logger().info(f'{algorithm} controller ({preset} preset{known}), trigger '
                               f'{self.trigger}, '
                               f'{"realtime" if self.realtime else "sim time"}; waiting for '
                               'the reference trajectory')

    def _limits(self, values):
        return tuple(zip(values['position_min_rad'], values['position_max_rad']))

    def warm_up(self, config):
        """
        Run the whole tick path once on made-up data, so the first real tick is not slow.

        The first call of each jitted kernel loads it from numba's cache and the first pass
        through the codecs builds their layouts: together tens of milliseconds, which in
        realtime left the mount without a command for 30 ms at the start (docs/graph.md).
        """
        probe = ControlLoop(config)
        hold = [[1.0, 0.5], [1.0, 0.5]]
        rest = [[0.0, 0.0], [0.0, 0.0]]
        probe.follower.set_knots(trajectory.Knots(0, 10 ** 10, hold, rest, rest))
        sample = wire.Template('sensor_msgs/msg/JointState', {
            'name': list(trajectory.JOINT_NAMES), 'position': [1.0, 0.5]}).payload()
        for _ in range(3):
            t_ns, q1, q2, _ = self.reader.read(sample)
            probe.step(t_ns, q1, q2, config.dt_s, t_ns)
            self.commands.encode(*probe.effort)
            self.states.encode(t_ns, q1, q2, probe.ref, probe.out, 0.0, 0.0, 0.0)
        self.reader = MeasurementReader()

    def _layout_sizes(self, config):
        probe = ControlLoop(config)
        probe.state = probe.spec.init_state(config, (0.0, 0.0))
        probe.spec.kernel(probe.params, probe.state, probe.inputs, config.dt_s, probe.state,
                          probe.out)
        return int(probe.out[layout.OUT_OBSERVER_ROWS]), int(probe.out[layout.OUT_LAMBDA_COLS])

    # ------------------------------------------------------------------ parameters
    def accept(self, changes):
        """Validate a live change by building the new configuration; apply it or say why not."""
        values = dict(self.values, **changes)
        try:
            config = build_dataclass(self.spec.config_class, self.defaults, values,
                                     self.spec.name)
            self.loop.set_config(config)
            self.loop.limits = self._limits(values)
            self.loop.stale_after_ns = int(values['stale_after_s'] * 1e9)
            self.loop.restart_after_ns = int(values['restart_after_s'] * 1e9)
        except ValueError as error:
            return ' '.join(str(error).split())
        self.values = values
        self.get_logger().info(f'parameters changed: {sorted(changes)}')
        return None

    # ------------------------------------------------------------------ inputs
    def on_trajectory(self, data):
        """
        Take a new reference trajectory (knots of the table, serialized), or refuse it.

        A refused trajectory (malformed, badly stamped, absurd knots: docs/graph.md, "Bad
        input") drops the reference: the controller sends its safe command with an ERROR
        diagnostic until a good one arrives. It never follows a plan it cannot check, and it
        never keeps following one that a newer plan replaced. One that ended before it arrived
        is taken (every tick is then "reference expired", the safe command) with an ERROR.
        """
        try:
            knots = trajectory.knots_from_message(data)
            table = trajectory.table_from_knots(knots)
        except ValueError as error:
            self.loop.follower.table = None
            self.problems.report('bad_trajectory', f'reference trajectory refused: {error}; '
                                 'safe command until a good one arrives', diagnostics.ERROR)
            return
        self.loop.follower.table = table
        now_ns = self.get_clock().now().nanoseconds
        if now_ns > 0 and table.end_ns < now_ns:
            # Well formed but over: every tick is "reference expired" (the safe command).
            self.problems.report('past_trajectory', 'reference trajectory ended '
                                 f'{(now_ns - table.end_ns) / 1e9:.3f} s before it arrived: '
                                 'safe command', diagnostics.ERROR)
            return
        self.problems.clear('bad_trajectory')
        self.problems.clear('past_trajectory')
        settle_memory()
        self.get_logger().info(f'reference trajectory: {table.n_knots} knots over '
                               f'{table.duration_s:.0f} s')

    def check_ready(self):
        """Subscribe to measurements once the reference and the outputs' subscribers are in."""
        if self.sub_meas is not None or self.loop.follower.table is None:
            return
        ready, self.waiting_for = self.gate.check()
        if not ready:
            return
        self.ready_timer.cancel()
        self.sub_meas = self.create_subscription(
            JointState, topics.JOINT_STATES, self.on_measurement,
            qos.LATEST if self.realtime else qos.LOOP, raw=True)
        if self.trigger == 'timer':
            self.tick_timer = self.create_timer(self.dt_s, self.on_timer)
        self.get_logger().info('taking measurements')

    def on_measurement(self, data):
        """Run a tick on each measurement (trigger=measurement), or keep it for the timer."""
        start_ns = time.perf_counter_ns()
        reported = None
        try:
            t_ns, q1, q2, problem = self.reader.read(data)
        except CdrError as error:
            reported = 'malformed_measurement'
            self.problems.report(reported, f'malformed /joint_states: {error}: safe command')
            t_ns, q1, q2 = self.now_ns(), float('nan'), float('nan')
        else:
            if problem is not None:
                reported = 'bad_joint_names'
                self.problems.report(reported, f'{problem}: safe command')
        self.last_measurement_ns = self.now_ns()
        if self.trigger == 'timer':
            self.latest = (t_ns, q1, q2, reported)
            return
        self.tick(start_ns, t_ns, q1, q2, reported)

    def on_timer(self):
        """Run a tick on the latest measurement (trigger=timer)."""
        start_ns = time.perf_counter_ns()
        if self.latest is None:
            return
        t_ns, q1, q2, reported = self.latest
        self.latest = None
        self.tick(start_ns, t_ns, q1, q2, reported)

    def on_watchdog(self):
        """Send the safe command when the measurements stopped (realtime)."""
        if not self.realtime or self.sub_meas is None or self.last_measurement_ns is None:
            # In lockstep time stands still without measurements, and a command nobody asked
            # for would be taken as the next step's: exactly one command per measurement.
            return
        now = self.now_ns()
        if now - self.last_measurement_ns > self.loop.stale_after_ns:
            self.problems.report('no_measurement', f'no /joint_states for '
                                 f'{(now - self.last_measurement_ns) / 1e9:.3f} s: safe command')
            self.loop.write_safe()
            self.publish(time.perf_counter_ns(), now, float('nan'), float('nan'), None,
                         tick=False, problem='no_measurement')

    # ------------------------------------------------------------------ the tick
    def now_ns(self):
        """Return the node clock's time (sim time in lockstep). [ns]."""
        return self.get_clock().now().nanoseconds

    def tick(self, start_ns, t_ns, q1, q2, reported=None):
        """Step the loop on one measurement and publish command and state."""
        now = self.now_ns() if self.realtime else None
        last_good_ns, restarts = self.loop.last_good_ns, self.loop.restarts
        problem = self.loop.step(t_ns, q1, q2, self.dt_s, now)
        if self.loop.restarts != restarts:
            self.get_logger().info(
                f'good measurements again {(t_ns - last_good_ns) / 1e9:.3f} s after the last '
                'good one: controller state restarted from the measurement')
        if reported is not None:
            pass                    # already counted as what it was (malformed, bad names)
        elif problem is None:
            for kind in ('nan_measurement', 'out_of_range_measurement', 'stale_measurement',
                         'no_reference', 'reference_expired', 'no_measurement',
                         'malformed_measurement', 'bad_joint_names'):
                if kind in self.problems.active:
                    self.problems.clear(kind)
        else:
            self.problems.report(problem, f'{problem.replace("_", " ")} at stamp {t_ns}: '
                                 'safe command')
        self.publish(start_ns, t_ns, q1, q2, now, problem=reported or problem)

    def publish(self, start_ns, t_ns, q1, q2, now, tick=True, problem=None):
        """Publish the command, then the state with this tick's timing and fault code."""
        out = self.loop.out
        self.delayed += qos.publish_waiting(self.pub_cmd, self.commands.encode(
            out[layout.OUT_EFFORT], out[layout.OUT_EFFORT + 1]))
        done_ns = time.perf_counter_ns()
        period = None if self.last_start_ns is None or not tick else (
            start_ns - self.last_start_ns)
        latency = (now - t_ns) if now is not None and tick else None
        if tick:
            self.last_start_ns = start_ns
            self.stats.record(period, done_ns - start_ns, latency)
        self.delayed += qos.publish_waiting(self.pub_state, self.states.encode(
            t_ns, q1, q2, self.loop.ref, out, (done_ns - start_ns) / 1e9,
            float('nan') if period is None else (period - self.dt_ns) / 1e9,
            float('nan') if latency is None else latency / 1e9,
            fault_code(problem, out[layout.OUT_FAULT] > 0.5)))

    # ------------------------------------------------------------------ diagnostics
    def loop_status(self):
        """Diagnostics of the control loop: inputs, faults, reference."""
        level, message, values = self.problems.status('tracking')
        if self.sub_meas is None:
            level = diagnostics.WARN
            message = ('waiting for the reference trajectory' if self.loop.follower.table is None
                       else f'waiting: {self.waiting_for or "starting"}')
        values.update({'algorithm': self.spec.name, 'trigger': self.trigger,
                       'reference': trajectory.STATUS_NAMES[self.loop.ref_status],
                       'fault': bool(self.loop.out[layout.OUT_FAULT] > 0.5),
                       'restarts after a fault': self.loop.restarts,
                       'publications delayed by a full reader': self.delayed})
        return level, message, values

    def timing_status(self):
        """Diagnostics of the tick timing (period error, compute time, misses)."""
        s = self.stats.summary()
        level = diagnostics.OK
        if self.realtime and s['ticks'] and s['deadline_misses'] > 0.01 * s['ticks']:
            level = diagnostics.WARN
        return level, f'{s["ticks"]} ticks', s

    def shutdown(self):
        """Let the last command and state reach their subscribers."""
        for publisher in (self.pub_cmd, self.pub_state):
            publisher.wait_for_all_acked(_duration(10.0))


def _duration(seconds):
    from rclpy.duration import Duration
    return Duration(nanoseconds=int(seconds * 1e9))


def main(args=None):
    """Run the controller node."""
    raise SystemExit(run(ControllerNode, args))


if __name__ == '__main__':
    main()
