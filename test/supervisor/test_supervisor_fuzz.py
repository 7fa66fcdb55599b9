"""
Operator requests cannot break the supervisor's core (issue 18, item 6): a property test.

Any sequence of set_mode (any name), goto and jog (any floats, NaN and infinities included)
and reset, at increasing times and with any measured pose, gets a Reply with a message, and
the plan that results is finite wherever the core gives a reference (none in FAULT).
"""

import math

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
from solartrack_supervisor import core as sv
from solartrack_supervisor import shaping
from sup_harness import synthetic_sun

# The suite's profile (test/conftest.py) is derandomized; this module's examples per test.
EXAMPLES = settings(max_examples=150)

SUN = synthetic_sun()
CONFIG = sv.SupervisorConfig(tick_s=0.1, night_stow=False)
ANY = st.floats(allow_nan=True, allow_infinity=True)
MODES = st.one_of(st.sampled_from(['TRACK', 'STOW', 'MANUAL', 'HOLD', 'FAULT', 'track', '']),
                  st.text(max_size=8))
REQUESTS = st.one_of(
    st.tuples(st.just('set_mode'), MODES.map(lambda m: m.strip().upper())),
    st.tuples(st.just('goto'), ANY, ANY, st.booleans()),
    st.tuples(st.just('jog'), st.tuples(ANY, ANY), ANY),
    st.tuples(st.just('reset')))


@EXAMPLES
@given(st.lists(st.tuples(REQUESTS, st.floats(0.0, 50.0), st.tuples(ANY, ANY)),
                min_size=1, max_size=6))
def test_any_request_sequence_gets_replies_and_finite_plans(sequence):
    state = sv.initial_state(CONFIG, 10.0)
    t_s = 10.0
    for what, dt_s, q in sequence:
        t_s += dt_s
        inputs = sv.Inputs(t_s=t_s, wind_m_s=2.0, wind_age_s=0.05, joint_states_age_s=0.001,
                           q_meas_rad=q, sun=SUN)
        state, reply, _ = sv.request(CONFIG, state, what, inputs)
        assert isinstance(reply.accepted, bool) and reply.message, (what, reply)
        for later in (0.0, 1.0, 30.0):
            ref = shaping.evaluate(state.plan, t_s + later, SUN)
            if ref is not None:
                assert np.all(np.isfinite(ref)), (what, reply, later, ref)
        if reply.accepted and what[0] == 'goto':
            assert math.isfinite(what[1]) and math.isfinite(what[2]), (what, reply)
