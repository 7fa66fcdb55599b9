"""
The test_bed case's whole day through the virtual board in lockstep (issue 17, target 5).

Runs the day (default 08:00-20:00) twice: through the virtual board, one period at a time
(solartrack_engine.board_run: the board's plant and watchdog, every TELEMETRY and COMMAND frame
encoded and decoded, the bridge's count and duty conversions, the controller kernel), and
through the offline engine. Prints both rows side by side (true error from ground truth, the
settled block after --settle seconds) and the board's speed. The paper's hardware claim is a
settled maximum of 0.5 deg. About an hour of one core for a 12 h day (some 13x real time; the
graph through the pty runs at about 1x).

Run: ``.venv/bin/python benchmarks/bench_board_day.py [--controller aadrc:service]
[--start 8 --end 20] [--case test_bed]``.
"""

import argparse
import math
import sys
import time

from solartrack_engine import board_run, engine

PAPER_BAND_DEG = 0.5


def _row(name, m, wall_s):
    e = [math.degrees(v) for v in m.error_max_abs_rad]
    r = [math.degrees(v) for v in m.error_rms_rad]
    wh = float(sum(m.electrical_energy_j)) / 3600.0
    return (f'{name:14s} {e[0]:9.4f} {e[1]:9.4f} {r[0]:9.4f} {r[1]:9.4f} {wh:10.4f} '
            f'{wall_s / 60.0:9.1f}')


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--controller', default='aadrc:service')
    parser.add_argument('--case', default='test_bed')
    parser.add_argument('--start', type=float, default=8.0, help='start [h]')
    parser.add_argument('--end', type=float, default=20.0, help='end [h]')
    parser.add_argument('--settle', type=float, default=300.0, help='settling time [s]')
    args = parser.parse_args(argv)
    scenario = engine.Scenario(controller=args.controller, case=args.case, start_h=args.start,
                               end_h=args.end, settle_s=args.settle, log_rate_hz=1.0)
    t0 = time.monotonic()
    offline = engine.run(scenario)      # metrics from its accumulators, a log row a second
    engine_s = time.monotonic() - t0
    board = board_run.run(scenario, progress=lambda line: print(line, flush=True))
    print(f'{args.controller} on {args.case}, {args.start:g}-{args.end:g} h, settled after '
          f'{args.settle:g} s')
    print(f'{"path":14s} {"max az":>9s} {"max el":>9s} {"rms az":>9s} {"rms el":>9s} '
          f'{"supply [Wh]":>10s} {"wall [min]":>9s}   (errors in deg, settled)')
    print(_row('engine', offline.metrics_settled, engine_s))
    print(_row('virtual board', board.metrics_settled, board.wall_s))
    dev = max(abs(math.degrees(a - b)) for a, b in zip(board.metrics_settled.error_max_abs_rad,
                                                        offline.metrics_settled.error_max_abs_rad))
    print(f'board - engine settled max: {dev:.4f} deg; frames dropped {board.frames_dropped}; '
          f'duty saturated in {board.duty_saturated} periods; board '
          f'{board.periods * scenario.dt_s / board.wall_s:.1f}x real time')
    worst = max(math.degrees(v) for v in board.metrics_settled.error_max_abs_rad)
    print(f'settled max through the board {worst:.4f} deg: '
          f'{"inside" if worst <= PAPER_BAND_DEG else "OUTSIDE"} the paper\'s 0.5 deg')
    return 0 if worst <= PAPER_BAND_DEG else 1


if __name__ == '__main__':
    sys.exit(main())
