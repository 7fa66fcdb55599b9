"""
Run closed-loop simulations offline at the 1 ms sample time and write one bag per run.

Each (controller, case) pair runs the core's kernels (the same code as the 1 kHz node) over
the window, by default the paper's whole day, 08:00-20:00 local solar time on day 93 at
19.12 N, 99.12 W. Metrics are integrated at every sample; what goes into the bag is
decimated to --log-rate (or every sample with --log-rate full). Comma-separated
--controller and --case lists run in parallel (--jobs, default the number of cores), one bag
each, under --out/<controller>-<case>/. The same --seed gives the same bag contents.

Example: solartrack simulate --controller aadrc,ladrc --case undisturbed,disturbed --out runs
"""

import math
import os
from pathlib import Path
import sys
import time

from solartrack_cli.errors import ArgumentError as _ArgError


def _controller_names():
    from solartrack_control import controller_names

    return controller_names()


CASE_NAMES = ('undisturbed', 'disturbed', 'test_bed')


def add_arguments(parser):
    """
    Declare the arguments of ``solartrack simulate``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.

    """
    parser.add_argument('--config', metavar='YAML',
                        help='scenario file (e.g. config/paper.yaml): a mapping "simulate:" '
                             'with any of the options below; options given here override it')
    parser.add_argument('--controller',
                        help='aadrc|assc|ladrc|pid, each optionally :PRESET (aadrc:service; '
                             'plain aadrc is aadrc:paper), or a comma-separated list '
                             '(default aadrc)')
    from solartrack_engine import controller_args

    controller_args.add_arguments(parser)
    parser.add_argument('--case',
                        help='undisturbed|disturbed|test_bed, or a comma-separated list '
                             '(default undisturbed)')
    parser.add_argument('--start', help='start, HH:MM local solar time on day 93 (default 08:00)')
    parser.add_argument('--end',
                        help='end, HH:MM local solar time (default 20:00; may exceed 24:00)')
    parser.add_argument('--log-rate',
                        help="bag log rate in Hz, or 'full' for every 1 ms sample (default 1)")
    parser.add_argument('--topic-rate', action='append', metavar='TOPIC=HZ',
                        help="log rate of one topic (Hz or 'full'), repeatable; e.g. "
                             '/solartrack/sim/ground_truth=full')
    parser.add_argument('--seed', type=int, help='noise/wind seed (default 0)')
    parser.add_argument('--algorithm', choices=('cooper', 'spa'),
                        help="sun reference: the paper's Cooper formulas (default) or NREL SPA")
    parser.add_argument('--night', choices=('follow', 'stow'),
                        help='below the horizon: follow the formula (default, the paper) or stow')
    parser.add_argument('--sensor', choices=('encoder', 'ideal'),
                        help='joint angle sensor: 1440 counts/rev encoder (default) or ideal')
    parser.add_argument('--noise-deg', type=float,
                        help='std of Gaussian angle noise before quantisation (default 0) [deg]')
    parser.add_argument('--settle', type=float,
                        help='settled metrics leave out the first SETTLE seconds (default 300)')
    parser.add_argument('--warmup', type=float,
                        help='closed-loop seconds before the window with the reference held '
                             '(default 0: a cold start at --start)')
    parser.add_argument('--jobs', type=int, default=None,
                        help='parallel runs (default: number of cores)')
    parser.add_argument('--out', required=True, help='output directory (one bag per run)')
    parser.add_argument('--overwrite', action='store_true',
                        help='replace existing bags of the same runs')
    parser.add_argument('--quiet', action='store_true', help='no progress output')


#: Scenario options: command-line destination -> default (also the keys of a --config file,
#: with '-' or '_').
DEFAULTS = {
    'controller': 'aadrc', 'case': 'undisturbed', 'start': '08:00', 'end': '20:00',
    'log_rate': '1', 'topic_rate': None, 'seed': 0, 'algorithm': 'cooper', 'night': 'follow',
    'sensor': 'encoder', 'noise_deg': 0.0, 'settle': 300.0, 'warmup': 0.0, 'set': None,
    'start_offset_deg': None,
}


