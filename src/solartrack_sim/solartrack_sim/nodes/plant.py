"""
The simulated plant node: Eq. (38), actuators, encoders and disturbances at 1 kHz.

``ros2 run solartrack_sim plant --ros-args -p case:=disturbed -p mode:=lockstep``

Subscribes ``/effort_controller/commands`` (two torques) and the latched
``/solartrack/reference_trajectory`` (for the start pose and, in lockstep, the start time);
publishes ``/joint_states`` (encoder readings; effort = torque over the previous sample),
``/solartrack/energy``, ``/solartrack/sim/ground_truth`` (true angles, rates and the torque fed
to the plant), ``/diagnostics``, and in lockstep ``/clock``. Each tick is
:class:`solartrack_sim.loop.PlantLoop`: the offline engine's plant-side kernels.

- ``lockstep``: the plant is the clock. It starts at the trajectory's stamp minus
  ``warmup_s`` once its outputs' consumers (``wait_for.*``, ``min_subscribers.*`` and every
  subscriber the ROS graph shows) are matched and a command publisher is
  (solartrack_node.readiness), publishes /clock and the measurement of tick k, and advances to k+1
  only when the command for tick k has arrived. Nothing depends on wall time.
- ``realtime``: a thread steps on absolute 1 ms deadlines of the wall clock, tick 0 at the
  trajectory's stamp (missed ticks are caught up), and applies the latest command; none for
  ``command_timeout_s`` -> zero torque. It too starts once its consumers are in.
"""

import math
import sys
import threading
import time

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from solartrack_bag import CdrError, topics
from solartrack_ephemeris import trajectory
from solartrack_msgs.msg import Energy, WindSpeed
from solartrack_node import diagnostics, qos, readiness, realtime
from solartrack_node.params import declare, Param
from solartrack_node.spin import run, settle_memory, start_loop_thread
from solartrack_node.timing import TickStats
from solartrack_sim import cases, wind
from solartrack_sim.errors import SimError
from solartrack_sim.loop import PlantLoop, validate_command
from solartrack_sim.nodes.messages import (
    ClockWriter,
    CommandReader,
    EnergyWriter,
    JointStateWriter,
)
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

PARAMS = [
    Param('mode', 'realtime', 'lockstep: the plant publishes /clock and steps on commands; '
          'realtime: 1 kHz on the wall clock.', read_only=True, choices=('lockstep', 'realtime')),
    Param('case', 'undisturbed', 'Simulated case (solartrack_sim.cases).', read_only=True,
          choices=cases.CASES),
    Param('sensor', 'encoder', 'Joint angle sensor.', read_only=True, choices=cases.SENSORS),
    Param('noise_std_rad', 0.0, 'Gaussian angle noise before quantisation. [rad]',
          read_only=True, low=0.0, high=0.1),
    Param('seed', 0, 'Seed of the noise and gust streams.', read_only=True, low=0,
          high=2 ** 31 - 1),
    Param('dt_s', 0.001, 'Sample time. [s]', read_only=True, low=1e-4, high=0.1),
    Param('warmup_s', 0.0, 'Lockstep: closed-loop time before the window with the reference '
          'held. [s]', read_only=True, low=0.0, high=3600.0),
    Param('duration_s', 0.0, 'Stop after this much of the window (0: run until stopped). [s]',
          read_only=True, low=0.0, high=1e6),
    Param('initial_position_rad', [], 'Start pose (azimuth, elevation); empty: the '
          'reference at the start. [rad]', read_only=True, kind='double_array'),
    Param('start_offset_rad', [0.0, 0.0], 'The mount starts this far from the reference at '
          'the start (azimuth, elevation), at rest: a recovery test (solartrack up '
          '--start-offset-deg). [rad]', read_only=True, kind='double_array'),
    Param('command_timeout_s', 0.05, 'Realtime: no command for this long -> zero torque; '
          'shorter gaps hold the last command, as a driver holds its duty. [s]', low=1e-4,
          high=10.0),
    Param('clock_period_steps', 1, 'Lockstep: publish /clock every this many steps.',
          read_only=True, low=1, high=1000),
    Param('wind_period_steps', 100, "Cases with wind: publish the wind model's speed on "
          "/solartrack/wind_speed every this many steps (the supervisor's anemometer).",
          read_only=True, low=1, high=100000),
    *readiness.params({'joint_states': (1, 'controller', '/joint_states'),
                       'ground_truth': (0, '', 'the ground truth'),
                       'energy': (0, '', 'the energy')}),
    *realtime.PARAMS,
]


