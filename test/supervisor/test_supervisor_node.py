"""The supervisor node's shell: bad parameters refuse the start, naming field and value."""

import os
import subprocess
import sys

import pytest

pytestmark = pytest.mark.graph


@pytest.mark.parametrize('override, text', [
    ('supervisor.wind_release_mean_m_s:=16.0', 'wind_release_mean_m_s must be below '
     'wind_stow_gust_m_s (15.0) for hysteresis, got 16.0'),
    ('supervisor.rate_limit_rad_s:=[0.1]', 'rate_limit_rad_s=(0.1,): must have 2 elements'),
    ('supervisor.q_max_rad:=[7.0,1.0]', 'stow_elevation_rad=1.5707963267948966: must be in '
     '[-0.1, 1.0]'),
    ('supervisor.tick_s:=0', 'parameter supervisor.tick_s=0: expected a double'),
])
def test_bad_parameters_refuse_the_start(ros_env, override, text):
    executable = os.path.join(os.path.dirname(sys.executable), 'supervisor')
    result = subprocess.run([executable, '--ros-args', '-p', override], env=ros_env,
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2, result.stdout + result.stderr
    lines = result.stderr.strip().splitlines()
    assert lines[-1].startswith('supervisor: error: ') and text in lines[-1], lines


def test_the_sun_azimuth_branch_follows_the_supervisors_stow_azimuth():
    """graph.plan and up's --param: the sun reference starts nearest the wrap's middle."""
    import math

    from solartrack_bringup import graph, up
    from solartrack_engine import engine
    from solartrack_supervisor import core as sv

    scenario = engine.Scenario(controller='pid', case='undisturbed', start_h=18.1, end_h=18.2)
    plain = graph.plan(scenario, 'lockstep', 10.0)
    assert 'stow_azimuth_rad' not in plain.node('sun_reference').parameters
    supervised = graph.plan(scenario, 'lockstep', 10.0, supervisor=True)
    assert supervised.node('sun_reference').parameters['stow_azimuth_rad'] \
        == sv.SupervisorConfig().stow_azimuth_rad == math.pi
    up._apply_params(supervised, ['supervisor.supervisor.stow_azimuth_rad=3.5'])
    assert supervised.node('sun_reference').parameters['stow_azimuth_rad'] == 3.5
    again = graph.plan(scenario, 'lockstep', 10.0, supervisor=True)
    up._apply_params(again, ['supervisor.supervisor.stow_azimuth_rad=3.5',
                             'sun_reference.stow_azimuth_rad=2.0'])
    assert again.node('sun_reference').parameters['stow_azimuth_rad'] == 2.0
