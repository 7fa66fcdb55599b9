"""
Benchmark the recorder and the player: throughput, CPU, memory, losses and playback timing.

    .venv/bin/python benchmarks/bench_record_play.py [--seconds 60] [--burst 100000]

Prints figures, asserts nothing (docs/bag.md quotes its output). Every ROS process runs on a
private domain with loopback-only discovery.

1. The graph recorded: a lockstep graph (AADRC, disturbed, from 12:00) for --seconds with the
   recorder; its CPU share (CPU seconds per wall second), peak resident memory, the messages
   per second it wrote, and the messages lost (gaps in the publication sequence numbers of
   every 1 kHz topic, and the recorder's own count).
2. Sustained rate: one publisher sends --burst small messages (std_msgs/String) as fast as
   it can (reliable, keep all); the recorder's messages per second, its CPU share and memory.
3. Playback timing: a full-rate bag's /joint_states (1 kHz, log times 1 ms apart) played at
   rate 1 into a subscriber in another process; period error p50/p99/max of the receive
   intervals against the recorded intervals.
"""

import argparse
import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import tempfile
import time

from mcap.reader import make_reader
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
BIN = Path(sys.executable).parent
LOOP_TOPICS = ('/joint_states', '/effort_controller/commands', '/solartrack/controller_state',
               '/solartrack/sim/ground_truth', '/solartrack/energy')
BURST = r"""
import sys, time
import rclpy
from rclpy.duration import Duration
from rclpy.qos import QoSProfile, HistoryPolicy, ReliabilityPolicy
from std_msgs.msg import String
n = int(sys.argv[1])
rclpy.init()
node = rclpy.create_node('burst')
pub = node.create_publisher(String, '/burst', QoSProfile(history=HistoryPolicy.KEEP_ALL,
                            depth=1, reliability=ReliabilityPolicy.RELIABLE))
while pub.get_subscription_count() < 1:
    time.sleep(0.01)
time.sleep(0.5)
from solartrack_node.qos import publish_waiting
msg = String(data='x' * 64)
t0 = time.monotonic()
retries = 0
for i in range(n):
    retries += publish_waiting(pub, msg)
pub.wait_for_all_acked(Duration(seconds=60))
print(time.monotonic() - t0, retries)
"""


def env(domain):
    e = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', ROS_DOMAIN_ID=str(domain))
    for name in ('ROS_LOCALHOST_ONLY', 'ROS_STATIC_PEERS', 'FASTRTPS_DEFAULT_PROFILES_FILE'):
        e.pop(name, None)
    return e


def cpu_s(pid):
    """Return user+system CPU seconds of a process."""
    with open(f'/proc/{pid}/stat') as handle:
        fields = handle.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def rss_mb(pid):
    """Return the peak resident memory of a process (VmHWM). [MB]."""
    with open(f'/proc/{pid}/status') as handle:
        for line in handle:
            if line.startswith('VmHWM:'):
                return int(line.split()[1]) / 1024.0
    return float('nan')


def sequences(bag, topics):
    out = {}
    for name in sorted(os.listdir(bag)):
        if name.endswith('.mcap'):
            with open(os.path.join(bag, name), 'rb') as handle:
                for _, channel, message in make_reader(handle).iter_messages(
                        topics=list(topics), log_time_order=False):
                    out.setdefault(channel.topic, []).append(message.sequence)
    return out


def graph_recorded(tmp, seconds):
    bag = Path(tmp) / 'graph'
    t0 = time.monotonic()
    result = subprocess.run([str(BIN / 'solartrack'), 'up', '--quiet', '--mode', 'lockstep',
                             '--controller', 'aadrc', '--case', 'disturbed', '--start', '12:00',
                             '--duration', str(seconds), '--record', str(bag)],
                            env=env(61), capture_output=True, text=True)
    wall = time.monotonic() - t0
    if result.returncode:
        print(result.stdout[-2000:], result.stderr[-2000:])
        raise SystemExit('graph run failed')
    summary = json.loads((Path(str(bag) + '.run') / 'summary.json').read_text())
    rec = summary['nodes']['recorder']
    seq = sequences(bag, LOOP_TOPICS)
    lost = sum(s[-1] - len(s) for s in seq.values())
    gaps = sum(1 for s in seq.values() if s != list(range(1, len(s) + 1)))
    from solartrack_bag import bag_info
    info = bag_info(bag)
    size_mb = sum(f.stat().st_size for f in bag.glob('*.mcap')) / 1e6
    speed = summary.get('sim_s_per_wall_s')
    running = seconds / speed if speed else wall   # wall time of the run, start-up excluded
    print(f'1. graph recorded ({seconds} s lockstep, {summary.get("sim_s_per_wall_s", 0):.2f} x '
          f'real time): recorder CPU {rec["cpu_s"]:.1f} s over {wall:.1f} s wall '
          f'({rec["cpu_s"] / running:.0%} of a core while running), peak RSS '
          f'{rec["rss_max_mb"]:.0f} MB; {info.message_count} messages '
          f'({info.message_count / running:.0f}/s), bag {size_mb:.1f} MB; '
          f'lost by sequence number: {lost} (topics with a gap: {gaps}); recorder diagnostics '
          f'lost: {sum(v for k, v in rec["diagnostics"].items() if k.startswith("lost "))}')


