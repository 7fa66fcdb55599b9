"""
The results table of a study: Parquet, written row by row, read back whole with pandas.

The table is the directory ``DIR/results/`` (a Parquet dataset: ``pandas.read_parquet(DIR /
'results')`` reads it as one table). Each finished run is written at once as a small part
file (written to a temporary name, then renamed, so a killed sweep never leaves half a file);
at the end of a sweep the parts are merged into one file. A key may appear twice only between a
merge's rename and its deletion of the parts: :func:`read` keeps the last row of each key.
"""

import json
import math
import os
from pathlib import Path
import time
import uuid

#: Columns of every row besides the parameters and the metrics.
STATUS_COLUMNS = ('key', 'status', 'error', 'wall_s', 'version', 'worker', 'worker_rss_bytes',
                  'bag', 'finished_unix_s', 'config_json')
#: The resolved scenario columns every row has (degrees and hours at this human edge).
SCENARIO_COLUMNS = ('controller', 'case', 'seed', 'latitude_deg', 'longitude_deg',
                    'day_of_year', 'start_h', 'end_h', 'algorithm', 'night', 'sensor',
                    'settle_s', 'warmup_s')


def results_dir(out):
    """Return the results dataset directory of a sweep's output directory."""
    return Path(out) / 'results'


def scenario_columns(point):
    """
    Return the resolved scenario columns of a point.

    Parameters
    ----------
    point : solartrack_studies.point.Point
        The point.

    Returns
    -------
    dict
        :data:`SCENARIO_COLUMNS` -> value.

    """
    sc = point.scenario
    return {'controller': sc.controller, 'case': sc.case, 'seed': sc.seed,
            'latitude_deg': math.degrees(point.latitude_rad),
            'longitude_deg': math.degrees(point.longitude_rad),
            'day_of_year': point.day_of_year, 'start_h': sc.start_h, 'end_h': sc.end_h,
            'algorithm': sc.algorithm, 'night': sc.night, 'sensor': sc.sensor,
            'settle_s': sc.settle_s, 'warmup_s': sc.warmup_s}


_STRING = ('key', 'status', 'error', 'version', 'worker', 'bag', 'config_json', 'controller',
           'case', 'algorithm', 'night', 'sensor')
_INTEGER = ('seed', 'day_of_year', 'worker_rss_bytes', 'steps', 'faults', 'settled_samples')


def param_columns(study):
    """Return the parameter columns of a study: its varied axes not already resolved."""
    return [a for a in study.axes if a not in SCENARIO_COLUMNS]


def schema(study):
    """
    Return the Arrow schema of a study's table (every part file has exactly these columns).

    Parameters
    ----------
    study : solartrack_studies.spec.Study
        The parsed spec.

    Returns
    -------
    pyarrow.Schema
        Status, scenario, parameter and metric columns.

    """
    import pyarrow as pa
    from solartrack_studies.point import metric_columns

    fields = []
    for name in (*STATUS_COLUMNS, *SCENARIO_COLUMNS):
        kind = pa.string() if name in _STRING else (
            pa.int64() if name in _INTEGER else pa.float64())
        fields.append(pa.field(name, kind))
    for name in param_columns(study):
        values = [param_value(p.get(name)) for p in study.params]
        numeric = all(v is None or (isinstance(v, (int, float)) and not isinstance(v, bool))
                      for v in values)
        fields.append(pa.field(name, pa.float64() if numeric else pa.string()))
    for name in metric_columns():
        fields.append(pa.field(name, pa.int64() if name in _INTEGER else pa.float64()))
    return pa.schema(fields)


def param_value(value):
    """Return a parameter as a table cell: numbers and strings as they are, the rest JSON."""
    if value is None or isinstance(value, (str, float)) or (
            isinstance(value, int) and not isinstance(value, bool)):
        return value
    return json.dumps(value)


class Writer:
    """
    Write rows of a study into its results directory, each at once, merged at the end.

    Parameters
    ----------
    out : path-like
        The sweep's output directory.
    table_schema : pyarrow.Schema
        The columns (:func:`schema`); a row's missing columns are null.

    """

    def __init__(self, out, table_schema):
        self.schema = table_schema
        self.dir = results_dir(out)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.parts = []

    def write(self, row):
        """
        Write one row as a part file.

        Parameters
        ----------
        row : dict
            Column -> value (None for missing).

        """
        import pyarrow as pa

        name = f'part-{time.time_ns():020d}-{uuid.uuid4().hex[:8]}.parquet'
        cells = {f.name: row.get(f.name) for f in self.schema}
        for key, value in cells.items():
            if isinstance(value, float) and math.isnan(value):
                cells[key] = None
        self._write(pa.Table.from_pylist([cells], schema=self.schema), name)
        self.parts.append(self.dir / name)

    def _write(self, table, name):
        import pyarrow.parquet as pq

        tmp = self.dir / f'.{name}.tmp'
        pq.write_table(table, tmp)
        os.replace(tmp, self.dir / name)

    def merge(self):
        """
        Merge every file of the results directory into one (rows de-duplicated by key).

        Returns
        -------
        pathlib.Path or None
            The merged file, None when there was nothing.

        """
        files = sorted(self.dir.glob('*.parquet'))
        if len(files) <= 1:
            return files[0] if files else None
        import pyarrow as pa

        frame = read(self.dir.parent)
        name = f'merged-{time.time_ns():020d}.parquet'
        self._write(pa.Table.from_pandas(frame, preserve_index=False), name)
        for path in files:
            path.unlink()
        self.parts = []
        return self.dir / name


def read(out):
    """
    Read a study's results table.

    Parameters
    ----------
    out : path-like
        The sweep's output directory.

    Returns
    -------
    pandas.DataFrame
        One row per key (the last written), empty when nothing is there yet.

    """
    import pandas as pd

    files = sorted(results_dir(out).glob('*.parquet'))
    if not files:
        return pd.DataFrame(columns=list(STATUS_COLUMNS))
    # Read file by file: a study extended with a new axis adds a column to its later files.
    frames = [pd.read_parquet(f, engine='pyarrow') for f in files]
    frame = pd.concat(frames, ignore_index=True, sort=False)
    frame = frame.sort_values('finished_unix_s', kind='stable')
    return frame.drop_duplicates('key', keep='last').reset_index(drop=True)


def finished_keys(out, retry_failed=False):
    """
    Return the keys of the runs already in the table.

    Parameters
    ----------
    out : path-like
        The sweep's output directory.
    retry_failed : bool
        Leave out the failed runs (so they run again).

    Returns
    -------
    set of str
        Keys.

    """
    frame = read(out)
    if frame.empty:
        return set()
    if retry_failed:
        frame = frame[frame['status'] == 'ok']
    return set(frame['key'])
