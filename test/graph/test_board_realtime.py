"""
Faults on the realtime link through the virtual board (issue 9): detected, reported, safe.

10 s of the test_bed case (PID, the board's PWM drive: the mount's friction and the brake hold
it while the motors are off) on the wall clock, with faults injected on the board's side:

- ``delay`` (frames held 40 ms): the samples arrive, but late; the bridge sends the safe
  command instead of the controller's (stale state) and reports it;
- ``drop`` (no frames for 0.2 s): stale state again, and the controller's own no-measurement
  watchdog;
- ``disconnect`` (0.5 s): the bridge loses the port and reconnects; the board's watchdog trips
  (motors off) and the bridge clears it when the link is back;
- ``corrupt_rx`` (bytes to the board flipped): the board drops the bad frames and never takes a
  command the bridge did not send (frame logs).

Wall-clock timing: a solo test. The run must end with the board enabled, no fault latched, and
the mount where it should be (settled error within a degree).
"""

import json
import math
import os

import pytest

pytestmark = [pytest.mark.graph, pytest.mark.slow, pytest.mark.solo]


def _log(path):
    with open(path) as f:
        return [line.split() for line in f]


def test_realtime_link_faults_are_detected_and_handled(run_up, tmp_path):
    board_log = tmp_path / 'board-frames.log'
    bridge_log = tmp_path / 'bridge-frames.log'
    faults = ['delay@3-3.5:40', 'drop@5-5.2', 'disconnect@6.5-7', 'corrupt_rx@8-8.5:0.01']
    run = run_up('--plant', 'board', '--mode', 'realtime', '--controller', 'pid', '--case',
                 'test_bed', '--start', '12:00', '--duration', '10', '--settle', '2',
                 '--param', 'stm32_bridge.drive=duty',
                 '--param', 'stm32_bridge.watchdog_ms=50',
                 '--param', f'stm32_bridge.frame_log={bridge_log}',
                 *(f'--board-arg=--fault={f}' for f in faults),
                 f'--board-arg=--log={board_log}', record=False, timeout=300)
    assert run.returncode == 0, run.explain()
    diag = {k.split(': ', 1)[1]: v for k, v in
            run.summary['nodes']['stm32_bridge']['diagnostics'].items()}
    with open(os.path.join(run.run_dir, 'board.json')) as f:
        board = json.load(f)
    print(json.dumps({'bridge': diag, 'board': board}, indent=1))
    assert int(diag.get('count stale_state', 0)) >= 1          # delay, drop
    assert int(diag['stale_overrides']) >= 1                    # the safe command instead
    assert int(diag['reconnects']) >= 1                         # disconnect
    assert board['watchdog_trips'] >= 1                         # motors off meanwhile
    assert sum(board['rx_dropped'].values()) >= 1               # corrupt_rx
    assert 'watchdog' not in board['final_status'], board['final_status']
    taken = [tuple(f[1:5]) for f in _log(board_log) if f[0] == 'cmd']
    sent = {tuple(f[1:5]) for f in _log(bridge_log) if f[0] == 'tx'}
    assert taken and all(c in sent for c in taken)
    settled = [math.degrees(v) for v in run.summary['settled']['error_max_abs_rad']]
    print('settled max error az/el [deg]:', settled)
    assert max(settled) < 1.0
