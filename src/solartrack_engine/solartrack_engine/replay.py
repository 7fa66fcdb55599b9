"""
Replay a recorded run's measurements into a controller, open loop, and write both commands.

Feeds every recorded /joint_states sample (measured angles and stamp) and the reference the
run followed into a controller (the controller node's own code: solartrack_control.loop
ControlLoop, the engine's kernel) and writes a bag with everything the recording held plus
the new commands on /solartrack/replay/effort_controller/commands (Float64MultiArray, one per
measurement, log time of that measurement). Open loop: the recorded plant does not react to
the new commands, so the replay answers "what would this controller have commanded on this
data", not "how would it have tracked". With the recording's controller and parameters, the
new commands equal the recorded ones bit for bit: a regression test of any controller change
against recorded (hardware) data. solartrack compare reads the output like the recording.

The reference: the recorded /solartrack/reference_trajectory (a graph or hardware run), else
the one the run's metadata describes (a solartrack simulate bag, rebuilt bit for bit). The
controller: --controller (default the recorded one) with the paper's gains, or the recorded
configuration when it is the recorded controller; --param FIELD=VALUE overrides a field of
its configuration class (values as JSON: 0.2, [1.0, 2.0]).

Typical uses:
  solartrack replay runs/live --out runs/live-replay
  solartrack replay runs/day/aadrc-disturbed --controller aadrc --param l1=0.2 --out runs/l1

"""

import dataclasses
import json
from pathlib import Path
import sys

import numpy as np
from solartrack_bag.topics import REPLAY_COMMANDS
from solartrack_cli.errors import ArgumentError


class ReplayError(ValueError):
    """A bag that cannot be replayed (the message says why)."""


@dataclasses.dataclass
class Replay:
    """What a replay computed."""

    controller: str
    t_ns: np.ndarray            # (N,) stamps of the measurements [ns]
    q_meas_rad: np.ndarray      # (N, 2)
    recorded_nm: np.ndarray     # (M, 2) recorded commands (M = N in a complete recording)
    new_nm: np.ndarray          # (N, 2)
    faults: int                 # ticks that sent the safe command
    reference: str              # where the reference came from

    def comparison(self):
        """Return (samples compared, samples that differ, max |difference|) [N m]."""
        n = min(len(self.recorded_nm), len(self.new_nm))
        a, b = self.recorded_nm[:n], self.new_nm[:n]
        same = (a == b) | (np.isnan(a) & np.isnan(b))
        differ = int(np.count_nonzero(~same.all(axis=1)))
        diff = np.abs(a - b)
        return n, differ, float(np.nanmax(diff)) if n and np.isfinite(diff).any() else 0.0


def _parse_params(items):
    out = {}
    for item in items:
        name, sep, text = item.partition('=')
        if not sep or not name:
            raise ArgumentError('--param', f'{item!r}: expected FIELD=VALUE')
        try:
            out[name] = json.loads(text)
        except ValueError:
            out[name] = text
    return out


def _controller_config(name, recorded_name, recorded_config, overrides):
    from solartrack_control import ConfigError, controller_names, parse_controller
    try:
        spec, preset = parse_controller(name)
    except ConfigError:
        raise ArgumentError('--controller', f'{name!r} is not one of '
                            f'{", ".join(controller_names())}') from None
    config = spec.configure(preset)
    if name == recorded_name and isinstance(recorded_config, dict):
        # The recorded configuration: every field the class has, from the run metadata.
        fields = {f.name for f in dataclasses.fields(config) if f.init}
        values = {k: v for k, v in recorded_config.items() if k in fields}
        config = _replace(config, values, 'the recorded configuration')
    if overrides:
        fields = {f.name for f in dataclasses.fields(config) if f.init}
        for key in overrides:
            if key not in fields:
                known = ', '.join(sorted(fields))
                raise ArgumentError('--param', f'{key!r} is not a field of '
                                    f'{type(config).__name__} (fields: {known})')
        config = _replace(config, overrides, '--param')
    return config


def _replace(config, values, where):
    converted = {}
    for field in dataclasses.fields(config):
        if field.name not in values:
            continue
        value = values[field.name]
        current = getattr(config, field.name)
        if dataclasses.is_dataclass(current) and isinstance(value, dict):
            value = _replace(current, value, where)
        elif isinstance(current, np.ndarray):
            value = np.asarray(value, dtype=current.dtype)
        elif isinstance(current, tuple) and isinstance(value, list):
            value = tuple(tuple(v) if isinstance(v, list) else v for v in value)
        elif isinstance(current, float) and isinstance(value, (int, float)) \
                and not isinstance(value, bool):
            value = float(value)
        converted[field.name] = value
    try:
        return dataclasses.replace(config, **converted)
    except (TypeError, ValueError) as error:
        raise ArgumentError('--param' if where == '--param' else 'BAG',
                            f'{where}: {" ".join(str(error).split())}') from None


def _knots(bag, metadata):
    """Return (knots, where from) of the reference the run followed."""
    from solartrack_bag.play import Playback
    from solartrack_engine import engine as E
    from solartrack_ephemeris import trajectory
    topic = '/solartrack/reference_trajectory'
    playback = Playback(bag)
    if topic in playback.topics:
        for _, name, data in playback.messages():
            if name != topic:
                continue
            knots = trajectory.knots_from_message(bytes(data))
            return knots, 'the recorded reference trajectory'
    scenario = metadata.get('scenario')
    if not isinstance(scenario, dict):
        raise ReplayError(f'{bag}: no {topic} and no scenario in the run metadata: the '
                          'reference the run followed is unknown')
    fields = {f.name for f in dataclasses.fields(E.Scenario)}
    assembly = E.assemble(E.Scenario(**{k: v for k, v in scenario.items() if k in fields}))
    t0 = metadata.get('reference_t0_ns')
    return (trajectory.table_knots(assembly.table, int(t0) if t0 is not None else None),
            "the run metadata's scenario (rebuilt)")


