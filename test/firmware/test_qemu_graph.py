"""
The real bridge node and controller against the firmware running in QEMU (issue 9).

Two images of the firmware's QEMU build (the test_bed plant model in place of the
peripherals; firmware/README.md):

- **lockstep** (``make qemu-lockstep``): the board's clock is the loop's, as with
  ``solartrack board --clock lockstep``: it sends TELEMETRY, waits for the COMMAND that answers
  it and applies it over the same period. ``solartrack up --plant stm32 --mode lockstep``:
  the sun reference, the PID controller, the metrics node and the stm32_bridge node with the
  firmware as the board (its application, protocol, watchdog and C plant model). The loop is
  closed at every period, so the firmware must track as the engine does: the settled maximum
  error equals the engine's test_bed figure to a hundredth of a degree, with a clean link
  (nothing dropped, no sequence gap, no watchdog trip).
- **realtime** (``make qemu``): SysTick is the period. The bridge identifies the board,
  configures it, resets its plant and the firmware takes the bridge's commands. QEMU runs the
  board at 0.5-1 x real time here and its USART model delivers input about one byte per
  main-loop pass, so at 1 kHz the input falls behind (command latency p50 from 20 ms to 2.2 s
  between runs): the loop is not closed at 1 kHz and tracking is printed, not asserted
  (docs/hardware.md, section 6).
"""

import json
import math
import os
import subprocess
import sys

import pytest

pytestmark = [pytest.mark.graph, pytest.mark.slow]


#: Bound on |QEMU - engine| of the settled maximum error per axis: the firmware's plant model
#: is the engine's bit for bit (test_plant_model.py); what differs is the float32 start pose
#: of SIM_RESET. A 25th of an encoder count. [deg]
QEMU_ENGINE_DEG = 0.01


def _diag(summary):
    return {k.split(': ', 1)[1]: v for k, v in
            summary['nodes']['stm32_bridge']['diagnostics'].items()}


def _up(ros_env, tmp_path, port, *args):
    command = [os.path.join(os.path.dirname(sys.executable), 'solartrack'), 'up', '--quiet',
               '--plant', 'stm32', '--port', port, '--case', 'test_bed', '--controller', 'pid',
               '--start', '12:00', *args]
    result = subprocess.run(command, env=dict(ros_env, TMPDIR=str(tmp_path)),
                            capture_output=True, text=True, timeout=240)
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-3000:]
    run_dir = next(p for p in tmp_path.iterdir() if p.name.startswith('solartrack-up-'))
    with open(run_dir / 'summary.json') as f:
        return json.load(f)


def _engine_settled_deg(duration_s, settle_s):
    from solartrack_engine import engine
    result = engine.run(engine.Scenario(controller='pid', case='test_bed', start_h=12.0,
                                        end_h=12.0 + duration_s / 3600.0, settle_s=settle_s,
                                        log_rate_hz=None))
    return [math.degrees(v) for v in result.metrics_settled.error_max_abs_rad]


def test_the_firmware_in_qemu_tracks_as_the_engine_in_lockstep(
        qemu_lockstep_elf, ros_env, tmp_path):
    from firmware_harness import qemu_board

    with qemu_board.boot(qemu_lockstep_elf) as board:
        # drive:=duty: the test_bed case is the paper's PWM drive (docs/hardware.md, 2).
        summary = _up(ros_env, tmp_path, board.pty, '--mode', 'lockstep', '--duration', '5',
                      '--settle', '2.5', '--param', 'stm32_bridge.drive=duty')
    diag = _diag(summary)
    print(json.dumps({k: v for k, v in diag.items() if 'count' not in k}, indent=1))
    assert diag['board'] == 'qemu' and diag['configured'] == 'True'
    assert summary['samples'] == 5000 and summary['complete']
    dropped = sum(int(diag[f'frames dropped {r}']) for r in
                  ('overrun', 'cobs', 'short', 'crc', 'version', 'type', 'length'))
    assert dropped <= 1                     # the frame cut by opening the pty mid-frame
    assert int(diag['frames lost (sequence gaps)']) == 0
    assert int(diag['watchdog recoveries']) == 0 and int(diag['safe_commands']) == 0
    settled = [math.degrees(v) for v in summary['settled']['error_max_abs_rad']]
    engine = _engine_settled_deg(5.0, 2.5)
    print('settled max error az/el [deg]: QEMU', settled, 'engine', engine)
    assert all(abs(q - e) <= QEMU_ENGINE_DEG for q, e in zip(settled, engine))


def test_bridge_talks_to_the_firmware_in_qemu_in_realtime(qemu_elf, ros_env, tmp_path):
    from firmware_harness import qemu_board

    with qemu_board.boot(qemu_elf) as board:
        # QEMU's board clock runs at 0.5-1 x real time: its samples age in host time, and
        # the bridge's staleness check would refuse every command.
        summary = _up(ros_env, tmp_path, board.pty, '--mode', 'realtime', '--duration', '3',
                      '--settle', '2', '--param', 'stm32_bridge.stale_after_s=10.0')
    diag = _diag(summary)
    print(json.dumps({k: v for k, v in diag.items() if 'count' not in k}, indent=1))
    assert diag['board'] == 'qemu' and diag['configured'] == 'True'
    assert int(diag['telemetry']) > 1000 and int(diag['truth']) > 1000
    # At most the frame cut by opening the pty mid-frame is dropped.
    dropped = sum(int(diag[f'frames dropped {r}']) for r in
                  ('overrun', 'cobs', 'short', 'crc', 'version', 'type', 'length'))
    assert dropped <= 2
    assert math.isfinite(float(diag['command latency p50 s']))   # commands were applied
    assert summary['samples'] > 1000
    settled = [math.degrees(v) for v in summary['settled']['error_max_abs_rad']]
    print('settled max error az/el [deg] (not asserted, see the docstring):', settled)
