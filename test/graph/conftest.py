"""
Fixtures of the live-graph tests: run ``solartrack up`` and read what it left.

Every run gets the test's own ROS_DOMAIN_ID and loopback-only discovery (``ros_env``).
"""

import json
import os
import subprocess
import sys

import pytest


class UpRun:
    """The outcome of one ``solartrack up``."""

    def __init__(self, result, run_dir, bag):
        self.returncode = result.returncode
        self.stdout = result.stdout
        self.stderr = result.stderr
        self.run_dir = run_dir
        self.bag = bag
        path = os.path.join(run_dir, 'summary.json')
        self.summary = json.load(open(path)) if os.path.exists(path) else None

    def log(self, node):
        """Return one node's log text."""
        with open(os.path.join(self.run_dir, 'logs', f'{node}.log'), encoding='utf-8') as f:
            return f.read()

    def explain(self):
        """Return what to print when a check fails: output and the nodes' log tails."""
        logs = ''
        directory = os.path.join(self.run_dir, 'logs')
        if os.path.isdir(directory):
            for name in sorted(os.listdir(directory)):
                if name.endswith('.log'):
                    with open(os.path.join(directory, name), encoding='utf-8') as f:
                        logs += f'\n--- {name}\n' + ''.join(f.readlines()[-15:])
        return f'exit {self.returncode}\n{self.stdout[-2000:]}\n{self.stderr[-3000:]}{logs}'


@pytest.fixture
def run_up(ros_env, tmp_path):
    """Return ``run(*args, timeout=...) -> UpRun``: solartrack up in a private domain."""
    def run(*args, timeout=240, record=True, name='run', env=None):
        bag = str(tmp_path / name) if record else None
        command = [os.path.join(os.path.dirname(sys.executable), 'solartrack'), 'up',
                   '--quiet', *args]
        env = dict(ros_env, TMPDIR=str(tmp_path), **(env or {}))
        if record:
            command += ['--record', bag]
        result = subprocess.run(command, env=env, capture_output=True, text=True,
                                timeout=timeout)
        if record:
            run_dir = bag + '.run'
        else:
            dirs = sorted((p for p in tmp_path.iterdir() if p.name.startswith('solartrack-up-')),
                          key=lambda p: p.stat().st_mtime)
            run_dir = str(dirs[-1]) if dirs else str(tmp_path)
        return UpRun(result, run_dir, bag)
    return run


@pytest.fixture
def spawn():
    """
    Return a Popen-like starter whose processes are stopped when the test ends.

    ``spawn(command, **popen_kwargs)`` returns the Popen. Whatever the test's outcome, a
    process still running at teardown gets SIGINT, then SIGKILL after 10 s, so that nothing a
    test started outlives it.
    """
    import signal
    started = []

    def start(command, **kwargs):
        process = subprocess.Popen(command, **kwargs)
        started.append(process)
        return process
    yield start
    for process in started:
        if process.poll() is None:
            process.send_signal(signal.SIGINT)
            try:
                process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
