"""
The live metrics' join against the offline engine (solartrack_engine.live_metrics).

The engine integrates each sample's true state, estimate and energy terms in one loop; the
metrics node gets them on three topics whose messages arrive interleaved in any order, and one
topic's backlog may be seconds behind the others' when the node is busy (issue 7's CI run lost
4428 of 60000 samples that way: the old join dropped samples that were only late). Here the
engine's own full-rate log is cut into the three streams and delivered in hostile orders; the
integrated metrics must equal the engine's bit for bit whenever no message is lost, and a lost
message must drop exactly its sample.
"""

import math

import numpy as np
import pytest
from solartrack_control import layout as cl
from solartrack_engine import engine as E
from solartrack_engine.live_metrics import LiveMetrics
from solartrack_ephemeris import trajectory
from solartrack_sim import actuator as sa
from solartrack_sim import tick as tk

DURATION_S = 8.0
SETTLE_S = 1.0


@pytest.fixture(scope='module')
def recorded():
    """Return the engine's result and the three per-sample streams it logged."""
    scenario = E.Scenario(controller='aadrc', case='disturbed', start_h=12.0,
                          end_h=12.0 + DURATION_S / 3600.0, settle_s=SETTLE_S, log_rate_hz=None)
    assembly = E.assemble(scenario)
    result = E.run(assembly)
    knots = trajectory.table_knots(assembly.table)
    dt_ns = 1_000_000
    truth, energy, estimate = [], [], []
    for row in result.log:
        t_ns = knots.t0_ns + int(row[E.L_STEP]) * dt_ns
        x = row[E.L_X:E.L_X + 4].copy()
        terms = np.empty(tk.N_TERMS)
        tk.energy_terms_kernel(row[E.L_ACT:E.L_ACT + sa.N_OUT].copy(), x, terms)
        truth.append((t_ns, tuple(x)))
        energy.append((t_ns, tuple(terms)))
        estimate.append((t_ns, tuple(row[E.L_CTRL + cl.OUT_X_HAT:E.L_CTRL + cl.OUT_X_HAT + 4])))
    assert len(truth) == DURATION_S * 1000
    return result, knots, truth, energy, estimate


def _live(knots, join='stamp', **kw):
    live = LiveMetrics(0.001, SETTLE_S, join, **kw)
    live.follower.set_knots(knots)
    return live


def _feed(live, events):
    done = []
    add = {0: live.add_truth, 1: live.add_energy, 2: live.add_estimate}
    for stream, t_ns, value in events:
        done.extend(add[stream](t_ns, value))
    return done


def _interleave(streams, order):
    """Deliver the streams in an order of stream indices (each stream in its own order)."""
    position = [0, 0, 0]
    events = []
    for s in order:
        t_ns, value = streams[s][position[s]]
        position[s] += 1
        events.append((s, t_ns, value))
    return events


def _assert_engine(live, result):
    assert np.array_equal(live.acc, result.acc)
    assert live.dropped == 0


def test_in_order_delivery_equals_the_engine(recorded):
    result, knots, *streams = recorded
    order = [s for _ in range(len(streams[0])) for s in (0, 1, 2)]
    live = _live(knots)
    done = _feed(live, _interleave(streams, order))
    assert len(done) == len(streams[0])
    _assert_engine(live, result)


def test_one_topic_seconds_behind_the_others_loses_nothing(recorded):
    """The CI failure: the estimates arrive 6 s (6000 samples) after truth and energy."""
    result, knots, *streams = recorded
    n = len(streams[0])
    lag = 6000
    order = []
    for k in range(n + lag):
        if k < n:
            order += [0, 1]
        if k >= lag:
            order.append(2)
    live = _live(knots)
    _feed(live, _interleave(streams, order))
    _assert_engine(live, result)
    assert live.samples == n


def test_random_interleaving_equals_the_engine(recorded):
    result, knots, *streams = recorded
    rng = np.random.default_rng(7)
    order = np.array([0, 1, 2] * len(streams[0]))
    rng.shuffle(order)
    live = _live(knots)
    _feed(live, _interleave(streams, order.tolist()))
    _assert_engine(live, result)


