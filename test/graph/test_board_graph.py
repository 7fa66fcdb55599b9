"""
The controller against the virtual board through the stm32_bridge node (issue 9), in lockstep.

``solartrack up --plant board`` starts ``solartrack board`` on a pty and the bridge in place of
the plant node; the controller, the sun reference and the metrics node are unchanged. The
board's clock steps on each command, so the runs are deterministic.

- the paper's scenario (AADRC, paper plant behind the board's current loop, the bridge's
  default drive): the loop closes over the serial protocol with a clean link (no dropped
  frame, no sequence gap, every period sampled and commanded), and after settling the error
  stays within the paper's 0.5 deg band and within one encoder count of what the offline
  engine (the simulated plant) gives for the same window;
- the test_bed case through the board's voltage-mode driver (``drive:=duty``, no back-EMF
  compensation: the engine's test_bed model of the paper's PWM drive) within one count of the
  engine's settled band for that case, with the PID and with the AADRC's service preset (in the
  paper's band);
- injected faults (corrupted bytes both ways, dropped frames, garbage, a disconnect) are
  detected and counted, the board's watchdog trips while the link is down and the bridge
  re-enables it when the link returns; every frame either side accepted is one the other side
  sent (frame logs);
- a stuck encoder: the mount starts 0.05 rad off the reference in azimuth and the board's
  azimuth count freezes at 0.1 s while the controller slews it; the bridge's back-EMF check
  (the motor's voltage and current say the joint turns, its count stands still) declares an
  encoder fault within its 0.3 s window and the board gets only the safe command from then
  on. (During tracking the joints turn a count a minute: a frozen count is then
  indistinguishable from a still mount, docs/hardware.md section 4.)
"""

import json
import math
import os
import re

import pytest

pytestmark = [pytest.mark.graph]

PAPER_BAND_DEG = 0.5


def _diag(summary, node):
    return {k.split(': ', 1)[1]: v for k, v in summary['nodes'][node]['diagnostics'].items()}


COUNT_DEG = 0.25            # one encoder count


def _engine_settled_deg(controller, case, duration_s, settle_s):
    from solartrack_engine import engine
    result = engine.run(engine.Scenario(controller=controller, case=case, start_h=12.0,
                                        end_h=12.0 + duration_s / 3600.0, settle_s=settle_s,
                                        log_rate_hz=None))
    return [math.degrees(v) for v in result.metrics_settled.error_max_abs_rad]


def _check_clean_link(run, periods):
    s = run.summary
    bridge = _diag(s, 'stm32_bridge')
    with open(os.path.join(run.run_dir, 'board.json')) as f:
        board = json.load(f)
    print(json.dumps({'bridge': bridge, 'board': board}, indent=1))
    assert s['samples'] == periods
    assert sum(int(bridge[f'frames dropped {r}']) for r in
               ('overrun', 'cobs', 'short', 'crc', 'version', 'type', 'length')) == 0
    assert int(bridge['frames lost (sequence gaps)']) == 0
    assert sum(board['rx_dropped'].values()) == 0
    assert board['commands_accepted'] >= periods and board['watchdog_trips'] == 0
    assert board['sim_resets'] == 1


def test_paper_scenario_through_the_board_tracks_in_the_band(run_up):
    run = run_up('--plant', 'board', '--controller', 'aadrc', '--case', 'undisturbed',
                 '--start', '12:00', '--duration', '30', '--settle', '20', record=False)
    assert run.returncode == 0, run.explain()
    _check_clean_link(run, 30000)
    settled = [math.degrees(v) for v in run.summary['settled']['error_max_abs_rad']]
    engine = _engine_settled_deg('aadrc', 'undisturbed', 30.0, 20.0)
    print('settled max error az/el [deg]: board', settled, 'engine', engine)
    assert max(settled) < PAPER_BAND_DEG
    assert all(b <= e + COUNT_DEG for b, e in zip(settled, engine))


def _test_bed_through_the_pwm_drive(run_up, controller, duration_s, settle_s):
    run = run_up('--plant', 'board', '--controller', controller, '--case', 'test_bed',
                 '--start', '12:00', '--duration', str(duration_s), '--settle', str(settle_s),
                 '--param', 'stm32_bridge.drive=duty', record=False)
    assert run.returncode == 0, run.explain()
    _check_clean_link(run, int(duration_s * 1000))
    settled = [math.degrees(v) for v in run.summary['settled']['error_max_abs_rad']]
    engine = _engine_settled_deg(controller, 'test_bed', float(duration_s), float(settle_s))
    print('settled max error az/el [deg]: board', settled, 'engine', engine)
    assert all(b <= e + COUNT_DEG for b, e in zip(settled, engine))
    return settled


def test_test_bed_case_through_the_pwm_drive_as_the_engine(run_up):
    _test_bed_through_the_pwm_drive(run_up, 'pid', 10, 5)


def test_service_preset_on_the_test_bed_through_the_pwm_drive(run_up):
    # The AADRC's service preset (docs/control.md 5.3) on the test_bed case behind the board's
    # voltage-mode driver: `up` gives it the known model of that drive (rotor inertia, viscous
    # and back-EMF damping), as the engine does for the test_bed case. Inside the paper's band
    # after settling, and within one count of the engine.
    settled = _test_bed_through_the_pwm_drive(run_up, 'aadrc:service', 20, 10)
    assert max(settled) < PAPER_BAND_DEG


def _log(path):
    with open(path) as f:
        return [line.split() for line in f]


