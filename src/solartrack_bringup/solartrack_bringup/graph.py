"""
The live graph of a scenario, as data: which nodes, with which parameters.

``solartrack up`` starts this plan as separate processes; the launch files of
solartrack_bringup describe the same graph for ``ros2 launch``. A scenario
(:class:`solartrack_engine.engine.Scenario`, the offline engine's) maps onto node parameters
so that a lockstep run of the graph computes the engine's numbers (docs/graph.md):

- the sun reference builds the engine's table (same algorithm, night policy and window);
- the plant runs the engine's case, sensor, noise and seed, warm-up and window length;
- the controller runs the registry's paper configuration (its defaults);
- the metrics node integrates with the engine's sample time and settling time.

Start order and readiness: every node but the plant waits (lockstep and realtime) until its
outputs have the subscribers the plan expects before it takes inputs, and the plant waits for
its own, so the first sample reaches every consumer (``min_subscribers.*`` parameters).
"""

import dataclasses
import json
import math
from typing import Optional

MODES = ('lockstep', 'realtime')
PLANTS = ('sim', 'board', 'stm32')

#: Lockstep: /clock every this many steps (10 ms of sim time). Each /clock message costs every
#: sim-time node a callback; at every step they took a quarter of the graph's CPU (a 30 s run:
#: 0.76 x real time at every step, 0.99 x at every 10th). The nodes' timers (diagnostics,
#: the sun reference's 10 Hz) need no finer clock, and the data carry exact stamps.
LOCKSTEP_CLOCK_PERIOD_STEPS = 10

#: Lockstep: the supervisor's /joint_states timeout (wall clock). Sim time stops with the
#: plant, so nothing moves while it is silent and the timeout only has to tell a dead plant
#: from a slow machine. Measured: with three test workers on two cores a whole lockstep
#: graph stood still for 3.2 s (one process per node), and with --layout composed it
#: paused 2-3 s after some reference changes; with 2 s both were taken for a stalled
#: plant. [s]
LOCKSTEP_STALE_S = 5.0

#: Realtime: the window starts this long after the sun reference node, time for the other
#: nodes to start (their first command comes ~1-2 s after start here) and to hold the start
#: pose before the window. [s]
REALTIME_START_DELAY_S = 5.0


@dataclasses.dataclass(frozen=True)
class NodePlan:
    """One node of the graph: its name, the module that runs it and its parameters."""

    name: str
    package: str
    executable: str
    module: str
    parameters: dict

    @property
    def node_class(self):
        """Return ``module:Class`` of the node (for a container process)."""
        return f'{self.module}:{_CLASSES[self.name]}'


_CLASSES = {'recorder': 'RecorderNode', 'metrics': 'MetricsNode',
            'sun_reference': 'SunReferenceNode', 'controller': 'ControllerNode',
            'plant': 'PlantNode', 'stm32_bridge': 'Stm32BridgeNode',
            'supervisor': 'SupervisorNode'}

#: With a supervisor the sun's azimuth starts on the branch nearest the supervisor's stow
#: azimuth, the middle of its cable wrap (else a window starting after about 17:00 puts q1*
#: near -90 deg, outside the wrap [0, 2 pi], and the supervisor holds). ``up`` passes a
#: ``--param supervisor.supervisor.stow_azimuth_rad`` on to the sun reference. [rad]
SUPERVISOR_STOW_AZIMUTH_RAD = math.pi

#: With a supervisor the sun reference publishes here and the supervisor publishes the
#: reference the controller follows (docs/operations.md).
SUN_TRAJECTORY_TOPIC = '/solartrack/sun_trajectory'

#: Process layouts: every node a process, or the plant and the controller in one container
#: process (docs/graph.md, "Process layout").
LAYOUTS = ('processes', 'composed')


@dataclasses.dataclass(frozen=True)
class GraphPlan:
    """The nodes of a run, in start order (the plant last: it starts the clock)."""

    mode: str
    scenario: object
    duration_s: float
    nodes: tuple
    record: Optional[str]
    layout: str = 'processes'

    @property
    def loop_node(self):
        """Return the name of the node that serves the plant's topics."""
        return 'plant' if any(plan.name == 'plant' for plan in self.nodes) else 'stm32_bridge'

    def processes(self):
        """Return ``[(process name, [NodePlan...])]`` in start order for the layout."""
        if self.layout == 'processes':
            return [(plan.name, [plan]) for plan in self.nodes]
        loop = [self.node('plant'), self.node('controller')]
        others = [(plan.name, [plan]) for plan in self.nodes if plan not in loop]
        return others + [('plant+controller', loop)]

    def node(self, name):
        """Return the plan of one node by name."""
        for plan in self.nodes:
            if plan.name == name:
                return plan
        raise KeyError(name)

    def params_yaml(self):
        """Return every node's parameters as a ROS 2 parameters file (text)."""
        import yaml

        doc = {plan.name: {'ros__parameters': plan.parameters} for plan in self.nodes}
        return yaml.safe_dump(doc, sort_keys=False, default_flow_style=None)


