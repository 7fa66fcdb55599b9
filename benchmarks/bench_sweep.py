"""
Benchmark solartrack sweep: throughput with 1 and 2 local workers, overhead, memory per worker.

Run ``python benchmarks/bench_sweep.py`` (default: 8 points of a 20 min window, the four
controllers x two days, disturbed case). Prints:

- the bare engine: every point run in this process (solartrack_studies.point.run_point,
  the same call a task makes), after a warm-up, summed;
- per worker count: the sweep layer's wall time for the same points on a fresh LocalCluster
  (every worker warmed by one tiny run first, so the first import and numba cache load are
  left out: they are a one-off cost per worker, printed separately), throughput in
  controller-days per hour (a controller-day = the paper's 12 h window, 43.2 M steps) and the
  scaling efficiency against one worker;
- the per-task overhead of the sweep layer (goal < 5 %): the sweep's wall time with 1 worker
  against the sum of the same runs' wall times measured inside the worker (scheduling,
  transfer, the Parquet row), and against the bare runs in this process;
- the peak resident memory of a worker (psutil, sampled at the end of every task).

Asserts nothing: timings on a shared 2-core VM are noisy.
"""

import argparse
import tempfile
import time


def _study(minutes, days):
    from solartrack_studies import spec

    end_min = 12 * 60 + minutes
    return spec.parse({
        'base': {'start': '12:00', 'end': f'{end_min // 60:02d}:{end_min % 60:02d}',
                 'case': 'disturbed'},
        'grid': {'controller': ['aadrc', 'assc', 'ladrc', 'pid'], 'day_of_year': days}})


def _warm(client):
    from solartrack_studies import spec
    from solartrack_studies.execute import run_task

    tiny = spec.parse({'base': {'start': '12:00', 'end': '12:00.05'},
                       'grid': {'controller': ['aadrc', 'ladrc', 'pid']}}).points
    workers = list(client.scheduler_info()['workers'])
    futures = [client.submit(run_task, p, f'warm-{i}-{w}', 'warm', workers=[w], pure=False)
               for w in workers for i, p in enumerate(tiny)]
    client.gather(futures)


def main(argv=None):
    """Run the benchmark and print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--minutes', type=int, default=20, help='window per point [min]')
    parser.add_argument('--days', default='93,180', help='days of year (comma-separated)')
    parser.add_argument('--workers', default='1,2', help='worker counts to measure')
    args = parser.parse_args(argv)

    from distributed import Client, LocalCluster
    from solartrack_studies import store
    from solartrack_studies.execute import execute
    from solartrack_studies.point import run_point

    study = _study(args.minutes, [int(d) for d in args.days.split(',')])
    n = len(study.points)
    sim_h = n * args.minutes / 60.0
    print(f'{n} points of {args.minutes} min (disturbed case), {sim_h:.2f} simulated hours')
    run_point(study.points[0])   # warm this process
    t0 = time.perf_counter()
    for point in study.points:
        run_point(point)
    bare_total = time.perf_counter() - t0
    print(f'bare engine, this process: {bare_total:.2f} s '
          f'({sim_h / 12.0 / (bare_total / 3600.0):.1f} controller-days/h)')
    base = None
    for workers in (int(w) for w in args.workers.split(',')):
        t_start = time.perf_counter()
        with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                          dashboard_address=':0', memory_limit=0) as cluster, \
                Client(cluster) as client:
            t_up = time.perf_counter() - t_start
            t1 = time.perf_counter()
            _warm(client)
            t_warm = time.perf_counter() - t1
            with tempfile.TemporaryDirectory() as out:
                counts = execute(study, out, client, f'bench-{workers}', quiet=True)
                frame = store.read(out)
        wall = counts['wall_s']
        rate = sim_h / 12.0 / (wall / 3600.0)
        base = base or rate
        print(f'{workers} worker(s): cluster start {t_up:.1f} s, first import + kernels '
              f'{t_warm:.1f} s; sweep {wall:.2f} s for {counts["ok"]} runs: {rate:.1f} '
              f'controller-days/h, scaling efficiency {rate / base / workers * 100:.0f} %; '
              f'task wall sum {frame["wall_s"].sum():.2f} s; peak worker RSS '
              f'{frame["worker_rss_bytes"].max() / 2**20:.0f} MiB')
        if workers == 1:
            inside = frame['wall_s'].sum()
            print(f'  sweep-layer overhead per task (1 worker): against the same runs timed '
                  f'inside the worker {(wall - inside) / inside * 100:+.1f} % '
                  f'({(wall - inside) / n * 1e3:+.0f} ms per task); against the bare runs in '
                  f'this process {(wall - bare_total) / bare_total * 100:+.1f} %')


if __name__ == '__main__':
    main()
