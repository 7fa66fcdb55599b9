"""
solartrack_engine.board_run, the in-process run through the virtual board, against the engine.

The engine is an independent path: its plant kernels without the board, its watchdog, the
frames and the integer duties and currents. The board quantises the command to the link's
units (1e-4 duty, 0.1 mA), so the two agree within what that changes, inside one encoder count
(0.25 deg). benchmarks/bench_board_day.py runs the test_bed case's whole day this way.
"""

import math

import pytest
from solartrack_cli.errors import ScenarioError
from solartrack_engine import board_run, engine
from solartrack_sim.link import protocol as p

COUNT_RAD = 2 * math.pi / 1440


def _scenario(controller, case, seconds=10.0):
    return engine.Scenario(controller=controller, case=case, start_h=12.0,
                           end_h=12.0 + seconds / 3600.0, settle_s=3.0, log_rate_hz=None)


def _agree(board, offline, max_tol_rad, rms_rel, whole=True):
    blocks = [(board.metrics_settled, offline.metrics_settled)]
    if whole:
        blocks.append((board.metrics, offline.metrics))
    for b, e in blocks:
        for axis in range(2):
            assert abs(b.error_max_abs_rad[axis] - e.error_max_abs_rad[axis]) < max_tol_rad
            if rms_rel is not None:
                assert b.error_rms_rad[axis] == pytest.approx(e.error_rms_rad[axis],
                                                              rel=rms_rel, abs=0.02 * COUNT_RAD)
            assert b.electrical_energy_j[axis] == pytest.approx(e.electrical_energy_j[axis],
                                                                rel=0.01)


@pytest.mark.parametrize('controller', ['aadrc:service', 'pid'])
def test_board_run_is_the_engine_within_the_links_quantisation(controller):
    scenario = _scenario(controller, 'test_bed')
    board = board_run.run(scenario)
    offline = engine.run(scenario)
    assert board.periods == 10000 and board.frames_dropped == 0
    assert board.board_status & 0x01, 'the board must be enabled at the end'
    _agree(board, offline, 0.1 * COUNT_RAD, 0.02)


def test_the_paper_preset_feels_the_current_setpoints_quantum(monkeypatch):
    # Behind the board's current loop the setpoint quantum is 0.1 mA, 0.44 mN m at the joint.
    # The paper preset's position stiffness d22 kp is 3.6 mN m/rad, so the quantum moves its
    # RMS error by up to 40 % and its maximum by a third of a count (the service preset's kp
    # of 400 s^-2 does not notice it). Once settled, with
    # the quantum ten times finer the board is the engine again: the difference is the link's.
    scenario = _scenario('aadrc', 'undisturbed')
    offline = engine.run(scenario)
    board = board_run.run(scenario)
    assert board.frames_dropped == 0
    _agree(board, offline, 0.5 * COUNT_RAD, None)
    monkeypatch.setattr(p, 'CURRENT_UNIT_A', 1e-5)
    monkeypatch.setattr(p, 'SETPOINT_FULL', 30000)
    fine = board_run.run(scenario)
    _agree(fine, offline, 0.02 * COUNT_RAD, 0.01, whole=False)


def test_a_start_offset_moves_the_board_as_the_engine():
    scenario = engine.Scenario(controller='aadrc:service', case='test_bed', start_h=12.0,
                               end_h=12.0 + 3.0 / 3600.0, settle_s=2.0, log_rate_hz=None,
                               start_offset_rad=(0.0, -0.05))
    board = board_run.run(scenario)
    offline = engine.run(scenario)
    # The whole window holds the 0.05 rad start: both see it as their largest error.
    assert board.metrics.error_max_abs_rad[1] == pytest.approx(0.05, abs=COUNT_RAD)
    assert abs(board.metrics_settled.error_max_abs_rad[1]
               - offline.metrics_settled.error_max_abs_rad[1]) < 0.1 * COUNT_RAD


def test_an_unknown_drive_is_refused_with_its_name():
    with pytest.raises(ScenarioError, match="drive='pwm'"):
        board_run.run(_scenario('pid', 'test_bed', 1.0), drive='pwm')
