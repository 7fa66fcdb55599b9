"""
Check ``solartrack compare`` on small simulated bags against values read with rosbags.

The bags come from the offline engine (two controllers x the paper's two cases, two minutes
at 10 Hz). References are independent of the report code: rosbags' reader with our .msg
files registered from source reads the same bags, and the expected table cells and plotted
curves are computed here from its messages. Damaged inputs (a file that is not a bag, a bag
without /solartrack/energy, a bag cut short, a bag without run metadata) are written with
rosbags and ``solartrack_bag.BagWriter`` directly.
"""

import csv
import json
import math
from pathlib import Path
import subprocess
import sys

import numpy as np
from PIL import Image
import pytest
from solartrack_bag import BagWriter, read_run_metadata
from solartrack_cli import cli
from solartrack_engine.engine import Scenario
from solartrack_engine.simulate import run_one
from solartrack_report import figures, runs

# Its module fixtures are built once: all its tests on one xdist worker (--dist loadgroup).
pytestmark = pytest.mark.xdist_group('compare')

REPO = Path(__file__).resolve().parents[2]
VENV_SOLARTRACK = REPO / '.venv' / 'bin' / 'solartrack'
CONTROLLERS = ('aadrc', 'pid')
CASES = ('undisturbed', 'disturbed')
START_H = 9.0
LOG_RATE_HZ = 10.0
PAPER_FIGURES = (
    'fig03_tracking_error_undisturbed.png', 'fig04_tracking_error_disturbed.png',
    'fig05_control_input_undisturbed.png', 'fig06_control_input_disturbed.png',
    'fig07_energy_undisturbed.png', 'fig08_energy_disturbed.png', 'fig09_estimation_index.png',
    'fig16_observer_gain_azimuth.png', 'fig17_observer_gain_elevation.png')
OTHER_FIGURES = ('tracking_error', 'control_input', 'energy', 'estimation_index',
                 'observer_gain_azimuth', 'observer_gain_elevation')
PNG_MAGIC = b'\x89PNG\r\n\x1a\n'


def _typestore():
    from rosbags.typesys import get_types_from_msg, get_typestore, Stores

    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for path in sorted((REPO / 'src' / 'solartrack_msgs' / 'msg').glob('*.msg')):
        types.update(get_types_from_msg(path.read_text(), f'solartrack_msgs/msg/{path.stem}'))
    store.register(types)
    return store


def _rosbags_read(bag_dir, topics):
    """Return topic -> list of (t_ns, message) read with rosbags."""
    from rosbags.highlevel import AnyReader

    out = {topic: [] for topic in topics}
    with AnyReader([Path(bag_dir)], default_typestore=_typestore()) as reader:
        wanted = [c for c in reader.connections if c.topic in out]
        for conn, t_ns, raw in reader.messages(connections=wanted):
            out[conn.topic].append((t_ns, reader.deserialize(raw, conn.msgtype)))
    return out


def _copy_bag(source, target, drop=(), run_metadata='same', chunk_size_bytes=None):
    """Copy a bag's raw messages with BagWriter, leaving out some topics."""
    from rosbags.highlevel import AnyReader

    metadata = read_run_metadata(source) if run_metadata == 'same' else run_metadata
    options = {} if chunk_size_bytes is None else {'chunk_size_bytes': chunk_size_bytes}
    batches = {}
    with AnyReader([Path(source)], default_typestore=_typestore()) as reader:
        types = {c.topic: c.msgtype for c in reader.connections if c.topic not in drop}
        for conn, t_ns, raw in reader.messages():
            if conn.topic in types:
                batches.setdefault(conn.topic, ([], []))
                batches[conn.topic][0].append(t_ns)
                batches[conn.topic][1].append(bytes(raw))
    with BagWriter(target, run_metadata=metadata, **options) as bag:
        for topic, msgtype in types.items():
            bag.add_topic(topic, msgtype)
        bag.write_interleaved({topic: (np.array(t, dtype=np.int64), payloads)
                               for topic, (t, payloads) in batches.items()})
    return Path(target)


