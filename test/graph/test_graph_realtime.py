"""
A realtime graph at 1 kHz on the wall clock tracks within the paper's band (issue 7, item 3).

60 s of the paper's scenario from 11:00 with the adaptive ADRC's service preset (what the live
graph runs; no recorder: on two cores it takes a third of a core, docs/graph.md "Measured"):
after the first 20 s the tracking error stays within the paper's 0.5 deg band (Section 4.3,
"absolute bounds around 0.5 degrees"), and at most 20 % of the controller's ticks miss their
deadline (a command that left later than one period after its measurement; the figures
measured here are 4-9 %, docs/graph.md). The measured figures are printed.

No rerun. The test used to rerun once: a stall of a few hundred milliseconds in the first
second (seen once in a fresh-clone CI run: the controller took no measurement for 0.3 s, the
plant fell back to zero torque and the elevation dropped 1 rad) left the paper preset's AADRC
creeping back for minutes. The service preset is back inside the band within 1.2 s from 1 rad
off on either axis, which test/tools/test_recovery.py checks deterministically offline, so
such a stall now costs about a second of the 20 s this test leaves for the start.
"""

import json
import math
import time

import pytest

pytestmark = [pytest.mark.graph, pytest.mark.slow, pytest.mark.solo]

PAPER_BAND_DEG = 0.5
MAX_MISSED_FRACTION = 0.20


def _cpu_idle_fraction(seconds=1.0):
    def sample():
        with open('/proc/stat', encoding='ascii') as f:
            values = [int(v) for v in f.readline().split()[1:]]
        return values[3] + values[4], sum(values)     # idle + iowait, total
    idle0, total0 = sample()
    time.sleep(seconds)
    idle1, total1 = sample()
    return (idle1 - idle0) / max(1, total1 - total0)


def _wait_for_idle_cpu(minimum=0.85, timeout_s=60.0):
    """Let the processes of earlier tests finish: the run measures wall-clock timing."""
    deadline = time.monotonic() + timeout_s
    idle = _cpu_idle_fraction()
    while idle < minimum and time.monotonic() < deadline:
        idle = _cpu_idle_fraction()
    return idle


def test_sixty_seconds_realtime_stay_in_the_paper_band(run_up):
    print(f'CPU idle before the run: {_wait_for_idle_cpu():.0%}')
    run = run_up('--controller', 'aadrc:service', '--case', 'undisturbed', '--mode', 'realtime',
                 '--start', '11:00', '--duration', '60', '--settle', '20', timeout=300,
                 record=False)
    assert run.returncode == 0, run.explain()
    s = run.summary
    settled_max = [math.degrees(v) for v in s['settled']['error_max_abs_rad']]
    timing = {k.split(': ', 1)[1]: float(v) for k, v in
              s['nodes']['controller']['diagnostics'].items() if k.startswith('timing: ')}
    plant = s['nodes']['plant']['diagnostics']
    missed = timing['deadline_misses'] / timing['ticks']
    print(json.dumps({'settled_max_deg': settled_max, 'deadline_miss_fraction': missed,
                      'period_error_p99_s': timing['period_error_p99_s'],
                      'latency_p99_s': timing['latency_p99_s'],
                      'plant_ticks_without_new_command': plant.get(
                          'plant: ticks without a new command')}, indent=1))
    assert s['samples'] == 60000
    assert max(settled_max) < PAPER_BAND_DEG, settled_max
    assert missed <= MAX_MISSED_FRACTION, timing
