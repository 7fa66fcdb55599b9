"""
The bridge to the STM32 test bed: the plant node's topics, served by a board over a serial link.

``ros2 run solartrack_sim stm32_bridge --ros-args -p port:=/dev/ttyACM0``

Exactly the plant node's contract: subscribes ``/effort_controller/commands`` (two joint
torques) and the latched ``/solartrack/reference_trajectory``; publishes ``/joint_states``
(angles from the encoder counts, effort from the measured currents), ``/solartrack/energy``
(from the measured currents, duties and supply voltage), ``/diagnostics``, and, from a
simulated board (the virtual board, the QEMU build), ``/solartrack/sim/ground_truth``; in
lockstep ``/clock`` from the board's clock. The protocol is docs/protocol.md; the conversions
are :mod:`solartrack_sim.link.bridge`.

- A thread owns the port: non-blocking reads (select), the decoder (bad frames counted and
  dropped), the handshake (INFO_REQUEST -> INFO, CONFIG -> CONFIG_ACK, SIM_RESET to the
  reference's start pose on a simulated board), one /joint_states per TELEMETRY, reconnection
  every ``reconnect_period_s`` after the port fails or vanishes.
- A command from the controller becomes a COMMAND frame at once (torque -> duty with back-EMF
  compensation from the measured speed). The safe command (ENABLE cleared: both bridges low,
  the motors brake) is sent instead when the command is not two finite numbers, when the
  board's state is older than ``stale_after_s``, when the encoder check fails, and when the
  controller has been silent for ``command_timeout_s``; the board's own watchdog covers a
  silent host.
- A board that latched WATCHDOG (the link was lost) is re-enabled with CLEAR_FAULTS once its
  frames are back for ``recover_after_s``; other latched faults, a stuck encoder and a lost
  homing need an operator: ``~/clear_faults`` and ``~/home`` (std_srvs/Trigger).
"""

import os
import select
import threading
import time

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from solartrack_bag import CdrError, topics
from solartrack_ephemeris import trajectory
from solartrack_msgs.msg import Energy
from solartrack_node import diagnostics, qos, readiness, realtime
from solartrack_node.params import declare, Param
from solartrack_node.spin import run, settle_memory, start_loop_thread
from solartrack_node.timing import TickStats
from solartrack_sim import tick
from solartrack_sim.actuator import ActuatorConfig
from solartrack_sim.link import protocol as p
from solartrack_sim.link import safety
from solartrack_sim.link.bridge import BridgeConfig, ClockMap, SpeedEstimator
from solartrack_sim.loop import validate_command
from solartrack_sim.nodes.messages import (
    ClockWriter,
    CommandReader,
    EnergyWriter,
    JointStateWriter,
)
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

_MOTOR = ActuatorConfig.test_bed()

