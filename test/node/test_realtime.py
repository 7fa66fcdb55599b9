"""
Real-time options of the loop nodes (issue 18, item 7): off by default, refused in one line.

They are applied in the loop thread; where not permitted, the node stops with one line.

The refusals are tested with the system calls replaced (the errors the kernel gives an
unprivileged process), and for real under an unprivileged user where ``setpriv`` exists; the
grants for real where this process may use them (root in CI).
"""

import errno
import os
import shutil
import subprocess
import sys

import pytest
from solartrack_node import realtime
from solartrack_node.params import ParameterError

DEFAULTS = {p.name: p.default for p in realtime.PARAMS}


class Refusing(realtime.System):
    """The system calls as an unprivileged process sees them (ulimit -r 0, ulimit -l 64)."""

    def __init__(self):
        self.calls = []

    def mlockall(self):
        raise OSError(errno.ENOMEM, os.strerror(errno.ENOMEM))

    def set_fifo(self, priority):
        raise PermissionError(errno.EPERM, os.strerror(errno.EPERM))

    def pin(self, cpu):
        self.calls.append(('pin', cpu))

    def allowed_cpus(self):
        return {0, 1}

    def rtprio_limit(self):
        return 0

    def memlock_limit_kb(self):
        return 64


def test_off_by_default_nothing_is_called():
    assert not realtime.requested(DEFAULTS)
    system = Refusing()
    assert realtime.apply(DEFAULTS, system) == ''
    assert system.calls == []


@pytest.mark.parametrize('values, words', [
    ({'realtime.priority': 80}, ['realtime.priority=80', 'SCHED_FIFO is not permitted',
                                 'ulimit -r, is 0', 'CAP_SYS_NICE']),
    ({'realtime.lock_memory': True}, ['realtime.lock_memory=true', 'mlockall failed',
                                      'ENOMEM', 'ulimit -l) is 64 kB', 'CAP_IPC_LOCK']),
    ({'realtime.cpu': 5}, ['realtime.cpu=5', 'CPUs [0, 1] only']),
])
def test_a_refused_option_is_one_line_naming_parameter_value_and_reason(values, words):
    with pytest.raises(ParameterError) as info:
        realtime.apply(dict(DEFAULTS, **values), Refusing())
    message = str(info.value)
    assert '\n' not in message
    for word in words:
        assert word in message, message


def test_the_options_are_declared_read_only_and_bounded():
    by_name = {p.name: p for p in realtime.PARAMS}
    assert all(p.read_only for p in realtime.PARAMS)
    assert (by_name['realtime.priority'].low, by_name['realtime.priority'].high) == (0, 99)
    from solartrack_control.nodes import controller
    from solartrack_sim.nodes import plant, stm32_bridge
    for params in (plant.PARAMS, stm32_bridge.PARAMS, controller.COMMON):
        assert set(by_name) <= {p.name for p in params}


PROBE = """
import os, sys
from solartrack_node import realtime
values = {'realtime.lock_memory': True, 'realtime.priority': 10, 'realtime.cpu': 0}
try:
    print(realtime.apply(values))
except ValueError as error:
    print('REFUSED', error)
    sys.exit(0)
policy = os.sched_getscheduler(0)
print('policy', policy == os.SCHED_FIFO, os.sched_getparam(0).sched_priority,
      sorted(os.sched_getaffinity(0)))
"""


def test_granted_for_real_where_permitted():
    result = subprocess.run([sys.executable, '-c', PROBE], capture_output=True, text=True,
                            timeout=60, check=True)
    if 'REFUSED' in result.stdout:
        pytest.skip(f'this process may not use real-time scheduling: {result.stdout.strip()}')
    lines = result.stdout.strip().splitlines()
    assert lines[0] == 'pinned to CPU 0, memory locked, SCHED_FIFO priority 10'
    assert lines[1] == 'policy True 10 [0]'


@pytest.mark.skipif(shutil.which('setpriv') is None or os.geteuid() != 0,
                    reason='needs setpriv and root to run the probe as an unprivileged user')
def test_refused_for_real_as_an_unprivileged_user():
    probe = PROBE.replace("'realtime.lock_memory': True, ", '')
    probe = probe.replace(", 'realtime.cpu': 0", '')
    result = subprocess.run(['setpriv', '--reuid=65534', '--regid=65534', '--clear-groups',
                             '--inh-caps=-all', '--bounding-set=-all', sys.executable, '-c',
                             probe], capture_output=True, text=True, timeout=60,
                            env=dict(os.environ, PYTHONDONTWRITEBYTECODE='1'))
    if result.returncode != 0 and 'Permission denied' in result.stderr:
        pytest.skip(f'the unprivileged user cannot read the venv: {result.stderr[-300:]}')
    assert result.returncode == 0, result.stderr[-2000:]
    assert result.stdout.startswith('REFUSED parameter realtime.priority=10: SCHED_FIFO is not '
                                    'permitted'), result.stdout
