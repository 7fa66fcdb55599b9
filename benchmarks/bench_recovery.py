"""
Recovery table (issue 17): every controller started on, and off, the reference.

For both AADRC presets (``aadrc`` = the paper's, ``aadrc:service``), the ASSC, the LADRC and
the PID, on the paper's plant (undisturbed and disturbed, 08:00 and 12:00), started on the
reference and 0.05, 0.3 and 1.0 rad off on each axis (the mount at rest, the controller
bumpless from the measurement): the time until the true error is inside 0.5 deg for good, the
overshoot past the reference as a fraction of the initial error, how long the torque saturates,
the farthest the mount went, and the largest error after 3 s. The worst over the starts is one
row per controller and case; ``--all`` prints every run. Errors are true (ground truth minus
reference), from solartrack_engine.recovery. The targets of test/tools/test_recovery.py: the
service preset inside the band within 2 s on the reference and 3 s from an offset, overshoot
<= 20 %, saturation <= 1 s.

Run: ``.venv/bin/python benchmarks/bench_recovery.py [--seconds 20] [--all]``.
"""

import argparse
import math
import sys
import time

from solartrack_cli.errors import EngineError
from solartrack_engine import recovery

CONTROLLERS = ('aadrc', 'aadrc:service', 'assc', 'ladrc', 'pid')
OFFSETS = [(0, 0.0)] + [(axis, o) for axis in (0, 1) for o in (0.05, -0.05, 0.3, -0.3, 1.0,
                                                                 -1.0)]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--seconds', type=float, default=20.0, help='length of each run [s]')
    parser.add_argument('--all', action='store_true', help='print every run')
    args = parser.parse_args(argv)
    print(f'{"controller":14s} {"case":11s} {"start":>5s} {"in band [s]":>11s} '
          f'{"overshoot":>9s} {"saturated [s]":>13s} {"farthest-e0 [deg]":>17s} '
          f'{"max after 3 s [deg]":>19s}')
    t0 = time.perf_counter()
    for controller in CONTROLLERS:
        for case in ('undisturbed', 'disturbed'):
            for start_h in (8.0, 12.0):
                worst = [0.0, 0.0, 0.0, -math.inf, 0.0]
                diverged = []
                for axis, offset in OFFSETS:
                    o = [0.0, 0.0]
                    o[axis] = offset
                    try:
                        r = recovery.run(controller, case, start_h, tuple(o),
                                         duration_s=args.seconds)
                    except EngineError:
                        # The plant's integration failed (issue 18: the 1 ms RK4 on a stiff
                        # term under a saturated command); reported, not hidden.
                        diverged.append(f'{"az" if axis == 0 else "el"} {offset:+.2f} rad')
                        continue
                    row = [r.in_band_s, r.overshoot, r.saturated_until_s,
                           math.degrees(r.farthest_rad - abs(offset)),
                           math.degrees(max(r.max_error_after_rad))]
                    if args.all:
                        print(f'  {controller:12s} {case:11s} {start_h:5.1f} axis {axis} '
                              f'{offset:+.2f} rad: ' + _cells(row))
                    worst = [max(a, b) for a, b in zip(worst, row)]
                note = f'  plant diverged from: {", ".join(diverged)}' if diverged else ''
                print(f'{controller:14s} {case:11s} {start_h:5.1f} ' + _cells(worst) + note,
                      flush=True)
    print(f'({time.perf_counter() - t0:.0f} s)', file=sys.stderr)


def _cells(row):
    band, over, sat, farther, after = row
    band_text = 'never' if math.isinf(band) else f'{band:.3f}'
    return (f'{band_text:>11s} {100 * over:8.1f}% {sat:13.3f} {farther:17.3f} '
            f'{after:19.3f}')


if __name__ == '__main__':
    main()
