"""
The service preset's targets (issue 17), true error from the engine's ground truth.

- started on the reference (08:00 and 12:00, both paper cases): inside 0.5 deg within 2 s and
  for the rest of the run;
- started 0.05, 0.3 and 1.0 rad off on each axis (both paper cases, 08:00 and 12:00): inside
  0.5 deg within 3 s, overshoot at most 20 % of the initial error, the torque saturated for at
  most the first second;
- the whole day 08:00-20:00 in both cases: settled max no worse than the paper preset's, supply
  energy within +5 % of it; on the test_bed case, settled max at most 0.5 deg (the paper's
  hardware claim).

The paper preset's day figures are those of docs/reproduction.md (its deterministic runs,
reproduced bit for bit since; test_closed_loop_paper.py checks them against the paper).
"""

import math

import pytest
from solartrack_engine import engine, recovery

BAND = math.radians(0.5)
SERVICE = 'aadrc:service'


@pytest.mark.parametrize('case', ['undisturbed', 'disturbed'])
@pytest.mark.parametrize('start_h', [8.0, 12.0])
def test_on_the_reference_inside_the_band_within_two_seconds(case, start_h):
    r = recovery.run(SERVICE, case, start_h, (0.0, 0.0), duration_s=30.0, after_s=2.0)
    assert r.in_band_s <= 2.0
    assert max(r.max_error_after_rad) < BAND


OFFSETS = [(axis, offset) for axis in (0, 1) for offset in (0.05, -0.05, 0.3, -0.3, 1.0, -1.0)]


@pytest.mark.solo      # 48 engine runs: alone, not beside the timing-sensitive graph tests
@pytest.mark.parametrize('case', ['undisturbed', 'disturbed'])
@pytest.mark.parametrize('start_h', [8.0, 12.0])
def test_from_an_offset_inside_the_band_within_three_seconds(case, start_h):
    worst = []
    for axis, offset in OFFSETS:
        o = [0.0, 0.0]
        o[axis] = offset
        r = recovery.run(SERVICE, case, start_h, tuple(o), duration_s=6.0, after_s=3.0)
        label = f'{case} {start_h} axis {axis} offset {offset}'
        assert r.in_band_s <= 3.0, label
        assert max(r.max_error_after_rad) < BAND, label
        assert r.overshoot <= 0.2, label
        assert r.saturated_until_s <= 1.0, label
        # Never further from the reference than the start plus 1 deg (the cold start's sag
        # before the window has the weight: at most 0.37 deg, 0.3 rad below at 08:00).
        assert r.farthest_rad <= abs(offset) + math.radians(1.0), label
        worst.append(r.in_band_s)
    assert max(worst) > 0.3   # the offsets did take the mount out of the band


def test_a_held_state_start_recovers_like_a_bumpless_one():
    held = recovery.run(SERVICE, 'undisturbed', 12.0, (0.0, -0.3), duration_s=6.0,
                        controller_start='reference')
    assert held.in_band_s <= 3.0 and held.overshoot <= 0.2


# docs/reproduction.md, "Encoder": the paper preset (plain aadrc), settled max e1/e2 [deg] and
# supply energy (azimuth + elevation) [Wh].
PAPER_DAY = {'undisturbed': ((0.260, 0.352), 0.7204 + 0.9584),
             'disturbed': ((0.291, 0.384), 0.7203 + 0.9583)}


def _day(case):
    r = engine.run(engine.Scenario(controller=SERVICE, case=case))
    return ([math.degrees(v) for v in r.metrics_settled.error_max_abs_rad],
            float(r.metrics.electrical_energy_j.sum()) / 3600.0)


@pytest.mark.slow
@pytest.mark.solo
def test_whole_day():
    # Three 12 h days (about 60 s of CPU each), on both cores. Solo (after the parallel phase,
    # alone): run beside the graph tests they starved the recorders there of CPU.
    from concurrent.futures import ProcessPoolExecutor

    cases = ('undisturbed', 'disturbed', 'test_bed')
    with ProcessPoolExecutor(2) as pool:
        days = dict(zip(cases, pool.map(_day, cases)))
    print({case: (round(s[0], 4), round(s[1], 4), round(wh, 4)) for case, (s, wh) in
           days.items()})
    settled, _ = days['test_bed']
    assert max(settled) <= 0.5
    for case in ('undisturbed', 'disturbed'):
        settled, supply_wh = days[case]
        bound, paper_wh = PAPER_DAY[case]
        assert settled[0] <= bound[0] and settled[1] <= bound[1], (case, settled)
        assert supply_wh <= 1.05 * paper_wh, (case, supply_wh)
