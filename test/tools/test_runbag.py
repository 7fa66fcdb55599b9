"""Check that a simulated run's bag holds the engine's numbers, read by rosbags (independent)."""

import json
import math
from pathlib import Path
import subprocess
import sys

import numpy as np
import pytest
from solartrack_bag import topics
from solartrack_control import layout as cl
from solartrack_engine import engine as E
from solartrack_engine import runbag
from solartrack_engine.simulate import run_one
import yaml

REPO = Path(__file__).resolve().parents[2]


def _typestore():
    from rosbags.typesys import get_types_from_msg, get_typestore, Stores

    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for path in sorted((REPO / 'src' / 'solartrack_msgs' / 'msg').glob('*.msg')):
        types.update(get_types_from_msg(path.read_text(), f'solartrack_msgs/msg/{path.stem}'))
    store.register(types)
    return store


def _read_all(bag_dir):
    from rosbags.highlevel import AnyReader

    store = _typestore()
    out = {}
    with AnyReader([Path(bag_dir)], default_typestore=store) as reader:
        for conn, t_ns, raw in reader.messages():
            out.setdefault(conn.topic, []).append((t_ns, reader.deserialize(raw, conn.msgtype)))
    return out


@pytest.fixture(scope='module')
def simulated(tmp_path_factory):
    sc = E.Scenario(controller='aadrc', case='disturbed', start_h=12.0,
                    end_h=12.0 + 6.0 / 3600.0, log_rate_hz=None, seed=7, chunk_s=2.5)
    log = E.run(sc).log
    bag_dir = tmp_path_factory.mktemp('bags') / sc.name
    summary = run_one(sc, bag_dir)
    return sc, log, bag_dir, summary


def test_every_topic_every_sample_with_the_engine_values(simulated):
    sc, log, bag_dir, _ = simulated
    msgs = _read_all(bag_dir)
    assert set(msgs) == set(runbag.TOPICS)
    n = sc.n_steps
    for topic in runbag.TOPICS:
        assert len(msgs[topic]) == n, topic
    t0 = E.assemble(sc).table.t0_ns
    truth = msgs[topics.GROUND_TRUTH]
    t_ns = np.array([t for t, _ in truth])
    np.testing.assert_array_equal(t_ns, t0 + np.arange(n) * 1_000_000)
    stamps = np.array([m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for _, m in truth])
    np.testing.assert_array_equal(stamps, t_ns)
    np.testing.assert_array_equal(np.array([m.position for _, m in truth]),
                                  log[:, E.L_X:E.L_X + 2])
    np.testing.assert_array_equal(np.array([m.velocity for _, m in truth]),
                                  log[:, E.L_X + 2:E.L_X + 4])
    joints = msgs[topics.JOINT_STATES]
    assert list(joints[0][1].name) == ['azimuth_joint', 'elevation_joint']
    np.testing.assert_array_equal(np.array([m.position for _, m in joints]),
                                  log[:, E.L_Q_MEAS:E.L_Q_MEAS + 2])
    assert all(len(m.velocity) == 0 for _, m in joints)  # no velocity sensor
    # Effort: the torque applied over the sample before t_k (zero before the first command),
    # what the graph's plant can publish before it has the command of t_k.
    effort = np.array([m.effort for _, m in joints])
    np.testing.assert_array_equal(effort[0], [0.0, 0.0])
    np.testing.assert_array_equal(effort[1:], log[:-1, E.L_ACT:E.L_ACT + 2])
    cmds = np.array([m.data for _, m in msgs[topics.EFFORT_COMMANDS]])
    np.testing.assert_array_equal(cmds, log[:, E.L_CTRL + cl.OUT_EFFORT:E.L_CTRL + 2])
    state = msgs[topics.CONTROLLER_STATE]
    assert state[0][1].controller == 'aadrc'
    assert state[0][1].observer_gain_rows == 4 and state[0][1].lambda_hat_cols == 5
    np.testing.assert_array_equal([m.fault for _, m in state],
                                  log[:, E.L_CTRL + cl.OUT_FAULT] > 0.5)
    np.testing.assert_array_equal(
        np.array([m.x_hat for _, m in state]),
        log[:, E.L_CTRL + cl.OUT_X_HAT:E.L_CTRL + cl.OUT_X_HAT + 4])
    np.testing.assert_array_equal(
        np.array([m.observer_gain for _, m in state]),
        log[:, E.L_CTRL + cl.OUT_OBSERVER_GAIN:E.L_CTRL + cl.OUT_OBSERVER_GAIN + 8])
    sun = msgs[topics.SUN_REFERENCE]
    np.testing.assert_array_equal(np.array([m.q_ref_rad for _, m in sun]),
                                  log[:, E.L_REF:E.L_REF + 2])
    assert all(m.sun_up for _, m in sun)   # noon on day 93
    assert sun[0][1].algorithm == 0        # Cooper


