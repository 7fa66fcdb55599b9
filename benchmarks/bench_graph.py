"""
Benchmark the live graph: 1 kHz jitter against a bare loop, lockstep speed, CPU and memory.

    .venv/bin/python benchmarks/bench_graph.py [--seconds 30] [--equivalence]

Prints figures and ratios, asserts nothing (docs/graph.md quotes its output). Every ROS
process runs on a private domain with loopback-only discovery.

1. Realtime jitter: a realtime graph (AADRC, 11:00) runs while a bare Python loop on absolute
   1 ms deadlines (time.sleep to the next deadline, the best a Python process can do here)
   runs beside it in its own process; the controller's period error (p50/p99/max of
   |period - 1 ms|, from its diagnostics) is divided by the bare loop's, measured in the same
   minute on the same machine. Also the command latency the plant sees (its state's
   publication to the next command's arrival) and the deadline-miss fractions.
2. Lockstep speed: simulated seconds per wall second of the same run in the four variants
   (one process per node or the plant and the controller composed; recording or not).
3. CPU share (CPU seconds per wall second while running) and resident memory per node.
4. ``--equivalence``: all four controllers in both cases for 60 s against the engine.
"""

import argparse
import json
import math
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
BARE = """
import sys, time, json
period = 1_000_000
n = int(sys.argv[1])
errors = []
deadline = time.monotonic_ns() + period
for _ in range(n):
    now = time.monotonic_ns()
    if deadline > now:
        time.sleep((deadline - now) / 1e9)
    start = time.monotonic_ns()
    errors.append(start - deadline)
    deadline += period
periods = [b - a for a, b in zip(errors, errors[1:])]
print(json.dumps([abs(p) for p in periods]))
"""


def env(domain):
    e = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', ROS_DOMAIN_ID=str(domain))
    for name in ('ROS_LOCALHOST_ONLY', 'ROS_STATIC_PEERS', 'FASTRTPS_DEFAULT_PROFILES_FILE'):
        e.pop(name, None)
    return e


def up(domain, tmp, *args, record=False):
    run_dir = Path(tmp) / f'run{domain}'
    command = [str(ROOT / '.venv' / 'bin' / 'solartrack'), 'up', '--quiet', *args]
    if record:
        command += ['--record', str(run_dir)]
    result = subprocess.run(command, env=dict(env(domain), TMPDIR=str(tmp)),
                            capture_output=True, text=True, timeout=1800)
    if result.returncode != 0:
        raise SystemExit(f'solartrack up failed:\n{result.stderr[-3000:]}')
    if record:
        summary_dir = Path(str(run_dir) + '.run')
    else:
        summary_dir = max((p for p in Path(tmp).iterdir() if p.name.startswith('solartrack-up')),
                          key=lambda p: p.stat().st_mtime)
    return json.loads((summary_dir / 'summary.json').read_text())


def diag(summary, node, task):
    prefix = f'{task}: '
    return {k[len(prefix):]: float(v) for k, v in summary['nodes'][node]['diagnostics'].items()
            if k.startswith(prefix) and _number(v)}


def _number(text):
    try:
        float(text)
        return True
    except ValueError:
        return False


