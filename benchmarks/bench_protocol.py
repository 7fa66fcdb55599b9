"""
Benchmark the serial codec and the bridge's per-frame work (docs/hardware.md quotes the output).

    .venv/bin/python benchmarks/bench_protocol.py [--frames 200000]

Prints figures, asserts nothing:

1. decoding one TELEMETRY frame (Decoder.feed of its 36 bytes), per frame and per 1 ms period;
2. decoding a 1 kHz stream as it arrives (TELEMETRY + SIM_TRUTH per period, fed in chunks of
   one period), per period;
3. encoding a COMMAND;
4. the virtual board's period (sample + actuate) for the paper's plant behind each drive;
5. a pty round trip: a frame written on one side, read and decoded on the other, p50/p99.
"""

import argparse
import os
import select
import statistics
import time
import tty

from solartrack_sim.link import board
from solartrack_sim import cases
from solartrack_sim.link import protocol as p


def per_call_us(fn, n):
    fn()
    start = time.perf_counter_ns()
    for _ in range(n):
        fn()
    return (time.perf_counter_ns() - start) / n / 1000.0


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--frames', type=int, default=200000)
    args = parser.parse_args()
    n = args.frames
    tel = p.Telemetry(123456, -1234567, 363, -215, 1870, 11987, -733, 2500, 1, 4659, 3)
    wire = p.encode(tel, 4660)
    decoder = p.Decoder()
    one = per_call_us(lambda: decoder.feed(wire), n)
    truth = p.encode(p.SimTruth(123456, 1.5, 0.25, 1e-4, 2e-4, 0.0, 0.3), 4661)
    period = wire + truth
    stream = per_call_us(lambda: decoder.feed(period), n // 2)
    cmd = per_call_us(lambda: p.encode(p.Command(1, 1000, -2000), 7), n)
    print(f'decode TELEMETRY: {one:.2f} us per frame ({one / 10:.2f} % of a 1 ms period)')
    print(f'decode TELEMETRY + SIM_TRUTH of one period: {stream:.2f} us')
    print(f'encode COMMAND: {cmd:.2f} us')
    for mode, flags in (('voltage (duty)', p.ENABLE), ('current loop', p.ENABLE | p.CURRENT)):
        b = board.VirtualBoard(cases.plant_setup('disturbed', drive='voltage'), (3.0, 1.2))
        b.watchdog.command(0, 1, p.Command(flags, 500, 500))

        def step(b=b):
            b.watchdog.last_cmd_us = b.t_us
            b.sample()
            b.actuate()
        print(f'virtual board period, {mode}: {per_call_us(step, 20000):.1f} us '
              f'({b.substeps if flags == p.ENABLE else 1} RK4 steps)')
    master, slave = os.openpty()
    tty.setraw(master)
    tty.setraw(slave)
    rx = p.Decoder()
    times = []
    for _ in range(5000):
        t0 = time.perf_counter_ns()
        os.write(master, wire)
        got = []
        while not got:
            select.select([slave], [], [], 1.0)
            got = rx.feed(os.read(slave, 4096))
        times.append(time.perf_counter_ns() - t0)
    times.sort()
    print(f'pty write -> read -> decode: p50 {times[len(times) // 2] / 1000:.1f} us, p99 '
          f'{times[int(len(times) * 0.99)] / 1000:.1f} us, mean '
          f'{statistics.fmean(times) / 1000:.1f} us')


if __name__ == '__main__':
    main()