def _config_values(path):
    """Read the ``simulate:`` mapping of a scenario file; refuse unknown keys by name."""
    import yaml

    option = '--config'
    try:
        with open(path, encoding='utf-8') as stream:
            doc = yaml.safe_load(stream)
    except OSError as error:
        raise _ArgError(option, f'cannot read {path}: {error.strerror}') from None
    except yaml.YAMLError as error:
        where = getattr(error, 'problem_mark', None)
        line = f' (line {where.line + 1})' if where is not None else ''
        raise _ArgError(option, f'{path} is not valid YAML{line}') from None
    if not isinstance(doc, dict) or not isinstance(doc.get('simulate'), dict):
        raise _ArgError(option, f'{path} needs a mapping "simulate:" of options')
    values = {}
    for key, value in doc['simulate'].items():
        dest = str(key).replace('-', '_')
        if dest == 'topic_rates' and isinstance(value, dict):
            dest, value = 'topic_rate', [f'{t}={r}' for t, r in value.items()]
        if dest not in DEFAULTS:
            raise _ArgError(option, f'{path}: unknown option {key!r} (known: '
                            f'{", ".join(sorted(DEFAULTS))}, topic_rates)')
        if isinstance(value, list) and dest in ('controller', 'case'):
            value = ','.join(str(v) for v in value)
        values[dest] = value
    return values


def resolve(args):
    """
    Merge the built-in defaults, the --config file and the command line (last wins).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments (scenario options that were not given are None).

    Returns
    -------
    dict
        Option destination -> value.

    """
    values = dict(DEFAULTS)
    if getattr(args, 'config', None):
        values.update(_config_values(args.config))
    for dest in DEFAULTS:
        given = getattr(args, dest, None)
        if given is not None:
            values[dest] = given
    return values


def _hhmm(option, text):
    if not isinstance(text, str):
        # YAML 1.1 reads an unquoted 10:00 as the base-60 integer 600.
        raise _ArgError(option, f'expected "HH:MM" (quoted in YAML), got {text!r}')
    parts = text.split(':')
    try:
        if len(parts) != 2:
            raise ValueError
        hours, minutes = int(parts[0]), float(parts[1])
    except ValueError:
        raise _ArgError(option, f'expected HH:MM, got {text!r}') from None
    if hours < 0 or not 0.0 <= minutes < 60.0:
        raise _ArgError(option, f'expected HH:MM, got {text!r}')
    return hours + minutes / 60.0


def _names(option, text, allowed):
    names = [n.strip() for n in str(text).split(',') if n.strip()]
    if not names:
        raise _ArgError(option, 'is empty')
    for n in names:
        if n not in allowed:
            raise _ArgError(option, f'{n!r} is not one of {", ".join(allowed)}')
    return list(dict.fromkeys(names))


def _rate(option, text):
    if str(text).lower() == 'full':
        return None
    try:
        rate = float(text)
    except (TypeError, ValueError):
        raise _ArgError(option, f"expected Hz or 'full', got {text!r}") from None
    if not (math.isfinite(rate) and 0.0 < rate <= 1000.0):
        raise _ArgError(option, f'must be in (0, 1000] Hz, got {text!r}')
    return rate


def _decimation(rate_hz, dt_s):
    return 1 if rate_hz is None else max(1, int(round(1.0 / (rate_hz * dt_s))))


def topic_decimations(values, dt_s=1e-3):
    """
    Return the base log rate and every topic's decimation relative to it.

    The engine logs at the finest rate asked for; each topic then keeps every n-th of those
    rows, so every topic's period must be a whole multiple of the finest period.

    Parameters
    ----------
    values : dict
        Resolved options (:func:`resolve`).
    dt_s : float
        Sample time. [s]

    Returns
    -------
    tuple
        (engine log rate in Hz or None for every sample, {topic: decimation of the rows}).

    """
    from solartrack_engine.runbag import TOPICS

    base = _rate('--log-rate', values['log_rate'])
    rates = dict.fromkeys(TOPICS, base)
    for item in values.get('topic_rate') or []:
        topic, sep, text = str(item).partition('=')
        if not sep or topic not in TOPICS:
            raise _ArgError('--topic-rate', f'expected TOPIC=HZ with TOPIC one of '
                            f'{", ".join(TOPICS)}, got {item!r}')
        rates[topic] = _rate('--topic-rate', text)
    finest = min(_decimation(r, dt_s) for r in rates.values())
    out = {}
    for topic, rate in rates.items():
        dec = _decimation(rate, dt_s)
        if dec % finest:
            raise _ArgError('--topic-rate', f'{topic}: a period of {dec} samples is not a '
                            f"multiple of the finest rate's {finest} samples")
        out[topic] = dec // finest
    engine_rate = None if finest == 1 else 1.0 / (finest * dt_s)
    return engine_rate, out