def _wrap(angle):
    return np.arctan2(np.sin(angle), np.cos(angle))


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    root = tmp_path_factory.mktemp('bags')
    made = {}
    for controller in CONTROLLERS:
        for case in CASES:
            sc = Scenario(controller=controller, case=case, start_h=START_H,
                          end_h=START_H + 2.0 / 60.0, log_rate_hz=LOG_RATE_HZ)
            run_one(sc, root / sc.name)
            made[(controller, case)] = root / sc.name
    return made


@pytest.fixture(scope='module')
def report(bags, tmp_path_factory):
    out = tmp_path_factory.mktemp('report')
    status = cli.main(['compare', *map(str, bags.values()), '--out', str(out), '--quiet'])
    return status, out


def _json_rows(out):
    return {row['bag']: row for row in json.loads((out / 'metrics.json').read_text())['runs']}


def test_every_paper_figure_is_a_png_and_on_both_pages(report):
    status, out = report
    assert status == 0
    html = (out / 'index.html').read_text()
    markdown = (out / 'report.md').read_text()
    for name in PAPER_FIGURES:
        path = out / name
        assert path.read_bytes()[:8] == PNG_MAGIC, name
        with Image.open(path) as image:
            image.verify()
        with Image.open(path) as image:
            assert image.format == 'PNG' and image.size[0] >= 800 and image.size[1] >= 400
        assert f'<img src="{name}"' in html, name
        assert f']({name})' in markdown, name
    assert sorted(p.name for p in out.glob('*.png')) == sorted(PAPER_FIGURES)
    for text in (html, markdown):
        assert 'AADRC' in text and 'PID' in text and 'controllers without observer gains: PID' \
            in text


def test_metrics_table_equals_the_last_messages_read_with_rosbags(bags, report):
    _, out = report
    rows = _json_rows(out)
    with open(out / 'metrics.csv', newline='') as stream:
        csv_rows = {row['bag']: row for row in csv.DictReader(stream)}
    assert set(rows) == set(csv_rows) == {str(p) for p in bags.values()}
    for (controller, case), bag in bags.items():
        msgs = _rosbags_read(bag, ['/solartrack/metrics', '/solartrack/energy'])
        m = msgs['/solartrack/metrics'][-1][1]
        e = msgs['/solartrack/energy'][-1][1]
        expected = {
            'error_rms_az_deg': m.error_rms_rad[0] * 180.0 / math.pi,
            'error_rms_el_deg': m.error_rms_rad[1] * 180.0 / math.pi,
            'error_max_az_deg': m.error_max_abs_rad[0] * 180.0 / math.pi,
            'error_max_el_deg': m.error_max_abs_rad[1] * 180.0 / math.pi,
            'pointing_rms_deg': m.pointing_error_rms_rad * 180.0 / math.pi,
            'pointing_max_deg': m.pointing_error_max_rad * 180.0 / math.pi,
            'estimation_index': m.estimation_index,
            'effort_az_nm2s': e.control_effort_nm2_s[0],
            'effort_el_nm2s': e.control_effort_nm2_s[1],
            'mechanical_az_j': e.mechanical_energy_j[0],
            'mechanical_el_j': e.mechanical_energy_j[1],
            'electrical_az_wh': e.electrical_energy_j[0] / 3600.0,
            'electrical_el_wh': e.electrical_energy_j[1] / 3600.0,
            'electrical_total_wh': (e.electrical_energy_j[0] + e.electrical_energy_j[1]) / 3600,
            'duration_s': m.duration_s,
        }
        row, csv_row = rows[str(bag)], csv_rows[str(bag)]
        assert row['label'] == controller.upper() and row['case'] == case
        assert row['samples'] == m.samples == int(csv_row['samples'])
        # Two minutes at 1 ms: the engine always logs the last tick of the window.
        assert m.samples == 120_000
        for key, value in expected.items():
            assert row[key] == pytest.approx(value, rel=1e-12, abs=1e-15), (bag, key)
            assert float(csv_row[key]) == pytest.approx(value, rel=1e-12, abs=1e-15), key
    table = (out / 'report.md').read_text()
    aadrc = rows[str(bags[('aadrc', 'undisturbed')])]
    assert f'| {aadrc["error_rms_az_deg"]:.4f} |' in table
    # Energy relative to the AADRC run of the same case, from the rosbags messages.
    relative = {item['bag']: item for item in
                json.loads((out / 'metrics.json').read_text())['relative_to_aadrc']}
    for case in CASES:
        last = {c: _rosbags_read(bags[(c, case)], ['/solartrack/energy'])[
            '/solartrack/energy'][-1][1] for c in CONTROLLERS}
        item = relative[str(bags[('pid', case)])]
        assert item['electrical_ratio'] == pytest.approx(
            sum(last['pid'].electrical_energy_j) / sum(last['aadrc'].electrical_energy_j),
            rel=1e-12)
        assert item['effort_ratio'] == pytest.approx(
            sum(last['pid'].control_effort_nm2_s) / sum(last['aadrc'].control_effort_nm2_s),
            rel=1e-12)
        assert item['mechanical_ratio'] == pytest.approx(
            sum(last['pid'].mechanical_energy_j) / sum(last['aadrc'].mechanical_energy_j),
            rel=1e-9)
        assert relative[str(bags[('aadrc', case)])]['electrical_ratio'] == 1.0


