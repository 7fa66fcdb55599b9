"""
Start the live graph as separate node processes, watch it, and stop it cleanly.

The nodes are solartrack_bringup.graph's plan of the scenario: the sun reference, the plant,
the controller, the metrics node and (with --record) the recorder, each a process of its own
with its parameters in RUN/params.yaml. Scenario options mean what they mean for
`solartrack simulate` (--config takes the same files). A status line shows every node's
diagnostics and the metrics; Ctrl-C, SIGTERM or the end of --duration stops the nodes in order
(the plant first, the recorder last, so the bag holds every message) and the summary is
printed. The exit status is non-zero if a node died or failed.

Example: solartrack up --controller aadrc --case disturbed --mode lockstep --duration 60
         --start 12:00 --record runs/live
"""

import json
import math
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

from solartrack_cli.errors import ArgumentError

#: Order in which the nodes are stopped: the sources of data first, the recorder last. The
#: processes of one stage stop together (a node's shutdown takes 0.3-0.5 s, mostly rclpy's and
#: DDS's; one after the other, the stop took 2-3 s of a 5 s run).
STOP_STAGES = (('plant', 'stm32_bridge', 'plant+controller', 'controller', 'supervisor',
                'sun_reference'), ('metrics',), ('recorder',), ('board',))


def add_arguments(parser):
    """
    Declare the arguments of ``solartrack up``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.

    """
    parser.add_argument('--plant', default='sim', choices=('sim', 'board', 'stm32'),
                        help='sim: the simulated plant node (default); board: the STM32 '
                             'bridge to a virtual board on a pty (solartrack board, started '
                             'here); stm32: the bridge to a board on --port (a real board '
                             'in realtime; in lockstep a simulated board whose clock is the '
                             "loop's, e.g. the firmware's QEMU lockstep image)")
    parser.add_argument('--port', metavar='DEVICE',
                        help="--plant stm32: the board's serial port, e.g. /dev/ttyACM0")
    parser.add_argument('--board-arg', action='append', default=[], metavar='ARG',
                        help='--plant board: one more argument for solartrack board (e.g. '
                             '--board-arg=--fault=drop@5-6)')
    parser.add_argument('--mode', default='lockstep', choices=('lockstep', 'realtime'),
                        help='lockstep: the plant publishes /clock and steps on each command '
                             '(deterministic, as fast as the machine allows); realtime: 1 kHz '
                             'wall clock (default lockstep)')
    parser.add_argument('--duration', type=float,
                        help='seconds of the window to run (default: the whole window)')
    parser.add_argument('--layout', default='processes', choices=('processes', 'composed'),
                        help='a process per node (default), or the plant and the controller '
                             'in one container process (faster lockstep, docs/graph.md)')
    parser.add_argument('--supervisor', action='store_true',
                        help='put the supervisor between the sun reference and the controller '
                             '(modes, wind and night stow, operator moves; docs/operations.md)')
    parser.add_argument('--record', metavar='DIR',
                        help='record every topic of the graph into this bag directory')
    parser.add_argument('--config', metavar='YAML', help='scenario file, as for simulate')
    parser.add_argument('--controller', help='aadrc|assc|ladrc|pid, optionally :PRESET '
                        '(default aadrc:service, the service design; plain aadrc is the '
                        "paper's configuration)")
    from solartrack_engine import controller_args

    controller_args.add_arguments(parser)
    parser.add_argument('--case', help='undisturbed|disturbed|test_bed (default undisturbed)')
    parser.add_argument('--start', help='start, HH:MM local solar time on day 93 (default 08:00)')
    parser.add_argument('--end', help='end, HH:MM (default: --start plus --duration, else 20:00)')
    parser.add_argument('--seed', type=int, help='noise/wind seed (default 0)')
    parser.add_argument('--algorithm', choices=('cooper', 'spa'), help='sun reference')
    parser.add_argument('--night', choices=('follow', 'stow'), help='below the horizon')
    parser.add_argument('--sensor', choices=('encoder', 'ideal'), help='joint angle sensor')
    parser.add_argument('--noise-deg', type=float, help='angle noise std [deg]')
    parser.add_argument('--settle', type=float, help='settled metrics from this time [s]')
    parser.add_argument('--warmup', type=float, help='closed-loop seconds before the window')
    parser.add_argument('--param', action='append', default=[], metavar='NODE.NAME=VALUE',
                        help='set one node parameter (repeatable), e.g. '
                             'controller.aadrc.l1=0.2 or controller.trigger=timer; the value '
                             'is read as YAML (0.2 a double, 1 an integer)')
    parser.add_argument('--quiet', action='store_true', help='no status lines')