def scenarios_from_args(args):
    """
    Build the scenarios the arguments (and the --config file) ask for.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    tuple
        (list of solartrack_engine.engine.Scenario, one per (controller, case), controllers
        outermost; {topic: decimation of the logged rows}).

    """
    from solartrack_engine.engine import Scenario

    v = resolve(args)
    from solartrack_cli.errors import ScenarioError
    from solartrack_engine import controller_args

    controllers = _names('--controller', v['controller'], _controller_names())
    cases = _names('--case', v['case'], CASE_NAMES)
    start_h = _hhmm('--start', v['start'])
    end_h = _hhmm('--end', v['end'])
    if start_h >= 24.0:
        raise _ArgError('--start', f'must be before 24:00, got {v["start"]!r}')
    if end_h <= start_h:
        raise _ArgError('--end', f'must be after --start {v["start"]}, got {v["end"]!r}')
    log_rate, decimations = topic_decimations(v)
    numbers = {}
    for option, dest in (('--seed', 'seed'), ('--noise-deg', 'noise_deg'),
                         ('--settle', 'settle'), ('--warmup', 'warmup')):
        value = v[dest]
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not math.isfinite(value) or value < 0:
            raise _ArgError(option, f'must be a number >= 0, got {value!r}')
        numbers[dest] = value
    if not isinstance(numbers['seed'], int):
        raise _ArgError('--seed', f'must be a whole number, got {numbers["seed"]!r}')
    if numbers['warmup'] > 3600.0:
        raise _ArgError('--warmup', f'must be at most 3600 s, got {numbers["warmup"]}')
    for option, dest, choices in (('--algorithm', 'algorithm', ('cooper', 'spa')),
                                  ('--night', 'night', ('follow', 'stow')),
                                  ('--sensor', 'sensor', ('encoder', 'ideal'))):
        if v[dest] not in choices:
            raise _ArgError(option, f'must be one of {", ".join(choices)}, got {v[dest]!r}')
    sets = v['set']
    if isinstance(sets, str):
        sets = [sets]
    sets = controller_args.parse_sets(sets, controllers)
    offset = controller_args.parse_offset(v['start_offset_deg'])
    scenarios = []
    for c in controllers:
        for k in cases:
            try:
                scenarios.append(Scenario(
                    controller=c, case=k, start_h=start_h, end_h=end_h, seed=numbers['seed'],
                    algorithm=v['algorithm'], night=v['night'], sensor=v['sensor'],
                    noise_std_rad=math.radians(numbers['noise_deg']), log_rate_hz=log_rate,
                    settle_s=float(numbers['settle']), warmup_s=float(numbers['warmup']),
                    controller_fields=controller_args.fields_for(c, sets),
                    start_offset_rad=offset))
            except ScenarioError as error:
                raise _ArgError(controller_args.SET, str(error)) from None
    return scenarios, decimations


_QUEUE = None


def _init_worker(queue):
    global _QUEUE
    _QUEUE = queue


def run_one(scenario, bag_dir, progress=None, decimations=None):
    """
    Run one scenario and write its bag.

    Parameters
    ----------
    scenario : solartrack_engine.engine.Scenario
        The run.
    bag_dir : path-like
        Bag directory to create.
    progress : callable, optional
        ``progress(done_steps, total_steps)``.
    decimations : dict, optional
        Topic -> keep every n-th logged row (default: every row on every topic).

    Returns
    -------
    dict
        Summary: name, bag path, wall time, metrics (SI), faults.

    """
    from solartrack_engine import engine
    from solartrack_engine.runbag import RunBag

    t0 = time.perf_counter()
    assembly = engine.assemble(scenario)
    with RunBag(bag_dir, assembly, decimations=decimations) as bag:
        result = engine.run(assembly, sink=bag, progress=progress)
    wall = time.perf_counter() - t0
    return {'name': scenario.name, 'bag': str(bag_dir), 'wall_s': wall,
            **metrics_summary(result, wall)}


