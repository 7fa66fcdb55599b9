"""
The sun reference node: where the sun is, and the joint trajectory the controller follows.

``ros2 run solartrack_ephemeris sun_reference --ros-args -p algorithm:=cooper``

Builds the reference table of a window once (Cooper's formulas as the paper, or NREL SPA;
solartrack_ephemeris.table), then publishes

- ``/solartrack/reference_trajectory`` (trajectory_msgs/JointTrajectory, latched): the
  table's quintic Hermite knots (q*, q*', q*'' every grid step), from which the controller
  rebuilds the identical pieces (solartrack_ephemeris.trajectory, docs/graph.md "Reference");
- ``/solartrack/sun_reference`` (solartrack_msgs/SunReference) at ``publish_rate_hz``: the
  sun's direction and q* at the node clock's time, for people and bags;
- ``/diagnostics``.

``scenario:=paper`` is the paper's day 93 at 19.12 N, 99.12 W with the window in local solar
time (``start_solar_h``, ``end_solar_h``); ``scenario:=site`` any site and UTC window.
``time_base:=table`` puts the window at its own UTC instants on the graph's clock (a lockstep
plant starts its clock there); ``time_base:=now`` replays the window from the node's start
(plus ``start_delay_s``) in real time.
"""

import math

from builtin_interfaces.msg import Duration as DurationMsg
import numpy as np
from rclpy.node import Node
from solartrack_bag import topics
from solartrack_ephemeris import layout as lo
from solartrack_ephemeris import trajectory
from solartrack_ephemeris.kernel import reference_eval_kernel, sun_eval_kernel
from solartrack_ephemeris.paper import paper_reference_table, paper_table_end_h
from solartrack_ephemeris.table import build_reference_table, ReferenceConfig
from solartrack_ephemeris.timeutil import format_utc, parse_instant_ns
from solartrack_msgs.msg import SunReference
from solartrack_node import diagnostics, qos
from solartrack_node.params import declare, Param
from solartrack_node.spin import run
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

PARAMS = [
    Param('scenario', 'paper', "paper: the paper's day and site; site: the parameters below.",
          read_only=True, choices=('paper', 'site')),
    Param('algorithm', 'cooper', 'Sun position: Cooper (the paper) or NREL SPA.',
          read_only=True, choices=('cooper', 'spa')),
    Param('night', 'follow', 'Below the horizon: follow the formula (the paper) or stow.',
          read_only=True, choices=('follow', 'stow')),
    Param('stow_azimuth_rad', ReferenceConfig.stow_azimuth_rad, 'The stow azimuth (a joint '
          'angle): the first day starts on the azimuth branch nearest it, so q1* starts within '
          'half a turn of it (and night:=stow stows there). With a supervisor: its stow '
          'azimuth, the middle of its cable wrap (docs/operations.md). [rad]', read_only=True,
          low=-4.0 * math.pi, high=4.0 * math.pi),
    Param('start_solar_h', 8.0, 'paper: window start, local solar time on day 93. [h]',
          read_only=True, low=0.0, high=23.999),
    Param('end_solar_h', 20.0, 'paper: window end, local solar time (may pass 24). [h]',
          read_only=True, low=0.0, high=48.0),
    Param('latitude_deg', 19.12, 'site: latitude, north positive. [deg]', read_only=True,
          low=-90.0, high=90.0),
    Param('longitude_deg', -99.12, 'site: longitude, east positive. [deg]', read_only=True,
          low=-180.0, high=180.0),
    Param('elevation_m', 0.0, 'site: height above sea level. [m]', read_only=True,
          low=-500.0, high=1e4),
    Param('start_utc', 'now', "site: window start, ISO 8601 with offset, or 'now'.",
          read_only=True),
    Param('duration_s', 43200.0, 'site: window length. [s]', read_only=True, low=60.0,
          high=7 * 86400.0),
    Param('time_base', 'table', 'table: the window at its own UTC time; now: replayed from '
          'the start of the node.', read_only=True, choices=('table', 'now')),
    Param('start_delay_s', 0.0, 'time_base now: the window starts this long after the node. '
          '[s]', read_only=True, low=0.0, high=3600.0),
    Param('trajectory_topic', topics.REFERENCE_TRAJECTORY, 'Topic of the trajectory: the '
          "controller's, or the supervisor's input when one sits between them "
          '(docs/operations.md).', read_only=True),
    Param('publish_rate_hz', 10.0, 'Rate of /solartrack/sun_reference. [Hz]', read_only=True,
          low=0.01, high=1000.0),
]


