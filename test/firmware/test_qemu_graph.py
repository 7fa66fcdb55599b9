"""
The real bridge node and controller against the firmware running in QEMU (issue 9).

``solartrack up --plant stm32 --port /dev/pts/N --mode realtime``: the sun reference, the PID
controller, the metrics node and the stm32_bridge node, with the firmware's QEMU build (the
test_bed plant model in place of the peripherals) as the board. The bridge identifies the
board (INFO: variant qemu), configures it, resets its plant to the reference's start pose,
publishes a /joint_states per TELEMETRY and the ground truth from SIM_TRUTH, and the firmware
takes the bridge's commands (the latency figure exists only for commands the board reported
applied).

What it does not show: tracking. QEMU runs the board at 0.5-1 x real time here and its USART
model takes input about one byte per main-loop pass; at 12 bytes of COMMAND per period the
input falls behind (measured: command latency p50 from 20 ms to 2.2 s between runs, hundreds
of watchdog trips and recoveries in 8 s) and the loop is not closed at 1 kHz: of two runs one
held the test_bed mount (settled max 0.13/0.00003 deg, the mount braked most of the time) and
one let the elevation run away (157 deg). The tracking figures are printed, not asserted
(docs/hardware.md, section 6; issue 9 stays open on it).
"""

import json
import math
import os
import subprocess
import sys

import pytest

pytestmark = [pytest.mark.graph, pytest.mark.slow]


def test_bridge_talks_to_the_firmware_in_qemu(qemu_elf, ros_env, tmp_path):
    from firmware_harness import qemu_board

    with qemu_board.boot(qemu_elf) as board:
        command = [os.path.join(os.path.dirname(sys.executable), 'solartrack'), 'up',
                   '--quiet', '--plant', 'stm32', '--port', board.pty, '--mode', 'realtime',
                   '--case', 'test_bed', '--controller', 'pid', '--start', '12:00',
                   '--duration', '5', '--settle', '3',
                   # QEMU's board clock runs at 0.5-1 x real time: its samples age in host
                   # time, and the bridge's staleness check would refuse every command.
                   '--param', 'stm32_bridge.stale_after_s=10.0']
        result = subprocess.run(command, env=dict(ros_env, TMPDIR=str(tmp_path)),
                                capture_output=True, text=True, timeout=240)
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-3000:]
    run_dir = next(p for p in tmp_path.iterdir() if p.name.startswith('solartrack-up-'))
    with open(run_dir / 'summary.json') as f:
        summary = json.load(f)
    diag = {k.split(': ', 1)[1]: v for k, v in
            summary['nodes']['stm32_bridge']['diagnostics'].items()}
    print(json.dumps({k: v for k, v in diag.items() if 'count' not in k}, indent=1))
    assert diag['board'] == 'qemu' and diag['configured'] == 'True'
    assert int(diag['telemetry']) > 1500 and int(diag['truth']) > 1500
    # At most the frame cut by opening the pty mid-frame is dropped.
    dropped = sum(int(diag[f'frames dropped {r}']) for r in
                  ('overrun', 'cobs', 'short', 'crc', 'version', 'type', 'length'))
    assert dropped <= 2
    assert math.isfinite(float(diag['command latency p50 s']))   # commands were applied
    assert summary['samples'] > 1500
    settled = [math.degrees(v) for v in summary['settled']['error_max_abs_rad']]
    print('settled max error az/el [deg] (not asserted, see the docstring):', settled)
