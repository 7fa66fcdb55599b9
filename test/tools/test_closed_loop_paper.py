"""
Close the loop on the real pieces: the paper's plant, sun reference, encoder and controllers.

Issue 3's acceptance: each controller tracks the paper's reference (day 93, 19.12 N, 99.12 W,
Cooper) for at least 10 minutes of simulated time in both disturbance cases, the adaptive ADRC
within the paper's reported band of about 0.5 degrees (Section 4.3: "absolute bounds around
0.5 degrees"). Windows at the start of the day, across solar noon (where the gravity gradient
on the elevation axis peaks) and before sunset. The reference band comes from the paper, not
from this code's output.
"""

import math

import pytest
from solartrack_engine import engine as E

PAPER_BAND_RAD = math.radians(0.5)
# The baselines have no band in the paper; they must stay bounded and well under a degree.
BASELINE_BOUND_RAD = math.radians(1.0)
WINDOWS_H = (8.0, 11.9, 17.5)


@pytest.mark.parametrize('case', ['undisturbed', 'disturbed'])
@pytest.mark.parametrize('controller', ['aadrc', 'assc', 'ladrc', 'pid'])
def test_ten_minutes_on_the_paper_reference_stay_in_band(controller, case):
    bound = PAPER_BAND_RAD if controller == 'aadrc' else BASELINE_BOUND_RAD
    for start_h in WINDOWS_H:
        sc = E.Scenario(controller=controller, case=case, start_h=start_h,
                        end_h=start_h + 10.0 / 60.0, warmup_s=300.0)
        result = E.run(sc)
        assert result.faults == 0
        assert result.metrics.duration_s == pytest.approx(600.0)
        worst = result.metrics.error_max_abs_rad
        assert worst.max() < bound, (start_h, [math.degrees(v) for v in worst])
        # Tracking, not standing still: the sun moves about 2.5 deg in ten minutes.
        assert result.metrics.pointing_error_rms_rad < math.radians(0.5)


@pytest.mark.parametrize('case', ['undisturbed', 'disturbed'])
def test_cold_start_of_the_adaptive_adrc_settles_into_the_band(case):
    # Started at rest at 08:00 with no knowledge of gravity: a sag of about a degree, then in
    # the band once settled (the settled metrics leave out the first five minutes).
    sc = E.Scenario(controller='aadrc', case=case, start_h=8.0, end_h=8.0 + 15.0 / 60.0,
                    settle_s=300.0)
    result = E.run(sc)
    assert result.metrics_settled.error_max_abs_rad.max() < PAPER_BAND_RAD
    assert result.metrics_settled.duration_s == pytest.approx(600.0)
    assert result.metrics.error_max_abs_rad[1] > PAPER_BAND_RAD  # the transient is real