def sustained(tmp, burst):
    domain = 62
    bag = Path(tmp) / 'burst'
    recorder = subprocess.Popen([str(BIN / 'solartrack'), 'record', '/burst', '-o', str(bag)],
                                env=env(domain), stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
    time.sleep(2.0)
    c0 = cpu_s(recorder.pid)
    t0 = time.monotonic()
    out = subprocess.run([sys.executable, '-c', BURST, str(burst)], env=env(domain),
                         capture_output=True, text=True)
    wall = time.monotonic() - t0
    c1 = cpu_s(recorder.pid)
    rss = rss_mb(recorder.pid)
    recorder.send_signal(signal.SIGINT)
    recorder.wait(timeout=60)
    from solartrack_bag import bag_info
    got = bag_info(bag).topics['/burst'].message_count
    if out.returncode:
        print(out.stderr[-2000:])
        raise SystemExit('the burst publisher failed')
    send_s, retries = out.stdout.strip().splitlines()[-1].split()
    send_s = float(send_s)
    print(f'2. sustained: {burst} messages sent in {send_s:.2f} s ({burst / send_s:.0f}/s, '
          f'the publisher waiting for acknowledgements; {retries} publications retried after '
          f"the writer's 100 ms block), {got} recorded "
          f'({got / send_s:.0f}/s); recorder CPU {(c1 - c0) / wall:.0%} of a core, peak RSS '
          f'{rss:.0f} MB')


PROBE = r"""
import sys, time, json
import rclpy
from rclpy.qos import QoSProfile, HistoryPolicy, ReliabilityPolicy
from sensor_msgs.msg import JointState
n = int(sys.argv[1])
rclpy.init()
node = rclpy.create_node('timing_probe')
times = []
node.create_subscription(JointState, '/joint_states', lambda m: times.append(time.monotonic()),
                         QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=1,
                                    reliability=ReliabilityPolicy.RELIABLE), raw=True)
deadline = time.monotonic() + 90
while len(times) < n and time.monotonic() < deadline:
    rclpy.spin_once(node, timeout_sec=0.1)
print(json.dumps(times))
"""


def playback(tmp, seconds):
    domain = 63
    n = int(seconds * 1000)
    # A bag whose log times are the sample times (solartrack simulate): a lockstep graph's
    # recording has log times on its /clock steps (10 ms), a realtime one the arrival jitter.
    runs = Path(tmp) / 'runs'
    made = subprocess.run([str(BIN / 'solartrack'), 'simulate', '--controller', 'pid',
                           '--start', '12:00', '--end', '12:01', '--log-rate', 'full',
                           '--out', str(runs)], capture_output=True, text=True)
    if made.returncode:
        raise SystemExit(made.stderr)
    bag = runs / 'pid-undisturbed'
    probe = subprocess.Popen([sys.executable, '-c', PROBE, str(n)], env=env(domain),
                             stdout=subprocess.PIPE, text=True)
    t0 = time.monotonic()
    player = subprocess.run([str(BIN / 'solartrack'), 'play', str(bag), '--topics',
                             '/joint_states', '--wait-for-subscribers', '1'],
                            env=env(domain), capture_output=True, text=True)
    player_wall = time.monotonic() - t0
    out, _ = probe.communicate(timeout=150)
    if player.returncode:
        print(player.stdout[-2000:], player.stderr[-2000:])
    received = np.array(json.loads(out))
    from solartrack_bag import read_bag
    recorded = read_bag(bag, topics=['/joint_states'])['/joint_states'].t_ns.astype(float) / 1e9
    k = min(len(received), len(recorded))
    # The subscriber (a Python process taking one message per spin) catches up on a backlog
    # during its first seconds; the steady state is what the player's timing shows.
    skip = min(5000, k // 4)
    error = np.abs(np.diff(received[skip:k]) - np.diff(recorded[skip:k]))
    print(f'3. playback at rate 1 of {k} /joint_states (1 kHz): period error against the '
          f'recorded intervals after the first {skip / 1000:g} s, p50/p99/max '
          f'{np.percentile(error, 50) * 1e6:.0f}/{np.percentile(error, 99) * 1e6:.0f}/'
          f'{error.max() * 1e6:.0f} us; received span {received[k - 1] - received[skip]:.3f} s '
          f'for {recorded[k - 1] - recorded[skip]:.3f} s recorded; the player took '
          f'{player_wall:.2f} s for the {recorded[-1] - recorded[0]:.3f} s bag '
          f'(start-up and discovery included; exit {player.returncode})')


def main():
    """Run the three measurements."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--seconds', type=float, default=60.0)
    parser.add_argument('--burst', type=int, default=100_000)
    parser.add_argument('--only', choices=('graph', 'sustained', 'playback'))
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix='bench-record-') as tmp:
        if args.only in (None, 'graph'):
            graph_recorded(tmp, args.seconds)
        if args.only in (None, 'sustained'):
            sustained(tmp, args.burst)
        if args.only in (None, 'playback'):
            playback(tmp, min(args.seconds, 30.0))


if __name__ == '__main__':
    main()
