"""
Messages of the supervisor node: trajectories of knots and the mode, built from the core's.

Times: the core works in table time t_s of the sun reference (seconds since its first knot,
graph time ``t0_ns``); a trajectory's stamp is the graph time of its first knot.
"""

import math

from builtin_interfaces.msg import Duration as DurationMsg
from solartrack_bag import topics
from solartrack_ephemeris import trajectory as reference
from solartrack_msgs.msg import SupervisorMode
from solartrack_supervisor import core as sv
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

MODE_TOPIC = topics.SUPERVISOR_MODE
WIND_TOPIC = topics.WIND_SPEED


def _stamp(t_ns):
    sec, nsec = divmod(int(t_ns), 1_000_000_000)
    return sec, nsec


def trajectory_message(t0_ns, t_from_s, step_s, positions, velocities, accelerations):
    """Return a JointTrajectory of knots every step_s from table time t_from_s."""
    msg = JointTrajectory()
    msg.header.stamp.sec, msg.header.stamp.nanosec = _stamp(t0_ns + round(t_from_s * 1e9))
    msg.header.frame_id = 'mount'
    msg.joint_names = list(reference.JOINT_NAMES)
    step_ns = int(round(step_s * 1e9))
    points = []
    for i in range(len(positions)):
        sec, nsec = _stamp(i * step_ns)
        points.append(JointTrajectoryPoint(
            positions=[float(v) for v in positions[i]],
            velocities=[float(v) for v in velocities[i]],
            accelerations=[float(v) for v in accelerations[i]],
            time_from_start=DurationMsg(sec=sec, nanosec=nsec)))
    msg.points = points
    return msg


def expired_trajectory(t0_ns, t_s, q_rad):
    """
    Return a trajectory that ended a second before t_s: the controller's safe command.

    The controller treats every stamp after a trajectory's last knot as an expired
    reference and sends its safe command (docs/graph.md, "Bad input"); ending it a second
    early makes measurements already in flight expired too.
    """
    q = [0.0 if not math.isfinite(v) else float(v) for v in q_rad]
    zero = [[0.0, 0.0], [0.0, 0.0]]
    return trajectory_message(t0_ns, t_s - 2.0, 1.0, [q, q], zero, zero)


def hold_trajectory(t0_ns, t_from_s, q_rad, span_s=7 * 86400.0):
    """
    Return a constant trajectory at a pose from t_from_s for span_s: two knots.

    A constant is its own quintic piece on any grid, so two knots carry it exactly (a long
    trajectory costs every subscriber time: measured, 1441 knots paused a loaded lockstep
    graph for about a second).
    """
    q = [float(v) for v in q_rad]
    zero = [[0.0, 0.0], [0.0, 0.0]]
    return trajectory_message(t0_ns, t_from_s, span_s, [q, q], zero, zero)


def slice_trajectory(msg, first, last):
    """Return the knots first..last (inclusive) of a trajectory as a trajectory of its own."""
    points = msg.points[first:last + 1]
    base = points[0].time_from_start.sec * 1_000_000_000 + points[0].time_from_start.nanosec
    out = JointTrajectory()
    out.header.stamp.sec, out.header.stamp.nanosec = _stamp(
        msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec + base)
    out.header.frame_id = msg.header.frame_id
    out.joint_names = list(msg.joint_names)
    rebased = []
    for p in points:
        t = p.time_from_start.sec * 1_000_000_000 + p.time_from_start.nanosec - base
        sec, nsec = _stamp(t)
        rebased.append(JointTrajectoryPoint(
            positions=p.positions, velocities=p.velocities, accelerations=p.accelerations,
            time_from_start=DurationMsg(sec=sec, nanosec=nsec)))
    out.points = rebased
    return out


def mode_message(t0_ns, change, state, sun, config):
    """Return the SupervisorMode message of one transition."""
    msg = SupervisorMode()
    msg.header.stamp.sec, msg.header.stamp.nanosec = _stamp(t0_ns + round(change.t_s * 1e9))
    msg.header.frame_id = 'mount'
    msg.mode = change.mode
    msg.mode_name = sv.MODE_NAMES[change.mode]
    msg.previous_mode = change.previous
    msg.cause = change.cause
    sun_state = None if sun is None else sun.state(change.t_s)
    msg.stow_causes = list(sv.stow_causes(config, state, sun_state))
    msg.fault_cause = state.fault_cause
    msg.wind_gust_m_s = float(state.gust_m_s)
    msg.wind_mean_m_s = float(state.mean_m_s)
    settled = state.plan.settled_s
    msg.bridge_end_s = ((t0_ns / 1e9 + settled) if math.isfinite(settled)
                        and state.plan.tail.kind != 'none' else 0.0)
    msg.transitions = state.transitions
    return msg