PARAMS = [
    Param('port', '/dev/ttyACM0', 'Serial device of the board (a pty for the virtual board).',
          read_only=True),
    Param('baud', 921600, 'UART baud rate (ignored by a pty and USB CDC).', read_only=True,
          low=9600, high=12_000_000),
    Param('mode', 'realtime', 'lockstep: a virtual board in lockstep; stamps and /clock from '
          "the board's clock. realtime: stamps in host time.", read_only=True,
          choices=('lockstep', 'realtime')),
    Param('counts_per_rev', [1440, 1440], 'Encoder counts per joint revolution (x4).',
          read_only=True, kind='integer_array'),
    Param('sign', [1, 1], '+1 where a positive count and duty raise the joint angle, else -1.',
          read_only=True, kind='integer_array'),
    Param('zero_offset_counts', [0, 0], 'Count at joint angle 0 (homing: absolute).',
          read_only=True, kind='integer_array'),
    Param('homing', 'absolute', 'absolute: zero_offset_counts; first_frame: the first '
          'sample reads as home_position_rad (and after a board reset, ~/home does it).',
          read_only=True, choices=('absolute', 'first_frame')),
    Param('home_position_rad', [0.0, 0.0], 'Pose of the mount at homing. [rad]',
          read_only=True, kind='double_array'),
    Param('sim_start', 'reference', 'On a simulated board: reference: SIM_RESET to the '
          "reference's pose at the start; none: leave the board's pose.", read_only=True,
          choices=('reference', 'none')),
    Param('supply_voltage_v', _MOTOR.supply_voltage_v, 'Supply voltage used when the board '
          'does not measure it. [V]', read_only=True, low=1.0, high=60.0),
    Param('gear_ratio', _MOTOR.gear_ratio, 'Motor / joint speed.', read_only=True, low=1.0,
          high=1e5),
    Param('gear_efficiency', _MOTOR.gear_efficiency, 'Gear efficiency.', read_only=True,
          low=1e-3, high=1.0),
    Param('torque_constant_nm_a', _MOTOR.torque_constant_nm_a, 'Motor Kt = Ke. [N m/A]',
          read_only=True, low=1e-6, high=10.0),
    Param('resistance_ohm', _MOTOR.resistance_ohm, 'Armature resistance. [ohm]',
          read_only=True, low=1e-3, high=1e3),
    Param('drive', 'current', "current: the board's current loop applies the commanded "
          'torque (COMMAND with CURRENT); duty: PWM duties from the motor model (a board '
          "without current loop, as the paper's test bed). docs/hardware.md.", read_only=True,
          choices=('current', 'duty')),
    Param('back_emf_compensation', False, "Add the measured speed's back-EMF to the duty "
          "(off by default: on the paper's mount it made the azimuth oscillate, "
          'docs/hardware.md).'),
    Param('speed_window', 20, 'Samples over which the speed is differenced.', read_only=True,
          low=1, high=1000),
    Param('duty_limit', 10000, 'Largest duty sent and configured on the board. [1e-4]',
          read_only=True, low=0, high=10000),
    Param('watchdog_ms', 5, "The board's watchdog. [ms]", read_only=True, low=1, high=1000),
    Param('current_limit_ma', 0, "The board's over-current limit (0: off). [mA]",
          read_only=True, low=0, high=30000),
    Param('period_us', 1000, "The board's control period. [us]", read_only=True, low=250,
          high=10000),
    Param('stale_after_s', 0.02, 'Board state older than this: the safe command. [s]',
          low=1e-3, high=10.0),
    Param('command_timeout_s', 0.05, 'No controller command for this long: the safe '
          'command. [s]', low=1e-3, high=10.0),
    Param('recover_after_s', 0.1, 'Frames back for this long after a link loss: clear the '
          "board's watchdog fault and re-enable. [s]", low=0.0, high=60.0),
    Param('reconnect_period_s', 0.2, 'Retry opening a lost port this often. [s]', low=0.01,
          high=60.0),
    Param('encoder_check_rad_s', 0.2, 'A speed implied by the back-EMF above this while the '
          'counts stand still for encoder_check_s: encoder fault. [rad/s]', low=0.0,
          high=100.0),
    Param('encoder_check_s', 0.3, 'See encoder_check_rad_s. [s]', low=0.01, high=60.0),
    Param('duration_s', 0.0, 'Stop after this much board time (0: until stopped). [s]',
          read_only=True, low=0.0, high=1e6),
    *readiness.params({'joint_states': (1, 'controller', '/joint_states'),
                       'ground_truth': (0, '', 'the ground truth'),
                       'energy': (0, '', 'the energy')}),
    Param('frame_log', '', 'Write every COMMAND sent and TELEMETRY accepted to this file.',
          read_only=True),
    *realtime.PARAMS,
]

_FAULT_KINDS = {p.ST_WATCHDOG: 'board_watchdog', p.ST_OVERCURRENT: 'board_overcurrent',
                p.ST_DRIVER_FAULT: 'board_driver_fault'}


