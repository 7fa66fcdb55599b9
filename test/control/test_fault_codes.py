"""
The controller's fault codes: the loop's problems against the message's FAULT_* constants.

The constants are read from the generated solartrack_msgs class (rosidl's reading of
ControllerState.msg), not from our own table; each problem is produced by a real tick of
the ControlLoop the node runs.
"""

import math

from solartrack_control import loop
from solartrack_control.adaptive import AadrcConfig
from solartrack_control.loop import ControlLoop
from solartrack_ephemeris import trajectory
from solartrack_msgs.msg import ControllerState


def test_codes_are_the_message_constants():
    m = ControllerState
    assert loop.FAULT_NONE == m.FAULT_NONE and loop.FAULT_KERNEL == m.FAULT_KERNEL
    expected = {loop.NAN_MEASUREMENT: m.FAULT_NAN_MEASUREMENT,
                loop.OUT_OF_RANGE: m.FAULT_OUT_OF_RANGE,
                loop.STALE_MEASUREMENT: m.FAULT_STALE_MEASUREMENT,
                loop.NO_MEASUREMENT: m.FAULT_NO_MEASUREMENT,
                loop.MALFORMED_MEASUREMENT: m.FAULT_MALFORMED_MEASUREMENT,
                loop.BAD_JOINT_NAMES: m.FAULT_MALFORMED_MEASUREMENT,
                loop.NO_REFERENCE: m.FAULT_NO_REFERENCE,
                loop.REFERENCE_EXPIRED: m.FAULT_REFERENCE_EXPIRED}
    assert loop.FAULT_CODES == expected
    assert loop.fault_code(None, False) == m.FAULT_NONE
    assert loop.fault_code(None, True) == m.FAULT_KERNEL
    # Every code a field's uint8 can hold, and no two constants share a value.
    values = [getattr(m, n) for n in dir(m) if n.startswith('FAULT_')]
    assert len(values) == len(set(values)) == 9 and max(values) < 256


def test_each_problem_of_a_tick_has_its_code():
    config = AadrcConfig()
    cl = ControlLoop(config, stale_after_ns=10_000_000)
    t_ns = 10 ** 9
    assert loop.fault_code(cl.step(t_ns, 1.0, 0.5, config.dt_s, t_ns), True) \
        == ControllerState.FAULT_NO_REFERENCE
    hold = [[1.0, 0.5], [1.0, 0.5]]
    rest = [[0.0, 0.0], [0.0, 0.0]]
    cl.follower.set_knots(trajectory.Knots(0, 10 ** 10, hold, rest, rest))
    cases = [((1.0, 0.5, t_ns), ControllerState.FAULT_NONE),
             ((math.nan, 0.5, t_ns), ControllerState.FAULT_NAN_MEASUREMENT),
             ((1.0, 4.0, t_ns), ControllerState.FAULT_OUT_OF_RANGE),
             ((1.0, 0.5, t_ns + 20_000_000), ControllerState.FAULT_STALE_MEASUREMENT),
             ((1.0, 0.5, 11 * 10 ** 9), ControllerState.FAULT_REFERENCE_EXPIRED)]
    for (q1, q2, now), code in cases:
        stamp = now if code != ControllerState.FAULT_STALE_MEASUREMENT else t_ns
        problem = cl.step(stamp, q1, q2, config.dt_s, now)
        fault = cl.out[loop.layout.OUT_FAULT] > 0.5
        assert loop.fault_code(problem, fault) == code, (q1, q2, problem)
        assert fault == (code != ControllerState.FAULT_NONE)
