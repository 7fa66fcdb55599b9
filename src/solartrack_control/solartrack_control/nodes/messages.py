"""
Serialized messages of the controller node: measurement in, command and state out.

Pure conversion between CDR bytes and the controller's arrays (solartrack_bag.wire), so the
1 kHz path never builds rclpy message objects (docs/graph.md, "Serialization").
"""

import math

from solartrack_bag import wire
from solartrack_control import layout

JOINT_NAMES = ('azimuth_joint', 'elevation_joint')


class MeasurementReader:
    """Decode ``sensor_msgs/JointState`` into (stamp, q1, q2) by joint name."""

    def __init__(self, joint_names=JOINT_NAMES):
        self.decoder = wire.Decoder('sensor_msgs/msg/JointState', (
            'header.stamp.sec', 'header.stamp.nanosec', 'name', 'position'))
        self.joint_names = tuple(joint_names)
        self._names = None
        self._index = (0, 1)

    def read(self, data):
        """
        Return ``(t_ns, q1, q2, problem)``; problem is None or a one-line reason.

        Raises
        ------
        solartrack_bag.CdrError
            If the message is malformed.

        """
        sec, nsec, names, position = self.decoder.decode(data)
        t_ns = sec * 1_000_000_000 + nsec
        if names != self._names:
            self._names = names
            try:
                self._index = ((0, 1) if not names and len(position) == 2 else
                               tuple(names.index(j) for j in self.joint_names))
            except ValueError:
                self._index = None
        if self._index is None:
            return t_ns, math.nan, math.nan, f'joint names {list(names)} lack {self.joint_names}'
        if len(position) < len(names) or len(position) < 2:
            return t_ns, math.nan, math.nan, f'{len(position)} positions for names {list(names)}'
        return t_ns, position[self._index[0]], position[self._index[1]], None


class CommandWriter:
    """``std_msgs/Float64MultiArray`` of the two torques, as forward_command_controller."""

    def __init__(self):
        self.template = wire.Template('std_msgs/msg/Float64MultiArray', {'data': [0.0, 0.0]})
        self._data = self.template.writer('data')

    def encode(self, u1, u2):
        """Return the serialized command. [N m]."""
        self._data(u1, u2)
        return self.template.payload()


class StateWriter:
    """``solartrack_msgs/ControllerState`` from the controller's output vector."""

    def __init__(self, controller, observer_rows, lambda_cols):
        self.rows = int(observer_rows)
        self.cols = int(lambda_cols)
        t = self.template = wire.Template('solartrack_msgs/msg/ControllerState', {
            'controller': controller, 'observer_gain_rows': self.rows,
            'observer_gain': [0.0] * (2 * self.rows), 'lambda_hat_cols': self.cols,
            'lambda_hat': [0.0] * (2 * self.cols)})
        self._stamp = t.stamp_writer()
        w = t.writer
        self._q_ref, self._q_meas, self._err = w('q_ref_rad'), w('q_meas_rad'), w(
            'tracking_error_rad')
        self._x_hat, self._xi = w('x_hat'), w('disturbance_hat_rad_s2')
        self._gain, self._lam = w('observer_gain'), w('lambda_hat')
        self._cond, self._unsat, self._effort = w('gram_condition_number'), w(
            'effort_unsaturated_nm'), w('effort_nm')
        self._sat, self._fault, self._code = w('saturated'), w('fault'), w('fault_code')
        self._compute, self._period, self._latency = w('compute_time_s'), w(
            'period_error_s'), w('input_latency_s')

    def encode(self, t_ns, q1, q2, ref, out, compute_s, period_error_s, latency_s,
               fault_code=0):
        """
        Return the serialized state of one step (``out``: the layout's output vector).

        ``fault_code`` is the message's FAULT_* of the step (solartrack_control.loop.fault_code).
        """
        self._stamp(t_ns)
        self._q_ref(ref[0], ref[1])
        self._q_meas(q1, q2)
        e = layout.OUT_TRACKING_ERROR
        self._err(out[e], out[e + 1])
        x = layout.OUT_X_HAT
        self._x_hat(out[x], out[x + 1], out[x + 2], out[x + 3])
        self._xi(out[layout.OUT_XI_HAT], out[layout.OUT_XI_HAT + 1])
        g = layout.OUT_OBSERVER_GAIN
        self._gain(*out[g:g + 2 * self.rows])
        lam = layout.OUT_LAMBDA_HAT
        self._lam(*out[lam:lam + 2 * self.cols])
        self._cond(out[layout.OUT_GRAM_COND])
        u = layout.OUT_EFFORT_UNSAT
        self._unsat(out[u], out[u + 1])
        self._effort(out[layout.OUT_EFFORT], out[layout.OUT_EFFORT + 1])
        s = layout.OUT_SATURATED
        self._sat(out[s] > 0.5, out[s + 1] > 0.5)
        self._fault(out[layout.OUT_FAULT] > 0.5)
        self._code(fault_code)
        self._compute(compute_s)
        self._period(period_error_s)
        self._latency(latency_s)
        return self.template.payload()
