"""
The controller against the virtual board through the stm32_bridge node (issue 9), in lockstep.

``solartrack up --plant board`` starts ``solartrack board`` on a pty and the bridge in place of
the plant node; the controller, the sun reference and the metrics node are unchanged. The
board's clock steps on each command, so the runs are deterministic.

- the loop closes over the serial protocol with a clean link (no dropped frame, no sequence
  gap), every period sampled, commanded and published;
- the azimuth tracks within the paper's 0.5 deg band; the elevation does not yet (strict
  xfail, docs/hardware.md "What the board shows"): the paper's mount has no rotor inertia, so
  behind a voltage-mode driver its back-EMF damping is 780 1/s on the elevation and the
  AADRC's estimates lag it;
- injected faults (corrupted bytes both ways, dropped frames, a disconnect) are detected and
  counted, the board's watchdog trips while the link is down and the bridge re-enables it when
  the link returns; every frame either side accepted is one the other side sent (frame logs).
"""

import json
import math
import os

import pytest

pytestmark = [pytest.mark.graph]

PAPER_BAND_DEG = 0.5


def _diag(summary, node):
    return {k.split(': ', 1)[1]: v for k, v in summary['nodes'][node]['diagnostics'].items()}


_RUNS = {}


@pytest.fixture
def clean_run(run_up):
    """One 6 s AADRC run through the virtual board (two tests read it; run once per worker)."""
    if 'clean' not in _RUNS:
        _RUNS['clean'] = run_up('--plant', 'board', '--controller', 'aadrc', '--case',
                                'undisturbed', '--start', '12:00', '--duration', '6',
                                '--settle', '3', record=False)
    return _RUNS['clean']


def test_loop_closes_over_a_clean_link(clean_run):
    run = clean_run
    assert run.returncode == 0, run.explain()
    s = run.summary
    bridge = _diag(s, 'stm32_bridge')
    with open(os.path.join(run.run_dir, 'board.json')) as f:
        board = json.load(f)
    print(json.dumps({'bridge': bridge, 'board': board}, indent=1))
    assert s['samples'] == 6000
    assert sum(int(bridge[f'frames dropped {r}']) for r in
               ('overrun', 'cobs', 'short', 'crc', 'version', 'type', 'length')) == 0
    assert int(bridge['frames lost (sequence gaps)']) == 0
    assert sum(board['rx_dropped'].values()) == 0
    assert board['commands_accepted'] >= 6000 and board['watchdog_trips'] == 0
    assert board['sim_resets'] == 1
    settled = [math.degrees(v) for v in s['settled']['error_max_abs_rad']]
    print('settled max error az/el [deg]:', settled)
    assert settled[0] < PAPER_BAND_DEG


@pytest.mark.xfail(strict=True, reason='the paper mount behind a voltage-mode driver: the '
                   'AADRC misses the band on the elevation (docs/hardware.md)')
def test_elevation_in_the_paper_band(clean_run):
    assert clean_run.returncode == 0, clean_run.explain()
    settled = [math.degrees(v) for v in clean_run.summary['settled']['error_max_abs_rad']]
    assert settled[1] < PAPER_BAND_DEG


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