def replay(bag, controller=None, params=None):
    """
    Run a controller open loop on a bag's measurements.

    Parameters
    ----------
    bag : path-like
        A recording with every /joint_states sample.
    controller : str, optional
        aadrc, assc, ladrc or pid (default: the recorded one).
    params : mapping, optional
        Configuration fields to override.

    Returns
    -------
    Replay

    """
    from solartrack_bag import read_bag, read_run_metadata
    from solartrack_control.loop import ControlLoop
    metadata = read_run_metadata(bag)
    recorded = metadata.get('controller')
    name = controller or recorded
    if not name:
        raise ArgumentError('--controller', f'{bag} does not say which controller ran; name one')
    config = _controller_config(name, recorded, metadata.get('controller_config'),
                                params or {})
    data = read_bag(bag, topics=['/joint_states', '/effort_controller/commands'])
    if '/joint_states' not in data:
        raise ReplayError(f'{bag}: no /joint_states to replay')
    js = data['/joint_states']
    t_ns = np.asarray(js.stamp_ns, dtype=np.int64)
    q = np.asarray(js.position, dtype=float)[:, :2]
    dt_ns = int(round(config.dt_s * 1e9))
    if len(t_ns) > 1:
        step = int(np.median(np.diff(t_ns)))
        if step > 2 * dt_ns:
            raise ReplayError(
                f'{bag}: /joint_states are {step / 1e6:g} ms apart but the controller runs '
                f'every {dt_ns / 1e6:g} ms: a replay needs every sample (solartrack simulate '
                '--log-rate full, or a recording of the live graph)')
    knots, where = _knots(bag, metadata)
    loop = ControlLoop(config)
    loop.follower.set_knots(knots)
    new = np.empty((len(t_ns), 2))
    faults = 0
    for k in range(len(t_ns)):
        problem = loop.step(int(t_ns[k]), float(q[k, 0]), float(q[k, 1]), config.dt_s)
        faults += problem is not None
        new[k] = loop.effort
    commands = data.get('/effort_controller/commands')
    recorded_nm = (np.asarray(commands.data, dtype=float)[:, :2] if commands is not None
                   else np.empty((0, 2)))
    return Replay(name, t_ns, q, recorded_nm, new, faults, where)


def write_bag(source, out, result, argv):
    """Copy the recording into `out` with the new commands beside the recorded ones."""
    from solartrack_bag import BagWriter, encode_float64_multi_array, read_run_metadata
    from solartrack_bag.reader import _Bag
    from solartrack_bag.recover import copy_topics
    metadata = read_run_metadata(source)
    n, differ, max_diff = result.comparison()
    metadata['replay'] = {'source': str(source), 'controller': result.controller,
                          'command': argv, 'samples': int(len(result.t_ns)),
                          'compared': n, 'differing': differ, 'max_abs_difference_nm': max_diff,
                          'reference': result.reference}
    bag = _Bag(source, None)
    with BagWriter(out, run_metadata=metadata) as writer:
        batches = copy_topics(bag, writer)
        writer.add_topic(REPLAY_COMMANDS, 'std_msgs/msg/Float64MultiArray')
        # The new command of measurement k at that measurement's log time.
        js_log = batches['/joint_states'][0]
        batches[REPLAY_COMMANDS] = (js_log, encode_float64_multi_array(result.new_nm))
        writer.write_interleaved(batches)


def add_arguments(parser):
    """Add the options of ``solartrack replay``."""
    parser.add_argument('bag', metavar='BAG', help='a recording with every /joint_states sample')
    parser.add_argument('--controller',
                        help='controller to run, algorithm or algorithm:preset (default: '
                             'the recorded one)')
    parser.add_argument('--param', action='append', default=[], metavar='FIELD=VALUE',
                        help='override a configuration field (repeatable)')
    parser.add_argument('--out', required=True, metavar='DIR', help='bag directory to write')


def run(args):
    """Run ``solartrack replay``; return 0 (1 if the replay differs from the recording)."""
    from solartrack_bag.errors import BagError
    params = _parse_params(args.param)
    out = Path(args.out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise ArgumentError('--out', f'{out} exists and is not an empty directory')
    try:
        result = replay(args.bag, args.controller, params)
        write_bag(args.bag, out, result, ['solartrack', 'replay', *sys.argv[2:]])
    except (BagError, ReplayError) as error:
        raise ArgumentError('BAG', str(error)) from None
    n, differ, max_diff = result.comparison()
    same = 'identical to' if differ == 0 and n == len(result.t_ns) else 'compared with'
    print(f'{result.controller} on {len(result.t_ns)} measurements of {args.bag} (reference '
          f'from {result.reference}): {result.faults} safe commands; new commands {same} the '
          f'{len(result.recorded_nm)} recorded ones: {differ} of {n} differ, max |difference| '
          f'{max_diff:.6g} N m')
    print(f'bag in {out} ({REPLAY_COMMANDS} beside /effort_controller/commands)')
    return 0