def test_last_metrics_and_energy_messages_are_the_run_totals(simulated):
    sc, log, bag_dir, summary = simulated
    msgs = _read_all(bag_dir)
    last = msgs[topics.METRICS][-1][1]
    assert last.samples == sc.n_steps
    assert last.duration_s == pytest.approx(6.0, rel=1e-12)
    np.testing.assert_allclose(last.error_rms_rad, summary['error_rms_rad'], rtol=1e-12)
    np.testing.assert_allclose(last.error_max_abs_rad, summary['error_max_abs_rad'], rtol=0)
    energy = msgs[topics.ENERGY]
    np.testing.assert_allclose(energy[-1][1].electrical_energy_j,
                               summary['electrical_energy_j'], rtol=1e-12)
    # The accumulated control effort is the sum of the instantaneous u^2 over the samples.
    u2 = np.array([m.effort_squared_nm2 for _, m in energy])
    np.testing.assert_allclose(energy[-1][1].control_effort_nm2_s, u2.sum(axis=0) * sc.dt_s,
                               rtol=1e-9)
    assert np.isfinite(last.estimation_index) and last.estimation_index > 0.0


def test_run_configuration_is_in_the_bag(simulated):
    sc, _, bag_dir, _ = simulated
    from solartrack_bag import read_run_metadata

    meta = read_run_metadata(bag_dir)
    assert meta['scenario']['seed'] == 7 and meta['scenario']['case'] == 'disturbed'
    assert meta['controller'] == 'aadrc'
    assert meta['controller_config'] and meta['plant_config'] and meta['chen_config']
    assert meta['software_version']
    doc = yaml.safe_load((bag_dir / 'metadata.yaml').read_text())
    info = doc['rosbag2_bagfile_information']
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in info['topics_with_message_count']}
    assert counts == {topic: sc.n_steps for topic in runbag.TOPICS}


def test_same_seed_same_bag_contents(tmp_path):
    from solartrack_bag import read_bag

    sc = E.Scenario(controller='pid', case='test_bed', start_h=9.0, end_h=9.0 + 3.0 / 3600.0,
                    log_rate_hz=100.0, seed=11, noise_std_rad=math.radians(0.02))
    run_one(sc, tmp_path / 'a')
    run_one(sc, tmp_path / 'b')
    a = read_bag(tmp_path / 'a')
    b = read_bag(tmp_path / 'b')
    for topic in runbag.TOPICS:
        np.testing.assert_array_equal(a[topic].t_ns, b[topic].t_ns)
    np.testing.assert_array_equal(a[topics.JOINT_STATES].position,
                                  b[topics.JOINT_STATES].position)
    np.testing.assert_array_equal(a[topics.GROUND_TRUTH].velocity, b[topics.GROUND_TRUTH].velocity)


