"""
The supervisor node: decides what the controller follows (docs/operations.md).

``ros2 run solartrack_supervisor supervisor``

Sits between the sun reference and the controller: subscribes the sun's trajectory
(``sun_trajectory_topic``, the sun reference node publishing there), ``/joint_states``,
``/solartrack/controller_state`` (its fault code), ``/solartrack/wind_speed`` and
``/diagnostics`` (the ERROR statuses of ``fault_sources``: the plant, the hardware bridge);
publishes the reference the
controller follows on ``/solartrack/reference_trajectory`` (latched), the active mode on
``/solartrack/supervisor/mode`` (solartrack_msgs/SupervisorMode, latched, one message per
transition) and ``/diagnostics``; serves ``~/set_mode``, ``~/goto`` and ``~/reset``. Each tick
is :func:`solartrack_supervisor.core.step`; each request :func:`~.supervisor.request`.
"""

import math
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from solartrack_bag import CdrError, topics, wire
from solartrack_ephemeris import trajectory
from solartrack_msgs.msg import ControllerState, SupervisorMode, WindSpeed
from solartrack_msgs.srv import Goto, SetMode
from solartrack_node import diagnostics, qos
from solartrack_node.params import build_dataclass, dataclass_params, declare, Param
from solartrack_node.spin import run
from solartrack_supervisor import core as sv
from solartrack_supervisor import shaping, timing
from solartrack_supervisor.nodes import supervisor_messages as sm
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

#: Wind samples may come in bursts (a sensor gateway, a lagging publisher): keep 100.
WIND_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                      reliability=ReliabilityPolicy.RELIABLE)

#: The mode: transient local, the last 10 transitions (a late subscriber gets the recent
#: history, the last message being the current mode; a recorder behind by one message
#: loses none, measured: with depth 1 a bag lost a transition 1.3 s before the next).
MODE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)

NODE_PARAMS = [
    Param('sun_trajectory_topic', '/solartrack/sun_trajectory', 'Where the sun reference '
          'publishes its trajectory.', read_only=True),
    Param('horizon_s', 5.0, 'A bridge trajectory runs this long past its end, time to send '
          'the steady one. [s]', read_only=True, low=1.0, high=600.0),
    Param('fault_sources', ['plant', 'stm32_bridge'], 'Nodes (their /diagnostics hardware_id) '
          'whose ERROR statuses latch FAULT: the plant and the hardware bridge.',
          read_only=True),
    Param('sun_horizon_s', 600.0, 'Back on the sun, the trajectory sent holds this much of '
          "the sun's knots ahead, renewed half-way. [s]", read_only=True, low=60.0,
          high=86400.0),
]


def _level(value):
    """Return a DiagnosticStatus level as an int (rclpy gives a one-byte bytes)."""
    return int.from_bytes(value, 'little') if isinstance(value, bytes) else int(value)


_ERROR = _level(DiagnosticStatus.ERROR)


def _describe(field):
    return f'Supervisor configuration field {field} (docs/operations.md).'