def run_metadata(scenario, mode, layout, duration_s):
    """
    Return the run metadata of a graph run: simulate's (solartrack_engine.runbag) plus the graph.

    The comparison report reads the controller, the case and the time origin from it, so a
    bag of the graph is labelled and placed on the time axis as an offline one.
    """
    from solartrack_engine import engine, runbag

    metadata = runbag.run_metadata(engine.assemble(scenario))
    metadata['graph'] = {'mode': mode, 'layout': layout, 'duration_s': duration_s}
    return metadata


def _flat(value):
    if not isinstance(value, (tuple, list)):
        return value
    out = []
    for v in value:
        out.extend(_flat(v) if isinstance(v, (tuple, list)) else [float(v)])
    return out


def controller_parameters(scenario, plant='sim', drive=None):
    """
    Return the controller node's parameters for a scenario: algorithm, preset and fields.

    The node's gain parameters default to the preset; the scenario's ``--set`` fields and, for
    a preset that takes the mount's known model, the model's rotor inertia and damping (those
    of the case, in voltage mode behind a board) are passed as ``<algorithm>.<field>``, so the
    node runs exactly the configuration :func:`solartrack_engine.engine.controller_config`
    builds offline. Behind a board the drive decides the damping: ``drive`` None is the
    bridge's default current loop (torque: no back-EMF), ``'duty'`` its PWM drive (voltage:
    the back-EMF damping is known too).
    """
    from solartrack_control import parse_controller
    from solartrack_sim import cases as scases

    spec, preset = parse_controller(scenario.controller)
    params = {'algorithm': spec.name, 'preset': preset}
    fields = dict(scenario.controller_fields)
    if preset in spec.model_presets and 'model' not in fields:
        setup = scases.plant_setup(scenario.case, scenario.sensor)
        known = setup.known_model(None if plant == 'sim' else
                                  ('voltage' if drive == 'duty' else 'torque'))
        for name, value in known.items():
            params[f'{spec.name}.model.{name}'] = _flat(value)
    for name, value in fields.items():
        params[f'{spec.name}.{name}'] = _flat(value)
    return params