class SunReferenceNode(Node):
    """Shell around the reference table: build once, publish knots, sample the sun."""

    def __init__(self):
        super().__init__('sun_reference')
        self.values = v = declare(self, PARAMS)
        self.table = self.build_table(v)
        if v['time_base'] == 'table':
            self.t0_ns = self.table.t0_ns
        else:
            self.t0_ns = self.get_clock().now().nanoseconds + int(v['start_delay_s'] * 1e9)
        self.knots = trajectory.table_knots(self.table, self.t0_ns)
        self.pub_traj = self.create_publisher(JointTrajectory, v['trajectory_topic'],
                                              qos.LATCHED)
        self.pub_sun = self.create_publisher(SunReference, topics.SUN_REFERENCE, qos.STATUS)
        self.pub_traj.publish(self.trajectory_message())
        self.ref = [0.0] * lo.N_OUT
        self.sun = [0.0] * lo.N_SUN_OUT
        self.last_status = None
        self.create_timer(1.0 / v['publish_rate_hz'], self.publish_sun)
        self.diag = diagnostics.Diagnostics(self)
        self.diag.add('reference', self.status)
        self.get_logger().info(
            f'{v["algorithm"]} reference, {self.table.n_segments + 1} knots every '
            f'{self.table.grid_step_s:g} s from {format_utc(self.t0_ns)} '
            f'({self.table.duration_s:.0f} s)')

    def build_table(self, v):
        """Build the reference table the parameters describe (raises ValueError on bad ones)."""
        if v['scenario'] == 'paper':
            if not v['end_solar_h'] > v['start_solar_h']:
                raise ValueError(f'parameter end_solar_h={v["end_solar_h"]!r}: must be after '
                                 f'start_solar_h={v["start_solar_h"]!r}')
            return paper_reference_table(v['algorithm'], v['night'], v['start_solar_h'],
                                         paper_table_end_h(v['start_solar_h'],
                                                           v['end_solar_h']),
                                         stow_azimuth_rad=v['stow_azimuth_rad'])
        config = ReferenceConfig(latitude_rad=math.radians(v['latitude_deg']),
                                 longitude_rad=math.radians(v['longitude_deg']),
                                 elevation_m=v['elevation_m'], algorithm=v['algorithm'],
                                 night=v['night'], stow_azimuth_rad=v['stow_azimuth_rad'])
        start = (self.get_clock().now().nanoseconds if v['start_utc'] == 'now'
                 else parse_instant_ns(v['start_utc']))
        return build_reference_table(config, start, v['duration_s'])

    def trajectory_message(self):
        """Return the knots as a JointTrajectory (stamp: graph time of the first knot)."""
        k = self.knots
        msg = JointTrajectory()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(k.t0_ns, 1_000_000_000)
        msg.header.frame_id = 'mount'
        msg.joint_names = list(trajectory.JOINT_NAMES)
        points = []
        for i, t in enumerate(k.times_from_start_ns.tolist()):
            sec, nsec = divmod(t, 1_000_000_000)
            points.append(JointTrajectoryPoint(
                positions=k.positions[i].tolist(), velocities=k.velocities[i].tolist(),
                accelerations=k.accelerations[i].tolist(),
                time_from_start=DurationMsg(sec=sec, nanosec=nsec)))
        msg.points = points
        return msg

    def publish_sun(self):
        """Publish where the sun is and q* at the node clock's time."""
        now = self.get_clock().now().nanoseconds
        t_s = trajectory.table_time_s(now, self.t0_ns)
        ref, sun = self.table_outputs(t_s)
        msg = SunReference()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(now, 1_000_000_000)
        msg.algorithm = self.table.config.algorithm_id
        msg.mode = int(ref[lo.OUT_MODE])
        msg.sun_up = bool(ref[lo.OUT_SUN_UP] > 0.5)
        msg.azimuth_rad = sun[lo.SUN_OUT_AZIMUTH]
        msg.elevation_rad = sun[lo.SUN_OUT_ELEVATION]
        msg.q_ref_rad = list(ref[lo.OUT_Q])
        msg.qd_ref_rad_s = list(ref[lo.OUT_QD])
        msg.qdd_ref_rad_s2 = list(ref[lo.OUT_QDD])
        self.pub_sun.publish(msg)

    def table_outputs(self, t_s):
        """Return (reference, sun) kernel outputs at a table time."""
        ref = np.zeros(lo.N_OUT)
        sun = np.zeros(lo.N_SUN_OUT)
        self.last_status = reference_eval_kernel(self.table.params, self.table.coeffs, t_s, ref)
        sun_eval_kernel(self.table.params, self.table.coeffs, t_s, sun)
        return ref, sun

    def status(self):
        """Diagnostics: the window and where the node clock is in it."""
        now = self.get_clock().now().nanoseconds
        t_s = trajectory.table_time_s(now, self.t0_ns)
        level, message = diagnostics.OK, 'inside the window'
        if t_s < 0.0:
            level, message = diagnostics.OK, 'before the window: the start pose is held'
        elif t_s > self.table.duration_s:
            level, message = diagnostics.WARN, 'after the window: the reference has expired'
        return level, message, {
            'algorithm': self.values['algorithm'], 'window start': format_utc(self.t0_ns),
            'window s': self.table.duration_s, 'knots': self.table.n_segments + 1,
            'grid step s': self.table.grid_step_s, 'time in window s': t_s}


def main(args=None):
    """Run the sun reference node."""
    raise SystemExit(run(SunReferenceNode, args))


if __name__ == '__main__':
    main()
