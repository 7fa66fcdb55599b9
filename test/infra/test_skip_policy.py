"""
The skip policy (test/skip_policy.py) fails a strict run on an unlisted skip, and only then.

Each case runs a small suite in a subprocess, with the plugin registered as test/conftest.py
registers it, in one process and under pytest-xdist (the workers' skips reach the controller).
"""

import os
import subprocess
import sys
import textwrap

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
POLICY = os.path.join(os.path.dirname(HERE), 'skip_policy.py')

SUITE = """
import pytest

def test_runs():
    assert True

def test_needs_a_tool():
    pytest.skip('the frobnicator is not installed')
"""


def run_suite(tmp_path, strict, allowed, *args):
    (tmp_path / 'conftest.py').write_text(textwrap.dedent(f"""
        import importlib.util
        spec = importlib.util.spec_from_file_location('policy', {POLICY!r})
        policy = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(policy)

        def pytest_configure(config):
            config.pluginmanager.register(policy.SkipPolicy(allowed={allowed!r}))
    """))
    (tmp_path / 'test_small.py').write_text(SUITE)
    env = {k: v for k, v in os.environ.items() if k != 'SOLARTRACK_STRICT_SKIPS'}
    if strict:
        env['SOLARTRACK_STRICT_SKIPS'] = '1'
    return subprocess.run([sys.executable, '-m', 'pytest', '-p', 'no:cacheprovider',
                           '-p', 'no:randomly', str(tmp_path), *args], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize('workers', [[], ['-n', '2']], ids=['one-process', 'xdist'])
def test_an_unlisted_skip_fails_a_strict_run(tmp_path, workers):
    result = run_suite(tmp_path, True, [], *workers)
    assert result.returncode == 1, result.stdout[-2000:]
    assert 'NOT ALLOWED: the frobnicator is not installed' in result.stdout
    assert '1 passed, 1 skipped' in result.stdout


@pytest.mark.parametrize('workers', [[], ['-n', '2']], ids=['one-process', 'xdist'])
def test_an_allowed_skip_passes_and_is_listed(tmp_path, workers):
    result = run_suite(tmp_path, True, [('frobnicator', 'CI has none')], *workers)
    assert result.returncode == 0, result.stdout[-2000:]
    assert 'allowed: the frobnicator is not installed' in result.stdout


def test_a_lax_run_lists_the_skip_and_passes(tmp_path):
    result = run_suite(tmp_path, False, [])
    assert result.returncode == 0, result.stdout[-2000:]
    assert 'NOT ALLOWED: the frobnicator is not installed' in result.stdout


def test_a_failing_run_keeps_its_failure(tmp_path):
    (tmp_path / 'test_bad.py').write_text('def test_bad():\n    assert False\n')
    result = run_suite(tmp_path, True, [('frobnicator', 'CI has none')])
    assert result.returncode == 1, result.stdout[-2000:]