def plan(scenario, mode='lockstep', duration_s=None, record=None, monitor=True,
         layout='processes', plant='sim', port=None, supervisor=False):
    """
    Plan the graph of a scenario.

    Parameters
    ----------
    scenario : solartrack_engine.engine.Scenario
        Controller, case, window, seed, sensor, noise, settle and warm-up.
    mode : str
        ``'lockstep'`` (the plant publishes /clock; the others use sim time) or
        ``'realtime'``.
    duration_s : float, optional
        Run length from the window's start; default the scenario's window. [s]
    record : str, optional
        Bag directory: a recorder node records the graph's topics there.
    monitor : bool
        Whether a monitor (``solartrack up`` itself) subscribes to the metrics: it is waited
        for like any consumer.
    layout : str
        ``'processes'`` or ``'composed'`` (see :data:`LAYOUTS`).
    plant : str
        ``'sim'``: the plant node; ``'board'``: the bridge node to a virtual board
        (``solartrack board``, which ``solartrack up`` starts on a pty); ``'stm32'``: the
        bridge node to a board on ``port`` (a real board in realtime; lockstep only with a
        simulated board whose clock is the loop's, e.g. the firmware's QEMU lockstep image:
        the bridge refuses a hardware board in lockstep).
    port : str, optional
        The bridge's serial port (the virtual board's pty link with ``'board'``).
    supervisor : bool
        Put the supervisor node between the sun reference and the controller (modes, stow,
        operator moves; docs/operations.md).

    Returns
    -------
    GraphPlan
        The nodes and their parameters.

    """
    if mode not in MODES:
        raise ValueError(f'mode={mode!r} must be one of {list(MODES)}')
    if layout not in LAYOUTS:
        raise ValueError(f'layout={layout!r} must be one of {list(LAYOUTS)}')
    if plant not in PLANTS:
        raise ValueError(f'plant={plant!r} must be one of {list(PLANTS)}')
    if plant != 'sim' and layout != 'processes':
        raise ValueError('the bridge runs in a process of its own (layout=processes)')
    if plant != 'sim' and scenario.warmup_s:
        raise ValueError('the bridge has no warm-up: use warmup 0 with a board')
    if plant != 'sim' and any(scenario.start_offset_rad):
        raise ValueError('a start offset needs the simulated plant (a board starts where the '
                         'mount is)')
    if plant != 'sim' and not port:
        raise ValueError(f'plant={plant!r} needs the serial port')
    window_s = scenario.n_steps * scenario.dt_s
    duration = window_s if duration_s is None else float(duration_s)
    if not (math.isfinite(duration) and 0.0 < duration <= window_s + 1e-9):
        raise ValueError(f'duration {duration_s!r} s must be in (0, {window_s:g}] (the window)')
    from solartrack_engine import engine

    lockstep = mode == 'lockstep'
    sim_time = {'use_sim_time': lockstep}
    rec = 1 if record else 0
    nodes = []
    if record:
        nodes.append(NodePlan('recorder', 'solartrack_bag', 'recorder',
                              'solartrack_bag.nodes.recorder',
                              dict(sim_time, output=str(record), run_metadata=json.dumps(
                                  run_metadata(scenario, mode, layout, duration)))))
    nodes.append(NodePlan('metrics', 'solartrack_engine', 'metrics',
                          'solartrack_engine.nodes.metrics', dict(
                              sim_time, dt_s=scenario.dt_s, settle_s=scenario.settle_s,
                              join='stamp' if lockstep else 'latest', duration_s=duration,
                              dni_table=engine.scenario_dni_table(scenario).tolist(),
                              publish_period_s=1.0,
                              **{'min_subscribers.metrics': rec + (1 if monitor else 0)})))
    nodes.append(NodePlan('sun_reference', 'solartrack_ephemeris', 'sun_reference',
                          'solartrack_ephemeris.nodes.sun_reference', dict(
                              sim_time, scenario='paper', algorithm=scenario.algorithm,
                              night=scenario.night, start_solar_h=scenario.start_h,
                              end_solar_h=scenario.end_h,
                              time_base='table' if lockstep else 'now',
                              start_delay_s=0.0 if lockstep else (
                                  REALTIME_START_DELAY_S + scenario.warmup_s),
                              **({'trajectory_topic': SUN_TRAJECTORY_TOPIC,
                                  'stow_azimuth_rad': SUPERVISOR_STOW_AZIMUTH_RAD}
                                 if supervisor else {}))))
    if supervisor:
        nodes.append(NodePlan('supervisor', 'solartrack_supervisor', 'supervisor',
                              'solartrack_supervisor.nodes.supervisor', dict(
                                  sim_time, sun_trajectory_topic=SUN_TRAJECTORY_TOPIC,
                                  **{'supervisor.joint_states_timeout_s':
                                     LOCKSTEP_STALE_S if lockstep else 0.5})))
    sup = 1 if supervisor else 0
    # The named consumers each producer waits for (solartrack_node.readiness); the recorder
    # is counted (min_subscribers), and any other subscriber the ROS graph shows is waited for.
    js_names = 'controller,supervisor' if supervisor else 'controller'
    nodes.append(NodePlan('controller', 'solartrack_control', 'controller',
                          'solartrack_control.nodes.controller', dict(
                              sim_time, **controller_parameters(scenario, plant),
                              **{'min_subscribers.commands': 1 + rec,
                                 'min_subscribers.controller_state': 1 + rec,
                                 'wait_for.commands': 'plant' if plant == 'sim'
                                 else 'stm32_bridge',
                                 'wait_for.controller_state': 'metrics'})))
    nodes.append(NodePlan('plant', 'solartrack_sim', 'plant', 'solartrack_sim.nodes.plant',
                          dict(mode=mode, case=scenario.case, sensor=scenario.sensor,
                               clock_period_steps=LOCKSTEP_CLOCK_PERIOD_STEPS if lockstep else 1,
                               noise_std_rad=scenario.noise_std_rad, seed=scenario.seed,
                               dt_s=scenario.dt_s,
                               warmup_s=scenario.warmup_s if lockstep else 0.0,
                               duration_s=duration,
                               start_offset_rad=list(scenario.start_offset_rad),
                               **{'min_subscribers.joint_states': 1 + rec + sup,
                                  'min_subscribers.ground_truth': 1 + rec,
                                  'min_subscribers.energy': 1 + rec,
                                  'wait_for.joint_states': js_names,
                                  'wait_for.ground_truth': 'metrics',
                                  'wait_for.energy': 'metrics'})))
    if plant != 'sim':
        # The bridge serves the plant's topics from the board (docs/hardware.md); the
        # controller and everything else are unchanged.
        nodes[-1] = NodePlan('stm32_bridge', 'solartrack_sim', 'stm32_bridge',
                             'solartrack_sim.nodes.stm32_bridge', dict(
                                 mode=mode, port=str(port), duration_s=duration,
                                 **{'min_subscribers.joint_states': 1 + rec + sup,
                                    'min_subscribers.ground_truth':
                                        1 + rec if plant == 'board' else 0,
                                    'min_subscribers.energy': 1 + rec,
                                    'wait_for.joint_states': js_names,
                                    'wait_for.ground_truth':
                                        'metrics' if plant == 'board' else '',
                                    'wait_for.energy': 'metrics'}))
    return GraphPlan(mode, scenario, duration, tuple(nodes), record, layout)