class SupervisorNode(Node):
    """Shell around the supervisor core: inputs, ticks, services, the reference out."""

    #: Callbacks in batches every 10 ms (solartrack_node.spin): two 1 kHz inputs cost one
    #: wake-up per batch instead of one per message (measured: with a wake-up per message
    #: the node's clock fell 0.8 s behind a loaded lockstep graph).
    batch_period_s = 0.0

    def __init__(self):
        super().__init__('supervisor')
        self.defaults = sv.SupervisorConfig()
        self.params = NODE_PARAMS + dataclass_params(self.defaults, 'supervisor', _describe,
                                                     {f.name for f in _fields()})
        self.values = v = declare(self, self.params)
        self.config = build_dataclass(sv.SupervisorConfig, self.defaults, v, 'supervisor')
        self.problems = diagnostics.Problems(self.get_logger())
        self.wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.sun = None            # shaping.SunReference, table time = graph time - t0
        self.sun_msg = None
        self.t0_ns = None
        self.state = None
        self.next_tick_s = None
        self.steady_sent = True
        self.steady_end_s = math.inf
        self.wind = timing.WindQueue()            # samples by stamp, and the one in force
        self.js_wall_ns = None
        # When this node last ran a callback, and its longest pause between two (steady
        # clock): staleness is not judged right after a pause of its own (see inputs()).
        self.pause = timing.PauseWatch(self.config.joint_states_timeout_s)
        self.q_meas = (math.nan, math.nan)
        self.controller_code = 0
        self.device_status = {}                   # status name -> (level, message)
        self.log_lines = []
        self.js_decoder = wire.Decoder('sensor_msgs/msg/JointState', (
            'header.stamp.sec', 'header.stamp.nanosec', 'position'))
        self.js_stamp_ns = 0
        self.state_decoder = wire.Decoder('solartrack_msgs/msg/ControllerState',
                                          ('fault', 'fault_code'))
        self.pub_ref = self.create_publisher(JointTrajectory, topics.REFERENCE_TRAJECTORY,
                                             qos.LATCHED)
        self.pub_mode = self.create_publisher(SupervisorMode, sm.MODE_TOPIC, MODE_QOS)
        self.create_subscription(JointTrajectory, v['sun_trajectory_topic'], self.on_sun,
                                 qos.LATCHED, raw=True)
        # Off the loop's critical path: best effort, so that a paused supervisor never holds
        # the plant's publications (solartrack_node.qos.OBSERVER).
        self.create_subscription(JointState, topics.JOINT_STATES, self.on_joint_states,
                                 qos.OBSERVER, raw=True)
        # The latest state of each batch: a keep-all queue that fell behind would block the
        # controller (measured: it stalled a lockstep graph for 2.9 s). A fault flag of a
        # single tick may pass unseen; one that lasts 10 ms is seen.
        self.create_subscription(ControllerState, topics.CONTROLLER_STATE, self.on_state,
                                 qos.OBSERVER, raw=True)
        self.create_subscription(WindSpeed, sm.WIND_TOPIC, self.on_wind, WIND_QOS)
        self.fault_sources = frozenset(v['fault_sources'])
        self.create_subscription(DiagnosticArray, '/diagnostics', self.on_diagnostics,
                                 qos.DIAGNOSTICS)
        self.create_service(SetMode, '~/set_mode', self.on_set_mode)
        self.create_service(Goto, '~/goto', self.on_goto)
        self.create_service(Trigger, '~/reset', self.on_reset)
        self.create_timer(self.config.tick_s, self.on_tick)
        # Staleness on the steady clock: a stalled lockstep plant stops sim time as well.
        self.watch_period_ns = int(min(0.05, self.config.joint_states_timeout_s / 2.0) * 1e9)
        self.create_timer(self.watch_period_ns / 1e9, self.on_watch, clock=self.wall)
        self.diag = diagnostics.Diagnostics(self)
        self.diag.add('supervisor', self.status)
        self.get_logger().info(f'supervisor: waiting for the sun trajectory on '
                               f'{v["sun_trajectory_topic"]}')

    # ------------------------------------------------------------------ inputs
    def on_sun(self, data):
        """Take the sun's trajectory; start in TRACK on it, passing it through unchanged."""
        try:
            knots = trajectory.knots_from_message(data)
            step_s = knots.step_ns / 1e9
            ratio = step_s / self.config.knot_step_s
            if abs(ratio - round(ratio)) > 1e-9:
                raise ValueError(f'its knot step {step_s!r} s is not a multiple of '
                                 f'knot_step_s={self.config.knot_step_s!r}')
            sun = shaping.SunReference(step_s, knots.positions, knots.velocities,
                                       knots.accelerations)
        except ValueError as error:
            self.problems.report('bad_sun_trajectory', f'sun trajectory refused: {error}',
                                 diagnostics.ERROR)
            return
        first = self.sun is None
        # The message itself too: the steady reference is sliced from its own points.
        msg = deserialize_message(data, JointTrajectory)
        self.sun, self.sun_msg, self.t0_ns = sun, msg, knots.t0_ns
        if first:
            self.state = sv.initial_state(self.config, self.t_s())
            self.pub_ref.publish(msg)
            # Before the lockstep plant's first /clock the node clock reads 0.
            t = self.t_s() if self.get_clock().now().nanoseconds > 0 else 0.0
            self.publish_mode(sv.Transition(t, sv.TRACK, sv.TRACK, 'start'))
            self.get_logger().info('TRACK: passing the sun reference through')

    def alive(self):
        """
        Note that this node runs a callback now; return whether it had paused before it.

        After a pause of its own callbacks, staleness of /joint_states is not judged until a
        sample was taken again (solartrack_supervisor.timing.PauseWatch says why and how long).
        """
        holding, paused_s = self.pause.alive(time.monotonic_ns())
        if paused_s is not None:
            self.problems.report('own_pause', f'this node ran no callback for {paused_s:.3f} '
                                 's: /joint_states staleness judged once one is taken')
        return holding

    def on_joint_states(self, data):
        """Keep the measured pose and when it came (plant or bridge health)."""
        self.alive()
        self.js_wall_ns = time.monotonic_ns()
        self.pause.sample_taken()                # staleness can be judged again
        try:
            sec, nsec, position = self.js_decoder.decode(data)
            self.q_meas = (position[0], position[1])
            self.js_stamp_ns = max(self.js_stamp_ns, sec * 1_000_000_000 + nsec)
        except (CdrError, IndexError):
            self.q_meas = (math.nan, math.nan)

    def on_state(self, data):
        """Keep the controller's fault code; a fault acts at once, not at the next tick."""
        self.alive()
        try:
            fault, code = self.state_decoder.decode(data)
        except CdrError:
            return
        # A controller that sets the flag without a code (none does) counts as its kernel's.
        self.controller_code = int(code) if code or not fault else ControllerState.FAULT_KERNEL
        if fault and self.state is not None and self.state.mode != sv.FAULT:
            self.on_watch()

    def on_diagnostics(self, msg):
        """Keep the plant's and the bridge's statuses; an ERROR acts at once."""
        error = False
        for status in msg.status:
            if status.hardware_id not in self.fault_sources:
                continue
            level = _level(status.level)
            self.device_status[status.name] = (level, status.message)
            error = error or level == _ERROR
        if error and self.state is not None and self.state.mode != sv.FAULT:
            self.on_watch()

    def device_faults(self):
        """Return the ERROR statuses of the fault sources, one text each."""
        return tuple(f'{name}: {message}' for name, (level, message)
                     in sorted(self.device_status.items()) if level == _ERROR)

    def on_wind(self, msg):
        """Queue a wind sample; a tick uses the newest one stamped at or before it."""
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        if not self.wind.push(msg.speed_m_s, stamp):
            self.problems.report('wind_out_of_order', 'wind sample older than the last: '
                                 'dropped')

    def t_s(self):
        """
        Return the table time of now: the node clock, or the newest measurement if later. [s].

        In lockstep /clock comes every 10 ms of sim time and may be taken late; the newest
        /joint_states stamp is the graph's time, so a bridge starts lead_s after it.
        """
        now = max(self.get_clock().now().nanoseconds, self.js_stamp_ns)
        return (now - self.t0_ns) / 1e9

    def inputs(self, t_s, tick=False):
        """
        Assemble the core's inputs at a table time.

        Only a tick takes the wind samples that are due (by their stamps): a sim clock that
        jumped makes the catch-up ticks see each its own sample, not the newest.
        """
        t_ns = self.t0_ns + round(t_s * 1e9)
        speed, stamp = self.wind.take_due(t_ns) if tick else self.wind.current
        wind_age = math.nan if stamp is None else t_s - (stamp - self.t0_ns) / 1e9
        js_age = (math.nan if self.js_wall_ns is None or self.alive()
                  else (time.monotonic_ns() - self.js_wall_ns) / 1e9)
        return sv.Inputs(t_s, speed, wind_age, js_age, self.q_meas, self.controller_code,
                         self.sun, self.device_faults(), self.t_s())

    # ------------------------------------------------------------------ ticks
    def on_tick(self):
        """Step the core for every tick that is due (a sim clock may jump several)."""
        if self.alive() or self.state is None:
            # After a pause of its own the graph's time is not known until a /joint_states
            # was taken: the ticks due are stepped then.
            return
        t = self.t_s()
        dt = self.config.tick_s
        due, self.next_tick_s = timing.ticks_due(self.next_tick_s, t, dt)
        for t_tick in due:
            self.state, out = sv.step(self.config, self.state, self.inputs(t_tick, tick=True),
                                      dt)
            self.after(out)
        self.send_steady(t)

    def on_watch(self):
        """Check the faults between ticks (steady clock): stale /joint_states, controller."""
        if self.state is None or self.state.mode == sv.FAULT:
            return
        self.state, out = sv.watch(self.config, self.state, self.inputs(self.t_s()))
        self.after(out)

    def after(self, out):
        """Publish what a core call changed: the reference, the mode, a log line."""
        if not out.plan_changed:
            return
        t = out.transitions[-1].t_s
        self.publish_reference(t)
        for change in out.transitions:
            self.publish_mode(change)

    def publish_reference(self, t_s):
        """Publish the plan from just before now to past its last bridge."""
        cfg = self.config
        plan = self.state.plan
        if plan.tail.kind == 'none':
            msg = sm.expired_trajectory(self.t0_ns, t_s, self.q_meas)
        else:
            t_from = shaping.lattice_floor(t_s - 1.0, cfg.knot_step_s)
            # Out of FAULT the plan starts where its hold at the measured pose does.
            for segment in plan.segments:
                if segment.kind == 'none' and segment.t1_s > t_from:
                    t_from = segment.t1_s
            t_to = shaping.lattice_ceil(max(plan.settled_s, t_s) + self.values['horizon_s'],
                                        cfg.knot_step_s)
            try:
                knots = shaping.knots(plan, t_from, t_to, cfg.knot_step_s, self.sun)
            except ValueError as error:
                # A bug or a sun window that ended: no reference is the safe answer.
                self.problems.report('no_reference', f'no reference to publish: {error}',
                                     diagnostics.ERROR)
                msg = sm.expired_trajectory(self.t0_ns, t_s, self.q_meas)
            else:
                msg = sm.trajectory_message(self.t0_ns, t_from, cfg.knot_step_s, *knots)
        self.pub_ref.publish(msg)
        self.steady_sent = plan.tail.kind == 'none'

    def send_steady(self, t_s):
        """
        After the last bridge, send the steady trajectory: the sun's knots, or a hold.

        On the sun: a slice of the sun's own knots from before now to ``sun_horizon_s``
        ahead, renewed half-way (a whole day's 4321 knots would pause the controller while
        it takes them).
        """
        plan = self.state.plan
        if not timing.steady_due(self.steady_sent, plan.tail.kind, t_s, self.steady_end_s,
                                 self.values['sun_horizon_s'], plan.settled_s):
            return
        if plan.tail.kind == 'sun':
            first, end, self.steady_end_s = timing.sun_slice(
                t_s, self.sun.step_s, len(self.sun_msg.points) - 1, self.values['sun_horizon_s'])
            self.pub_ref.publish(sm.slice_trajectory(self.sun_msg, first, end))
        else:
            t_from = shaping.lattice_floor(t_s - 1.0, self.config.knot_step_s)
            self.pub_ref.publish(sm.hold_trajectory(self.t0_ns, t_from, plan.tail.coeffs))
            self.steady_end_s = math.inf
        self.steady_sent = True

    def publish_mode(self, change):
        """Publish and log one transition."""
        text = (f'{sv.MODE_NAMES[change.previous]} -> {sv.MODE_NAMES[change.mode]} at '
                f't = {change.t_s:.3f} s: {change.cause}')
        if change.mode == sv.FAULT:
            self.get_logger().error(text)
        else:
            self.get_logger().info(text)
        self.log_lines = (self.log_lines + [text])[-5:]
        self.pub_mode.publish(sm.mode_message(self.t0_ns, change, self.state, self.sun,
                                              self.config))

    # ------------------------------------------------------------------ services
    def answer(self, what):
        """Run one operator request through the core; return its Reply."""
        if self.state is None:
            return sv.Reply(False, 'refused: no sun trajectory yet')
        if self.get_clock().now().nanoseconds <= 0 and self.js_stamp_ns <= 0:
            # Sim time before the plant's first /clock is 0: a plan made now would be stamped
            # 50 years before the window (issue 18: an early STOW killed the graph).
            reply = sv.Reply(False, "refused: the graph's time has not started (no /clock and "
                             'no joint states yet); try again once the plant steps')
            self.get_logger().info(f'request {what!r}: {reply.message}')
            return reply
        if self.alive():
            reply = sv.Reply(False, 'refused: the supervisor is catching up after a pause of '
                             "its own (the graph's time not known yet); try again")
            self.get_logger().info(f'request {what!r}: {reply.message}')
            return reply
        self.state, reply, out = sv.request(self.config, self.state, what,
                                            self.inputs(self.t_s()))
        self.after(out)
        self.get_logger().info(f'request {what!r}: {reply.message}')
        return reply

    def on_set_mode(self, request, response):
        """Serve ~/set_mode."""
        reply = self.answer(('set_mode', request.mode.strip().upper()))
        response.accepted, response.message = reply.accepted, reply.message
        response.mode = sv.MODE_NAMES[self.state.mode] if self.state else ''
        return response

    def on_goto(self, request, response):
        """Serve ~/goto (a pose, or a jog)."""
        if request.jog:
            what = ('jog', tuple(float(r) for r in request.rate_rad_s), request.duration_s)
        else:
            what = ('goto', request.azimuth_rad, request.elevation_rad,
                    request.absolute_azimuth)
        reply = self.answer(what)
        response.accepted, response.message = reply.accepted, reply.message
        response.arrival_s = (reply.arrival_s + self.t0_ns / 1e9
                              if reply.accepted and self.t0_ns else math.nan)
        return response

    def on_reset(self, request, response):
        """Serve ~/reset."""
        reply = self.answer(('reset',))
        response.success, response.message = reply.accepted, reply.message
        return response

    # ------------------------------------------------------------------ diagnostics
    def status(self):
        """Diagnostics: mode, causes, wind, the last transitions."""
        level, message, values = self.problems.status('ok')
        if self.state is None:
            return diagnostics.WARN, 'waiting for the sun trajectory', values
        s = self.state
        if s.mode == sv.FAULT:
            level, message = diagnostics.ERROR, f'FAULT: {s.fault_cause}'
        elif not self.problems.active:
            message = f'{sv.MODE_NAMES[s.mode]}: {s.last_cause}'
        values.update({'mode': sv.MODE_NAMES[s.mode], 'transitions': s.transitions,
                       'wind gust m/s': s.gust_m_s, 'wind mean m/s': s.mean_m_s,
                       'wind stowed': s.wind_stowed, 'fault': s.fault_cause or 'none',
                       'longest pause of its own callbacks s': self.pause.longest_pause_s})
        for i, line in enumerate(self.log_lines):
            values[f'transition {i}'] = line
        return level, message, values


def _fields():
    import dataclasses
    return dataclasses.fields(sv.SupervisorConfig)


def main(args=None):
    """Run the supervisor node."""
    raise SystemExit(run(SupervisorNode, args))


if __name__ == '__main__':
    main()
