"""
Compare runs from bags: the paper's figures and a table of metrics, as HTML and Markdown.

For any set of bags (one per run, e.g. those of "solartrack simulate"), writes into --out:
index.html and report.md (the same content), the figures as PNG, metrics.csv and
metrics.json. Figures follow Section 4 of Palomino-Resendiz et al. (Mathematics 2021,
doi:10.3390/math9222871): tracking error per axis without and with disturbance (Figs. 3-4),
control inputs (Figs. 5-6), energy per actuator (Figs. 7-8), the estimation index (Fig. 9) and
the observer gains over time (Figs. 16-17). Each run is labelled with the controller of its
run metadata; bags without it (e.g. "ros2 bag record") get their directory name and the case
"other". Cases other than undisturbed/disturbed get their own figure set.

A bag cut short by a kill is read up to its last complete chunk, with a warning. A path that
is not a bag, or a run without a topic a figure needs, gives a one-line error naming it and
the rest of the report is still written. Exit status: 0 when everything was drawn, 1 when
something was left out, 2 on bad arguments. See docs/report.md.

A folder of runs (the --out of solartrack simulate, the parent of solartrack up --record bags, a
sweep) stands for every bag under it. The runs table says which kind each bag is: offline
engine, live graph (lockstep or realtime), replay, or a recording without run metadata.

Example: solartrack compare runs/day runs/live --out report
"""

import os
from pathlib import Path
import sys
import time

from solartrack_cli.errors import ArgumentError as _ArgError

PROG = 'solartrack compare'


def add_arguments(parser):
    """
    Declare the arguments of ``solartrack compare``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.

    """
    parser.add_argument('bags', nargs='+', metavar='BAG',
                        help='bag directories or .mcap files, one per run, or folders of '
                             'bags (every bag under them)')
    parser.add_argument('--out', required=True, metavar='DIR',
                        help='report directory (created; files of an earlier report in it are '
                             'replaced)')
    parser.add_argument('--title', default='solartrack controller comparison',
                        help='report title')
    parser.add_argument('--dpi', type=int, default=120,
                        help='resolution of the PNG figures, 50-600 (default 120)')
    parser.add_argument('--quiet', action='store_true',
                        help='no progress output (errors and warnings are still printed)')


def _check_args(args):
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise _ArgError('--out', f'{out} exists and is not a directory')
    if not out.exists():
        # Refuse here, in one line, what the report could not create later.
        for parent in out.parents:
            if parent.exists():
                if not parent.is_dir():
                    raise _ArgError('--out', f'cannot create {out}: {parent} is not a '
                                    'directory')
                if not os.access(parent, os.W_OK):
                    raise _ArgError('--out', f'cannot create {out}: {parent} is not writable')
                break
    if not 50 <= args.dpi <= 600:
        raise _ArgError('--dpi', f'must be in 50-600, got {args.dpi}')
    if not args.title.strip():
        raise _ArgError('--title', 'is empty')
    seen = {}
    for bag in args.bags:
        key = Path(bag).resolve()
        if key in seen:
            raise _ArgError('BAG', f'{bag} is given twice (also as {seen[key]})')
        seen[key] = bag
        if key == out.resolve() or key in out.resolve().parents:
            raise _ArgError('--out', f'{out} would write into the bag {bag}')
    return out


def expand_bags(paths):
    """Return the bags the paths name: a bag itself, or every bag under a folder of runs."""
    from solartrack_bag import find_bags
    from solartrack_bag.errors import BagError
    out = []
    for path in paths:
        try:
            out.extend(str(bag) for bag in find_bags(path))
        except BagError:
            out.append(path)        # the report says, in one line, why it is not a bag
    return out


def run(args):
    """
    Run ``solartrack compare``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    int
        0 when every figure and table entry was drawn, 1 when something was left out.

    """
    args.bags = expand_bags(args.bags)
    out = _check_args(args)
    t0 = time.perf_counter()
    from solartrack_cli.cli import package_version
    from solartrack_report import build, page

    stream = sys.stderr

    def say(prefix):
        def emit(line):
            stream.write(f'{PROG}: {prefix}{line}\n')
            stream.flush()
        return emit

    progress = None if args.quiet else say('')
    report = build.build_report(args.bags, out, title=args.title, dpi=args.dpi,
                                progress=progress, error=say('error: '),
                                warning=say('warning: '))
    elapsed = time.perf_counter() - t0
    version = package_version()
    page.write_html(report, out / 'index.html', elapsed, version)
    page.write_markdown(report, out / 'report.md', elapsed, version)
    page.write_csv(report, out / 'metrics.csv')
    page.write_json(report, out / 'metrics.json', elapsed, version)
    status = 1 if report.problems else 0
    summary = (f'{len(report.figures)} figures, {len(report.rows)} runs in the table, '
               f'{len(report.problems)} error(s), {len(report.warnings)} warning(s) in '
               f'{time.perf_counter() - t0:.1f} s: {out / "index.html"}')
    print(summary)
    return status