def scenario_from_args(args):
    """Return the one Scenario the arguments describe (simulate's parsing and defaults)."""
    import argparse
    import dataclasses

    from solartrack_engine import simulate

    values = {dest: getattr(args, dest, None) for dest in simulate.DEFAULTS}
    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        raise ArgumentError('--duration', f'must be a positive number, got {args.duration}')
    from_duration = values['end'] is None and args.duration is not None
    if from_duration:
        values['end'] = '47:59'     # placeholder, replaced by start + duration below
    if values['controller'] is None and not (
            args.config and 'controller' in simulate._config_values(args.config)):
        from solartrack_control import service_name

        # The live graph runs the service design unless told otherwise (docs/control.md).
        values['controller'] = service_name('aadrc')
    namespace = argparse.Namespace(config=args.config, **values)
    scenarios, _ = simulate.scenarios_from_args(namespace)
    if len(scenarios) != 1:
        raise ArgumentError('--controller', 'up runs one controller and one case at a time')
    scenario = scenarios[0]
    if from_duration:
        # The window is exactly the run, as `simulate --end` of the same instant.
        scenario = dataclasses.replace(scenario,
                                       end_h=scenario.start_h + args.duration / 3600.0)
    return scenario


class _Monitor:
    """An rclpy node in this process: the nodes' diagnostics and the metrics."""

    def __init__(self):
        from diagnostic_msgs.msg import DiagnosticArray
        import rclpy
        from rclpy.node import Node
        from solartrack_bag import topics
        from solartrack_msgs.msg import TrackingMetrics
        from solartrack_node import dds, qos
        from solartrack_node.spin import make_executor

        dds.use_in_process()
        rclpy.init(args=['--ros-args', '-r', '__node:=solartrack_up'],
                   signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        self.rclpy = rclpy
        self.node = Node('solartrack_up')
        self.status = {}
        self.values = {}
        self.first = self.last = None
        self.metrics = None
        self.settled = None
        self.node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self.on_diag,
                                      qos.DIAGNOSTICS)
        self.node.create_subscription(TrackingMetrics, topics.METRICS, self.on_metrics,
                                      qos.STATUS)
        self.node.create_subscription(TrackingMetrics, topics.METRICS_SETTLED,
                                      self.on_settled, qos.STATUS)
        self.executor = make_executor()
        self.executor.add_node(self.node)

    def on_diag(self, msg):
        # One array per node: keep its worst task.
        worst = None
        for status in msg.status:
            self.values.setdefault(status.hardware_id, {}).update(
                {f'{status.name.split(": ", 1)[-1]}: {kv.key}': kv.value for kv in status.values})
            level = status.level[0] if isinstance(status.level, bytes) else int(status.level)
            if worst is None or level > worst[0]:
                worst = (level, status.message, status.hardware_id)
        if worst is not None:
            self.status[worst[2]] = worst[:2]

    def on_metrics(self, msg):
        self.metrics = msg
        point = (time.monotonic(), msg.duration_s)
        self.first = self.first or point
        self.last = point

    def speed(self):
        """Return simulated seconds per wall second between the first and last metrics."""
        if self.first is None or self.last[0] - self.first[0] < 1.0:
            return None
        return (self.last[1] - self.first[1]) / (self.last[0] - self.first[0])

    def on_settled(self, msg):
        self.settled = msg

    def spin(self, seconds):
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=max(0.0, min(0.05, deadline - time.monotonic())))

    def close(self):
        self.executor.remove_node(self.node)
        self.node.destroy_node()
        self.rclpy.try_shutdown()


