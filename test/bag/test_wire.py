"""
solartrack_bag.wire's Template and Decoder against rclpy and rosbags, for every graph message.

wire encodes and decodes every 1 kHz message of the graph. The references are independent of
it: rclpy (rosidl's C typesupport) serializes each message type the graph uses, and rosbags
(a pure-Python CDR codec) decodes what wire wrote. For each type:

- a Template made from a message encodes to rclpy's bytes, byte for byte (rclpy's alignment
  padding zeroed, as rosbags and wire write it);
- every number leaf a Template writes reads back in rosbags as written, the bytes are what
  rosbags writes for that message, and rclpy reads the same message from them;
- a Decoder reads every leaf of rclpy's bytes as rosbags reads it, and again after a message
  whose sequences have other lengths (a new layout).

test/bag/test_wire_trajectory.py does the same for the trajectory decoder.
"""

import dataclasses
import math

import numpy as np
import pytest
from solartrack_bag import topics, wire

rclpy_serialization = pytest.importorskip('rclpy.serialization')
sensor_msgs = pytest.importorskip('sensor_msgs.msg')
std_msgs = pytest.importorskip('std_msgs.msg')
rosgraph_msgs = pytest.importorskip('rosgraph_msgs.msg')
diagnostic_msgs = pytest.importorskip('diagnostic_msgs.msg')
solartrack_msgs = pytest.importorskip('solartrack_msgs.msg')

STAMP = (1617458400, 123456789)


def _stamped(msg, frame='tracker_base'):
    msg.header.stamp.sec, msg.header.stamp.nanosec = STAMP
    msg.header.frame_id = frame
    return msg


def joint_state(n=2):
    msg = _stamped(sensor_msgs.JointState())
    msg.name = ['azimuth_joint', 'elevation_joint', 'third'][:n]
    msg.position = [1.25, -0.5, 3.0][:n]
    msg.velocity = [7.5e-05, -3.1e-05, 0.0][:n]
    msg.effort = [0.125, -1.96, 2.0][:n]
    return msg


def commands(n=2):
    msg = std_msgs.Float64MultiArray()
    msg.layout.data_offset = 7
    msg.data = [0.75, -1.5, 2.25][:n]
    return msg


def clock():
    msg = rosgraph_msgs.Clock()
    msg.clock.sec, msg.clock.nanosec = STAMP
    return msg


def diagnostics(n=1):
    msg = _stamped(diagnostic_msgs.DiagnosticArray())
    statuses = []
    for i in range(n):
        status = diagnostic_msgs.DiagnosticStatus(level=bytes([1 + i]), name=f'plant: loop{i}',
                                                  message='waiting', hardware_id='sim')
        status.values = [diagnostic_msgs.KeyValue(key='tick', value=str(17 + i))]
        statuses.append(status)
    msg.status = statuses
    return msg


def custom(name):
    import importlib.util
    import os
    path = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), 'graph',
                        'msg_samples.py')
    spec = importlib.util.spec_from_file_location('solartrack_wire_samples', path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.build(getattr(solartrack_msgs, name))


#: Every message type of the graph (solartrack_bag.topics.GRAPH_TYPES, the trajectory aside):
#: a message, and one whose sequences have other lengths where the type has sequences.
CASES = {
    'sensor_msgs/msg/JointState': (lambda: joint_state(2), lambda: joint_state(3)),
    'std_msgs/msg/Float64MultiArray': (lambda: commands(2), lambda: commands(3)),
    'rosgraph_msgs/msg/Clock': (clock, clock),
    'diagnostic_msgs/msg/DiagnosticArray': (lambda: diagnostics(1), lambda: diagnostics(2)),
    **{f'solartrack_msgs/msg/{name}': (lambda name=name: custom(name),) * 2 for name in (
        'SunReference', 'ControllerState', 'Energy', 'TrackingMetrics', 'SupervisorMode',
        'WindSpeed')},
}


def test_every_graph_type_is_a_case():
    graph = set(topics.GRAPH_TYPES.values()) - {'trajectory_msgs/msg/JointTrajectory'}
    assert graph == set(CASES)


@pytest.fixture(scope='module')
def store():
    """Return a rosbags Jazzy type store with solartrack_msgs registered from the .msg files."""
    import os

    from rosbags.typesys import get_types_from_msg, get_typestore, Stores
    typestore = get_typestore(Stores.ROS2_JAZZY)
    directory = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(
        os.path.abspath(__file__)))), 'src', 'solartrack_msgs', 'msg')
    types = {}
    for name in os.listdir(directory):
        with open(os.path.join(directory, name), encoding='utf-8') as f:
            types.update(get_types_from_msg(f.read(), f'solartrack_msgs/msg/{name[:-4]}'))
    typestore.register(types)
    return typestore


def as_value(obj):
    """Return a rosbags message as the nested dicts and lists wire's prototypes take."""
    if dataclasses.is_dataclass(obj):
        # The fields, not the constants (rosbags makes both dataclass fields).
        return {f.name: as_value(getattr(obj, f.name)) for f in dataclasses.fields(obj)
                if not f.name.startswith('__') and not f.name.isupper()}
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (list, tuple)):
        return [as_value(v) for v in obj]
    return obj


