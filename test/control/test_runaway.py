"""
The run-away of docs/control.md section 5.1, and the paper preset's slow-pole recovery.

Started off the reference with the controller's state on the reference (a state held over a
fault while the mount moved), the paper's configuration ran away to -62 deg: the observer's
convergence transient entered the window fit as a disturbance. The innovation gate of the
adaptive kernel restarts the estimate at the measurement and keeps that sample out of the
window. These runs check the outcome against an independent prediction: the slowest eigenvalue
of the hand linearisation of test_stability.py at the mount's elevation, integrated from the
error at 1 s. The runs are the offline engine on the paper's plant (true error, ground truth).
"""

import math

import numpy as np
import pytest
from solartrack_engine import recovery
import test_stability as ts

START_H = 11.0
AT_S = (1.0, 5.0, 10.0, 20.0)
# The paper preset's own tracking error on the moving reference (its settled maximum, 0.26 /
# 0.35 deg, docs/reproduction.md) bounds what the slow pole does not predict.
FORCED_RAD = math.radians(0.35)


def _slow_pole(axis, q2_rad):
    kp, kd = ts._gains(ts.PAPER)
    if axis == 0:
        m = ts.aadrc_loop(kp, kd, *ts.L_AZ, ts.N_WINDOW, 0.0, ts._d11(q2_rad))
    else:
        m = ts.aadrc_loop(kp, kd, *ts.L_EL, ts.N_WINDOW, ts._gamma(q2_rad), ts.D22)
    return math.log(ts.rho(m)) / ts.H


def _run(case, axis, offset, start):
    o = [0.0, 0.0]
    o[axis] = offset
    return recovery.run('aadrc', case, START_H, tuple(o), duration_s=20.0, at_s=AT_S,
                        controller_start=start)


CASES = ([('undisturbed', axis, offset) for axis in (0, 1)
          for offset in (0.05, -0.05, 0.3, -0.3, 1.0, -1.0)]
         + [('disturbed', axis, -0.3) for axis in (0, 1)])


@pytest.mark.parametrize('case,axis,offset', CASES)
def test_paper_preset_comes_back_along_its_slow_pole(case, axis, offset):
    r = _run(case, axis, offset, 'reference')
    excess_deg = math.degrees(r.farthest_rad - abs(offset))
    if axis == 1 and offset == -1.0:
        # 1 rad below the 11:00 reference the mount is at 9 deg of elevation, where the weight
        # pulls hardest (72 rad/s^2): the cold start's disturbance estimate, zero until the
        # paper's observer (L* = [40, 1400]) has seen the fall, lets it sag 1.5 deg in the
        # first 50 ms. The bumpless start from the measurement sags the same (1.6 deg): the
        # paper's start, not a run-away.
        assert excess_deg < 2.0
    else:
        assert excess_deg < 1.0, f'went {excess_deg:.3f} deg further than its start'
    e1 = r.error_at_rad[1.0][axis]
    assert abs(e1 - offset) < math.radians(1.0)
    q2 = [r.reference_at_rad[t][1] + r.error_at_rad[t][1] for t in (1.0, 20.0)]
    lam = 0.5 * (_slow_pole(axis, q2[0]) + _slow_pole(axis, q2[1]))
    assert -0.025 < lam < -0.01
    for t in AT_S[1:]:
        predicted = e1 * math.exp(lam * (t - 1.0))
        measured = r.error_at_rad[t][axis]
        assert measured == pytest.approx(predicted, abs=0.03 * abs(e1) + FORCED_RAD), t


def test_without_the_gate_the_run_away_comes_back():
    # The decision the test guards: with the gate off the held-state start runs away exactly as
    # docs/control.md 5.1 measured it (-62 deg at 1 s), with it on it creeps back.
    off = recovery.run('aadrc', 'undisturbed', START_H, (0.0, -0.3), duration_s=1.0,
                       at_s=(1.0,), controller_start='reference',
                       controller_fields=(('innovation_reset_rad', (0.0, 0.0)),))
    assert math.degrees(off.error_at_rad[1.0][1]) < -50.0
    on = _run('undisturbed', 1, -0.3, 'reference')
    assert math.degrees(on.error_at_rad[1.0][1]) == pytest.approx(-17.4, abs=0.5)
    assert math.degrees(on.error_at_rad[20.0][1]) == pytest.approx(-12.4, abs=0.6)


def test_bumpless_and_held_starts_agree_after_the_first_second():
    held = _run('undisturbed', 1, 0.3, 'reference')
    bumpless = _run('undisturbed', 1, 0.3, 'measurement')
    for t in AT_S:
        assert held.error_at_rad[t][1] == pytest.approx(bumpless.error_at_rad[t][1],
                                                        abs=math.radians(0.5))
    assert np.isfinite(held.max_error_after_rad).all()
