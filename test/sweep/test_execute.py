"""Sweep execution on Dask: rows, failures, resume, a lost worker; the table read by pandas."""

import io
import os

import pandas as pd
import pytest
from solartrack_studies import execute as ex
from solartrack_studies import spec, store
from solartrack_studies.point import run_point

distributed = pytest.importorskip('distributed')

BASE = {'start': '11:00', 'end': '11:00.1'}   # 6 s windows


def _study():
    return spec.parse({'base': dict(BASE), 'list': [
        {'controller': 'aadrc'}, {'controller': 'pid'}, {'controller': 'pid', 'seed': 1,
                                                         'noise_deg': 0.02},
        # Beyond the plant's sub-step limit (h lambda > 2e5 at 1 ms): the step is refused.
        {'controller': 'ladrc', 'plant.gravity_m_s2': 1.0e16},
    ]})


RUN_KEYS = []


def _recording_task(point, key, version, bag_dir=None):
    RUN_KEYS.append(key)
    return ex.run_task(point, key, version, bag_dir)


@pytest.fixture(scope='module')
def threads_client():
    # In-process workers: the recording task sees the test's list.
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=':0') as cluster, \
            distributed.Client(cluster) as client:
        yield client


def test_rows_failure_and_resume(tmp_path, threads_client):
    study = _study()
    RUN_KEYS.clear()
    counts = ex.execute(study, tmp_path, threads_client, 'test-v1', quiet=True,
                        task=_recording_task)
    assert counts['ok'] == 3 and counts['failed'] == 1 and counts['skipped'] == 0
    keys = [p.key('test-v1') for p in study.points]
    assert sorted(RUN_KEYS) == sorted(keys)
    table = pd.read_parquet(tmp_path / 'results')        # pandas reads the dataset directly
    assert len(table) == 4 and set(table['key']) == set(keys)
    failed = table[table['status'] == 'failed']
    assert list(failed['controller']) == ['ladrc']
    error = failed['error'].iloc[0]
    assert error.startswith('EngineError: ladrc-undisturbed: the plant integration failed')
    assert '\n' not in error
    ok = table.set_index('key').loc[keys[2]]
    direct = run_point(study.points[2])
    for column in ('pointing_error_rms_rad', 'settled_pointing_error_max_rad',
                   'electrical_energy_wh', 'dni_loss_wh_m2', 'control_effort_nm2_s'):
        assert ok[column] == direct[column] or (pd.isna(ok[column]) and pd.isna(direct[column]))
    assert ok['seed'] == 1 and ok['day_of_year'] == 93 and ok['status'] == 'ok'

    # Lose two finished rows (as if killed before they were written), then run again: exactly
    # those two run; the failed point is not retried unless asked.
    kept = table[~table['key'].isin(keys[:2])]
    for path in (tmp_path / 'results').glob('*.parquet'):
        path.unlink()
    kept.to_parquet(tmp_path / 'results' / 'part-kept.parquet', index=False)
    RUN_KEYS.clear()
    counts = ex.execute(study, tmp_path, threads_client, 'test-v1', quiet=True,
                        task=_recording_task)
    assert sorted(RUN_KEYS) == sorted(keys[:2])
    assert counts['skipped'] == 2
    assert len(store.read(tmp_path)) == 4
    RUN_KEYS.clear()
    ex.execute(study, tmp_path, threads_client, 'test-v1', quiet=True, task=_recording_task)
    assert RUN_KEYS == []
    ex.execute(study, tmp_path, threads_client, 'test-v1', retry_failed=True, quiet=True,
               task=_recording_task)
    assert RUN_KEYS == [keys[3]]
    # Another software version is another key: everything runs again.
    RUN_KEYS.clear()
    ex.execute(study, tmp_path, threads_client, 'test-v2', quiet=True, task=_recording_task)
    assert len(RUN_KEYS) == 4
    assert len(store.read(tmp_path)) == 8


def test_progress_line_has_an_eta():
    stream = io.StringIO()
    bar = ex.Progress(4, stream, period_s=0.0, skipped=1)
    bar.update()
    bar.update(failed=True)
    line = stream.getvalue().splitlines()[-1]
    assert '2/4 runs (1 failed, 1 done before)' in line and 'ETA 0:00:' in line


def test_a_lost_worker_is_retried_on_a_process_cluster(tmp_path):
    marker = tmp_path / 'killed-once'
    study = spec.parse({'base': dict(BASE), 'grid': {'controller': ['pid', 'aadrc']}})

    def dies_once(point, key, version, bag_dir=None):
        # The first attempt of the pid point kills its worker process outright.
        if point.scenario.controller == 'pid' and not marker.exists():
            marker.write_text('x')
            os._exit(1)
        from solartrack_studies.execute import run_task

        return run_task(point, key, version, bag_dir)

    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=':0') as cluster, \
            distributed.Client(cluster) as client:
        counts = ex.execute(study, tmp_path / 'out', client, 'v', quiet=True, task=dies_once)
    assert marker.exists()
    assert counts['ok'] == 2 and counts['failed'] == 0
    table = store.read(tmp_path / 'out')
    assert sorted(table['controller']) == ['aadrc', 'pid']
    direct = run_point(study.points[0])
    row = table[table['controller'] == 'pid'].iloc[0]
    assert row['pointing_error_max_rad'] == direct['pointing_error_max_rad']
    assert row['worker_rss_bytes'] > 10e6


def test_selected_points_keep_their_bags(tmp_path, threads_client):
    from solartrack_bag.reader import read_run_metadata

    study = spec.parse({'base': dict(BASE), 'grid': {'controller': ['pid', 'ladrc']},
                        'bags': [{'controller': 'pid'}]})
    ex.execute(study, tmp_path, threads_client, 'v', quiet=True)
    table = store.read(tmp_path).set_index('controller')
    assert pd.isna(table.loc['ladrc', 'bag'])
    bag = table.loc['pid', 'bag']
    assert bag.startswith(str(tmp_path / 'bags' / 'pid-undisturbed-'))
    assert (tmp_path / 'bags').is_dir() and len(list((tmp_path / 'bags').iterdir())) == 1
    assert read_run_metadata(bag)['scenario']['controller'] == 'pid'
