"""
Run a study's points on a dask.distributed cluster, skipping those already in the table.

Each point is one task (:func:`run_task`, one offline engine run); its row is written to the
results table as soon as it arrives, so a killed sweep loses at most the runs in flight. A run
that raises becomes a row with status ``failed`` and its one-line error; a worker that dies
(killed, out of memory) has its tasks rescheduled by the Dask scheduler on another worker, up
to ``distributed.scheduler.allowed-failures`` times (3 unless configured), after which the
point is recorded as failed with the scheduler's reason.
"""

import math
import sys
import time


def one_line(error):
    """Return an exception as ``Type: first line of the message``."""
    text = str(error).strip().splitlines()
    return f'{type(error).__name__}: {text[0] if text else ""}'.rstrip(': ')


def run_task(point, key, version, bag_dir=None):
    """
    Run one point and return its table row; never raises for an error of the run.

    Parameters
    ----------
    point : solartrack_studies.point.Point
        The point.
    key : str
        Its key.
    version : str
        The software version the key was made with.
    bag_dir : str, optional
        Where to write its bag.

    Returns
    -------
    dict
        ``key``, ``status`` (``ok`` or ``failed``), ``error``, the metrics, ``wall_s``, the
        worker's address and resident memory.

    """
    import os

    import psutil
    from solartrack_studies.point import run_point

    t0 = time.perf_counter()
    row = {'key': key, 'version': version, 'bag': bag_dir}
    try:
        row.update(run_point(point, bag_dir))
        row['status'] = 'ok'
    except Exception as error:  # recorded per point; the sweep goes on
        row.update(status='failed', error=one_line(error), wall_s=time.perf_counter() - t0)
    try:
        from distributed import get_worker

        row['worker'] = get_worker().address
    except (ImportError, ValueError):
        row['worker'] = f'pid {os.getpid()}'
    row['worker_rss_bytes'] = psutil.Process().memory_info().rss
    return row


class Progress:
    """A one-line progress bar with rate and ETA on a stream (redrawn in place on a tty)."""

    def __init__(self, total, stream=sys.stderr, period_s=2.0, skipped=0):
        self.total = total
        self.stream = stream
        self.period_s = period_s
        self.skipped = skipped
        self.done = 0
        self.failed = 0
        self.t0 = time.perf_counter()
        self.last = -math.inf
        self.tty = getattr(stream, 'isatty', lambda: False)()

    def update(self, failed=False, force=False):
        """Count one finished run and redraw at most every ``period_s``."""
        self.done += 1
        self.failed += bool(failed)
        now = time.perf_counter()
        if not force and now - self.last < self.period_s and self.done < self.total:
            return
        self.last = now
        end = '' if self.tty else '\n'
        self.stream.write(('\r' if self.tty else '') + self.line(now) + end)
        self.stream.flush()

    def line(self, now=None):
        """Return the progress line."""
        elapsed = (now or time.perf_counter()) - self.t0
        frac = self.done / self.total if self.total else 1.0
        width = 30
        bar = '#' * int(round(frac * width))
        eta = elapsed / self.done * (self.total - self.done) if self.done else math.nan
        eta_text = '?' if not math.isfinite(eta) else _duration(eta)
        return (f'[{bar:<{width}s}] {self.done}/{self.total} runs ({self.failed} failed, '
                f'{self.skipped} done before) {_duration(elapsed)} elapsed, ETA {eta_text}')

    def close(self):
        """End the line on a tty."""
        if self.tty:
            self.stream.write('\n')
            self.stream.flush()


def _duration(seconds):
    seconds = int(round(seconds))
    h, rem = divmod(seconds, 3600)
    m, s = divmod(rem, 60)
    return f'{h:d}:{m:02d}:{s:02d}'


def open_client(scheduler='local', workers=None, dashboard_address=':8787'):
    """
    Connect to a Dask scheduler, or start a LocalCluster on this machine.

    Parameters
    ----------
    scheduler : str
        ``'local'`` (a LocalCluster of ``workers`` single-threaded worker processes) or the
        address of a running scheduler (``tcp://host:8786``).
    workers : int, optional
        Local worker processes (default: the number of cores); ignored for a remote
        scheduler.
    dashboard_address : str or None
        The local cluster's dashboard (``':0'``: any free port; None: none).

    Returns
    -------
    tuple
        (distributed.Client, the LocalCluster or None); close both.

    """
    import os

    from distributed import Client, LocalCluster

    if scheduler == 'local':
        n = workers or os.cpu_count() or 1
        # One thread per worker: a run is one jitted loop that holds the GIL.
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               dashboard_address=dashboard_address, memory_limit=0)
        return Client(cluster), cluster
    return Client(scheduler), None


def execute(study, out, client, version, retry_failed=False, progress_stream=sys.stderr,
            quiet=False, task=run_task):
    """
    Run the points of a study not yet in its table, writing each row as it arrives.

    Parameters
    ----------
    study : solartrack_studies.spec.Study
        The parsed spec.
    out : path-like
        Output directory (results/, bags/).
    client : distributed.Client
        Where to run.
    version : str
        Software version (solartrack_studies.point.software_version).
    retry_failed : bool
        Run the points recorded as failed again.
    progress_stream : file
        Where the progress bar goes.
    quiet : bool
        No progress bar.
    task : callable
        The task run per point (:func:`run_task`; tests wrap it).

    Returns
    -------
    dict
        ``submitted``, ``skipped``, ``ok``, ``failed`` counts and ``wall_s``.

    """
    from pathlib import Path

    from distributed import as_completed
    from solartrack_studies import store

    out = Path(out)
    done = store.finished_keys(out, retry_failed)
    writer = store.Writer(out, store.schema(study))
    todo = []
    for point, params, bag in zip(study.points, study.params, study.bags):
        key = point.key(version)
        if key in done:
            continue
        done.add(key)  # one task per key even if two points hash alike
        bag_dir = str(out / 'bags' / f'{point.scenario.name}-{key}') if bag else None
        todo.append((key, point, params, bag_dir))
    skipped = len(study.points) - len(todo)
    t0 = time.perf_counter()
    progress = None if quiet else Progress(len(todo), progress_stream, skipped=skipped)
    futures = {}
    for key, point, params, bag_dir in todo:
        future = client.submit(task, point, key, version, bag_dir, key=f'sweep-{key}',
                               pure=False)
        futures[future] = (key, point, params, bag_dir)
    counts = {'ok': 0, 'failed': 0}
    try:
        for future in as_completed(futures):
            key, point, params, bag_dir = futures.pop(future)
            try:
                row = future.result()
            except Exception as error:  # the task itself was lost (KilledWorker, ...)
                row = {'key': key, 'version': version, 'status': 'failed',
                       'error': one_line(error), 'bag': bag_dir}
            row.update(store.scenario_columns(point))
            row.update({k: store.param_value(params.get(k))
                        for k in store.param_columns(study)})
            row['config_json'] = _config_json(point)
            row['finished_unix_s'] = time.time()
            writer.write(row)
            counts[row['status']] += 1
            if progress is not None:
                progress.update(failed=row['status'] != 'ok')
    finally:
        for future in futures:
            future.cancel()
        if progress is not None:
            progress.close()
        writer.merge()
    return {'submitted': len(todo), 'skipped': skipped, **counts,
            'wall_s': time.perf_counter() - t0}


def _config_json(point):
    import json

    return json.dumps(point.config_dict(), sort_keys=True)