@pytest.mark.parametrize('case', CASES)
def test_plotted_curves_are_the_bag_values(bags, case, tmp_path):
    loaded = [runs.load_run(bags[(c, case)]) for c in CONTROLLERS]
    colors = figures.assign_colors(loaded)
    result, tracking = figures.draw_tracking_error(loaded, case, 'te.png', 'Fig. x', tmp_path,
                                                   colors)
    assert result.title.endswith('(true error)')
    _, inputs = figures.draw_control_input(loaded, case, 'u.png', 'Fig. x', tmp_path, colors)
    _, energy = figures.draw_energy(loaded, case, 'e.png', 'Fig. x', tmp_path, colors)
    _, index = figures.draw_estimation_index({case: loaded}, 'j.png', 'Fig. x', tmp_path,
                                             colors)

    def line(ax, name):
        (found,) = [ln for ln in ax.lines if ln.get_label().split(':')[0] == name]
        return found

    for controller in CONTROLLERS:
        msgs = _rosbags_read(bags[(controller, case)], [
            '/solartrack/sim/ground_truth', '/solartrack/sun_reference',
            '/solartrack/controller_state', '/solartrack/energy', '/solartrack/metrics'])
        truth = msgs['/solartrack/sim/ground_truth']
        t_ns = np.array([t for t, _ in truth])
        q = np.array([msg.position for _, msg in truth])
        q_ref = np.array([msg.q_ref_rad for _, msg in msgs['/solartrack/sun_reference']])
        effort = np.array([msg.effort_nm for _, msg in msgs['/solartrack/controller_state']])
        cumulative = {
            0: np.array([msg.control_effort_nm2_s for _, msg in msgs['/solartrack/energy']]),
            2: np.array([msg.mechanical_energy_j for _, msg in msgs['/solartrack/energy']]),
            4: np.array([msg.electrical_energy_j for _, msg in msgs['/solartrack/energy']])
            / 3600.0}
        j = np.array([msg.estimation_index for _, msg in msgs['/solartrack/metrics']])
        name = controller.upper()
        for axis in range(2):
            curve = line(tracking.axes[axis], name)
            # Tick 0 is logged first: the paper's t starts at the scenario's start_h.
            np.testing.assert_allclose(curve.get_xdata(), START_H + (t_ns - t_ns[0]) / 3.6e12,
                                       rtol=0, atol=1e-12)
            np.testing.assert_allclose(curve.get_ydata(), np.degrees(_wrap(q - q_ref))[:, axis],
                                       rtol=0, atol=1e-9)
            np.testing.assert_array_equal(line(inputs.axes[axis], name).get_ydata(),
                                          effort[:, axis])
            for panel, values in cumulative.items():
                np.testing.assert_allclose(line(energy.axes[panel + axis], name).get_ydata(),
                                           values[:, axis], rtol=1e-12)
        np.testing.assert_array_equal(line(index.axes[0], name).get_ydata(), j)

    # AADRC's gains: column 0 (azimuth) has non-zero rows q1 and q1dot (the paper's L*).
    gains = np.array([msg.observer_gain for _, msg in _rosbags_read(
        bags[('aadrc', case)], ['/solartrack/controller_state'])['/solartrack/controller_state']])
    result, fig = figures.draw_observer_gains({case: loaded}, 0, 'g.png', 'Fig. x', tmp_path,
                                              colors)
    assert 'controllers without observer gains: PID' in result.notes
    whole = fig.axes[::2]
    assert [ax.get_ylabel() for ax in whole] == ['L[q1, azimuth] [1/s]',
                                                 'L[q1dot, azimuth] [1/s²]']
    for ax, row in zip(whole, (0, 2)):
        np.testing.assert_array_equal(line(ax, 'AADRC').get_ydata(), gains[:, 2 * row])
    assert any('L[q2, azimuth]' in note for note in result.notes)