def _status_line(elapsed, monitor, plan, processes):
    names = {0: 'ok', 1: 'WARN', 2: 'ERROR', 3: 'STALE'}
    parts = []
    process_of = {n.name: p for p, members in plan.processes() for n in members}
    for plan_node in plan.nodes:
        name = plan_node.name
        process = processes[process_of[name]]
        if process.poll() is not None:
            parts.append(f'{name}: exited {process.returncode}')
            continue
        level, message = monitor.status.get(name, (None, ''))
        parts.append(f'{name}: {names.get(level, "starting")}'
                     + (f' ({message[:60]})' if level else ''))
    m = monitor.metrics
    progress = ''
    if m is not None and m.samples:
        d = math.degrees
        progress = (f' | {m.duration_s:7.1f} s of {plan.duration_s:g} s, error rms az/el '
                    f'{d(m.error_rms_rad[0]):.4f}/{d(m.error_rms_rad[1]):.4f} deg')
    return f'[{elapsed:6.1f} s]{progress} | ' + ', '.join(parts)


class _Usage:
    """CPU time and resident memory of the node processes, read from /proc (Linux)."""

    def __init__(self):
        self.cpu_s = {}
        self.rss_max_mb = {}
        self.ticks = os.sysconf('SC_CLK_TCK') if hasattr(os, 'sysconf') else 100

    def sample(self, processes):
        for name, process in processes.items():
            try:
                with open(f'/proc/{process.pid}/stat', encoding='ascii') as f:
                    fields = f.read().rsplit(')', 1)[1].split()
                with open(f'/proc/{process.pid}/status', encoding='ascii') as f:
                    rss_kb = next(int(line.split()[1]) for line in f
                                  if line.startswith('VmRSS:'))
            except (OSError, StopIteration, IndexError, ValueError):
                continue
            self.cpu_s[name] = (int(fields[11]) + int(fields[12])) / self.ticks
            self.rss_max_mb[name] = max(self.rss_max_mb.get(name, 0.0), rss_kb / 1024.0)


def given_keys(items):
    """Return the NODE.NAME keys of --param items."""
    return {item.partition('=')[0] for item in items}


def _apply_params(the_plan, items):
    """Set ``NODE.NAME=VALUE`` overrides in the plan (refused by name when malformed)."""
    import yaml

    names = {plan.name for plan in the_plan.nodes}
    for item in items:
        key, sep, text = item.partition('=')
        node, dot, name = key.partition('.')
        if not sep or not dot or not name:
            raise ArgumentError('--param', f'expected NODE.NAME=VALUE, got {item!r}')
        if node not in names:
            raise ArgumentError('--param', f'{item!r}: no node {node!r} in this graph (nodes: '
                                f'{", ".join(sorted(names))})')
        try:
            value = yaml.safe_load(text) if text else ''
        except yaml.YAMLError:
            raise ArgumentError('--param', f'{item!r}: the value is not YAML') from None
        the_plan.node(node).parameters[name] = value
    given = given_keys(items)
    # Behind a board's PWM drive the controller's known model has the back-EMF damping too
    # (graph.controller_parameters), unless the model is given here.
    if 'stm32_bridge' in names and the_plan.node('stm32_bridge').parameters.get(
            'drive') == 'duty':
        from solartrack_bringup import graph

        controller = the_plan.node('controller').parameters
        for name, value in graph.controller_parameters(the_plan.scenario, 'board',
                                                       'duty').items():
            if '.model.' in name and f'controller.{name}' not in given:
                controller[name] = value
    # The supervisor's stow azimuth is the middle of its cable wrap: the sun's azimuth branch
    # follows it unless the sun reference's own is given (graph.SUPERVISOR_STOW_AZIMUTH_RAD).
    if 'supervisor' in names and 'supervisor.supervisor.stow_azimuth_rad' in given \
            and 'sun_reference.stow_azimuth_rad' not in given:
        value = the_plan.node('supervisor').parameters['supervisor.stow_azimuth_rad']
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            # (A value of another type is refused by the supervisor itself, by name.)
            the_plan.node('sun_reference').parameters['stow_azimuth_rad'] = float(value)


