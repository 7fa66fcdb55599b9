"""The supervisor node's shell: bad parameters refuse the start, naming field and value."""

import os
import subprocess
import sys

import pytest

pytestmark = pytest.mark.graph


@pytest.mark.parametrize('override, text', [
    ('supervisor.wind_release_mean_m_s:=16.0', 'wind_release_mean_m_s must be below '
     'wind_stow_gust_m_s (15.0) for hysteresis, got 16.0'),
    ('supervisor.rate_limit_rad_s:=[0.1]', 'rate_limit_rad_s must be two numbers'),
    ('supervisor.q_max_rad:=[7.0,1.0]', 'stow_elevation_rad must be a finite number in '
     '[-0.1, 1.0], got 1.5707963267948966'),
    ('supervisor.tick_s:=0', 'parameter supervisor.tick_s=0: expected a double'),
])
def test_bad_parameters_refuse_the_start(ros_env, override, text):
    executable = os.path.join(os.path.dirname(sys.executable), 'supervisor')
    result = subprocess.run([executable, '--ros-args', '-p', override], env=ros_env,
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2, result.stdout + result.stderr
    lines = result.stderr.strip().splitlines()
    assert lines[-1].startswith('supervisor: error: ') and text in lines[-1], lines
