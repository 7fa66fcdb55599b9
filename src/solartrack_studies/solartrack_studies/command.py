"""
Run a study (many offline engine runs) on Dask, or report on one: ``solartrack sweep``.

``solartrack sweep SPEC.yaml --out DIR`` runs every point of the spec (docs/studies.md: a base
scenario and axes as a grid, a list or random/Latin-hypercube samples) as one offline engine
run per Dask task, on a LocalCluster of --workers processes (default) or on a running Dask
scheduler (--scheduler tcp://HOST:8786). Every finished run is one row of the Parquet table
DIR/results/ (parameters, every metric of summary.json, status, wall time), written as it
arrives; running the command again skips the runs already there. ``solartrack sweep report
DIR`` writes DIR/report/ (Pareto fronts, best configurations, sensitivities).

Example: solartrack sweep config/sweeps/seasons.yaml --out runs/seasons --workers 2
"""

import sys

from solartrack_cli.errors import ArgumentError


def add_arguments(parser):
    """
    Declare the arguments of ``solartrack sweep``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.

    """
    parser.add_argument('spec', metavar='SPEC.yaml|report',
                        help="the study's spec file, or 'report' followed by DIR")
    parser.add_argument('dir', nargs='?', metavar='DIR', help='(report) the sweep directory')
    parser.add_argument('--out', help='output directory (results/, bags/, sweep.json)')
    parser.add_argument('--scheduler', default='local',
                        help="'local' (default: a LocalCluster on this machine) or the address "
                             'of a Dask scheduler, tcp://HOST:PORT')
    parser.add_argument('--workers', type=int,
                        help='local worker processes (default: the number of cores)')
    parser.add_argument('--dashboard', default=':8787',
                        help="local dashboard address (default :8787; ':0' any free port)")
    parser.add_argument('--retry-failed', action='store_true',
                        help='run the points recorded as failed again')
    parser.add_argument('--dry-run', action='store_true',
                        help='validate the spec and list the points to run, run nothing')
    parser.add_argument('--error-bound-deg', type=float,
                        help='(report) bound on the settled max pointing error (default: the '
                             "spec's error_bound_deg, else 0.5) [deg]")
    parser.add_argument('--quiet', action='store_true', help='no progress bar')


def run(args):
    """
    Run ``solartrack sweep``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    int
        0 when every run finished, 1 when one failed.

    """
    if args.spec == 'report':
        if not args.dir:
            raise ArgumentError('DIR', 'sweep report needs the sweep directory')
        from solartrack_studies.report import write_report

        index = write_report(args.dir, error_bound_deg=args.error_bound_deg)
        print(f'report: {index}')
        return 0
    if args.dir:
        raise ArgumentError('DIR', f'unexpected {args.dir!r} (only sweep report takes DIR)')
    if not args.out:
        raise ArgumentError('--out', 'is required')
    if args.workers is not None and args.workers < 1:
        raise ArgumentError('--workers', f'must be >= 1, got {args.workers}')
    if args.scheduler != 'local' and '://' not in args.scheduler:
        raise ArgumentError('--scheduler', f"expected 'local' or tcp://HOST:PORT, got "
                            f'{args.scheduler!r}')
    import json
    from pathlib import Path

    from solartrack_cli.cli import output_directory
    from solartrack_studies import spec, store
    from solartrack_studies.point import software_version
    import yaml

    study = spec.load(args.spec)
    version = software_version()
    out = Path(args.out)
    done = store.finished_keys(out, args.retry_failed) if out.is_dir() else set()
    keys = [p.key(version) for p in study.points]
    todo = sum(1 for k in dict.fromkeys(keys) if k not in done)
    print(f'sweep: {len(study.points)} points ({", ".join(study.axes) or "base only"}), '
          f'{len(study.points) - todo} already done, {todo} to run; version {version}')
    if args.dry_run:
        for point, key in zip(study.points, keys):
            mark = 'done' if key in done else 'todo'
            print(f'  {key} {mark} {point.scenario.name} day {point.day_of_year} '
                  f'{point.scenario.start_h:.4f}-{point.scenario.end_h:.4f} h '
                  f'{dict(point.controller_fields) or ""}{list(point.plant_fields) or ""}')
        return 0
    output_directory('--out', out)
    with open(args.spec, encoding='utf-8') as stream:
        doc = yaml.safe_load(stream)
    (out / 'sweep.json').write_text(json.dumps(
        {'spec': doc, 'spec_path': str(args.spec), 'axes': list(study.axes),
         'error_bound_deg': study.error_bound_deg, 'version': version}, indent=2,
        default=str) + '\n')
    if todo == 0:
        print(f'nothing to run; results in {store.results_dir(out)}')
        return 0
    from solartrack_studies.execute import execute, open_client

    client, cluster = open_client(args.scheduler, args.workers, args.dashboard)
    try:
        n = len(client.scheduler_info().get('workers', {}))
        print(f'dask: scheduler {client.scheduler.address}, {n} workers, dashboard '
              f'{client.dashboard_link}', flush=True)
        counts = execute(study, out, client, version, args.retry_failed, quiet=args.quiet)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    print(f'sweep: {counts["ok"]} ok, {counts["failed"]} failed, {counts["skipped"]} skipped, '
          f'{counts["wall_s"]:.1f} s; results in {store.results_dir(out)} '
          f"(pandas.read_parquet('{store.results_dir(out)}'))")
    if counts['failed']:
        frame = store.read(out)
        for _, row in frame[frame['status'] == 'failed'].iterrows():
            print(f'solartrack sweep: error: {row["key"]} {row["controller"]}: {row["error"]}',
                  file=sys.stderr)
    return 1 if counts['failed'] else 0
