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
3. CPU share (CPU seconds per wall second while running) and resident memory per node,
   against the targets of issue 18 (120 MB for the sun reference, metrics, recorder, player
   and supervisor; 180 MB for the plant and controller).
4. Start-up: a 5 s lockstep run's wall time, and the time from ``up`` starting the node
   processes to the first command (the plant's tick 0).
5. Real-time scheduling (solartrack_node.realtime), in the same run: the realtime graph again
   with the plant and the controller at SCHED_FIFO 50, memory locked, pinned to CPUs 0 and 1;
   deadline misses and period errors against the run without, and what the recorder and the
   metrics node lose (states recorded and samples measured per plant tick). Skipped with the
   reason where the process may not use SCHED_FIFO.
6. ``--equivalence``: all four controllers in both cases for 60 s against the engine.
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


def up(domain, tmp, *args, record=False, tag=''):
    run_dir = Path(tmp) / f'run{domain}{tag}'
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
    summary = json.loads((summary_dir / 'summary.json').read_text())
    summary['run_dir'] = str(summary_dir)
    summary['record_dir'] = str(run_dir) if record else None
    return summary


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


#: Issue 18's resident-memory targets per node. [MB]
RSS_TARGET_MB = {'sun_reference': 120, 'metrics': 120, 'recorder': 120, 'player': 120,
                 'supervisor': 120, 'plant': 180, 'controller': 180, 'stm32_bridge': 180}


def usage(summaries):
    print('\n3. CPU share (CPU s per wall s of the run) and peak resident memory per node '
          '(target in brackets)')
    for title, s in summaries:
        wall = s['wall_s']
        parts = ', '.join(f'{n} {v["cpu_s"] / wall:.0%} {v["rss_max_mb"]:.0f} MB'
                          f' ({RSS_TARGET_MB.get(n, "-")})'
                          for n, v in s['nodes'].items() if v['cpu_s'] is not None)
        print(f'   {title}: {parts}')


def _first_tick_s(summary):
    """Seconds from the node processes' start (their params.yaml) to the plant's tick 0."""
    import re
    run_dir = Path(summary['run_dir'])
    started = (run_dir / 'params.yaml').stat().st_mtime
    for name in ('plant.log', 'plant+controller.log'):
        log = run_dir / 'logs' / name
        if log.exists():
            for line in log.read_text(errors='replace').splitlines():
                m = re.match(r'\[\w+\] \[(\d+\.\d+)\] \[\w+\]: stepping from tick 0', line)
                if m:
                    return float(m.group(1)) - started
    return math.nan


def startup(tmp):
    print('\n4. start-up: 5 s lockstep PID runs (before issue 18: 13-18 s of wall time)')
    for domain, layout in ((46, 'processes'), (47, 'composed')):
        s = up(domain, tmp, '--mode', 'lockstep', '--layout', layout, '--controller', 'pid',
               '--duration', '5', record=True, tag='start')
        print(f'   {layout:10s} wall {s["wall_s"]:5.1f} s; node processes -> first command '
              f'{_first_tick_s(s):4.1f} s (target 1.5 s)')


def _losses(summary, seconds):
    """
    Return what the recorder and the metrics node lost of a realtime run's window.

    The plant stamps each state with its tick and ends with the window's last tick, so the
    window's stamps are known: a missing one in the bag is a state the recorder lost (the
    metrics node, which takes the same states, had them all when its count is full). The
    controller publishes a ControllerState, stamped with the state it answers, with every
    command it sends: their count per window tick is what the recorder has of the
    controller's outputs, which includes the ticks the controller itself skipped (a late
    measurement is replaced by a newer one: "plant ticks without a command").
    """
    from solartrack_bag.reader import read_bag
    topics = ('/joint_states', '/solartrack/controller_state')
    bag = read_bag(summary['record_dir'], list(topics))
    n = round(seconds * 1000)
    states = np.unique(bag['/joint_states'].stamp_ns)
    first = states[-1] - (n - 1) * 1_000_000
    in_window = [np.count_nonzero(np.unique(bag[t].stamp_ns) >= first) for t in topics]
    return 1.0 - in_window[0] / n, in_window[1] / n, 1.0 - summary.get('samples', 0) / n


RT_PARAMS = ('plant.realtime.priority=50', 'plant.realtime.lock_memory=true',
             'plant.realtime.cpu=0', 'controller.realtime.priority=50',
             'controller.realtime.lock_memory=true', 'controller.realtime.cpu=1')


def scheduling(tmp, seconds):
    import os as _os
    try:
        _os.sched_setscheduler(0, _os.SCHED_FIFO, _os.sched_param(1))
        _os.sched_setscheduler(0, _os.SCHED_OTHER, _os.sched_param(0))
    except PermissionError:
        print('\n5. real-time scheduling: skipped, this process may not use SCHED_FIFO '
              '(ulimit -r 0, no CAP_SYS_NICE)')
        return
    print(f'\n5. real-time scheduling, realtime 1 kHz AADRC, {seconds:g} s each, recording '
          '(the plant and the controller at SCHED_FIFO 50, memory locked, CPUs 0 and 1)')
    print('   options  misses  period error p99    max  command latency p99  plant ticks '
          'without a command | bag: states lost  controller states per tick | metrics: samples lost')
    rows = {}
    for domain, (name, params) in enumerate((('off', ()), ('on', RT_PARAMS),
                                             ('off', ()), ('on', RT_PARAMS)), 54):
        args = ['--mode', 'realtime', '--controller', 'aadrc', '--start', '11:00',
                '--duration', str(seconds), '--settle', str(seconds / 3)]
        for item in params:
            args += ['--param', item]
        s = up(domain, tmp, *args, record=True, tag=name)
        t = diag(s, 'controller', 'timing')
        plant = diag(s, 'plant', 'plant')
        lost_states, lost_cmds, lost_samples = _losses(s, seconds)
        rows.setdefault(name, []).append(t['period_error_p99_s'])
        print(f'   {name:7s} {t["deadline_misses"] / t["ticks"]:6.1%}  '
              f'{t["period_error_p99_s"] * 1e6:12.0f} us {t["period_error_max_s"] * 1e6:6.0f} us'
              f'  {plant["command latency p99 s"] * 1e6:15.0f} us  '
              f'{plant["ticks without a new command"] / (seconds * 1000):22.1%} | '
              f'{lost_states:16.2%} {lost_cmds:26.1%} | {lost_samples:20.2%}')
    on, off = np.median(rows['on']), np.median(rows['off'])
    print(f'   p99 period error with / without: {on / off:.2f}x (medians of two runs each)')


def equivalence(tmp):
    from solartrack_engine import engine as E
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
        startup(tmp)
        scheduling(tmp, args.seconds)
        if args.equivalence:
            equivalence(tmp)


if __name__ == '__main__':
    main()
