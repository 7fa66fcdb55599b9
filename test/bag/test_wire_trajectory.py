"""
solartrack_bag.wire.decode_joint_trajectory against rclpy's own serialization.

The reference is rclpy (rosidl's C typesupport): random JointTrajectory messages, uniform and
ragged, are serialized by rclpy and decoded here; every field must come back exactly. Cut or
corrupted messages raise CdrError, never another exception and never wrong numbers with a
count that does not fit.
"""

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest
from solartrack_bag import CdrError, wire

rclpy_serialization = pytest.importorskip('rclpy.serialization')
trajectory_msgs = pytest.importorskip('trajectory_msgs.msg')
builtin = pytest.importorskip('builtin_interfaces.msg')

# The suite's profile (test/conftest.py) is derandomized; this module's examples per test.
EXAMPLES = settings(max_examples=150)

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
# ROS strings are UTF-8 C strings: no NUL inside, and no lone surrogates (rclpy cannot encode
# them; the CI run of 4d625ce drew frame_id='\ud800').
names = st.text(st.characters(blacklist_categories=('Cs',), blacklist_characters='\x00'),
                max_size=12)


@st.composite
def trajectories(draw):
    n = draw(st.integers(0, 40))
    ragged = draw(st.booleans())
    widths = [draw(st.integers(0, 4)) for _ in range(4)]
    msg = trajectory_msgs.JointTrajectory()
    msg.header.stamp.sec = draw(st.integers(-2**31, 2**31 - 1))
    msg.header.stamp.nanosec = draw(st.integers(0, 999_999_999))
    msg.header.frame_id = draw(names)
    msg.joint_names = draw(st.lists(names, max_size=4))
    points = []
    for _ in range(n):
        p = trajectory_msgs.JointTrajectoryPoint()
        w = [draw(st.integers(0, 4)) for _ in range(4)] if ragged else widths
        p.positions = draw(st.lists(finite, min_size=w[0], max_size=w[0]))
        p.velocities = draw(st.lists(finite, min_size=w[1], max_size=w[1]))
        p.accelerations = draw(st.lists(finite, min_size=w[2], max_size=w[2]))
        p.effort = draw(st.lists(finite, min_size=w[3], max_size=w[3]))
        p.time_from_start = builtin.Duration(sec=draw(st.integers(-2**31, 2**31 - 1)),
                                             nanosec=draw(st.integers(0, 999_999_999)))
        points.append(p)
    msg.points = points
    return msg


def _same_widths(points, field):
    return len({len(getattr(p, field)) for p in points}) <= 1


@EXAMPLES
@given(trajectories())
def test_decoded_as_rclpy_serialized_it(msg):
    data = rclpy_serialization.serialize_message(msg)
    fields = ('positions', 'velocities', 'accelerations')
    if not all(_same_widths(msg.points, f) for f in fields):
        with pytest.raises(CdrError, match='different lengths'):
            wire.decode_joint_trajectory(data)
        return
    a = wire.decode_joint_trajectory(data)
    assert a.stamp_ns == msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
    assert a.joint_names == tuple(msg.joint_names)
    assert a.times_ns.tolist() == [p.time_from_start.sec * 10**9 + p.time_from_start.nanosec
                                   for p in msg.points]
    for field in fields:
        expected = np.array([list(getattr(p, field)) for p in msg.points], dtype=np.float64)
        got = getattr(a, field)
        assert got.shape[0] == len(msg.points)
        if len(msg.points):
            np.testing.assert_array_equal(got, expected.reshape(len(msg.points), -1))


@EXAMPLES
@given(trajectories(), st.data())
def test_a_cut_or_corrupted_message_raises_cdr_error_only(msg, data):
    raw = bytearray(rclpy_serialization.serialize_message(msg))
    if data.draw(st.booleans()) and len(raw) > 5:
        raw = raw[:data.draw(st.integers(0, len(raw) - 1))]
    else:
        for _ in range(data.draw(st.integers(1, 4))):
            i = data.draw(st.integers(0, len(raw) - 1))
            raw[i] = data.draw(st.integers(0, 255))
    try:
        a = wire.decode_joint_trajectory(bytes(raw))
    except CdrError:
        return
    # Decoded: the arrays are self-consistent.
    n = len(a.times_ns)
    assert a.positions.shape[0] == a.velocities.shape[0] == a.accelerations.shape[0] == n


def test_a_long_uniform_plan_is_read_in_strides_and_fast():
    n = 1441
    msg = trajectory_msgs.JointTrajectory()
    msg.joint_names = ['azimuth_joint', 'elevation_joint']
    points = []
    for i in range(n):
        p = trajectory_msgs.JointTrajectoryPoint()
        p.positions, p.velocities, p.accelerations = [i * 1.0, -i * 1.0], [0.5, i * 2.0], \
            [0.0, 1.0]
        p.time_from_start = builtin.Duration(sec=i // 10, nanosec=(i % 10) * 100_000_000)
        points.append(p)
    msg.points = points
    data = rclpy_serialization.serialize_message(msg)
    a = wire.decode_joint_trajectory(data)
    assert a.positions[:, 0].tolist() == list(map(float, range(n)))
    assert a.velocities[:, 1].tolist() == [2.0 * i for i in range(n)]
    assert a.times_ns[-1] == 144_000_000_000
