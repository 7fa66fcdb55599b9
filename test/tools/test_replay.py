"""
solartrack replay (issue 8): a recording's measurements into a controller, open loop.

The independent reference for the new commands is the controller's pure-Python API
(solartrack_control.api.init_state/step) fed with the engine log's own measured angles and
reference (its ``L_Q_MEAS`` and ``L_REF`` columns, i.e. the engine's reference kernel, not the
replay's trajectory follower).
"""

import os
import subprocess
import sys

import numpy as np
import pytest
import solartrack_bag as sb
from solartrack_control import api
from solartrack_control.api import CONTROLLERS
from solartrack_engine import engine as E
from solartrack_engine import replay as R

# Its module fixtures are built once: all its tests on one xdist worker (--dist loadgroup).
pytestmark = pytest.mark.xdist_group('replay')

SOLARTRACK = os.path.join(os.path.dirname(sys.executable), 'solartrack')
COMMANDS = '/effort_controller/commands'


@pytest.fixture(scope='module')
def recording(tmp_path_factory):
    """Return a full-rate 60 s simulate bag of the AADRC in the disturbed case."""
    out = tmp_path_factory.mktemp('replay')
    result = subprocess.run([SOLARTRACK, 'simulate', '--controller', 'aadrc', '--case',
                             'disturbed', '--start', '12:00', '--end', '12:01', '--log-rate',
                             'full', '--out', str(out / 'runs')], capture_output=True,
                            text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    return out / 'runs' / 'aadrc-disturbed'


@pytest.fixture(scope='module')
def same(recording):
    """Return the CLI replay of the recording with its own controller (in its runs folder)."""
    out = recording.parent / 'replayed'
    result = _replay(recording, out)
    assert result.returncode == 0, result.stderr
    return out, result


def _replay(bag, out, *args):
    return subprocess.run([SOLARTRACK, 'replay', str(bag), '--out', str(out), *args],
                          capture_output=True, text=True, timeout=300)


def test_same_controller_gives_the_recorded_commands_bit_for_bit(recording, same):
    out, result = same
    assert 'identical to the 60000 recorded ones: 0 of 60000 differ' in result.stdout
    data = sb.read_bag(out, topics=[COMMANDS, R.REPLAY_COMMANDS])
    assert np.array_equal(data[COMMANDS].data, data[R.REPLAY_COMMANDS].data)
    assert np.array_equal(data[COMMANDS].t_ns, data[R.REPLAY_COMMANDS].t_ns)
    # Everything the recording held is in the replay's bag.
    before, after = sb.bag_info(recording), sb.bag_info(out)
    for topic, info in before.topics.items():
        assert after.topics[topic].message_count == info.message_count
    assert sb.read_run_metadata(out)['replay']['differing'] == 0


def test_another_controller_matches_the_controller_api_on_the_logged_inputs(recording):
    replayed = R.replay(recording, 'pid')
    scenario = E.Scenario(controller='aadrc', case='disturbed', start_h=12.0,
                          end_h=12.0 + 1 / 60, log_rate_hz=None)
    log = E.run(scenario).log
    config = CONTROLLERS['pid'].paper()
    q_meas = log[:, E.L_Q_MEAS:E.L_Q_MEAS + 2]
    assert np.array_equal(q_meas, replayed.q_meas_rad)
    state = api.init_state(config, tuple(q_meas[0]))
    for k in range(0, 2000):
        inputs = np.concatenate([q_meas[k], log[k, E.L_REF:E.L_REF + 6]])
        state, output = api.step(config, state, inputs, config.dt_s)
        assert np.array_equal(np.asarray(output.effort_nm), replayed.new_nm[k]), k
    assert replayed.comparison()[1] > 0        # the PID commands other torques


def test_a_changed_gain_changes_the_commands(recording):
    replayed = R.replay(recording, None, {'l1': 0.5})
    compared, differing, max_diff = replayed.comparison()
    assert compared == 60_000 and differing > 50_000 and max_diff > 0.0


def test_bad_input_is_one_line(recording, tmp_path):
    bad_field = _replay(recording, tmp_path / 'x', '--param', 'no_such_gain=1')
    assert bad_field.returncode == 2 and 'no_such_gain' in bad_field.stderr
    assert len(bad_field.stderr.strip().splitlines()) == 1, bad_field.stderr
    sparse = tmp_path / 'sparse'
    made = subprocess.run([SOLARTRACK, 'simulate', '--controller', 'pid', '--start', '12:00',
                           '--end', '12:01', '--out', str(sparse)], capture_output=True,
                          text=True, timeout=300)
    assert made.returncode == 0, made.stderr
    refused = _replay(sparse / 'pid-undisturbed', tmp_path / 'y')
    assert refused.returncode == 2
    assert 'needs every sample' in refused.stderr and '--log-rate full' in refused.stderr
    assert len(refused.stderr.strip().splitlines()) == 1, refused.stderr


def test_compare_reads_a_folder_with_a_replay_and_names_each_kind(recording, same, tmp_path):
    result = subprocess.run([SOLARTRACK, 'compare', str(recording.parent), '--out',
                             str(tmp_path / 'report'), '--quiet'], capture_output=True,
                            text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    text = (tmp_path / 'report' / 'report.md').read_text()
    assert 'offline engine (solartrack simulate)' in text
    assert 'replay: aadrc open loop on the recorded measurements' in text
    rows = (tmp_path / 'report' / 'metrics.csv').read_text().splitlines()
    assert len(rows) == 3