def test_cli_runs_in_parallel(tmp_path):
    exe = [sys.executable, '-m', 'solartrack_cli.cli']
    done = subprocess.run(exe + ['simulate', '--controller', 'pid,ladrc', '--case', 'undisturbed',
                                 '--start', '09:00', '--end', '09:01', '--log-rate', '5',
                                 '--jobs', '2', '--out', str(tmp_path)],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert '2/2 done' in done.stderr
    summary = json.loads((tmp_path / 'summary.json').read_text())
    assert [s['name'] for s in summary] == ['pid-undisturbed', 'ladrc-undisturbed']
    for s in summary:
        assert s['steps'] == 60000 and (tmp_path / s['name'] / 'metadata.yaml').exists()


def _cli(args, capsys):
    from solartrack_cli.cli import main

    try:
        status = main(args)
    except SystemExit as exit_:
        status = exit_.code
    return status, capsys.readouterr().err


def test_cli_refuses_bad_arguments_on_one_line(tmp_path, capsys):
    (tmp_path / 'taken' / 'pid-undisturbed').mkdir(parents=True)
    (tmp_path / 'taken' / 'pid-undisturbed' / 'x').write_text('')
    cases = [(['--start', '09:00', '--end', '09:00'], '--end'),
             (['--log-rate', 'fast'], '--log-rate'), (['--case', 'stormy'], '--case'),
             (['--start', '9h'], '--start'), (['--seed', '-3'], '--seed'),
             (['--topic-rate', '/nope=5'], '--topic-rate'),
             (['--log-rate', '3', '--topic-rate', '/joint_states=2'], '--topic-rate'),
             (['--config', str(tmp_path / 'missing.yaml')], '--config')]
    for args, name in cases:
        status, err = _cli(['simulate', '--out', str(tmp_path / 'x')] + args, capsys)
        assert status == 2 and name in err and err.count('\n') == 1, (args, err)
    status, err = _cli(['simulate', '--controller', 'pid', '--start', '09:00', '--end', '09:01',
                        '--out', str(tmp_path / 'taken')], capsys)
    assert status == 2 and 'exists' in err


def test_an_output_directory_that_cannot_be_made_is_a_one_line_error(tmp_path, capsys):
    blocker = tmp_path / 'file.txt'
    blocker.write_text('not a directory')
    for command in (['simulate', '--controller', 'pid', '--start', '09:00', '--end', '09:01'],
                    ['compare', str(tmp_path)]):
        status, err = _cli(command + ['--out', str(blocker / 'sub')], capsys)
        assert status == 2 and err.count('\n') == 1, err
        assert '--out' in err and 'cannot create' in err and 'Traceback' not in err


def test_a_run_shorter_than_the_settling_time_has_no_settled_metrics(tmp_path, capsys):
    from solartrack_cli import cli
    status = cli.main(['simulate', '--controller', 'pid', '--start', '09:00', '--end', '09:01',
                       '--settle', '300', '--quiet', '--out', str(tmp_path)])
    assert status in (0, None)
    assert 'no settled samples' in capsys.readouterr().out

    def refuse(constant):
        raise ValueError(f'{constant} is not JSON')
    summary = json.loads((tmp_path / 'summary.json').read_text(), parse_constant=refuse)
    settled = summary[0]['settled']
    assert settled['samples'] == 0
    assert settled['error_max_abs_rad'] is None and settled['error_rms_rad'] is None


def test_config_file_with_overrides_and_per_topic_rates(tmp_path, capsys):
    config = tmp_path / 'scenario.yaml'
    config.write_text('simulate:\n  controller: [pid]\n  case: [undisturbed]\n'
                      '  start: "10:00"\n  end: "10:00"\n  log_rate: 2\n'
                      '  topic_rates: {/solartrack/sim/ground_truth: full}\n')
    # The file's window is empty; with --end from the command line it runs a minute.
    status, err = _cli(['simulate', '--config', str(config), '--out', str(tmp_path / 'a')],
                       capsys)
    assert status == 2 and '--end' in err
    status, err = _cli(['simulate', '--config', str(config), '--end', '10:01', '--quiet',
                        '--out', str(tmp_path / 'b')], capsys)
    assert status == 0, err
    from solartrack_bag import read_bag

    bag = read_bag(tmp_path / 'b' / 'pid-undisturbed')
    assert len(bag[topics.GROUND_TRUTH].t_ns) == 60000          # every 1 ms sample
    assert len(bag[topics.JOINT_STATES].t_ns) == 121           # 2 Hz and the last sample
    np.testing.assert_array_equal(
        bag[topics.JOINT_STATES].t_ns,
        bag[topics.GROUND_TRUTH].t_ns[list(range(0, 60000, 500)) + [59999]])
    assert bag[topics.METRICS].samples[-1] == 60000


@pytest.mark.parametrize('text,name', [
    ('simulate:\n  start: 10:00\n', '"HH:MM"'),
    ('simulate:\n  colour: red\n', "unknown option 'colour'"),
    ('[1, 2\n', 'not valid YAML'),
    ('other: {}\n', 'simulate:')])
def test_bad_config_files_are_named(tmp_path, capsys, text, name):
    config = tmp_path / 'bad.yaml'
    config.write_text(text)
    status, err = _cli(['simulate', '--config', str(config), '--out', str(tmp_path / 'o')],
                       capsys)
    assert status == 2 and name in err and err.count('\n') == 1, err


def test_shipped_config_files_are_valid_scenarios():
    import argparse

    from solartrack_engine import simulate

    windows = (('paper.yaml', (8.0, 20.0)), ('demo.yaml', (11.0 + 59 / 60, 12.0 + 1 / 60)))
    for name, window in windows:
        parser = argparse.ArgumentParser()
        simulate.add_arguments(parser)
        args = parser.parse_args(['--config', str(REPO / 'config' / name), '--out', 'x'])
        scenarios, decimations = simulate.scenarios_from_args(args)
        controllers = {'aadrc', 'assc', 'ladrc', 'pid'}
        if name == 'demo.yaml':
            controllers.add('aadrc:service')   # both AADRC presets (docs/control.md 5.3)
        assert len(scenarios) == 2 * len(controllers)
        assert {s.controller for s in scenarios} == controllers
        assert (scenarios[0].start_h, scenarios[0].end_h) == window
        assert set(decimations.values()) == {1}
