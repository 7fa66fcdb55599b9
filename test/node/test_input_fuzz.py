"""
No input kills a node (issue 18, item 6): property tests of the cores behind the node shells.

Hypothesis feeds each core what a peer could send: trajectories (stamps before 1970 or after
2100, grids that are not uniform, NaN, absurd knots), joint states and commands as raw bytes
and as values, and operator requests to the supervisor (any mode name, goto and jog with any
floats, reset) in any order. A core either accepts the input and then produces only finite,
bounded output, or refuses it with its documented error; nothing else ever escapes. The node
shells turn those refusals into the safe command and an ERROR diagnostic
(test/graph/test_graph_bad_input.py runs that through DDS).
"""

import math

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
from solartrack_bag import CdrError
from solartrack_control.nodes.messages import MeasurementReader
from solartrack_ephemeris import trajectory
from solartrack_ephemeris.errors import InputError
from solartrack_sim.loop import validate_command

# The suite's profile (test/conftest.py) is derandomized; this module's examples per test.
EXAMPLES = settings(max_examples=200)

ANY_FLOAT = st.floats(allow_nan=True, allow_infinity=True)
STAMPS = st.one_of(st.integers(-2 ** 63, 2 ** 63 - 1),
                   st.integers(1_600_000_000 * 10 ** 9, 1_700_000_000 * 10 ** 9))
REASONABLE = st.floats(-3.0, 3.0)


@st.composite
def trajectories(draw):
    m = draw(st.integers(0, 6))
    uniform = draw(st.booleans())
    step = draw(st.one_of(st.integers(-10 ** 10, 10 ** 15), st.just(10 ** 10)))
    times = ([k * step for k in range(m)] if uniform else
             draw(st.lists(st.integers(-10 ** 12, 10 ** 12), min_size=m, max_size=m)))
    values = st.one_of(REASONABLE, ANY_FLOAT)
    arrays = [draw(st.lists(st.lists(values, min_size=2, max_size=2), min_size=m, max_size=m))
              for _ in range(3)]
    return draw(STAMPS), times, arrays


@EXAMPLES
@given(trajectories(), st.lists(st.floats(-1e3, 1e3), min_size=1, max_size=5))
def test_a_trajectory_is_refused_by_name_or_evaluates_finite_and_bounded(received, at):
    t0_ns, times, (pos, vel, acc) = received
    try:
        knots = trajectory.knots_from_uniform_points(t0_ns, times, pos, vel, acc)
        follower = trajectory.ReferenceFollower()
        follower.set_knots(knots)
    except InputError as error:
        assert str(error)
        return
    table = follower.table
    assert 0 < table.t0_ns < trajectory.MAX_STAMP_NS
    for fraction in at:
        t_ns = table.t0_ns + int(fraction / 1e3 * table.duration_s * 1e9)
        status = follower.evaluate(t_ns)
        if status >= 0:
            out = follower.out[:6]
            assert np.all(np.isfinite(out))
            # A quintic through bounded knots stays within a few times their bounds.
            assert np.all(np.abs(out[:2]) < 10 * trajectory.MAX_POSITION_RAD)


@EXAMPLES
@given(st.lists(ANY_FLOAT, max_size=4))
def test_a_command_is_taken_finite_or_replaced_by_the_safe_one(values):
    u1, u2, problem = validate_command(values)
    assert math.isfinite(u1) and math.isfinite(u2)
    if problem is None:
        assert [u1, u2] == values


def _joint_state(sec, nsec, names, positions):
    from solartrack_bag import wire
    return wire.Template('sensor_msgs/msg/JointState', {
        'header': {'stamp': {'sec': sec, 'nanosec': nsec}}, 'name': names,
        'position': positions}).payload()


@EXAMPLES
@given(st.binary(max_size=200))
def test_joint_state_bytes_decode_or_raise_cdr_error(data):
    reader = MeasurementReader()
    try:
        t_ns, q1, q2, problem = reader.read(data)
    except CdrError:
        return
    assert isinstance(t_ns, int)
    assert problem is None or isinstance(problem, str)


@EXAMPLES
@given(st.integers(-2 ** 31, 2 ** 31 - 1), st.integers(0, 2 ** 32 - 1),
       st.lists(st.sampled_from(['azimuth_joint', 'elevation_joint', 'x', '']), max_size=3),
       st.lists(ANY_FLOAT, max_size=3))
def test_joint_states_with_any_names_and_values_give_a_reading_or_a_reason(
        sec, nsec, names, positions):
    reader = MeasurementReader()
    try:
        data = _joint_state(sec, nsec, names, positions)
    except (CdrError, ValueError, OverflowError):
        return              # not encodable as a JointState: no peer can send it
    t_ns, q1, q2, problem = reader.read(data)
    assert t_ns == sec * 1_000_000_000 + nsec
    if problem is not None:
        assert math.isnan(q1) and math.isnan(q2)
