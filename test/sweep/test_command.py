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


def test_a_sweep_runs_on_a_separate_scheduler_and_worker(tmp_path):
    # --scheduler tcp://HOST:PORT, as on other machines: a `dask scheduler` and a `dask
    # worker` started by hand (here on the loopback interface), the sweep only a client.
    import json
    import time

    import pandas as pd

    dask = os.path.join(os.path.dirname(sys.executable), 'dask')
    info = tmp_path / 'scheduler.json'
    started = []
    try:
        started.append(subprocess.Popen(
            [dask, 'scheduler', '--host', '127.0.0.1', '--port', '0', '--no-dashboard',
             '--scheduler-file', str(info)], stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL, cwd=tmp_path))
        deadline = time.monotonic() + 60
        while not info.exists() or not info.read_text().strip():
            assert time.monotonic() < deadline, 'the scheduler wrote no address'
            time.sleep(0.2)
        time.sleep(0.2)
        address = json.loads(info.read_text())['address']
        assert address.startswith('tcp://127.0.0.1:')
        started.append(subprocess.Popen(
            [dask, 'worker', address, '--nworkers', '1', '--nthreads', '1',
             '--no-dashboard', '--host', '127.0.0.1'], stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL, cwd=tmp_path))
        spec = tmp_path / 'one.yaml'
        spec.write_text('base: {start: "11:00", end: "11:00.1"}\ngrid: {controller: [pid]}\n')
        result = _run(str(spec), '--out', str(tmp_path / 'out'), '--scheduler', address)
        assert result.returncode == 0, result.stderr
        assert address in result.stdout and '1 ok, 0 failed, 0 skipped' in result.stdout
        table = pd.read_parquet(tmp_path / 'out' / 'results')
        assert list(table['status']) == ['ok'] and list(table['controller']) == ['pid']
        assert table['worker'][0].startswith('tcp://127.0.0.1:')
    finally:
        for process in reversed(started):
            process.terminate()
            try:
                process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()


def test_a_killed_sweep_loses_only_the_runs_in_flight(tmp_path):
    # SIGKILL to the sweep and its whole local cluster once the first row is on disk: the
    # rows written stay readable, and the second run does exactly the points not in them.
    import signal
    import time

    import pandas as pd

    spec = tmp_path / 'four.yaml'
    spec.write_text('base: {start: "11:00", end: "11:00.1"}\n'
                    'grid: {controller: [pid, ladrc], seed: [1, 2]}\n')
    out = tmp_path / 'out'
    args = (str(spec), '--out', str(out), '--workers', '1', '--dashboard', ':0', '--quiet')
    process = subprocess.Popen([SOLARTRACK, 'sweep', *args], cwd=REPO,
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                               start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while not list((out / 'results').glob('part-*.parquet')):
            assert process.poll() is None, 'the sweep ended before it was killed'
            assert time.monotonic() < deadline, 'no row written in 120 s'
            time.sleep(0.05)
    finally:
        os.killpg(process.pid, signal.SIGKILL)
        process.wait()
    kept = pd.read_parquet(out / 'results')
    assert 1 <= len(kept) < 4 and set(kept['status']) == {'ok'}
    second = _run(*args)
    assert second.returncode == 0, second.stderr
    assert f'{len(kept)} already done, {4 - len(kept)} to run' in second.stdout
    table = pd.read_parquet(out / 'results')
    assert len(table) == 4 and table['key'].is_unique and set(table['status']) == {'ok'}
    assert set(kept['key']) <= set(table['key'])
    # The rows kept from the killed run are the same rows, not runs done again.
    again = table.set_index('key').loc[list(kept['key']), 'finished_unix_s']
    assert list(again) == list(kept.set_index('key')['finished_unix_s'])
