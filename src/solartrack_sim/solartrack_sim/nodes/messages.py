"""
Serialized messages of the plant node: command in; measurement, truth, energy and clock out.

Pure conversion between CDR bytes and the plant's numbers (solartrack_bag.wire), so the 1 kHz
path builds no rclpy message objects (docs/graph.md, "Serialization").
"""

from solartrack_bag import wire

JOINT_NAMES = ('azimuth_joint', 'elevation_joint')


class CommandReader:
    """Decode ``std_msgs/Float64MultiArray`` into its values."""

    def __init__(self):
        self.decoder = wire.Decoder('std_msgs/msg/Float64MultiArray', ('data',))

    def read(self, data):
        """Return the tuple of values (raises CdrError on a malformed message)."""
        return self.decoder.decode(data)[0]


class JointStateWriter:
    """``sensor_msgs/JointState`` of both joints: position, optional velocity, effort."""

    def __init__(self, with_velocity):
        value = {'name': list(JOINT_NAMES), 'position': [0.0, 0.0], 'effort': [0.0, 0.0]}
        if with_velocity:
            value['velocity'] = [0.0, 0.0]
        self.template = wire.Template('sensor_msgs/msg/JointState', value)
        self._stamp = self.template.stamp_writer()
        self._position = self.template.writer('position')
        self._velocity = self.template.writer('velocity')
        self._effort = self.template.writer('effort')

    def encode(self, t_ns, q1, q2, e1, e2, v1=0.0, v2=0.0):
        """Return the serialized message. [ns, rad, N m, rad/s]."""
        self._stamp(t_ns)
        self._position(q1, q2)
        self._velocity(v1, v2)
        self._effort(e1, e2)
        return self.template.payload()


class EnergyWriter:
    """``solartrack_msgs/Energy`` from the energy terms and their integrals."""

    def __init__(self):
        t = self.template = wire.Template('solartrack_msgs/msg/Energy')
        self._stamp = t.stamp_writer()
        self._fields = [t.writer(name) for name in (
            'effort_squared_nm2', 'mechanical_power_w', 'electrical_power_w',
            'control_effort_nm2_s', 'mechanical_energy_j', 'electrical_energy_j')]

    def encode(self, t_ns, terms, integrals):
        """Return the serialized message (terms, integrals: 6 values each, as tick writes them)."""
        self._stamp(t_ns)
        f = self._fields
        f[0](terms[0], terms[1])
        f[1](terms[2], terms[3])
        f[2](terms[4], terms[5])
        f[3](integrals[0], integrals[1])
        f[4](integrals[2], integrals[3])
        f[5](integrals[4], integrals[5])
        return self.template.payload()


class ClockWriter:
    """``rosgraph_msgs/Clock``."""

    def __init__(self):
        self.template = wire.Template('rosgraph_msgs/msg/Clock')
        self._stamp = self.template.stamp_writer('clock')

    def encode(self, t_ns):
        """Return the serialized clock message. [ns]."""
        self._stamp(t_ns)
        return self.template.payload()