def metrics_summary(result, wall_s):
    """
    Return the metrics of one engine run as the plain values of summary.json.

    Parameters
    ----------
    result : solartrack_engine.engine.RunResult
        The run.
    wall_s : float
        Wall time of the whole run (tables, loop, bag). [s]

    Returns
    -------
    dict
        Loop time, steps, faults, speed and every metric (SI; per-axis lists).

    """
    scenario = result.scenario
    m = result.metrics
    ms = result.metrics_settled
    loss, loss_settled = result.dni_loss_wh_m2
    return {
        'loop_s': result.wall_s,
        'steps': result.steps, 'faults': result.faults,
        'sim_s_per_wall_s': result.steps * scenario.dt_s / max(wall_s, 1e-9),
        'error_rms_rad': m.error_rms_rad.tolist(),
        'error_max_abs_rad': m.error_max_abs_rad.tolist(),
        'pointing_error_rms_rad': float(m.pointing_error_rms_rad),
        'pointing_error_max_rad': float(m.pointing_error_max_rad),
        'estimation_index': float(m.estimation_index),
        'control_effort_nm2_s': m.control_effort_nm2_s.tolist(),
        'mechanical_energy_j': m.mechanical_energy_j.tolist(),
        'electrical_energy_j': m.electrical_energy_j.tolist(),
        # Clear-sky DNI x (1 - cos pointing error), integrated (solartrack_engine.irradiance).
        'dni_loss_wh_m2': loss,
        # A run shorter than the settling time has no settled samples: null, not 0 or NaN.
        'settled': {
            'from_s': scenario.settle_s,
            'samples': int(ms.samples),
            'error_rms_rad': ms.error_rms_rad.tolist() if ms.samples else None,
            'error_max_abs_rad': ms.error_max_abs_rad.tolist() if ms.samples else None,
            'pointing_error_rms_rad': float(ms.pointing_error_rms_rad) if ms.samples else None,
            'pointing_error_max_rad': float(ms.pointing_error_max_rad) if ms.samples else None,
            'dni_loss_wh_m2': loss_settled if ms.samples else None,
        },
    }


def _worker(scenario, bag_dir, decimations):
    name = scenario.name

    def progress(done, total):
        if _QUEUE is not None:
            _QUEUE.put((name, done, total))

    try:
        return run_one(scenario, bag_dir, progress, decimations)
    except Exception as exc:  # reported per run; the other runs go on
        return {'name': name, 'bag': str(bag_dir), 'error': f'{type(exc).__name__}: {exc}'}


class _Progress:
    """Print one status line for all runs, at most every `period_s`."""

    def __init__(self, names, stream, period_s=2.0):
        self.state = {n: (0, 1) for n in names}
        self.stream = stream
        self.period_s = period_s
        self.t0 = time.perf_counter()
        self.last = -1e9
        self.tty = getattr(stream, 'isatty', lambda: False)()

    def update(self, name, done, total, force=False):
        self.state[name] = (done, total)
        now = time.perf_counter()
        if not force and now - self.last < self.period_s:
            return
        self.last = now
        finished = sum(1 for d, t in self.state.values() if d >= t)
        parts = [f'{n} {100.0 * d / max(t, 1):5.1f}%' for n, (d, t) in self.state.items()
                 if 0 < d < t]
        line = (f'[{now - self.t0:6.1f} s] {finished}/{len(self.state)} done  '
                + '  '.join(parts))
        if self.tty:
            self.stream.write('\r' + line[:200])
        else:
            self.stream.write(line + '\n')
        self.stream.flush()

    def done(self):
        if self.tty:
            self.stream.write('\n')
            self.stream.flush()