def test_non_bag_and_bag_without_energy_give_one_line_errors(bags, tmp_path, capsys):
    not_a_bag = tmp_path / 'notes.txt'
    not_a_bag.write_text('not a bag\n')
    no_energy = _copy_bag(bags[('pid', 'undisturbed')], tmp_path / 'pid-no-energy',
                          drop=('/solartrack/energy',))
    out = tmp_path / 'report'
    paths = [str(bags[('aadrc', 'undisturbed')]), str(not_a_bag), str(no_energy),
             str(bags[('aadrc', 'disturbed')])]
    status = cli.main(['compare', *paths, '--out', str(out), '--quiet'])
    err = capsys.readouterr().err
    assert status == 1
    errors = [line for line in err.splitlines() if ': error: ' in line]
    about_file = [line for line in errors if str(not_a_bag) in line]
    assert len(about_file) == 1 and 'not an MCAP file' in about_file[0]
    about_energy = [line for line in errors if str(no_energy) in line]
    assert about_energy and all('/solartrack/energy' in line for line in about_energy)
    assert any('fig07_energy_undisturbed.png' in line for line in about_energy)
    assert any('metrics table' in line for line in about_energy)
    assert len(errors) == len(about_file) + len(about_energy)
    for name in PAPER_FIGURES:
        assert (out / name).read_bytes()[:8] == PNG_MAGIC, name
    rows = _json_rows(out)
    assert str(not_a_bag) not in rows
    row = rows[str(no_energy)]
    assert row['electrical_total_wh'] is None and row['effort_az_nm2s'] is None
    assert row['error_rms_az_deg'] is not None
    document = json.loads((out / 'metrics.json').read_text())
    assert len(document['problems']) == len(errors)
    html = (out / 'index.html').read_text()
    assert 'not an MCAP file' in html and 'Left out: ' in html


