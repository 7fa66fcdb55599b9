"""
Benchmark the offline engine: simulated seconds per wall second, per controller.

Run ``python benchmarks/bench_engine.py`` (a 30 min window per controller, then an
extrapolation to the paper's 12 h day) or ``--full-day`` (the real 43.2 M-step day, about half
a minute per adaptive controller). Prints figures; asserts nothing (timings on a shared VM are
noisy). Numba's compile time is excluded by a warm-up run.
"""

import argparse
import time


def main(argv=None):
    """Run the benchmark and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--full-day', action='store_true', help='run 08:00-20:00')
    parser.add_argument('--minutes', type=float, default=30.0, help='window (default 30 min)')
    parser.add_argument('--case', default='undisturbed')
    parser.add_argument('--controllers', default='aadrc,assc,ladrc,pid')
    args = parser.parse_args(argv)

    from solartrack_engine import engine as E

    start_h = 8.0 if args.full_day else 12.0
    end_h = 20.0 if args.full_day else start_h + args.minutes / 60.0
    E.run(E.Scenario(controller='pid', start_h=12.0, end_h=12.0 + 1.0 / 60.0))  # compile
    print(f'window {start_h:g}-{end_h:g} h, case {args.case}, 1 ms steps, 1 Hz log')
    print(f'{"controller":10s} {"steps":>10s} {"loop [s]":>9s} {"ns/step":>8s} '
          f'{"sim s/wall s":>13s} {"12 h day [s]":>13s}')
    for name in args.controllers.split(','):
        sc = E.Scenario(controller=name, case=args.case, start_h=start_h, end_h=end_h)
        assembly = E.assemble(sc)
        E.run(E.Scenario(controller=name, case=args.case, start_h=12.0,
                         end_h=12.0 + 1.0 / 60.0))
        t0 = time.perf_counter()
        result = E.run(assembly)
        wall = time.perf_counter() - t0
        sim_s = result.steps * sc.dt_s
        print(f'{name:10s} {result.steps:10d} {wall:9.2f} {wall / result.steps * 1e9:8.0f} '
              f'{sim_s / wall:13.0f} {43200.0 / (sim_s / wall):13.1f}')


if __name__ == '__main__':
    main()