def test_a_lost_message_drops_exactly_its_sample(recorded):
    """Losing one estimate drops that sample; the others are integrated as the engine does."""
    result, knots, truth, energy, estimate = recorded
    lost = 1500
    events = []
    for k in range(len(truth)):
        events += [(0, *truth[k]), (1, *energy[k])]
        if k != lost:
            events.append((2, *estimate[k]))
    live = _live(knots)
    done = _feed(live, events)
    assert live.dropped == 1
    assert live.samples == len(truth) - 1
    assert truth[lost][0] not in done
    # Reference: the same join with that sample removed from every stream.
    reference = _live(knots)
    _feed(reference, [e for e in events if e[1] != truth[lost][0]])
    assert np.array_equal(live.acc, reference.acc)
    assert not np.array_equal(live.acc, result.acc)


def test_a_lost_message_behind_a_lagging_topic_is_dropped_when_the_topic_passes_it(recorded):
    """The truth of sample 10 is lost while the estimates lag: nothing else is dropped."""
    result, knots, truth, energy, estimate = recorded
    events = [(1, *energy[k]) for k in range(200)]
    events += [(0, *truth[k]) for k in range(200) if k != 10]
    events += [(2, *estimate[k]) for k in range(200)]
    live = _live(knots)
    _feed(live, events)
    assert live.dropped == 1
    assert live.samples == 199


def test_repeated_and_out_of_order_stamps_are_refused_and_counted(recorded):
    result, knots, truth, energy, estimate = recorded
    live = _live(knots)
    for k in range(5):
        live.add_truth(*truth[k])
        live.add_energy(*energy[k])
        live.add_estimate(*estimate[k])
    assert live.samples == 5
    assert live.add_truth(*truth[3]) == []
    assert live.add_energy(*energy[4]) == []
    assert live.out_of_order == 2
    assert live.samples == 5 and live.dropped == 0


def test_latest_join_uses_the_newest_estimate_at_or_before_the_sample(recorded):
    """Realtime join: truth and energy make a sample; the estimate is the latest one."""
    result, knots, truth, energy, estimate = recorded
    live = _live(knots, join='latest')
    for k in range(len(truth)):
        live.add_estimate(*estimate[k])
        live.add_truth(*truth[k])
        live.add_energy(*energy[k])
    # Every estimate came before its sample: the engine's numbers.
    assert np.array_equal(live.acc, result.acc)


def test_a_topic_that_stops_is_bounded_by_max_pending(recorded):
    result, knots, truth, energy, estimate = recorded
    live = _live(knots, max_pending=100)
    for k in range(1000):
        live.add_truth(*truth[k])
        live.add_energy(*energy[k])
    assert len(live.truth) <= 100 and len(live.energy) <= 100
    assert live.dropped == 900


def test_collector_loss_equals_the_engine_with_the_table_the_graph_passes(recorded):
    # solartrack up hands the metrics node engine.scenario_dni_table(scenario): with it, the
    # live collector loss is the engine's bit for bit, and the bags' per-row loss (L_LOSS)
    # ends at the same value.
    result, knots, *streams = recorded
    order = [s for _ in range(len(streams[0])) for s in (0, 1, 2)]
    live = _live(knots, dni_table=E.scenario_dni_table(result.scenario))
    _feed(live, _interleave(streams, order))
    whole, settled = result.dni_loss_wh_m2
    assert 0.0 < settled < whole
    assert live.dni_loss_wh_m2(0) == whole and live.dni_loss_wh_m2(1) == settled
    assert result.log[-1, E.L_LOSS] / 3600.0 == whole
    assert math.isnan(_live(knots).dni_loss_wh_m2(0))     # no table: unknown, not zero
    with pytest.raises(ValueError, match='dni_table'):
        LiveMetrics(0.001, SETTLE_S, 'stamp', dni_table=[0.0, 800.0])