def test_truncated_bag_is_read_to_its_last_complete_chunk(bags, tmp_path, capsys):
    source = bags[('aadrc', 'disturbed')]
    cut = _copy_bag(source, tmp_path / 'killed', chunk_size_bytes=16 * 1024)
    (cut / 'metadata.yaml').unlink()
    mcap = next(cut.glob('*.mcap'))
    data = mcap.read_bytes()
    mcap.write_bytes(data[:len(data) // 2])
    out = tmp_path / 'report'
    status = cli.main(['compare', str(cut), str(bags[('pid', 'disturbed')]), '--out', str(out),
                       '--quiet'])
    err = capsys.readouterr().err
    assert status == 0, err
    warnings_ = [line for line in err.splitlines() if ': warning: ' in line]
    assert len(warnings_) == 1 and str(mcap) in warnings_[0], err
    assert ': error: ' not in err
    row = _json_rows(out)[str(cut)]
    assert row['label'] == 'AADRC' and row['case'] == 'disturbed'
    samples = [msg.samples for _, msg in _rosbags_read(source, ['/solartrack/metrics'])[
        '/solartrack/metrics']]
    # A prefix of the run: one of the original messages, well before the end.
    assert row['samples'] in samples and row['samples'] < samples[len(samples) * 3 // 4]
    assert 'truncated' in (out / 'report.md').read_text()
    assert (out / 'fig04_tracking_error_disturbed.png').exists()


def test_bag_without_run_metadata_is_labelled_by_its_directory(bags, tmp_path, capsys):
    hardware = _copy_bag(bags[('pid', 'disturbed')], tmp_path / 'bench_run',
                         drop=('/solartrack/sim/ground_truth',), run_metadata=None)
    out = tmp_path / 'report'
    status = cli.main(['compare', str(hardware), '--out', str(out), '--quiet'])
    assert status == 0, capsys.readouterr().err
    for kind in OTHER_FIGURES:
        assert (out / f'other_{kind}.png').read_bytes()[:8] == PNG_MAGIC, kind
    assert not list(out.glob('fig0*.png'))
    row = _json_rows(out)[str(hardware)]
    assert row['label'] == 'bench_run' and row['case'] == 'other'
    loaded = runs.load_run(hardware)
    result, fig = figures.draw_tracking_error([loaded], 'other', 'x.png', 'as Figs. 3-4',
                                              tmp_path, {})
    assert result.title == 'Tracking error, other case (measured error) (as Figs. 3-4)'
    state = _rosbags_read(hardware, ['/solartrack/controller_state'])[
        '/solartrack/controller_state']
    t_ns = np.array([t for t, _ in state])
    np.testing.assert_allclose(fig.axes[0].lines[0].get_xdata(), (t_ns - t_ns[0]) / 3.6e12,
                               atol=1e-12)
    np.testing.assert_allclose(fig.axes[1].lines[0].get_ydata(),
                               np.degrees([msg.tracking_error_rad[1] for _, msg in state]))
    assert fig.axes[1].get_xlabel() == "time since the bag's start [h]"


@pytest.mark.parametrize('extra, option', [
    (['--dpi', '0'], '--dpi'), (['--title', ' '], '--title'), (['--out-is-a-file'], '--out'),
    (['--twice'], 'twice')])
def test_bad_arguments_exit_2_with_one_line(bags, tmp_path, capsys, extra, option):
    bag = str(bags[('pid', 'undisturbed')])
    out = tmp_path / 'report'
    if extra == ['--out-is-a-file']:
        out.write_text('x')
        extra = []
    elif extra == ['--twice']:
        extra = [bag]
    status = cli.main(['compare', bag, *extra, '--out', str(out)])
    err = capsys.readouterr().err
    assert status == 2 and err.count('\n') == 1 and option in err, err
    assert not (out / 'index.html').exists()


def test_missing_arguments_exit_2(capsys):
    no_bag, no_out, bad_dpi = (['compare', '--out', 'x'], ['compare', 'bag'],
                               ['compare', 'b', '--dpi', 'x', '--out', 'o'])
    for argv in (no_bag, no_out, bad_dpi):
        with pytest.raises(SystemExit) as exc:
            cli.main(argv)
        assert exc.value.code == 2
        assert capsys.readouterr().err.count('\n') == 1


def test_cli_through_the_venv_executable(bags, tmp_path):
    out = tmp_path / 'report'
    done = subprocess.run([str(VENV_SOLARTRACK), 'compare', *map(str, bags.values()),
                           '--out', str(out)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stderr.count('reading bag') == len(bags)
    assert done.stderr.count('drawing figure') == len(PAPER_FIGURES)
    assert 'index.html' in done.stdout
    assert all((out / name).exists() for name in PAPER_FIGURES)
    bad = subprocess.run([str(VENV_SOLARTRACK), 'compare', str(out / 'nope'), '--dpi', '9',
                          '--out', str(out)], capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and bad.stderr.count('\n') == 1, bad.stderr
    helped = subprocess.run([str(VENV_SOLARTRACK), '--help'], capture_output=True, text=True,
                            timeout=60)
    assert helped.returncode == 0 and 'compare' in helped.stdout
    assert 'Compare runs from bags' in helped.stdout


def test_subcommand_module_imports_no_numpy_or_matplotlib():
    code = ('import sys, solartrack_report.compare as c; '
            'print(sorted(m for m in ("numpy", "matplotlib") if m in sys.modules))')
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 0 and done.stdout.strip() == '[]', done.stderr


def test_reduce_curve_keeps_every_extreme():
    rng = np.random.default_rng(3)
    t = np.arange(1_000_001, dtype=np.float64)
    y = rng.normal(size=t.size)
    y[123_457] = 50.0
    y[876_543] = -60.0
    t_r, y_r = figures.reduce_curve(t, y, max_points=10_000)
    assert len(t_r) <= 10_000 and y_r.max() == 50.0 and y_r.min() == -60.0
    assert np.all(np.diff(t_r) >= 0)
    short_t, short_y = figures.reduce_curve(t[:100], y[:100])
    np.testing.assert_array_equal(short_t, t[:100])
    np.testing.assert_array_equal(short_y, y[:100])