def resolve(obj, path):
    """Return the value at a dotted leaf path (through a sequence of messages: a tuple)."""
    head, _, rest = path.partition('.')
    value = getattr(obj, head)
    if rest:
        if isinstance(value, list):
            return tuple(resolve(v, rest) for v in value)
        return resolve(value, rest)
    return value


def same(a, b):
    """Exact equality of leaves (NaN equals NaN, arrays and tuples element by element)."""
    if isinstance(a, np.ndarray):
        a = a.tolist()
    if isinstance(b, np.ndarray):
        b = b.tolist()
    if isinstance(a, (list, tuple)) or isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, float) or isinstance(b, float):
        return (math.isnan(a) and math.isnan(b)) or float(a) == float(b)
    return a == b


def serialize(msg):
    return bytes(rclpy_serialization.serialize_message(msg))


def canonical(store, data, msgtype):
    """
    Return rosbags' encoding of what a message holds: rclpy's bytes, padding zeroed.

    rclpy (Fast CDR) leaves the alignment padding as it finds it in memory (measured: 0x7f
    after JointState's frame_id), so its bytes are compared through rosbags, which writes
    zeros there as wire does.
    """
    return bytes(store.serialize_cdr(store.deserialize_cdr(data, msgtype), msgtype))


@pytest.mark.parametrize('msgtype', sorted(CASES))
def test_a_template_encodes_as_rclpy(store, msgtype):
    for make in CASES[msgtype]:
        data = serialize(make())
        prototype = as_value(store.deserialize_cdr(data, msgtype))
        assert wire.Template(msgtype, prototype).payload() == canonical(store, data, msgtype)


def _random_leaf(rng, kind, count=None):
    def one():
        if kind in ('float64',):
            return float(rng.choice([rng.normal() * 10.0 ** rng.integers(-12, 12), -0.0,
                                     math.inf, 1e308]))
        if kind == 'float32':
            return float(np.float32(rng.normal() * 1e3))
        if kind == 'bool':
            return bool(rng.integers(2))
        bits = {'int8': 8, 'uint8': 8, 'byte': 8, 'char': 8, 'int16': 16, 'uint16': 16,
                'int32': 32, 'uint32': 32, 'int64': 64, 'uint64': 64}[kind]
        if kind.startswith('u') or kind in ('byte', 'char'):
            return int(rng.integers(0, 2 ** bits, dtype=np.uint64)) if bits == 64 else int(
                rng.integers(0, 2 ** bits))
        return int(rng.integers(-2 ** (bits - 1), 2 ** (bits - 1) - 1, dtype=np.int64))
    return one() if count is None else [one() for _ in range(count)]


@pytest.mark.parametrize('msgtype', sorted(CASES))
def test_every_number_a_template_writes_reads_back_in_rosbags(store, msgtype):
    rng = np.random.default_rng(sum(map(ord, msgtype)))
    data = serialize(CASES[msgtype][0]())
    template = wire.Template(msgtype, as_value(store.deserialize_cdr(data, msgtype)))
    numbers = {path: spec for path, spec in template.leaves.items() if spec[0] in 'pa'}
    assert numbers, msgtype
    for _ in range(20):
        written = {}
        for path, spec in numbers.items():
            if spec[0] == 'p':
                written[path] = _random_leaf(rng, spec[2])
                template.writer(path)(written[path])
            else:
                written[path] = _random_leaf(rng, spec[2], spec[3])
                template.writer(path)(*written[path])
        payload = template.payload()
        back = store.deserialize_cdr(payload, msgtype)
        for path, value in written.items():
            got = resolve(back, path)
            if isinstance(got, bytes):
                got = list(got) if isinstance(value, list) else got[0]
            assert same(got, value), (path, got, value)
        # rosbags writes the same bytes, and rclpy reads the same message.
        assert canonical(store, payload, msgtype) == payload
        cls = type(CASES[msgtype][0]())
        again = serialize(rclpy_serialization.deserialize_message(payload, cls))
        assert canonical(store, again, msgtype) == payload


def _decodable(template):
    """Return the leaf paths a Decoder reads: numbers, arrays, strings, sequences of strings."""
    return [path for path, spec in template.leaves.items()
            if spec[0] in 'pas'
            or (spec[0] == 'l' and all(sub[0] == 's' for sub in spec[1]))]


@pytest.mark.parametrize('msgtype', sorted(CASES))
def test_a_decoder_reads_what_rosbags_reads(store, msgtype):
    first = serialize(CASES[msgtype][0]())
    paths = _decodable(wire.Template(msgtype, as_value(store.deserialize_cdr(first, msgtype))))
    decoder = wire.Decoder(msgtype, paths)
    for make in CASES[msgtype] + CASES[msgtype][:1]:
        data = serialize(make())
        reference = store.deserialize_cdr(data, msgtype)
        for path, got in zip(paths, decoder.decode(data)):
            expected = resolve(reference, path)
            if isinstance(expected, bytes):
                expected = expected[0]
            if isinstance(expected, tuple) and expected and isinstance(expected[0], bytes):
                expected = tuple(b[0] for b in expected)
            assert same(got, expected), (msgtype, path, got, expected)
    # Three messages: the layout is learnt once, again for other lengths, and again on the
    # way back; never more.
    assert 1 <= decoder.layouts_computed <= 3