class Stm32BridgeNode(Node):
    """Serial link to the board behind the plant node's topics."""

    def __init__(self):
        super().__init__('stm32_bridge')
        self.values = v = declare(self, PARAMS)
        self.realtime_values = {spec.name: v[spec.name] for spec in realtime.PARAMS}
        for name in ('counts_per_rev', 'sign', 'zero_offset_counts', 'home_position_rad'):
            if len(v[name]) != 2:
                raise ValueError(f'parameter {name}={list(v[name])!r}: give two values')
        actuator = ActuatorConfig(
            mode='voltage', supply_voltage_v=v['supply_voltage_v'], gear_ratio=v['gear_ratio'],
            gear_efficiency=v['gear_efficiency'],
            torque_constant_nm_a=v['torque_constant_nm_a'], resistance_ohm=v['resistance_ohm'])
        self.cfg = BridgeConfig(
            counts_per_rev=tuple(int(x) for x in v['counts_per_rev']),
            sign=tuple(int(x) for x in v['sign']),
            zero_offset_counts=tuple(int(x) for x in v['zero_offset_counts']),
            actuator=actuator, back_emf_compensation=v['back_emf_compensation'],
            speed_window=v['speed_window'], duty_limit=v['duty_limit'])
        self.board_config = p.Config(v['period_us'], v['watchdog_ms'], v['duty_limit'],
                                     v['current_limit_ma'])
        self.lockstep = v['mode'] == 'lockstep'
        self.current_drive = v['drive'] == 'current'
        self.problems = diagnostics.Problems(self.get_logger())
        self.lock = threading.Lock()            # the port and the command state
        self.stop = threading.Event()
        self.finished = False
        self.exit_code = 0
        # Writers, publishers, subscriptions (as the plant node).
        self.commands = CommandReader()
        self.js = JointStateWriter(with_velocity=False)
        self.truth = JointStateWriter(with_velocity=True)
        self.energy_writer = EnergyWriter()
        self.clock = ClockWriter()
        self.pub_js = self.create_publisher(JointState, topics.JOINT_STATES, qos.LOOP)
        self.pub_truth = self.create_publisher(JointState, topics.GROUND_TRUTH, qos.LOOP)
        self.pub_energy = self.create_publisher(Energy, topics.ENERGY, qos.LOOP)
        self.pub_clock = (self.create_publisher(ClockMsg, topics.CLOCK, qos.LOOP)
                          if self.lockstep else None)
        self.sub_cmd = self.create_subscription(
            Float64MultiArray, topics.EFFORT_COMMANDS, self.on_command,
            qos.LOOP if self.lockstep else qos.LATEST, raw=True)
        self.gate = readiness.from_values(self, v, {'joint_states': self.pub_js,
                                                    'ground_truth': self.pub_truth,
                                                    'energy': self.pub_energy})
        self.gate.add_input(self.sub_cmd)
        self.waiting_for = ''
        self.create_subscription(JointTrajectory, topics.REFERENCE_TRAJECTORY,
                                 self.on_trajectory, qos.LATCHED, raw=True)
        self.create_service(Trigger, '~/clear_faults', self.on_clear_faults)
        self.create_service(Trigger, '~/home', self.on_home)
        self.follower = trajectory.ReferenceFollower()
        self.frame_log = open(v['frame_log'], 'w', buffering=1 << 16) if v['frame_log'] else None
        self.log_lock = threading.Lock()        # two threads write it; a text file is not safe
        # Link state.
        self.fd = None
        self.serial = None
        self.decoder = p.Decoder(accept='board')
        self.seq = 0
        self.sequence = p.SequenceCounter()
        self.session = 0                         # board sessions (connections) so far
        self.reconnects = 0
        self.info = None
        self.configured = False
        self.sim_reset_sent = False
        self.last_request_ns = 0
        self.link_since_ns = None
        # Board state as last seen.
        self.telemetry = None
        self.last_rx_ns = None                   # monotonic time of the last TELEMETRY
        self.status = 0
        self.clockmap = ClockMap()
        self.speed = SpeedEstimator(self.cfg.speed_window)
        self.qd = (0.0, 0.0)
        self.supply_v = v['supply_voltage_v']
        # The bridge's judgements (solartrack_sim.link.safety): homing, the stuck encoder.
        self.homing = safety.Homing(list(self.cfg.zero_offset_counts), v['homing'] == 'absolute')
        self.encoder = safety.EncoderCheck(v['encoder_check_rad_s'], v['encoder_check_s'])
        # Publication state.
        self.started = False
        self.t_origin_ns = None
        self.window_origin_ns = None             # the first reference's start (the window's)
        self.board_start_ns = None
        self.last_board_ns = None
        self.last_t_ns = None                    # stamp of the last published sample
        self.energy = np.zeros(6)               # the engine's energy integrals, from tick 0
        self.terms = np.zeros(tick.N_TERMS)
        self.duration_ns = int(v['duration_s'] * 1e9) if v['duration_s'] else None
        # Commands.
        self.last_command_ns = None              # monotonic arrival of the last command
        self.clear_pending = False
        self.recoveries = 0
        self.pending = {}                        # seq -> send time (latency)
        # The executor sends commands, the serial thread takes their echoes: one lock (a
        # realtime run through QEMU raised 'dictionary changed size during iteration').
        self.pending_lock = threading.Lock()
        self.safe_reasons = {}                  # why safe commands were sent, and how often
        self.safe_reason = None
        self.latency = TickStats(int(v['period_us'] * 1000))
        self.counters = dict.fromkeys(
            ('telemetry', 'published', 'repeated', 'commands', 'safe_commands',
             'stale_overrides', 'duty_saturated', 'truth', 'write_errors'), 0)
        self.wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(0.05, self.housekeeping, clock=self.wall)
        self.diag = diagnostics.Diagnostics(self)
        self.diag.publish_on_errors(self.problems)
        self.diag.add('link', self.link_status)
        self.diag.add('board', self.board_status)
        if not self.lockstep:
            # The serial thread publishes, the executor takes commands: hand the GIL over
            # quickly (as the realtime plant node does).
            import sys
            sys.setswitchinterval(2e-4)
        self.thread = start_loop_thread(self, self.io_loop, 'stm32-serial', 'the serial thread')
        self.get_logger().info(f'bridge on {v["port"]} ({v["mode"]}), homing {v["homing"]}')

    # ------------------------------------------------------------------ the reference
    def on_trajectory(self, data):
        """Keep the reference: the simulated board's start pose, the lockstep time origin."""
        try:
            self.follower.set_knots(trajectory.knots_from_message(data, derivatives=False))
            settle_memory()
        except ValueError as error:
            self.problems.report('bad_trajectory', f'reference trajectory refused: {error}',
                                 diagnostics.ERROR)

    # ------------------------------------------------------------------ the port
    def open_port(self):
        """Open the port (pyserial, raw, non-blocking); return whether it worked."""
        import serial
        try:
            port = serial.Serial(self.values['port'], self.values['baud'], timeout=0,
                                 write_timeout=0, exclusive=True)
            port.reset_input_buffer()
        except (OSError, serial.SerialException, ValueError) as error:
            self.problems.report('port_unavailable', f'cannot open {self.values["port"]}: '
                                 f'{error}; retrying every {self.values["reconnect_period_s"]}'
                                 ' s', diagnostics.ERROR)
            return False
        with self.lock:
            self.serial = port
            self.fd = port.fileno()
            self.decoder.buffer.clear()
            self.decoder.overrun = False
            self.sequence.reset()
            self.info = None
            self.configured = False
            self.sim_reset_sent = False
            self.last_request_ns = 0
            self.link_since_ns = time.monotonic_ns()
            self.speed.reset()
        self.session += 1
        if self.session > 1:
            self.reconnects += 1
            self.get_logger().info(f'link back on {self.values["port"]}')
        self.problems.clear('port_unavailable')
        self.problems.clear('link_lost')
        # A zero flushes whatever the board's receiver holds, then ask who it is.
        self.write(b'\x00' + self.encode(p.InfoRequest()))
        return True

    def close_port(self, reason):
        """Drop the port after an error; the I/O loop reopens it."""
        with self.lock:
            port, self.serial, self.fd = self.serial, None, None
            self.configured = False
        if port is not None:
            try:
                port.close()
            except OSError:
                pass
        self.problems.report('link_lost', f'link to {self.values["port"]} lost: {reason}',
                             diagnostics.ERROR)

    def encode(self, message):
        data = p.encode(message, self.seq)
        self.seq = (self.seq + 1) % p.SEQ_MOD
        return data

    def write(self, data):
        """Write a frame; a full or failed port drops it (counted)."""
        fd = self.fd
        if fd is None:
            return False
        try:
            written = os.write(fd, data)
        except BlockingIOError:
            written = 0
        except OSError:
            self.counters['write_errors'] += 1
            return False
        if written != len(data):
            self.counters['write_errors'] += 1
            return False
        return True

    def io_loop(self):
        """Own the port: read, decode, dispatch; reconnect."""
        period = self.values['reconnect_period_s']
        while not self.stop.is_set() and not self.finished:
            if self.fd is None:
                if not self.open_port():
                    self.stop.wait(period)
                    continue
            fd = self.fd
            try:
                ready, _, _ = select.select([fd], [], [], 0.01)
                data = os.read(fd, 65536) if ready else None
            except OSError as error:
                self.close_port(str(error))
                continue
            if data == b'':
                self.close_port('end of file (the port closed)')
                continue
            if data:
                rx_wall_ns = time.time_ns()
                for frame in self.decoder.feed(data):
                    self.on_frame(frame, rx_wall_ns)
            elif not os.path.exists(self.values['port']):
                self.close_port('the device disappeared')
                continue
            self.handshake()

    # ------------------------------------------------------------------ handshake
    def handshake(self):
        """Repeat INFO_REQUEST / CONFIG until answered; SIM_RESET once on a simulated board."""
        now = time.monotonic_ns()
        if self.info is None or not self.configured:
            if now - self.last_request_ns > 200_000_000:
                self.last_request_ns = now
                message = p.InfoRequest() if self.info is None else p.Config(*self.board_config)
                self.write(self.encode(message))
            return
        if self.sim_reset_sent or self.telemetry is None:
            return
        if self.session > 1 and not self.status & p.ST_NO_COMMAND:
            # A reconnection to a board that was commanded: its mount is where it is.
            self.sim_reset_sent = True
            return
        if (self.info.variant != p.VARIANT_HARDWARE
                and self.values['sim_start'] == 'reference'):
            pose = self.start_pose()
            if pose is None:
                return
            self.write(self.encode(p.SimReset(*pose)))
            self.sim_reset_sent = True
            self.speed.reset()            # the counts jump to the new pose
            self.get_logger().info(f'simulated board reset to the reference pose '
                                   f'({pose[0]:.6f}, {pose[1]:.6f}) rad')

    def start_pose(self):
        """Return the reference's pose at the start (None until the trajectory is in)."""
        table = self.follower.table
        if table is None:
            return None
        t_ns = table.t0_ns if self.lockstep else time.time_ns()
        if self.follower.evaluate(t_ns) < 0:
            if self.follower.evaluate(table.t0_ns) < 0:
                return None
        return self.follower.out[0], self.follower.out[1]

    def ready(self):
        """Return whether samples may be published (handshake done, consumers in)."""
        if self.started:
            return True
        if not self.configured or self.info is None:
            return False
        sim = self.info.variant != p.VARIANT_HARDWARE
        if sim and self.values['sim_start'] == 'reference' and not self.sim_reset_sent:
            return False
        if self.lockstep and self.follower.table is None:
            return False
        ready, self.waiting_for = self.gate.check()
        if not ready:
            return False
        self.started = True
        self.speed.reset()
        self.get_logger().info("publishing the board's samples")
        return True

    # ------------------------------------------------------------------ frames
    def on_frame(self, frame, rx_wall_ns):
        """Dispatch one decoded frame from the board."""
        self.sequence.update(frame.seq)
        msg = frame.message
        if frame.type == p.TELEMETRY:
            self.on_telemetry(msg, rx_wall_ns)
        elif frame.type == p.SIM_TRUTH:
            self.on_truth(msg)
        elif frame.type == p.INFO:
            self.on_info(msg)
        elif frame.type == p.CONFIG_ACK:
            self.on_config_ack(msg)

    def on_info(self, info):
        if info.protocol != p.VERSION:
            self.problems.report('protocol_version', f'the board speaks protocol '
                                 f'{info.protocol}, this bridge {p.VERSION}: not enabling',
                                 diagnostics.ERROR)
            return
        if self.lockstep and info.variant == p.VARIANT_HARDWARE:
            # A real board's clock is the wall clock: it neither waits for a command nor
            # stands still, so its stamps cannot be the graph's lockstep time.
            self.problems.report('lockstep_hardware', 'mode=lockstep needs a simulated board '
                                 "(its clock is the loop's); this one is hardware: use "
                                 'mode=realtime. Not enabling', diagnostics.ERROR)
            return
        first = self.info is None
        self.info = info
        if first:
            self.get_logger().info(
                f'board: {p.VARIANT_NAMES.get(info.variant, info.variant)} firmware '
                f'{info.fw_major}.{info.fw_minor}.{info.fw_patch}, protocol {info.protocol}')
            self.last_request_ns = 0

    def on_config_ack(self, ack):
        if ack.result == p.ACK_OK:
            self.configured = True
            self.problems.clear('config_refused')
        elif ack.result == p.ACK_BUSY:
            # Enabled from an earlier session: disable, then configure again.
            self.write(self.encode(p.Command(0, 0, 0)))
        else:
            name = p.CONFIG_RANGES[ack.field][0] if ack.field < 4 else ack.field
            self.problems.report('config_refused', f'the board refused {name}='
                                 f'{self.board_config[ack.field]}', diagnostics.ERROR)

    def on_telemetry(self, tel, rx_wall_ns):
        self.counters['telemetry'] += 1
        now = time.monotonic_ns()
        self.last_rx_ns = now
        self.problems.clear('stale_state')
        if self.frame_log is not None:
            with self.log_lock:
                if self.frame_log is not None:
                    self.frame_log.write(f'rx {tel.t_us} {tel.counts0} {tel.counts1} '
                                         f'{tel.status}\n')
        with self.pending_lock:
            sent = self.pending.pop(tel.last_cmd_seq, None)
        if sent is not None:
            self.latency.record(None, 0, now - sent)
        self.check_status(tel.status)
        board_ns = self.clockmap.board_ns(tel.t_us)
        if self.last_board_ns is not None and board_ns <= self.last_board_ns:
            self.counters['repeated'] += 1      # a lockstep board repeats an unanswered one
            return
        if not self.homing.homed:
            self.home(tel)
        cfg = self.cfg
        q = [0.0, 0.0]
        for axis, counts in enumerate((tel.counts0, tel.counts1)):
            q[axis] = cfg.angle_rad(axis, counts, self.homing.zero[axis])
        self.check_encoder(tel, board_ns)
        self.qd = self.speed.update(board_ns // 1000, q[0], q[1])
        self.supply_v = (tel.supply_mv / 1000.0 if tel.supply_mv
                         else self.values['supply_voltage_v'])
        self.telemetry = tel
        if not self.ready():
            return
        if self.lockstep:
            if self.board_start_ns is None:
                self.board_start_ns = board_ns
                self.t_origin_ns = self.follower.table.t0_ns
            t_ns = self.t_origin_ns + (board_ns - self.board_start_ns)
        else:
            t_ns = self.clockmap.host_ns(board_ns, rx_wall_ns)
            if self.board_start_ns is None:
                self.board_start_ns = board_ns
        if self.window_origin_ns is None and self.follower.table is not None:
            self.window_origin_ns = self.follower.table.t0_ns
        dt_s = 0.0 if self.last_board_ns is None else (board_ns - self.last_board_ns) / 1e9
        self.last_board_ns = board_ns
        tau = [cfg.torque_nm(axis, current / 1000.0)
               for axis, current in enumerate((tel.current_ma0, tel.current_ma1))]
        power = [cfg.supply_power_w(self.supply_v, duty, current / 1000.0)
                 for duty, current in ((tel.duty0, tel.current_ma0),
                                       (tel.duty1, tel.current_ma1))]
        terms = self.terms
        terms[0], terms[1] = tau[0] ** 2, tau[1] ** 2
        terms[2], terms[3] = tau[0] * self.qd[0], tau[1] * self.qd[1]
        terms[4], terms[5] = power
        if dt_s > 0.0:
            tick.energy_accumulate_kernel(self.energy, 0, dt_s, terms)
        if self.pub_clock is not None:
            qos.publish_waiting(self.pub_clock, self.clock.encode(t_ns))
        qos.publish_waiting(self.pub_js, self.js.encode(t_ns, q[0], q[1], tau[0], tau[1]))
        qos.publish_waiting(self.pub_energy, self.energy_writer.encode(t_ns, terms, self.energy))
        self.counters['published'] += 1
        self.last_t_ns = t_ns
        if self.duration_ns is not None and self.window_over(t_ns, board_ns):
            self.send_safe('the run is over')
            self.finished = True

    def window_over(self, t_ns, board_ns):
        """
        Return whether duration_s of the window has passed (from the reference's start).

        The start is the first reference's: a supervisor's later trajectories (a FAULT's
        expired one is stamped 2 s back) do not move the window.
        """
        if self.window_origin_ns is not None:
            return t_ns >= self.window_origin_ns + self.duration_ns
        return board_ns - self.board_start_ns >= self.duration_ns

    def on_truth(self, truth):
        if not self.started or self.last_board_ns is None:
            return
        board_ns = self.clockmap.board_ns(truth.t_us)
        if board_ns != self.last_board_ns:
            return                        # its TELEMETRY was lost or repeated
        self.counters['truth'] += 1
        qos.publish_waiting(self.pub_truth, self.truth.encode(
            self.last_t_ns, truth.q0, truth.q1, truth.tau0, truth.tau1, truth.qd0, truth.qd1))

    def home(self, tel):
        """Homing first_frame: this sample's counts read as home_position_rad."""
        self.homing.home(self.cfg, (tel.counts0, tel.counts1), self.values['home_position_rad'])
        self.problems.clear('homing_lost')
        self.get_logger().info(f'homed: zero offsets {self.homing.zero} counts')

    def check_status(self, status):
        """Report the board's latched faults; schedule the recovery from a watchdog trip."""
        previous, self.status = self.status, status
        for bit, kind in _FAULT_KINDS.items():
            if status & bit:
                if not previous & bit:
                    self.problems.report(kind, f'the board latched {kind[6:].upper()}: motors '
                                         'off', diagnostics.ERROR)
            else:
                self.problems.clear(kind)
        if not status & p.ST_WATCHDOG:
            self.problems.clear('watchdog_recovered')
        if self.homing.on_status(status, self.values['homing'] == 'first_frame',
                                 self.counters['commands'], self.clear_pending):
            self.problems.report('homing_lost', 'the board was reset: homing lost, call '
                                 '~/home with the mount at home_position_rad', diagnostics.ERROR)
        if status & p.ST_CMD_REJECTED:
            self.problems.report('command_rejected', 'the board rejected a command')
        else:
            self.problems.clear('command_rejected')

    def check_encoder(self, tel, board_ns):
        """Check the encoders: the back-EMF says a joint moves, its count stands still."""
        if self.encoder.update(self.cfg.actuator, self.supply_v, (tel.duty0, tel.duty1),
                               (tel.current_ma0 / 1000.0, tel.current_ma1 / 1000.0),
                               (tel.counts0, tel.counts1), board_ns):
            self.problems.report('encoder_fault', 'the back-EMF says a joint moves but its '
                                 'count stands still: safe command until ~/clear_faults',
                                 diagnostics.ERROR)
            self.send_safe('encoder fault')

    # ------------------------------------------------------------------ commands
    def on_command(self, data):
        """Turn a controller command into a COMMAND frame (or the safe command)."""
        now = time.monotonic_ns()
        self.last_command_ns = now
        self.counters['commands'] += 1
        try:
            values = self.commands.read(data)
        except CdrError as error:
            self.problems.report('malformed_command', f'malformed command: {error}')
            self.send_safe('malformed command')
            return
        u1, u2, problem = validate_command(values)
        if problem is not None:
            self.problems.report(problem, f'{problem.replace("_", " ")} {list(values)!r}: '
                                 'safe command')
            self.send_safe(problem.replace('_', ' '))
            return
        for kind in ('wrong_length_command', 'non_finite_command', 'malformed_command',
                     'command_timeout'):
            self.problems.clear(kind)
        self.maybe_recover(now)
        reason = self.unsafe_reason(now)
        if reason is not None:
            self.counters['stale_overrides'] += reason in ('stale', 'stale sample')
            self.send_safe(reason)
            return
        flags = p.ENABLE
        if self.current_drive:
            d0, sat0 = self.cfg.current(0, u1)
            d1, sat1 = self.cfg.current(1, u2)
            flags |= p.CURRENT
        else:
            d0, sat0 = self.cfg.duty(0, u1, self.qd[0], self.supply_v)
            d1, sat1 = self.cfg.duty(1, u2, self.qd[1], self.supply_v)
        self.counters['duty_saturated'] += sat0 or sat1
        if self.clear_pending:
            flags |= p.CLEAR_FAULTS
            self.clear_pending = False
        self.send_command(p.Command(flags, d0, d1))

    def unsafe_reason(self, now):
        """Return why the board must get the safe command now (safety.unsafe_reason), or None."""
        reason = safety.unsafe_reason(
            self.encoder.faulted, self.homing, self.status, self.clear_pending, self.lockstep,
            self.values['stale_after_s'],
            None if self.last_rx_ns is None else now - self.last_rx_ns,
            None if self.last_t_ns is None else time.time_ns() - self.last_t_ns)
        if reason == 'stale':
            self.problems.report('stale_state', 'no board state for more than '
                                 f'{self.values["stale_after_s"]} s: safe command')
        elif reason == 'stale sample':
            # Frames arrive but late (a delayed link): the sample itself is too old.
            self.problems.report('stale_state', "the board's latest sample is older than "
                                 f'{self.values["stale_after_s"]} s: safe command')
        return reason

    def send_command(self, command):
        with self.lock:
            data = self.encode(command)
            seq = (self.seq - 1) % p.SEQ_MOD
            ok = self.write(data)
        if ok:
            with self.pending_lock:
                self.pending[seq] = time.monotonic_ns()
                if len(self.pending) > 1000:
                    self.pending.pop(next(iter(self.pending)))
            if self.frame_log is not None:
                with self.log_lock:
                    if self.frame_log is not None:
                        self.frame_log.write(f'tx {seq} {command.flags} {command.duty0} '
                                             f'{command.duty1}\n')

    def send_safe(self, reason):
        """Send the safe command: ENABLE cleared, both bridges low (the motors brake)."""
        self.counters['safe_commands'] += 1
        self.safe_reasons[reason] = self.safe_reasons.get(reason, 0) + 1
        if reason != self.safe_reason:
            # Once per change of reason, not per period: the diagnostics count them all.
            self.get_logger().info(f'safe command: {reason}')
            self.safe_reason = reason
        self.send_command(p.Command(0, 0, 0))

    # ------------------------------------------------------------------ timers, services
    def housekeeping(self):
        """Every 50 ms: stale state, a silent controller, recovery after a link loss."""
        now = time.monotonic_ns()
        if self.fd is None or not self.started:
            return
        if not self.lockstep and self.last_rx_ns is not None and now - self.last_rx_ns > \
                self.values['stale_after_s'] * 1e9:
            self.problems.report('stale_state', 'no board state for '
                                 f'{(now - self.last_rx_ns) / 1e9:.3f} s')
        if (not self.lockstep and self.last_command_ns is not None
                and now - self.last_command_ns > self.values['command_timeout_s'] * 1e9):
            self.problems.report('command_timeout', 'no command for more than '
                                 f'{self.values["command_timeout_s"]} s: safe command')
            self.send_safe('command timeout')
        self.maybe_recover(now)

    def maybe_recover(self, now):
        """Clear a watchdog trip with the next command once the board's frames flow again."""
        if safety.recover_watchdog(
                self.status, None if self.last_rx_ns is None else now - self.last_rx_ns,
                None if self.link_since_ns is None else now - self.link_since_ns,
                self.values['recover_after_s'], self.clear_pending, self.encoder.faulted):
            self.clear_pending = True
            self.recoveries += 1
            self.problems.report('watchdog_recovered', "the board's watchdog tripped and its "
                                 'frames flow: clearing it with the next command')

    def on_clear_faults(self, request, response):
        """Operator: clear the board's latched faults and the bridge's encoder fault."""
        self.encoder.clear()
        self.problems.clear('encoder_fault')
        self.clear_pending = True
        response.success = True
        response.message = 'faults will be cleared with the next command'
        return response

    def on_home(self, request, response):
        """Operator: the mount is at home_position_rad; take the present counts as that pose."""
        tel = self.telemetry
        if tel is None:
            response.success = False
            response.message = 'no sample from the board yet'
            return response
        self.home(tel)
        self.clear_pending = True
        response.success = True
        response.message = f'homed: zero offsets {self.homing.zero} counts'
        return response

    # ------------------------------------------------------------------ diagnostics, end
    def link_status(self):
        level, message, values = self.problems.status('linked')
        if self.fd is None:
            level, message = diagnostics.ERROR, f'no link on {self.values["port"]}'
        elif not self.started and self.waiting_for and level == diagnostics.OK:
            level, message = diagnostics.WARN, f'waiting: {self.waiting_for}'
        info = self.info
        values.update({'port': self.values['port'], 'connected': self.fd is not None,
                       'sessions': self.session, 'reconnects': self.reconnects,
                       'board': 'unknown' if info is None else
                       p.VARIANT_NAMES.get(info.variant, str(info.variant)),
                       'firmware': '' if info is None else
                       f'{info.fw_major}.{info.fw_minor}.{info.fw_patch}',
                       'configured': self.configured, 'frames received': self.decoder.frames,
                       'watchdog recoveries': self.recoveries,
                       'frames lost (sequence gaps)': self.sequence.lost,
                       'frames repeated': self.sequence.repeated})
        values.update({f'frames dropped {reason}': n for reason, n in
                       self.decoder.dropped.items()})
        values.update(self.counters)
        values.update({f'safe commands: {reason}': n for reason, n in self.safe_reasons.items()})
        lat = self.latency.summary()
        values.update({'command latency p50 s': lat['latency_p50_s'],
                       'command latency p99 s': lat['latency_p99_s'],
                       'command latency max s': lat['latency_max_s']})
        if self.last_rx_ns is not None:
            values['state age s'] = (time.monotonic_ns() - self.last_rx_ns) / 1e9
        return level, message, values

    def board_status(self):
        tel = self.telemetry
        if tel is None:
            return diagnostics.WARN, 'no sample yet', {}
        names = p.status_names(tel.status)
        level = diagnostics.ERROR if tel.status & p.ST_FAULTS else diagnostics.OK
        return level, ', '.join(names) or 'disabled', {
            'status': tel.status, 'board time s': self.clockmap.board_us / 1e6,
            'counts': f'{tel.counts0} {tel.counts1}', 'zero offsets': f'{self.homing.zero}',
            'current mA': f'{tel.current_ma0} {tel.current_ma1}', 'supply mV': tel.supply_mv,
            'duty': f'{tel.duty0} {tel.duty1}', 'board rx_bad': tel.rx_bad,
            'homed': self.homing.homed, 'encoder fault': self.encoder.faulted}

    def shutdown(self):
        """Leave the motors off, stop the thread, close the port."""
        self.send_safe('shutdown')
        self.stop.set()
        self.thread.join(timeout=1.0)
        if self.serial is not None:
            self.serial.close()
        if self.frame_log is not None:
            with self.log_lock:
                self.frame_log.close()
                self.frame_log = None
        from rclpy.duration import Duration
        for publisher in (self.pub_js, self.pub_truth, self.pub_energy):
            publisher.wait_for_all_acked(Duration(seconds=5))


def main(args=None):
    """Run the bridge node."""
    raise SystemExit(run(Stm32BridgeNode, args))


if __name__ == '__main__':
    main()