def _format_summary(summaries):
    head = (f'{"run":24s} {"rms az/el [deg]":>19s} {"max az/el [deg]":>19s} '
            f'{"settled max [deg]":>19s} {"effort [N2m2s]":>15s} {"elec [Wh]":>10s} '
            f'{"sim/wall":>9s}')
    lines = [head, '-' * len(head)]
    for s in summaries:
        if 'error' in s:
            lines.append(f'{s["name"]:24s} FAILED: {s["error"]}')
            continue
        rms = [math.degrees(v) for v in s['error_rms_rad']]
        mx = [math.degrees(v) for v in s['error_max_abs_rad']]
        settled = s['settled']['error_max_abs_rad']
        smx = (f'{math.degrees(settled[0]):9.4f}/{math.degrees(settled[1]):<9.4f}'
               if settled is not None else f'{"no settled samples":>19s}')
        effort = sum(s['control_effort_nm2_s'])
        wh = sum(s['electrical_energy_j']) / 3600.0
        lines.append(f'{s["name"]:24s} {rms[0]:9.4f}/{rms[1]:<9.4f} {mx[0]:9.4f}/{mx[1]:<9.4f} '
                     f'{smx} {effort:15.5g} {wh:10.4f} {s["sim_s_per_wall_s"]:9.0f}')
    return '\n'.join(lines)


def run(args):
    """
    Run ``solartrack simulate``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    int
        0 when every run finished, 1 when one failed.

    """
    import json
    import multiprocessing
    import shutil

    from solartrack_cli.cli import output_directory

    scenarios, decimations = scenarios_from_args(args)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise _ArgError('--out', f'{out} exists and is not a directory')
    jobs = args.jobs if args.jobs is not None else (os.cpu_count() or 1)
    if jobs < 1:
        raise _ArgError('--jobs', f'must be >= 1, got {jobs}')
    jobs = min(jobs, len(scenarios))
    bag_dirs = [out / s.name for s in scenarios]
    for d in bag_dirs:
        if d.exists() and any(d.iterdir()):
            if not args.overwrite:
                raise _ArgError('--out', f'{d} exists and is not empty (use --overwrite)')
            shutil.rmtree(d)
    output_directory('--out', out)

    stream = sys.stderr
    progress = None if args.quiet else _Progress([s.name for s in scenarios], stream)
    summaries = []
    if jobs == 1:
        for s, d in zip(scenarios, bag_dirs):
            def cb(done, total, name=s.name):
                if progress is not None:
                    progress.update(name, done, total, force=done == total)
            try:
                summaries.append(run_one(s, d, cb, decimations))
            except Exception as exc:  # one failed run does not stop the others
                summaries.append({'name': s.name, 'bag': str(d),
                                  'error': f'{type(exc).__name__}: {exc}'})
    else:
        ctx = multiprocessing.get_context('fork')
        queue = ctx.Queue()
        with ctx.Pool(jobs, initializer=_init_worker, initargs=(queue,)) as pool:
            pending = [pool.apply_async(_worker, (s, d, decimations))
                       for s, d in zip(scenarios, bag_dirs)]
            while not all(p.ready() for p in pending):
                _drain(queue, progress, timeout=0.5)
            _drain(queue, progress, timeout=0.0)
            summaries = [p.get() for p in pending]
    if progress is not None:
        progress.done()
    (out / 'summary.json').write_text(json.dumps(json_safe(summaries), indent=2,
                                                 allow_nan=False) + '\n')
    print(_format_summary(summaries))
    print(f'bags and summary.json in {out}')
    failed = [s for s in summaries if 'error' in s]
    for s in failed:
        print(f'solartrack simulate: error: {s["name"]}: {s["error"]}', file=sys.stderr)
    return 1 if failed else 0


def json_safe(value):
    """Return a copy with every non-finite float as None (JSON has no NaN or infinity)."""
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _drain(queue, progress, timeout):
    import queue as queue_mod

    try:
        item = queue.get(timeout=timeout) if timeout > 0 else queue.get_nowait()
    except queue_mod.Empty:
        return
    while True:
        if progress is not None:
            name, done, total = item
            progress.update(name, done, total, force=done == total)
        try:
            item = queue.get_nowait()
        except queue_mod.Empty:
            return
