"""
The supervisor node's judgements of time (solartrack_supervisor.timing), tested directly.

Before, these lived in the node and only graph tests reached them; three fixes of an earlier
round were in exactly this code. Each test here gives the times a loaded machine produced.
"""

import math

import pytest
from solartrack_supervisor import timing

S = 1_000_000_000


def test_a_pause_of_its_own_holds_the_staleness_judgement_until_a_sample():
    watch = timing.PauseWatch(timeout_s=1.0)
    assert watch.alive(0) == (False, None)
    assert watch.alive(S // 2) == (False, None)            # exactly half: not a pause
    holding, pause = watch.alive(S // 2 + 2_500_000_000)  # a 2.5 s pause (CI)
    assert holding and pause == pytest.approx(2.5)
    # Still holding 35 ms later (the queue being worked off), until a sample is taken.
    assert watch.alive(3 * S + 35_000_000) == (True, None)
    watch.sample_taken()
    assert watch.alive(3 * S + 36_000_000) == (False, None)
    assert watch.longest_pause_s == pytest.approx(2.5)


def test_without_a_sample_the_hold_ends_one_timeout_after_the_pause():
    watch = timing.PauseWatch(timeout_s=1.0)
    watch.alive(0)
    watch.alive(2 * S)                                    # a 2 s pause ends at t = 2 s
    t = 2 * S
    while t < 3 * S - 100_000_000:                        # callbacks every 100 ms
        t += 100_000_000
        assert watch.alive(t)[0]
    assert watch.alive(3 * S + 1)[0] is False             # a silent plant is judged now


def test_each_catch_up_tick_takes_its_own_wind_sample():
    wind = timing.WindQueue()
    assert wind.current[1] is None and math.isnan(wind.current[0])
    for k, speed in enumerate((3.0, 9.0, 15.0)):
        assert wind.push(speed, k * S)
    assert not wind.push(1.0, S // 2)                    # older than the last: dropped
    due, following = timing.ticks_due(None, 2.0, 1.0)    # a clock that jumped to 2 s
    assert due == [2.0] and following == 3.0
    assert [wind.take_due(int(t * S))[0] for t in (0.0, 1.0, 2.0)] == [3.0, 9.0, 15.0]
    assert wind.take_due(10 * S) == (15.0, 2 * S)         # none newer: the last stays


def test_ticks_due_on_the_lattice_and_after_a_jump():
    due, nxt = timing.ticks_due(None, 0.25, 0.1)
    assert due == [] and nxt == pytest.approx(0.3)
    due, nxt = timing.ticks_due(nxt, 0.62, 0.1)
    assert due == pytest.approx([0.3, 0.4, 0.5, 0.6]) and nxt == pytest.approx(0.7)
    due, _ = timing.ticks_due(0.7, 0.7 - 1e-10, 0.1)     # within the 1 ns tolerance
    assert due == [0.7]


def test_the_sun_slice_and_its_renewal():
    step, last, horizon = 20.0, 4320, 3600.0
    first, end, until = timing.sun_slice(1000.0, step, last, horizon)
    assert (first, end) == (49, 230) and until == 4600.0
    assert timing.sun_slice(0.5, step, last, horizon)[0] == 0
    first, end, until = timing.sun_slice(86000.0, step, last, horizon)
    assert end == last and until == math.inf and first == 4299
    first, end, _ = timing.sun_slice(86500.0, step, last, horizon)
    assert (first, end) == (last - 1, last)             # never fewer than two knots
    # Sent once settled; renewed on the sun half-way through the slice, a hold never.
    assert not timing.steady_due(False, 'sun', 10.0, math.inf, horizon, settled_s=9.8)
    assert timing.steady_due(False, 'sun', 10.4, math.inf, horizon, settled_s=9.8)
    assert not timing.steady_due(True, 'sun', 2700.0, 4600.0, horizon, settled_s=0.0)
    assert timing.steady_due(True, 'sun', 2801.0, 4600.0, horizon, settled_s=0.0)
    assert not timing.steady_due(True, 'hold', 1e6, math.inf, horizon, settled_s=0.0)
