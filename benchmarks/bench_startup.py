"""
Start the lockstep graph many times and count how many started (issue 18, target 50 of 50).

    .venv/bin/python benchmarks/bench_startup.py [--starts 50] [--seconds 2]

Each start is ``solartrack up --controller pid --mode lockstep --duration SECONDS``, in a
private ROS domain on loopback, in one of five variants taken in turn: plain; a recorder
(``solartrack record -a``) started first; ``--supervisor``; ``--layout composed``; the
supervisor with a recorder started first; a recorder started first that announces itself
every 3 s, Fast DDS's default, as one from outside the project would (every solartrack process
announces every 0.5 s, solartrack_node.dds). Half of the starts have a recorder first. A start
counts as started when ``up`` exits 0 with every sample's metrics; with a recorder first, the
recorder must also have every ``/joint_states`` message from tick 0. Prints one line per
start (wall time; time from ``up`` to the plant's tick 0, which the first command follows
within the tick; the time from ``up`` starting the node processes, when it writes their
params.yaml, to tick 0; for a stall what ``up`` said was waited for), then the totals.
"""

import argparse
import os
from pathlib import Path
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = Path(__file__).resolve().parent.parent
BIN = Path(sys.executable).parent
VARIANTS = (('plain', False, []), ('recorder first', True, []),
            ('supervisor', False, ['--supervisor']), ('composed', False, ['--layout', 'composed']),
            ('supervisor, recorder first', True, ['--supervisor']),
            ('3 s recorder first', 'foreign', []))
#: Fast DDS's default announcement period, for the recorder "from outside the project".
DEFAULT_ANNOUNCEMENTS = """<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="fast_dds_default" is_default_profile="true">
      <rtps><builtin><discovery_config><leaseAnnouncement>
        <sec>3</sec><nanosec>0</nanosec>
      </leaseAnnouncement></discovery_config></builtin></rtps>
    </participant>
  </profiles>
</dds>
"""
LOG_TIME = re.compile(r'\[(?:INFO|WARN)\] \[(\d+\.\d+)\] \[(\w+)\]: (.*)')


def env(domain, tmp):
    e = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', ROS_DOMAIN_ID=str(domain),
             TMPDIR=str(tmp))
    for name in ('ROS_LOCALHOST_ONLY', 'ROS_STATIC_PEERS'):
        e.pop(name, None)
    return e


def _log_time(path, node_text):
    if not path.exists():
        return None
    for line in path.read_text(errors='replace').splitlines():
        m = LOG_TIME.match(line)
        if m and node_text in m.group(3):
            return float(m.group(1))
    return None


def one(n, seconds, tmp):
    name, recorder_first, extra = VARIANTS[n % len(VARIANTS)]
    domain = 60 + n % 40
    work = Path(tmp) / f's{n}'
    work.mkdir()
    e = env(domain, work)
    recorder = None
    bag = work / 'first'
    if recorder_first:
        log = open(work / 'recorder.log', 'w')
        e_rec = dict(e)
        if recorder_first == 'foreign':
            profile = work / 'default_announcements.xml'
            profile.write_text(DEFAULT_ANNOUNCEMENTS)
            e_rec['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(profile)
        recorder = subprocess.Popen([str(BIN / 'solartrack'), 'record', '-a', '-o', str(bag)],
                                    env=e_rec, stdout=log, stderr=subprocess.STDOUT)
        deadline = time.monotonic() + 60
        while 'recording' not in (work / 'recorder.log').read_text():
            if time.monotonic() > deadline:
                break
            time.sleep(0.05)
    wall0 = time.time()
    t0 = time.monotonic()
    result = subprocess.run([str(BIN / 'solartrack'), 'up', '--quiet', '--controller', 'pid',
                             '--mode', 'lockstep', '--duration', str(seconds), *extra],
                            env=e, capture_output=True, text=True, timeout=600)
    wall = time.monotonic() - t0
    run_dir = next(iter(sorted(work.glob('solartrack-up-*'))), None)
    logs = run_dir / 'logs' if run_dir else work
    plant_log = logs / ('plant+controller.log' if '--layout' in extra else 'plant.log')
    tick0 = _log_time(plant_log, 'stepping from tick')
    params = run_dir / 'params.yaml' if run_dir else None
    started = params.stat().st_mtime if params and params.exists() else None
    samples = int(seconds * 1000)
    ok = result.returncode == 0 and f'{samples} samples' in result.stdout
    why = ''
    if not ok:
        lines = [line for line in result.stderr.splitlines()
                 if 'has not started' in line or 'failed' in line or 'no progress' in line]
        why = lines[0] if lines else result.stderr.strip().splitlines()[-1:] or ['?']
        why = why if isinstance(why, str) else why[0]
    recorded = None
    if recorder is not None:
        recorder.send_signal(signal.SIGINT)
        try:
            recorder.wait(timeout=30)
        except subprocess.TimeoutExpired:
            recorder.kill()
        from solartrack_bag.reader import read_bag
        try:
            recorded = len(read_bag(str(bag), ['/joint_states'])['/joint_states'])
        except Exception as error:      # noqa: BLE001 (a benchmark reports, never stops)
            recorded = f'unreadable: {error}'
        if recorded != samples:
            ok = False
            why = why or f'the recorder started first has {recorded} of {samples} states'
    to_tick0 = None if tick0 is None else tick0 - wall0
    processes_to_tick0 = None if tick0 is None or started is None else tick0 - started
    return name, ok, wall, to_tick0, recorded, why, processes_to_tick0


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--starts', type=int, default=50)
    parser.add_argument('--seconds', type=float, default=2.0, help='window of each run [s]')
    args = parser.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in range(args.starts):
            row = one(n, args.seconds, tmp)
            rows.append(row)
            name, ok, wall, to_tick0, recorded, why, p_tick0 = row
            print(f'{n + 1:3d}/{args.starts} {name:27s} {"started" if ok else "STALLED":8s} '
                  f'wall {wall:5.1f} s, up -> tick 0 '
                  f'{"-" if to_tick0 is None else f"{to_tick0:4.1f} s"}, processes -> tick 0 '
                  f'{"-" if p_tick0 is None else f"{p_tick0:4.1f} s"}'
                  + (f', recorder {recorded} states' if recorded is not None else '')
                  + (f' | {why}' if why else ''), flush=True)
    started = sum(r[1] for r in rows)
    print(f'\nstarted {started} of {len(rows)}')
    for name, *_ in VARIANTS:
        mine = [r for r in rows if r[0] == name]
        if mine:
            ticks = [r[3] for r in mine if r[3] is not None]
            p_ticks = [r[6] for r in mine if r[6] is not None]
            print(f'  {name:27s} {sum(r[1] for r in mine)} of {len(mine)}; wall median '
                  f'{statistics.median(r[2] for r in mine):.1f} s; up -> tick 0 median '
                  f'{statistics.median(ticks) if ticks else float("nan"):.1f} s; processes '
                  f'-> tick 0 median '
                  f'{statistics.median(p_ticks) if p_ticks else float("nan"):.1f} s')
    return 0 if started == len(rows) else 1


if __name__ == '__main__':
    sys.exit(main())
