"""The solartrack sweep command line: a refused spec, a dry run of the issue's example."""

import os
import subprocess
import sys

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SOLARTRACK = os.path.join(os.path.dirname(sys.executable), 'solartrack')


def _run(*args):
    return subprocess.run([SOLARTRACK, 'sweep', *args], capture_output=True, text=True,
                          cwd=REPO, timeout=120)


def test_invalid_spec_is_refused_before_anything_runs(tmp_path):
    spec = tmp_path / 'bad.yaml'
    spec.write_text('base: {start: "11:00", end: "11:10"}\n'
                    'grid: {controller: [aadrc, pid], pid.kp_nm_rad: [[1, 1], [-1, 1]]}\n')
    result = _run(str(spec), '--out', str(tmp_path / 'out'))
    assert result.returncode == 2, result.stderr
    line = result.stderr.strip().splitlines()[-1]
    assert 'point 3' in line and 'kp_nm_rad' in line
    assert not (tmp_path / 'out').exists()


def test_dry_run_of_the_issue_example(tmp_path):
    spec = tmp_path / 'issue.yaml'
    spec.write_text('base: {config: config/paper.yaml, start: "11:00", end: "11:10"}\n'
                    'grid: {controller: [aadrc, pid], day_of_year: [93, 180]}\n')
    result = _run(str(spec), '--out', str(tmp_path / 'out'), '--dry-run')
    assert result.returncode == 0, result.stderr
    assert '8 points (case, controller, day_of_year), 0 already done, 8 to run' in result.stdout
    assert result.stdout.count(' todo ') == 8


def test_a_sweep_runs_on_a_local_cluster_and_a_second_run_skips_it(tmp_path):
    import pandas as pd

    spec = tmp_path / 'two.yaml'
    spec.write_text('base: {start: "11:00", end: "11:00.1"}\n'
                    'grid: {controller: [pid, ladrc]}\n')
    out = tmp_path / 'out'
    args = (str(spec), '--out', str(out), '--workers', '1', '--dashboard', ':0')
    first = _run(*args)
    assert first.returncode == 0, first.stderr
    assert 'dashboard http://' in first.stdout
    assert '2 ok, 0 failed, 0 skipped' in first.stdout
    assert '2/2 runs (0 failed, 0 done before)' in first.stderr and 'ETA' in first.stderr
    table = pd.read_parquet(out / 'results')
    assert sorted(table['controller']) == ['ladrc', 'pid']
    second = _run(*args)
    assert second.returncode == 0
    assert '2 already done, 0 to run' in second.stdout and 'nothing to run' in second.stdout