class PlantNode(Node):
    """Shell around PlantLoop: parameters, messages, the two clock modes, diagnostics."""

    def __init__(self):
        super().__init__('plant')
        self.values = v = declare(self, PARAMS)
        self.realtime_values = {spec.name: v[spec.name] for spec in realtime.PARAMS}
        offset = v['start_offset_rad']
        if len(offset) != 2 or not all(math.isfinite(x) and abs(x) <= math.pi for x in offset):
            raise ValueError(f'parameter start_offset_rad={offset!r}: must be two finite '
                             'angles within [-pi, pi]')
        if len(v['initial_position_rad']) not in (0, 2):
            raise ValueError(f'parameter initial_position_rad={v["initial_position_rad"]!r}: '
                             'give two angles or none')
        self.setup = cases.plant_setup(v['case'], v['sensor'], v['noise_std_rad'])
        self.lockstep = v['mode'] == 'lockstep'
        self.dt_s = v['dt_s']
        self.dt_ns = int(round(v['dt_s'] * 1e9))
        self.n_window = int(round(v['duration_s'] / v['dt_s'])) if v['duration_s'] else None
        self.problems = diagnostics.Problems(self.get_logger())
        self.commands = CommandReader()
        self.js = JointStateWriter(with_velocity=False)
        self.truth = JointStateWriter(with_velocity=True)
        self.energy = EnergyWriter()
        self.clock = ClockWriter()
        self.pub_js = self.create_publisher(JointState, topics.JOINT_STATES, qos.LOOP)
        self.pub_truth = self.create_publisher(JointState, topics.GROUND_TRUTH, qos.LOOP)
        self.pub_energy = self.create_publisher(Energy, topics.ENERGY, qos.LOOP)
        self.pub_clock = (self.create_publisher(ClockMsg, topics.CLOCK, qos.LOOP)
                          if self.lockstep else None)
        self.pub_wind = (self.create_publisher(WindSpeed, topics.WIND_SPEED, qos.STATUS)
                         if self.setup.use_wind else None)
        self.sub_cmd = self.create_subscription(
            Float64MultiArray, topics.EFFORT_COMMANDS, self.on_command,
            qos.LOOP if self.lockstep else qos.LATEST, raw=True)
        # Raw CDR (trajectory.knots_from_message); dropped once stepping (try_start).
        self.sub_ref = self.create_subscription(JointTrajectory, topics.REFERENCE_TRAJECTORY,
                                                self.on_trajectory, qos.LATCHED, raw=True)
        self.follower = trajectory.ReferenceFollower()
        self.gate = readiness.from_values(self, v, {'joint_states': self.pub_js,
                                                    'ground_truth': self.pub_truth,
                                                    'energy': self.pub_energy})
        self.gate.add_input(self.sub_cmd)
        self.waiting_for = ''
        self.plant = None
        self.t_origin_ns = None       # stamp of tick 0
        self.finished = False
        self.exit_code = 0
        self.awaiting = False         # lockstep: the state of tick k is out, its command not
        self.tau_prev = (0.0, 0.0)
        self.latest = (0.0, 0.0)      # realtime: the last valid command
        self.latest_ns = None         # its arrival (monotonic)
        self.fresh = False            # a command arrived since the last realtime tick
        self.stale_ticks = 0
        self.late_ticks = 0
        self.caught_up = 0
        self.unexpected = 0
        self.thread = None
        self.delayed = 0
        self.published_ns = None
        self.latency = TickStats(self.dt_ns)
        self.first_wait_ns = None
        self.stop = threading.Event()
        self.wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.start_timer = self.create_timer(0.02, self.try_start, clock=self.wall)
        self.diag = diagnostics.Diagnostics(self)
        self.diag.publish_on_errors(self.problems)
        self.diag.add('plant', self.status)
        self.get_logger().info(f'{v["case"]} plant, {v["sensor"]} sensor, {v["mode"]}; '
                               'waiting for the reference trajectory')

    # ------------------------------------------------------------------ start
    def on_trajectory(self, data):
        """Keep the reference: it gives the start pose (and the start time in lockstep)."""
        try:
            self.follower.set_knots(trajectory.knots_from_message(data, derivatives=False))
            settle_memory()
        except ValueError as error:
            self.problems.report('bad_trajectory', f'reference trajectory refused: {error}',
                                 diagnostics.ERROR)

    def try_start(self):
        """Start once the reference (or a given pose) and, in lockstep, the consumers are in."""
        if self.plant is not None:
            return
        v = self.values
        table = self.follower.table
        if table is None and not (v['initial_position_rad'] and not self.lockstep):
            return
        ready, self.waiting_for = self.gate.check()
        if not ready:
            return
        if table is not None:
            self.t_origin_ns = table.t0_ns
        else:
            self.t_origin_ns = self.get_clock().now().nanoseconds
        if self.lockstep:
            k_start = -int(round(v['warmup_s'] / self.dt_s))
        else:
            # Tick 0 is the window's start on the wall clock; before it the start pose is held
            # (a warm-up), after it the plant joins the window where it is.
            k_start = (self.get_clock().now().nanoseconds - self.t_origin_ns) // self.dt_ns
            if self.n_window is not None and k_start >= self.n_window:
                self.problems.report('window_over', 'the window is over before the start')
                return
        start_ns = self.stamp(k_start)
        if v['initial_position_rad']:
            q0 = v['initial_position_rad']
        else:
            status = self.follower.evaluate(start_ns)
            if status < 0:
                self.problems.report('no_start_pose', 'the reference gives no pose at the start '
                                     f'({trajectory.STATUS_NAMES[status]}): waiting')
                return
            offset = v['start_offset_rad']
            q0 = (self.follower.out[0] + offset[0], self.follower.out[1] + offset[1])
        self.plant = PlantLoop(self.setup, q0, self.dt_s, v['seed'], k_start)
        self.start_timer.cancel()
        # Stepping, the plant needs no reference: a new plan (the supervisor's) would cost
        # its loop thread the message's conversion for nothing (docs/graph.md, "Reference
        # changes").
        self.destroy_subscription(self.sub_ref)
        self.sub_ref = None
        self.get_logger().info(f'stepping from tick {k_start}, q0 = ({q0[0]:.6f}, '
                               f'{q0[1]:.6f}) rad')
        self.publish_state()
        if not self.lockstep:
            # Bumpless start: the 1 kHz loop starts with the first command (the engine applies
            # one from tick 0; zero torque meanwhile would let the elevation sag).
            self.first_timer = self.create_timer(0.001, self.start_realtime, clock=self.wall)

    def start_realtime(self):
        """Start the 1 kHz thread once the first command arrived (or after a second)."""
        waited = time.monotonic_ns() - (self.first_wait_ns or time.monotonic_ns())
        self.first_wait_ns = self.first_wait_ns or time.monotonic_ns()
        if self.latest_ns is None and waited < 1_000_000_000:
            return
        self.first_timer.cancel()
        # The executor thread takes commands; hand the GIL over quickly to the 1 kHz loop.
        sys.setswitchinterval(2e-4)
        self.thread = start_loop_thread(self, self.realtime_loop, 'plant-1kHz',
                                        'the 1 kHz loop')

    def send(self, publisher, data):
        """Publish a loop message, waiting while a slow reader is full (qos.publish_waiting)."""
        self.delayed += qos.publish_waiting(publisher, data)

    def stamp(self, k):
        """Return the stamp of tick k. [ns]."""
        return self.t_origin_ns + k * self.dt_ns

    # ------------------------------------------------------------------ one tick
    def publish_state(self):
        """Measure tick k and publish it (and /clock in lockstep)."""
        plant = self.plant
        k = plant.k
        t_ns = self.stamp(k)
        q1, q2, fault = plant.measure()
        if fault:
            self.problems.report('encoder_fault', f'non-finite encoder reading at tick {k}')
        if self.pub_clock is not None and k % self.values['clock_period_steps'] == 0:
            self.send(self.pub_clock, self.clock.encode(t_ns))
        self.send(self.pub_js, self.js.encode(t_ns, q1, q2, *self.tau_prev))
        self.published_ns = time.perf_counter_ns()
        self.awaiting = True

    def apply_and_advance(self, u1, u2):
        """Apply a command over tick k, integrate; return the truth and energy messages of k."""
        plant = self.plant
        k = plant.k
        t_ns = self.stamp(k)
        if plant.apply(u1, u2):
            self.problems.report('actuator_fault', f'actuator fault at tick {k}')
        if self.pub_wind is not None and k % self.values['wind_period_steps'] == 0:
            self.publish_wind(t_ns, plant.wind_out[wind.OUT_SPEED])
        x = plant.x
        drive = plant.tau_drive
        truth = self.truth.encode(t_ns, x[0], x[1], drive[0], drive[1], x[2], x[3])
        energy = self.energy.encode(t_ns, plant.terms, plant.energy)
        self.tau_prev = plant.tau_applied
        try:
            plant.advance()
        except SimError as error:
            self.problems.report('integration_failed', f'plant integration failed: {error}',
                                 diagnostics.ERROR)
            self.finished = True
            self.exit_code = 1
        if self.n_window is not None and plant.k >= self.n_window:
            self.finished = True
        return truth, energy

    def publish_wind(self, t_ns, speed_m_s):
        """Publish the wind model's speed over tick k (an anemometer's sample)."""
        msg = WindSpeed()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
        msg.speed_m_s = float(speed_m_s)
        msg.direction_rad = float(self.setup.wind_config.direction_rad)
        self.pub_wind.publish(msg)

    def command(self, data):
        """Decode and check a command; return (u1, u2) (the safe command on bad input)."""
        try:
            values = self.commands.read(data)
        except CdrError as error:
            self.problems.report('malformed_command', f'malformed command: {error}')
            return 0.0, 0.0, 'malformed_command'
        u1, u2, problem = validate_command(values)
        if problem is not None:
            self.problems.report(problem, f'{problem.replace("_", " ")} {list(values)!r}: '
                                 'zero torque')
        return u1, u2, problem

    # ------------------------------------------------------------------ lockstep
    def on_command(self, data):
        """Lockstep: the command of tick k completes the step. Realtime: keep it."""
        if self.published_ns is not None:
            # Command latency: the last state's publication to this command's arrival.
            self.latency.record(None, 0, time.perf_counter_ns() - self.published_ns)
        if not self.lockstep:
            u1, u2, problem = self.command(data)
            self.latest = (u1, u2)
            self.latest_ns = time.monotonic_ns()
            self.fresh = True
            if problem is None:
                for kind in ('wrong_length_command', 'non_finite_command', 'malformed_command',
                             'command_timeout'):
                    self.problems.clear(kind)
            return
        if self.plant is None or not self.awaiting or self.finished:
            self.unexpected += 1
            self.problems.report('unexpected_command', 'command while no step awaited one: '
                                 'ignored')
            return
        u1, u2, problem = self.command(data)
        if problem is None:
            for kind in ('wrong_length_command', 'non_finite_command', 'malformed_command'):
                self.problems.clear(kind)
        self.awaiting = False
        truth, energy = self.apply_and_advance(u1, u2)
        if not self.finished:
            self.publish_state()
        self.send(self.pub_truth, truth)
        self.send(self.pub_energy, energy)

    # ------------------------------------------------------------------ realtime
    def realtime_loop(self):
        """Step on absolute deadlines of the wall clock; catch up after a stall."""
        timeout_ns = int(self.values['command_timeout_s'] * 1e9)
        wall_to_mono = time.monotonic_ns() - time.time_ns()
        # The state of the first tick is out and its command in: apply it; the mount stood
        # still while the first command was awaited, so the clock resumes at the present
        # tick (catching up those ticks would integrate them without a command).
        self.apply_command_and_publish(timeout_ns)
        present = (time.time_ns() - self.t_origin_ns) // self.dt_ns + 1
        self.plant.k = max(self.plant.k, present)
        while not self.stop.is_set() and not self.finished:
            deadline = self.stamp(self.plant.k) + wall_to_mono
            now = time.monotonic_ns()
            if deadline > now:
                time.sleep((deadline - now) / 1e9)
            elif now - deadline > 1_000_000_000:
                # Stalled for over a second (the process was stopped): resynchronise.
                self.caught_up += 1
                self.plant.k += (now - deadline) // self.dt_ns
                continue
            self.publish_state()
            if not self.fresh:
                self.stale_ticks += 1
            self.apply_command_and_publish(timeout_ns)
            if time.monotonic_ns() > deadline + self.dt_ns:
                self.late_ticks += 1

    def apply_command_and_publish(self, timeout_ns):
        """Realtime: apply the latest command (zero after the timeout) over this tick."""
        self.fresh = False
        u1, u2 = self.latest
        if self.latest_ns is None or time.monotonic_ns() - self.latest_ns > timeout_ns:
            if self.latest_ns is not None:
                self.problems.report('command_timeout', 'no command for more than '
                                     f'{timeout_ns / 1e9:.4f} s: zero torque')
            u1, u2 = 0.0, 0.0
        truth, energy = self.apply_and_advance(u1, u2)
        self.send(self.pub_truth, truth)
        self.send(self.pub_energy, energy)

    # ------------------------------------------------------------------ diagnostics, end
    def status(self):
        """Diagnostics: tick, time, faults, command health."""
        level, message, values = self.problems.status('stepping')
        if self.plant is None:
            level = diagnostics.WARN
            message = ('waiting for the reference trajectory' if self.follower.table is None
                       else f'waiting: {self.waiting_for or "the start pose"}')
        else:
            values.update({'tick': self.plant.k, 'sim time s': self.plant.k * self.dt_s,
                           'finished': self.finished})
        lat = self.latency.summary()
        values.update({'command latency p50 s': lat['latency_p50_s'],
                       'command latency p99 s': lat['latency_p99_s'],
                       'command latency max s': lat['latency_max_s'],
                       'commands later than a period': lat['deadline_misses']})
        values.update({'mode': self.values['mode'], 'case': self.values['case'],
                       'ticks without a new command': self.stale_ticks,
                       'late ticks': self.late_ticks, 'stall resyncs': self.caught_up,
                       'unexpected commands': self.unexpected,
                       'publications delayed by a full reader': self.delayed})
        return level, message, values

    def shutdown(self):
        """Stop the realtime thread; let the last messages reach their subscribers."""
        self.stop.set()
        if self.thread is not None:
            self.thread.join(timeout=1.0)
        from rclpy.duration import Duration
        for publisher in (self.pub_js, self.pub_truth, self.pub_energy):
            publisher.wait_for_all_acked(Duration(seconds=10))
        if self.finished and self.plant is not None:
            self.get_logger().info(f'finished after {self.plant.k} ticks')


def main(args=None):
    """Run the plant node."""
    raise SystemExit(run(PlantNode, args))


if __name__ == '__main__':
    main()
