"""The study report: Pareto front against brute force, rank correlations, best configuration."""

import json
import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats
from solartrack_studies import report


def _brute_front(x, y):
    n = len(x)
    out = np.zeros(n, dtype=bool)
    for i in range(n):
        if not (np.isfinite(x[i]) and np.isfinite(y[i])):
            continue
        out[i] = not any(x[j] <= x[i] and y[j] <= y[i] and (x[j] < x[i] or y[j] < y[i])
                         for j in range(n) if np.isfinite(x[j]) and np.isfinite(y[j]))
    return out


@pytest.mark.parametrize('seed', range(5))
def test_pareto_mask_equals_brute_force(seed):
    rng = np.random.default_rng(seed)
    x = rng.integers(0, 8, 60).astype(float)      # ties on purpose
    y = rng.integers(0, 8, 60).astype(float)
    x[::17] = np.nan
    assert np.array_equal(report.pareto_mask(x, y), _brute_front(x, y))


def test_spearman_equals_scipy_and_seasons():
    rng = np.random.default_rng(1)
    x = rng.normal(size=30)
    y = x ** 3 + rng.normal(scale=0.5, size=30)
    assert report.spearman(x, y) == pytest.approx(stats.spearmanr(x, y).statistic, abs=1e-12)
    assert math.isnan(report.spearman([1.0, 1.0, 1.0], [1.0, 2.0, 3.0]))
    assert [report.season(d) for d in (15, 59, 60, 166, 244, 349)] == [
        'Dec-Feb', 'Dec-Feb', 'Mar-May', 'Jun-Aug', 'Sep-Nov', 'Dec-Feb']


def _table(tmp_path):
    rows = []
    rng = np.random.default_rng(2)
    for i, (controller, day, l1) in enumerate(
            [(c, d, g) for c in ('aadrc', 'pid') for d in (15, 180) for g in (0.05, 0.1, 0.2)]):
        err = math.radians(0.1 + 0.5 * (controller == 'pid') + l1) + rng.uniform(0, 1e-4)
        rows.append({'key': f'k{i}', 'status': 'ok', 'controller': controller, 'case': 'x',
                     'day_of_year': day, 'latitude_deg': 19.12, 'longitude_deg': -99.12,
                     'aadrc.l1': l1 if controller == 'aadrc' else np.nan,
                     'settled_pointing_error_max_rad': err,
                     'settled_pointing_error_rms_rad': err / 3,
                     'pointing_error_max_rad': err, 'pointing_error_rms_rad': err / 3,
                     'electrical_energy_wh': 10.0 - 20.0 * l1 + (day == 180),
                     'control_effort_nm2_s': 1.0 / l1, 'dni_loss_wh_m2': err,
                     'finished_unix_s': float(i)})
    rows.append({'key': 'bad', 'status': 'failed', 'error': 'EngineError: x',
                 'controller': 'pid', 'day_of_year': 15, 'finished_unix_s': 99.0})
    (tmp_path / 'results').mkdir()
    pd.DataFrame(rows).to_parquet(tmp_path / 'results' / 'part-0.parquet', index=False)
    (tmp_path / 'sweep.json').write_text(json.dumps(
        {'axes': ['controller', 'day_of_year', 'aadrc.l1'], 'error_bound_deg': 0.25}))


def test_report_best_configuration_and_files(tmp_path):
    _table(tmp_path)
    index = report.write_report(tmp_path)
    out = tmp_path / 'report'
    for name in ('index.html', 'report.md', 'pareto.png', 'sensitivity.png', 'best.csv',
                 'pareto.csv', 'sensitivity.csv'):
        assert (out / name).is_file(), name
    assert index == out / 'index.html'
    best = pd.read_csv(out / 'best.csv')
    # Within 0.25 deg only AADRC with l1 = 0.05 and 0.1; the least energy is l1 = 0.1.
    assert list(best['season']) == ['Dec-Feb', 'Jun-Aug']
    assert list(best['controller']) == ['aadrc', 'aadrc']
    assert list(best['aadrc.l1']) == [0.1, 0.1]
    assert list(best['configurations']) == [4, 4] and list(best['within_bound']) == [2, 2]
    assert list(best['mean_electrical_energy_wh']) == [8.0, 9.0]
    sens = pd.read_csv(out / 'sensitivity.csv').set_index(['parameter', 'controller'])
    assert sens.loc[('aadrc.l1', 'aadrc'), 'electrical_energy_wh'] < -0.5
    assert sens.loc[('aadrc.l1', 'aadrc'), 'settled_pointing_error_max_rad'] > 0.5
    text = (out / 'report.md').read_text()
    assert '12 ok, 1 failed' in text and '0.25 deg' in text