def test_faults_are_detected_handled_and_no_bad_frame_is_accepted(run_up, tmp_path):
    board_log = tmp_path / 'board-frames.log'
    bridge_log = tmp_path / 'bridge-frames.log'
    faults = ['corrupt@0.5-0.6:0.02', 'corrupt_rx@1.0-1.1:0.02', 'drop@1.5-1.52',
              'garbage@1.7-1.8:12', 'disconnect@2.0-2.3']
    run = run_up('--plant', 'board', '--controller', 'pid', '--case', 'undisturbed',
                 '--start', '12:00', '--duration', '4', '--settle', '3',
                 *(f'--board-arg=--fault={f}' for f in faults),
                 f'--board-arg=--log={board_log}', '--board-arg=--step-timeout-s=0.02',
                 '--param', f'stm32_bridge.frame_log={bridge_log}', record=False)
    assert run.returncode == 0, run.explain()
    bridge = _diag(run.summary, 'stm32_bridge')
    with open(os.path.join(run.run_dir, 'board.json')) as f:
        board = json.load(f)
    print(json.dumps({'bridge': bridge, 'board': board}, indent=1))
    dropped = sum(int(bridge[f'frames dropped {r}']) for r in
                  ('overrun', 'cobs', 'short', 'crc', 'version', 'type', 'length'))
    assert dropped > 0                                     # corrupt, garbage
    assert int(bridge['frames lost (sequence gaps)']) > 0  # drop
    assert sum(board['rx_dropped'].values()) > 0           # corrupt_rx
    assert int(bridge['reconnects']) >= 1                  # disconnect
    assert board['watchdog_trips'] >= 1                    # no commands while disconnected
    assert 'watchdog' not in board['final_status']         # re-enabled once the link was back
    assert run.summary['samples'] > 3000
    # Every frame accepted was sent by the other side, unaltered.
    sent_telemetry = {tuple(f[2:6]) for f in _log(board_log) if f[0] == 'tx'}
    got_telemetry = [tuple(f[1:5]) for f in _log(bridge_log) if f[0] == 'rx']
    assert got_telemetry and all(t in sent_telemetry for t in got_telemetry)
    sent_commands = {tuple(f[1:5]) for f in _log(bridge_log) if f[0] == 'tx'}
    taken = [tuple(f[1:5]) for f in _log(board_log) if f[0] == 'cmd']
    assert taken and all(c in sent_commands for c in taken)


def test_a_stuck_encoder_is_detected_and_the_motors_are_stopped(run_up, tmp_path):
    board_log = tmp_path / 'board-frames.log'
    stuck_at_s, check_s = 0.1, 0.3           # the fault; the bridge's encoder_check_s default
    # The reference's pose at 12:00 is (pi, 1.3177) rad; the mount starts 0.05 rad short.
    # With the supervisor: the bridge's ERROR on /diagnostics latches its FAULT.
    run = run_up('--plant', 'board', '--controller', 'pid', '--case', 'undisturbed',
                 '--start', '12:00', '--duration', '1.5', '--settle', '1', '--supervisor',
                 '--param', 'stm32_bridge.sim_start=none',
                 '--board-arg=--initial-position-rad', f'--board-arg={math.pi - 0.05}',
                 '--board-arg=1.3177', f'--board-arg=--fault=stuck_encoder@{stuck_at_s}-2:0',
                 f'--board-arg=--log={board_log}', record=False)
    assert run.returncode == 0, run.explain()
    bridge = _diag(run.summary, 'stm32_bridge')
    assert bridge['encoder fault'] == 'True' and int(bridge['count encoder_fault']) == 1
    # The safe commands are counted by why they were sent: the fault, then the run's end.
    reasons = {k[len('safe commands: '):]: int(v) for k, v in bridge.items()
               if k.startswith('safe commands: ')}
    assert reasons.get('encoder fault', 0) > 0, reasons
    assert set(reasons) <= {'encoder fault', 'the run is over'}, reasons
    # One COMMAND a period (lockstep): its index is the period. Enabled while the count moved,
    # the safe command (ENABLE cleared, both half-bridges low) from the detection on.
    flags = [int(f[2]) for f in _log(board_log) if f[0] == 'cmd']
    assert len(flags) >= 1400
    first_safe = next(i for i, f in enumerate(flags) if not f & 1)
    print('first safe command at period', first_safe)
    assert all(f & 1 for f in flags[:int(stuck_at_s * 1000)])
    # Declared check_s after the count last changed (at or just before the freeze; measured:
    # period 376), never before the freeze, and within the window (+ 50 periods of slack).
    assert stuck_at_s * 1000 < first_safe <= (stuck_at_s + check_s) * 1000 + 50
    assert not any(f & 1 for f in flags[first_safe:])
    # The supervisor took the bridge's ERROR status (published at once, not at the next 1 Hz
    # period) for a FAULT of its own, whose cause names it, in the same period; the plant's
    # end came later. Its log has every transition (its diagnostics, 1 Hz of sim time, may
    # not have been sampled after the fault in a 1.5 s run).
    faults = re.findall(r'TRACK -> FAULT at t = ([0-9.]+) s: fault: (.*)', run.log('supervisor'))
    assert faults, run.log('supervisor')
    t_fault, cause = float(faults[0][0]), faults[0][1]
    assert cause.startswith('stm32_bridge: link: ') and 'count stands still' in cause, cause
    assert abs(t_fault - first_safe / 1000.0) <= 0.01, (t_fault, first_safe)