def jitter(tmp, seconds):
    n = int(seconds * 1000)
    bare = subprocess.Popen([sys.executable, '-c', BARE, str(n + 5000)], stdout=subprocess.PIPE,
                            text=True)
    summary = up(41, tmp, '--mode', 'realtime', '--controller', 'aadrc', '--start', '11:00',
                 '--duration', str(seconds), '--settle', str(seconds / 3))
    bare_periods = np.array(json.loads(bare.communicate()[0])) / 1e9
    timing = diag(summary, 'controller', 'timing')
    plant = diag(summary, 'plant', 'plant')
    b50, b99, bmax = (np.percentile(bare_periods, 50), np.percentile(bare_periods, 99),
                      bare_periods.max())
    print(f'\n1. realtime 1 kHz, {seconds:g} s (window of {timing["ticks"]:.0f} controller '
          'ticks; the bare loop ran beside it)')
    print('   |period error|      p50        p99        max')
    print(f'   bare Python loop  {b50 * 1e6:7.0f} us {b99 * 1e6:7.0f} us {bmax * 1e6:7.0f} us')
    print(f'   controller        {timing["period_error_p50_s"] * 1e6:7.0f} us '
          f'{timing["period_error_p99_s"] * 1e6:7.0f} us '
          f'{timing["period_error_max_s"] * 1e6:7.0f} us')
    print(f'   ratio             {timing["period_error_p50_s"] / b50:7.2f}x   '
          f'{timing["period_error_p99_s"] / b99:7.2f}x   '
          f'{timing["period_error_max_s"] / bmax:7.2f}x')
    print(f'   command latency at the plant: p50 {plant["command latency p50 s"] * 1e6:.0f} us, '
          f'p99 {plant["command latency p99 s"] * 1e6:.0f} us, max '
          f'{plant["command latency max s"] * 1e6:.0f} us')
    print(f'   controller: compute p50 {timing["compute_p50_s"] * 1e6:.0f} us, p99 '
          f'{timing["compute_p99_s"] * 1e6:.0f} us; deadline misses '
          f'{timing["deadline_misses"] / timing["ticks"]:.1%}; plant ticks without a new '
          f'command {plant["ticks without a new command"] / (seconds * 1000):.1%}')
    settled = [math.degrees(v) for v in summary['settled']['error_max_abs_rad']]
    print(f'   AADRC settled max error az/el {settled[0]:.3f}/{settled[1]:.3f} deg')
    return summary


def speed(tmp, seconds):
    print(f'\n2. lockstep, {seconds:g} s of aadrc-disturbed from 12:00')
    print('   layout      recording  sim s / wall s   start-up + stop [s]')
    results = {}
    for domain, (layout, record) in enumerate((('processes', True), ('processes', False),
                                               ('composed', True), ('composed', False)), 42):
        s = up(domain, tmp, '--mode', 'lockstep', '--layout', layout, '--controller', 'aadrc',
               '--case', 'disturbed', '--start', '12:00', '--duration', str(seconds),
               record=record)
        overhead = s['wall_s'] - s['duration_s'] / s['sim_s_per_wall_s']
        print(f'   {layout:10s}  {"yes" if record else "no":9s}  {s["sim_s_per_wall_s"]:12.2f}'
              f'   {overhead:8.1f}')
        results[(layout, record)] = s
    return results


def usage(summaries):
    print('\n3. CPU share (CPU s per wall s of the run) and peak resident memory per node')
    for title, s in summaries:
        wall = s['wall_s']
        parts = ', '.join(f'{n} {v["cpu_s"] / wall:.0%} {v["rss_max_mb"]:.0f} MB'
                          for n, v in s['nodes'].items() if v['cpu_s'] is not None)
        print(f'   {title}: {parts}')


def equivalence(tmp):
    from solartrack_tools import engine as E
    print('\n4. lockstep graph against the engine, 60 s from 12:00 (composed layout)')
    for i, (controller, case) in enumerate(
            (c, k) for c in ('aadrc', 'assc', 'ladrc', 'pid')
            for k in ('undisturbed', 'disturbed')):
        s = up(50 + i, tmp, '--mode', 'lockstep', '--layout', 'composed', '--controller',
               controller, '--case', case, '--start', '12:00', '--duration', '60',
               '--settle', '30')
        r = E.run(E.Scenario(controller=controller, case=case, start_h=12.0,
                             end_h=12.0 + 60 / 3600, settle_s=30.0))
        same = all(np.array_equal(np.asarray(s[f]), np.asarray(getattr(r.metrics, f)))
                   for f in ('error_rms_rad', 'error_max_abs_rad', 'pointing_error_rms_rad',
                             'pointing_error_max_rad', 'estimation_index'))
        print(f'   {controller}-{case:12s} {"bit-identical" if same else "DIFFERENT"}  '
              f'({s["samples"]} samples, {s["sim_s_per_wall_s"]:.2f} x real time)')


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--seconds', type=float, default=30.0)
    parser.add_argument('--equivalence', action='store_true')
    args = parser.parse_args()
    print(f'bench_graph: {os.cpu_count()} cores, {time.strftime("%Y-%m-%d %H:%M")}')
    with tempfile.TemporaryDirectory() as tmp:
        realtime = jitter(tmp, args.seconds)
        lockstep = speed(tmp, args.seconds)
        usage([('realtime', realtime), ('lockstep, processes, recording',
                                        lockstep[('processes', True)])])
        if args.equivalence:
            equivalence(tmp)


if __name__ == '__main__':
    main()