def _die_with_parent():
    """Child setup: get SIGTERM when ``up`` dies, even by SIGKILL (Linux; no-op elsewhere)."""
    try:
        import ctypes
        ctypes.CDLL('libc.so.6', use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


#: A run whose sample time has not advanced for this long is declared stalled. [s]
STALL_S = 60.0
#: A graph whose nodes all report but that has given no metrics this long after the last one
#: came up has not started (issue 18): up names who waits for what and stops it. [s]
START_STALL_S = 20.0
#: Longest wait for every node to report its diagnostics at all. [s]
NODES_UP_S = 120.0


def start_stall(monitor, names, since_s):
    """
    Return the line that explains a graph that has not started, naming who waits for what.

    Parameters
    ----------
    monitor : _Monitor
        Its ``status`` holds each node's worst diagnostic (level, message).
    names : sequence of str
        The planned nodes.
    since_s : float
        How long the graph has been waited for. [s]

    """
    waits = []
    for name in names:
        level, message = monitor.status.get(name, (None, ''))
        if level is None:
            waits.append(f'{name}: no diagnostics yet (still starting)')
        elif message.startswith('waiting') or level >= 2:
            waits.append(f'{name}: {message}')
    return (f'the graph has not started {since_s:g} s after its nodes came up: '
            + ('; '.join(waits) if waits else 'no node says what it waits for'))


def _stop(processes, names, log, timeout_s=10.0):
    """Stop the named processes together (SIGINT, then a kill after the timeout)."""
    running = {n: processes[n] for n in names if n in processes and processes[n].poll() is None}
    for process in running.values():
        process.send_signal(signal.SIGINT)
    deadline = time.monotonic() + timeout_s
    killed = []
    for name, process in running.items():
        try:
            process.wait(timeout=max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            log(f'{name} did not stop within {timeout_s:g} s: killed')
            process.kill()
            process.wait()
            killed.append(name)
    return killed


def run(args):
    """
    Run ``solartrack up``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    int
        0 when every node ran and stopped cleanly (at the end of the window or on a signal),
        1 when a node died or failed.

    """
    from solartrack_bringup import graph

    if args.plant == 'stm32' and not args.port:
        raise ArgumentError('--port', "give the board's serial port with --plant stm32")
    if args.port and args.plant != 'stm32':
        raise ArgumentError('--port', 'only with --plant stm32')
    scenario = scenario_from_args(args)
    record = None
    if args.record:
        record = Path(args.record)
        if record.exists() and (not record.is_dir() or any(record.iterdir())):
            raise ArgumentError('--record', f'{record} exists and is not an empty directory')
        from solartrack_cli.cli import output_directory
        output_directory('--record', record.parent)
    run_dir = Path(str(record) + '.run') if record else Path(
        os.environ.get('TMPDIR', '/tmp')) / f'solartrack-up-{os.getpid()}'
    port = args.port if args.plant == 'stm32' else (
        str(run_dir / 'board.pty') if args.plant == 'board' else None)
    try:
        the_plan = graph.plan(scenario, args.mode, args.duration,
                              str(record) if record else None, layout=args.layout,
                              plant=args.plant, port=port, supervisor=args.supervisor)
    except ValueError as error:
        raise ArgumentError('--duration' if 'duration' in str(error) else '--plant',
                            str(error)) from None
    _apply_params(the_plan, args.param)
    (run_dir / 'logs').mkdir(parents=True, exist_ok=True)
    params = run_dir / 'params.yaml'
    params.write_text(the_plan.params_yaml(), encoding='utf-8')

    def log(text):
        print(f'solartrack up: {text}', file=sys.stderr, flush=True)

    stop_requested = []

    def handler(signum, frame):
        stop_requested.append(signum)

    previous = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    env = dict(os.environ, PYTHONUNBUFFERED='1', ROS_LOG_DIR=str(run_dir / 'logs' / 'ros'),
               RCUTILS_COLORIZED_OUTPUT='0')
    processes = {}
    usage = _Usage()
    monitor = None
    failed = []
    t0 = time.monotonic()
    try:
        monitor = _Monitor()
        if args.plant == 'board':
            out = open(run_dir / 'logs' / 'board.log', 'w', encoding='utf-8')
            processes['board'] = subprocess.Popen(
                [sys.executable, '-m', 'solartrack_sim.link.virtual_board', '--port-link', port,
                 '--case', scenario.case, '--clock', args.mode, '--seed', str(scenario.seed),
                 '--noise-std-rad', repr(scenario.noise_std_rad),
                 '--summary', str(run_dir / 'board.json'), *args.board_arg],
                stdout=out, stderr=subprocess.STDOUT, env=env, start_new_session=True,
                preexec_fn=_die_with_parent)
            out.close()
        for name, members in the_plan.processes():
            out = open(run_dir / 'logs' / f'{name}.log', 'w', encoding='utf-8')
            if len(members) == 1:
                # Through solartrack_node.entry: a stop during the imports is a clean exit.
                command = [sys.executable, '-m', 'solartrack_node.entry', members[0].module,
                           '--ros-args', '-r', f'__node:={name}']
            else:
                command = [sys.executable, '-m', 'solartrack_node.container',
                           *(m.node_class for m in members), '--ros-args']
            processes[name] = subprocess.Popen(
                command + ['--params-file', str(params)], stdout=out,
                stderr=subprocess.STDOUT, env=env, start_new_session=True,
                preexec_fn=_die_with_parent)
            out.close()
        start = f'{int(scenario.start_h):02d}:{(scenario.start_h % 1.0) * 60.0:05.2f}'
        log(f'{args.mode} graph of {scenario.name} ({the_plan.duration_s:g} s from {start} '
            f'solar time), {len(processes)} nodes in {len(processes)} processes'
            if args.layout == 'processes' else
            f'{args.mode} graph of {scenario.name} ({the_plan.duration_s:g} s from {start} '
            f'solar time), {len(the_plan.nodes)} nodes in {len(processes)} processes')
        log(f'logs in {run_dir / "logs"}')
        last_line = 0.0
        all_up = None
        # Realtime: the sun reference starts the window some seconds after the start.
        start_bound_s = START_STALL_S + (0.0 if args.mode == 'lockstep' else
                                         graph.REALTIME_START_DELAY_S + scenario.warmup_s)
        planned = [n.name for n in the_plan.nodes]
        ends_by_itself = (the_plan.loop_node, 'metrics', 'plant+controller')
        while not stop_requested:
            monitor.spin(0.2)
            usage.sample(processes)
            dead = [n for n, p in processes.items() if p.poll() is not None]
            if any(processes[n].returncode != 0 for n in dead) or any(
                    n not in ends_by_itself for n in dead):
                failed = [n for n in dead if processes[n].returncode != 0
                          or n not in ends_by_itself]
                break
            if all(n in dead for n in ends_by_itself if n in processes):
                break
            if monitor.last is not None and time.monotonic() - monitor.last[0] > STALL_S:
                log(f'no progress for {STALL_S:g} s: stopping')
                failed = ['graph (stalled)']
                break
            if monitor.first is None:
                now = time.monotonic()
                if all_up is None and all(n in monitor.status for n in planned):
                    all_up = now
                waited = now - (all_up if all_up is not None else t0)
                if waited > (start_bound_s if all_up is not None else NODES_UP_S):
                    log(start_stall(monitor, planned, round(waited)) + ': stopping')
                    failed = ['graph (did not start)']
                    break
            if not args.quiet and time.monotonic() - last_line > 2.0:
                last_line = time.monotonic()
                print(_status_line(last_line - t0, monitor, the_plan, processes),
                      file=sys.stderr, flush=True)
        if stop_requested:
            log('stopping (signal)')
        for stage in STOP_STAGES:
            if 'recorder' in stage and 'recorder' in processes:
                monitor.spin(0.3)
            failed += _stop(processes, stage, log)
        for name, process in processes.items():
            if process.returncode not in (0, None) and name not in failed:
                failed.append(name)
        monitor.spin(0.2)
    finally:
        for process in processes.values():
            if process.poll() is None:
                process.kill()
                process.wait()
        if monitor is not None:
            monitor.close()
        for s, h in previous.items():
            signal.signal(s, h)
    wall = time.monotonic() - t0
    for name in failed:
        if name not in processes:
            continue
        tail = (run_dir / 'logs' / f'{name}.log').read_text(encoding='utf-8').splitlines()[-5:]
        log(f'node {name} failed (exit {processes[name].returncode}):\n    '
            + '\n    '.join(tail))
    summary = _summary(scenario, the_plan, monitor, wall, record)
    summary['nodes'] = {
        name: {'cpu_s': usage.cpu_s.get(name), 'exit': processes[name].returncode,
               'rss_max_mb': usage.rss_max_mb.get(name),
               'diagnostics': monitor.values.get(name, {}) if monitor else {}}
        for name in processes}
    from solartrack_engine.simulate import json_safe
    (run_dir / 'summary.json').write_text(json.dumps(json_safe(summary), indent=2,
                                                     allow_nan=False) + '\n')
    print(_format(summary))
    if record:
        print(f'bag in {record}; parameters, logs and summary.json in {run_dir}')
    return 1 if failed else 0


def _summary(scenario, the_plan, monitor, wall, record):
    m = monitor.metrics if monitor else None
    s = monitor.settled if monitor else None
    out = {'name': scenario.name, 'mode': the_plan.mode, 'duration_s': the_plan.duration_s,
           'wall_s': wall, 'bag': str(record) if record else None,
           'complete': bool(m is not None and round(m.duration_s / scenario.dt_s)
                            >= round(the_plan.duration_s / scenario.dt_s))}
    if m is not None:
        out.update({
            'samples': int(m.samples), 'sim_s_per_wall_s': monitor.speed(),
            'sim_s_per_wall_s_with_start': m.duration_s / max(wall, 1e-9),
            'error_rms_rad': list(m.error_rms_rad), 'error_max_abs_rad': list(
                m.error_max_abs_rad), 'pointing_error_rms_rad': m.pointing_error_rms_rad,
            'pointing_error_max_rad': m.pointing_error_max_rad,
            'estimation_index': m.estimation_index, 'dni_loss_wh_m2': m.dni_loss_wh_m2})
    if s is not None:
        out['settled'] = {'from_s': scenario.settle_s, 'samples': int(s.samples),
                          'error_rms_rad': _finite_or_none(s.error_rms_rad),
                          'error_max_abs_rad': _finite_or_none(s.error_max_abs_rad)
                          if s.samples else None,
                          'dni_loss_wh_m2': s.dni_loss_wh_m2 if s.samples else None}
    return out


def _speed(summary):
    running = summary.get('sim_s_per_wall_s')
    text = f'{running:.2f} x real time' if running else 'run too short to time'
    return f'{text} ({summary["sim_s_per_wall_s_with_start"]:.2f} x with the start-up)'


def _finite_or_none(values):
    return [float(v) if math.isfinite(v) else None for v in values]


def _format(summary):
    if 'samples' not in summary:
        return f'{summary["name"]}: no metrics received'
    d = math.degrees
    rms = summary['error_rms_rad']
    mx = summary['error_max_abs_rad']
    line = (f'{summary["name"]} ({summary["mode"]}): {summary["samples"]} samples, error rms '
            f'az/el {d(rms[0]):.4f}/{d(rms[1]):.4f} deg, max {d(mx[0]):.4f}/{d(mx[1]):.4f} '
            f'deg, {_speed(summary)}')
    settled = summary.get('settled')
    if settled and settled.get('error_max_abs_rad'):
        smx = settled['error_max_abs_rad']
        line += f'; settled max {d(smx[0]):.4f}/{d(smx[1]):.4f} deg'
    elif settled is not None:
        line += '; no settled samples'
    return line
