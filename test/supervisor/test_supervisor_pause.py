"""
A paused supervisor never holds the lockstep loop (issue 18, item 2).

The supervisor is off the loop's critical path: it takes the joint states and the controller
state best effort (solartrack_node.qos.OBSERVER), so the plant's keep-all writer never waits
for it. Before, a supervisor paused for 5.5 s blocked the plant's publications for 60 s and
the plant failed. Here its process is stopped (SIGSTOP) for 8 s of a 12 s lockstep run, and
the run must end on time with every sample; the plant's publications are never held.
"""

import json
import os
import signal
import subprocess
import sys
import time

import pytest
from scenario import child_pid

pytestmark = pytest.mark.graph


def test_a_stopped_supervisor_does_not_hold_the_plant(ros_env, tmp_path):
    solartrack = os.path.join(os.path.dirname(sys.executable), 'solartrack')
    bag = tmp_path / 'run'
    up = subprocess.Popen([solartrack, 'up', '--quiet', '--supervisor', '--controller', 'pid',
                           '--mode', 'lockstep', '--duration', '12', '--record', str(bag)],
                          env=dict(ros_env, TMPDIR=str(tmp_path)), stdout=subprocess.PIPE,
                          stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        plant_log = tmp_path / 'run.run' / 'logs' / 'plant.log'
        while not (plant_log.exists() and 'stepping from tick' in plant_log.read_text()):
            assert up.poll() is None and time.monotonic() < deadline, up.communicate()
            time.sleep(0.1)
        time.sleep(0.5)
        pid = child_pid(up.pid, 'solartrack_supervisor.nodes.supervisor')
        os.kill(pid, signal.SIGSTOP)
        stopped = time.monotonic()
        try:
            time.sleep(8.0)
        finally:
            os.kill(pid, signal.SIGCONT)
        out, err = up.communicate(timeout=180)
        after = time.monotonic() - stopped
    finally:
        if up.poll() is None:
            up.kill()
            up.communicate()
    assert up.returncode == 0, out + err
    assert '12000 samples' in out, out
    summary = json.loads((tmp_path / 'run.run' / 'summary.json').read_text())
    plant = {k.split(': ', 1)[1]: v for k, v in
             summary['nodes']['plant']['diagnostics'].items()}
    print('plant diagnostics:', plant, 'ended', round(after, 1), 's after the stop')
    assert int(plant['publications delayed by a full reader']) == 0
