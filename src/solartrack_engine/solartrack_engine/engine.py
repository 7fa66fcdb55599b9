"""
Offline closed-loop engine: the core's kernels in one jitted loop at the 1 ms sample time.

One tick (docs/sim.md, section 1; the same order the 1 kHz graph runs):

1. reference q*, q*', q*'' at t_k from the precomputed table (never SPA in the loop);
2. encoder: true angle -> quantised (and optionally noisy) measurement;
3. controller kernel on [q_meas, q*, q*', q*''] -> saturated command u_k;
4. actuator: command -> applied joint torque, voltage, current, supply power;
5. disturbances: Chen load (at the plant's level) and wind torque;
6. metrics integrated at full rate (solartrack_engine.metrics), with the collector loss
   DNI (1 - cos p) from a clear-sky DNI table of the window (solartrack_engine.irradiance);
7. a log row every ``decimation`` ticks (the state at t_k and everything computed from it);
8. plant RK4 over [t_k, t_k+1] with the inputs held (ZOH), then the disturbance states.

The loop runs chunk by chunk (default one simulated minute) so that a caller can stream each
chunk's log rows to a bag and show progress; the loop itself reads no clock and draws no random
numbers (the engine draws the standard normal samples per chunk from a numpy Generator seeded
by the scenario), so the same scenario gives the same numbers bit for bit.
"""

import dataclasses
import math
from typing import NamedTuple, Optional

import numpy as np
from solartrack_cli.errors import EngineError, ScenarioError
from solartrack_control import layout as cl
from solartrack_control import NominalModel, parse_controller
from solartrack_control.adaptive import adaptive_kernel
from solartrack_control.errors import ControlError
from solartrack_control.ladrc import ladrc_kernel
from solartrack_control.pid import pid_kernel
from solartrack_core import jit
from solartrack_engine import metrics as mt
from solartrack_ephemeris import kernel as ek
from solartrack_ephemeris import layout as el
from solartrack_sim import actuator as sa
from solartrack_sim import cases as scases
from solartrack_sim import chen as sc
from solartrack_sim import encoder as se
from solartrack_sim import tick as tk
from solartrack_sim import wind as sw

# Log row layout (float64[N_LOG]).
L_STEP = 0                 # tick index k (t = k dt_s since the run's start)
L_Q_MEAS = 1               # 2: measured joint angles [rad]
L_X = 3                    # 4: true state [q1, q2, q1dot, q2dot] [rad, rad/s]
L_REF = 7                  # 8: reference_eval_kernel output
L_SUN = 15                 # 3: sun_eval_kernel output (azimuth, elevation, up)
L_CTRL = 18                # N_OUT (40): controller output
L_ACT = L_CTRL + cl.N_OUT  # 18: actuator output
L_ETA = L_ACT + sa.N_OUT   # 2: external disturbance at the plant's level
L_WIND = L_ETA + 2         # 2: wind torque [N m]
L_ACC = L_WIND + 2         # N_ACC: metrics accumulator after this tick
L_FAULTS = L_ACC + mt.N_ACC  # 1: bit field of faults seen at this tick
L_TAU_PREV = L_FAULTS + 1  # 2: torque applied over the previous sample (/joint_states effort:
#                            what the sensors see at t_k, before this tick's command) [N m]
L_LOSS = L_TAU_PREV + 2    # metrics.N_LOSS: collector-loss accumulator after this tick [J/m^2]
N_LOG = L_LOSS + mt.N_LOSS

# Fault bits (L_FAULTS and the run's fault mask); the plant's come from solartrack_sim.tick.
FAULT_ENCODER = tk.FAULT_ENCODER
FAULT_CONTROLLER = 2
FAULT_ACTUATOR = tk.FAULT_ACTUATOR
FAULT_PLANT = tk.FAULT_PLANT
FAULT_REFERENCE = 16

CASES = scases.CASES
SENSORS = scases.SENSORS


@dataclasses.dataclass(frozen=True)
class Scenario:
    """
    One closed-loop run: which controller, which disturbance case, which window.

    Attributes
    ----------
    controller : str
        ``'aadrc'``, ``'assc'``, ``'ladrc'`` or ``'pid'`` (paper configurations, see
        docs/control.md).
    case : str
        ``'undisturbed'`` (Section 4.2, first test: no external disturbance),
        ``'disturbed'`` (Section 4.2, second test: 0.01 x first state of a Chen system at the
        plant's disturbance level), or ``'test_bed'`` (Section 4.3: payload, friction, rotor
        inertia, voltage-mode drive and wind; docs/sim.md).
    start_h, end_h : float
        Window in the paper's time t (local apparent solar time on day 93). [h]
    dt_s : float
        Sample time of controller and plant (the paper's 1 ms). [s]
    seed : int
        Seed of the measurement-noise and wind streams.
    algorithm : str
        Sun reference, ``'cooper'`` (the paper) or ``'spa'``.
    night : str
        ``'follow'`` (the paper) or ``'stow'``.
    sensor : str
        ``'encoder'`` (1440 counts/rev on the joint shaft, docs/sim.md) or ``'ideal'``.
    noise_std_rad : float
        Standard deviation of additive Gaussian angle noise before quantisation. [rad]
    log_rate_hz : float or None
        Log rate; None logs every sample. The last sample of the window is always logged,
        so the last metrics row covers every sample. [Hz]
    settle_s : float
        Start of the "settled" metrics, which leave out the start-up transient (the whole-window
        metrics keep it). [s]
    warmup_s : float
        Closed-loop time before the window with the reference held at its first value: the
        controller settles on the mount's weight before t = 0 (a cold start when 0). Nothing of
        the warm-up is logged or counted. [s]
    chunk_s : float
        Length of one chunk of the loop (progress and streaming granularity). [s]
    controller_fields : tuple
        Sorted ``(field, value)`` pairs changing the preset's configuration (``--set
        CONTROLLER.FIELD=VALUE``), checked by the configuration class.
    start_offset_rad : tuple of float
        The mount starts this far from the reference at t = 0 (azimuth, elevation), at rest;
        the controller starts bumpless from that measurement. [rad]

    The controller is ``algorithm`` or ``algorithm:preset`` (solartrack_control's registry);
    plain ``algorithm`` is its paper preset, and ``algorithm:paper`` is normalised to it. A
    preset that takes the mount's known model (the AADRC's ``service``) gets the case's
    (:meth:`solartrack_sim.cases.PlantSetup.known_model`) unless a ``model`` field is given.

    """

    controller: str = 'aadrc'
    case: str = 'undisturbed'
    start_h: float = 8.0
    end_h: float = 20.0
    dt_s: float = 1e-3
    seed: int = 0
    algorithm: str = 'cooper'
    night: str = 'follow'
    sensor: str = 'encoder'
    noise_std_rad: float = 0.0
    log_rate_hz: Optional[float] = 1.0
    settle_s: float = 300.0
    warmup_s: float = 0.0
    chunk_s: float = 60.0
    controller_fields: tuple = ()
    start_offset_rad: tuple = (0.0, 0.0)

    def __post_init__(self):
        """Validate every field; raise ScenarioError naming the field and value."""
        try:
            spec, preset = parse_controller(self.controller)
        except ControlError as error:
            raise ScenarioError(str(error)) from None
        if preset == 'paper':
            object.__setattr__(self, 'controller', spec.name)
        _choice('case', self.case, CASES)
        offset = self.start_offset_rad
        if not isinstance(offset, (tuple, list)) or len(offset) != 2 or any(
                isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)
                or abs(v) > math.pi for v in offset):
            _bad('start_offset_rad', offset, 'must be two finite angles within [-pi, pi]')
        object.__setattr__(self, 'start_offset_rad', tuple(float(v) for v in offset))
        fields = self.controller_fields
        if not isinstance(fields, (tuple, list)) or any(
                not isinstance(f, (tuple, list)) or len(f) != 2 or not isinstance(f[0], str)
                for f in fields):
            _bad('controller_fields', fields, 'must be (field, value) pairs')
        object.__setattr__(self, 'controller_fields',
                           tuple(sorted((str(k), v) for k, v in fields)))
        try:
            controller_config(self)
        except (ControlError, TypeError) as error:
            raise ScenarioError(str(error)) from None
        _choice('sensor', self.sensor, SENSORS)
        _choice('algorithm', self.algorithm, ('cooper', 'spa'))
        _choice('night', self.night, ('follow', 'stow'))
        for name in ('start_h', 'end_h', 'dt_s', 'noise_std_rad', 'chunk_s', 'settle_s',
                     'warmup_s'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value):
                _bad(name, value, 'must be a finite number')
        if not 0.0 <= self.start_h < 24.0:
            _bad('start_h', self.start_h, 'must be in [0, 24)')
        if not self.end_h > self.start_h:
            _bad('end_h', self.end_h, f'must be after start_h={self.start_h}')
        if not 1e-5 <= self.dt_s <= 0.1:
            _bad('dt_s', self.dt_s, 'must be in [1e-5, 0.1]')
        if abs(self.dt_s * 1e9 - round(self.dt_s * 1e9)) > 1e-6:
            _bad('dt_s', self.dt_s, 'must be a whole number of nanoseconds (ROS time is integer '
                 'ns)')
        if self.noise_std_rad < 0.0:
            _bad('noise_std_rad', self.noise_std_rad, 'must be >= 0')
        if self.settle_s < 0.0:
            _bad('settle_s', self.settle_s, 'must be >= 0')
        if not 0.0 <= self.warmup_s <= 3600.0:
            _bad('warmup_s', self.warmup_s, 'must be in [0, 3600]')
        if self.chunk_s < self.dt_s:
            _bad('chunk_s', self.chunk_s, f'must be >= dt_s={self.dt_s}')
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            _bad('seed', self.seed, 'must be a non-negative int')
        if self.log_rate_hz is not None:
            r = self.log_rate_hz
            if isinstance(r, bool) or not isinstance(r, (int, float)) or not math.isfinite(r) \
                    or r <= 0.0:
                _bad('log_rate_hz', r, "must be a positive number or None ('full')")
            if r > 1.0 / self.dt_s * (1.0 + 1e-9):
                _bad('log_rate_hz', r, f'must not exceed the sample rate {1.0 / self.dt_s} Hz')

    @property
    def name(self):
        """Return ``controller-case`` (``aadrc-service-case`` for a preset), the short name."""
        return f'{self.controller.replace(":", "-")}-{self.case}'

    @property
    def n_steps(self):
        """Return the number of control samples in the window."""
        return int(round((self.end_h - self.start_h) * 3600.0 / self.dt_s))

    @property
    def dt_ns(self):
        """Return the sample time in integer nanoseconds (the graph's time base)."""
        return int(round(self.dt_s * 1e9))

    @property
    def decimation(self):
        """Return the number of samples per log row."""
        if self.log_rate_hz is None:
            return 1
        return max(1, int(round(1.0 / (self.log_rate_hz * self.dt_s))))

    def as_dict(self):
        """Return the fields as a plain dict (bag metadata)."""
        return dataclasses.asdict(self)


def controller_config(scenario, setup=None):
    """
    Build the controller configuration of a scenario.

    Its preset, the mount's known model where the preset takes one, and its fields.

    Parameters
    ----------
    scenario : Scenario
        The run.
    setup : solartrack_sim.cases.PlantSetup, optional
        The run's plant side (built from the scenario's case when not given).

    Returns
    -------
    object
        The controller's frozen configuration.

    """
    spec, preset = parse_controller(scenario.controller)
    fields = dict(scenario.controller_fields)
    if preset in spec.model_presets and 'model' not in fields:
        setup = setup or scases.plant_setup(scenario.case, scenario.sensor)
        fields['model'] = NominalModel(**setup.known_model())
    return spec.configure(preset, **fields)


def _bad(name, value, requirement):
    raise ScenarioError(f'{name}={value!r}: {requirement}')


def _choice(name, value, choices):
    if value not in choices:
        _bad(name, value, f'must be one of {list(choices)}')


class Assembly(NamedTuple):
    """Everything one run needs, configured and packed once."""

    scenario: Scenario
    table: object              # solartrack_ephemeris.ReferenceTable
    controller_config: object
    plant_config: object
    actuator_config: object
    encoder_config: object
    chen_config: Optional[object]
    wind_config: Optional[object]
    kind_id: int
    arrays: dict               # packed parameter arrays for the loop


def assemble(scenario):
    """
    Build and pack the configurations of a scenario.

    Parameters
    ----------
    scenario : Scenario
        The run.

    Returns
    -------
    Assembly
        Configurations and packed parameter arrays.

    """
    from solartrack_ephemeris import paper_reference_table

    table = paper_reference_table(scenario.algorithm, scenario.night, scenario.start_h,
                                  table_end_h(scenario))
    spec, _ = parse_controller(scenario.controller)
    setup = scases.plant_setup(scenario.case, scenario.sensor, scenario.noise_std_rad)
    config = controller_config(scenario, setup)
    arrays = {
        'ref_p': np.ascontiguousarray(table.params, dtype=np.float64),
        'ref_c': np.ascontiguousarray(table.coeffs, dtype=np.float64),
        'ctl_p': config.params(),
        'dni_p': dni_table(table, scenario),
    }
    arrays.update(setup.arrays)
    return Assembly(scenario, table, config, setup.plant_config,
                    setup.actuator_config, setup.encoder_config, setup.chen_config,
                    setup.wind_config, spec.kind_id, arrays)


def dni_table(table, scenario):
    """
    Return the clear-sky DNI table of a run's window at the reference table's site.

    Parameters
    ----------
    table : solartrack_ephemeris.ReferenceTable
        The run's reference table (site and UTC start).
    scenario : Scenario
        The run (its window length).

    Returns
    -------
    numpy.ndarray
        ``[step_s, DNI every step_s...]`` (solartrack_engine.irradiance). [s, W/m^2]

    """
    from solartrack_engine.irradiance import clear_sky_dni_table

    config = table.config
    return clear_sky_dni_table(config.latitude_rad, config.longitude_rad, table.t0_ns,
                               scenario.n_steps * scenario.dt_s, config.elevation_m)


def scenario_dni_table(scenario):
    """
    Return the clear-sky DNI table a scenario's run integrates its collector loss with.

    The graph's metrics node gets this same table (solartrack_bringup.graph), so its loss is
    the engine's bit for bit.

    Parameters
    ----------
    scenario : Scenario
        The run.

    Returns
    -------
    numpy.ndarray
        :func:`dni_table` of the scenario's reference table. [s, W/m^2]

    """
    from solartrack_ephemeris import paper_reference_table

    table = paper_reference_table(scenario.algorithm, scenario.night, scenario.start_h,
                                  table_end_h(scenario))
    return dni_table(table, scenario)


def table_end_h(scenario):
    """
    Return the end of the reference table a scenario builds (the graph builds the same one).

    Parameters
    ----------
    scenario : Scenario
        The run.

    Returns
    -------
    float
        End of the table, local solar time. [h]

    """
    from solartrack_ephemeris.paper import paper_table_end_h

    return paper_table_end_h(scenario.start_h, scenario.end_h)


class RunState(NamedTuple):
    """Mutable arrays carried from chunk to chunk (owned by the engine)."""

    x: np.ndarray           # plant state
    ctl: np.ndarray         # controller state
    chen: np.ndarray        # Chen state
    wind: np.ndarray        # gust state
    acc: np.ndarray         # metrics accumulator
    faults: np.ndarray      # int64[1]: bit field of every fault seen
    tau_prev: np.ndarray    # torque applied over the last sample run (zero at the start)
    loss: np.ndarray        # collector-loss accumulator (metrics.N_LOSS) [J/m^2]


def initial_state(assembly):
    """
    Return the run's initial arrays: the mount at rest on the reference at t = 0.

    Parameters
    ----------
    assembly : Assembly
        The configured run.

    Returns
    -------
    RunState
        Fresh arrays.

    """
    ref = np.zeros(el.N_OUT)
    ek.reference_eval_kernel(assembly.arrays['ref_p'], assembly.arrays['ref_c'], 0.0, ref)
    x = np.array([ref[0] + assembly.scenario.start_offset_rad[0],
                  ref[1] + assembly.scenario.start_offset_rad[1], 0.0, 0.0])
    # Bumpless start from the first tick's measurement, noise included, as the node does it.
    sc_ = assembly.scenario
    noise = (scases.first_noise(sc_.seed, sc_.warmup_s > 0.0)
             if assembly.encoder_config.noise_std_rad > 0.0 else np.zeros(2))
    enc_out = np.zeros(se.N_OUT)
    tk.sense_kernel(assembly.arrays['enc_p'], x, noise, enc_out)
    q_meas = enc_out[se.OUT_Q:se.OUT_Q + 2].copy()
    ctl = np.asarray(parse_controller(sc_.controller)[0].init_state(
        assembly.controller_config, q_meas), dtype=np.float64).copy()
    chen = (assembly.chen_config.initial() if assembly.chen_config is not None
            else np.zeros(sc.N_STATE))
    wind = np.zeros(sw.N_STATE)
    return RunState(x, ctl, chen, wind, np.zeros(mt.N_ACC), np.zeros(1, dtype=np.int64),
                    np.zeros(2), np.zeros(mt.N_LOSS))


@jit.njit(cache=True, error_model='numpy')
def _controller_step(kind, p, s, inputs, dt_s, out):
    if kind == 0 or kind == 1:
        adaptive_kernel(p, s, inputs, dt_s, s, out)
    elif kind == 2:
        ladrc_kernel(p, s, inputs, dt_s, s, out)
    else:
        pid_kernel(p, s, inputs, dt_s, s, out)


@jit.njit(cache=True, error_model='numpy')
def run_chunk_kernel(kind, k0, n_steps, k_last, dt_s, dt_ns, decimation, settle_s, use_chen,
                     use_wind, ref_p, ref_c, enc_p, ctl_p, act_p, plant_p, chen_p, wind_p,
                     x, ctl, chen, wind, acc, faults, tau_prev, enc_normals, wind_normals,
                     log, dni_p, loss):
    """
    Run `n_steps` ticks from tick `k0`, updating the state arrays in place.

    Time is integer nanoseconds, as in the graph: tick k is at ``k dt_ns`` and its table time
    ``t_s = float(k dt_ns) / 1e9`` is what the controller node computes from a message stamp.
    The plant side of each tick is solartrack_sim.tick's kernels, the plant node's code.

    Ticks k < 0 are the warm-up: the reference table holds its first value there, and nothing
    is logged or integrated. From k = 0 on, every tick is integrated into `acc` (and the
    collector loss, with the DNI of `dni_p`, into `loss`), and a log row
    is taken where k % decimation == 0 and at k = k_last. Returns the number of log rows
    written. A plant status other than OK stops the chunk early; the caller reads the fault
    bits.
    """
    ref = np.empty(el.N_OUT)
    sun = np.empty(el.N_SUN_OUT)
    enc_out = np.empty(se.N_OUT)
    inputs = np.empty(cl.N_IN)
    out = np.zeros(cl.N_OUT)
    act_out = np.empty(sa.N_OUT)
    wind_out = np.zeros(sw.N_OUT)
    eta = np.zeros(2)
    plant_in = np.zeros(tk.N_PLANT_IN)
    terms = np.empty(tk.N_TERMS)
    noise = np.zeros(2)
    wn = np.zeros(2)
    q_ref = np.empty(2)
    x_hat = np.empty(4)
    u = np.empty(2)
    rows = 0
    for j in range(n_steps):
        if j == 0:
            # The first tick's "previous" torque: the state carries it across chunks.
            tau_prev1, tau_prev2 = tau_prev[0], tau_prev[1]
        k = k0 + j
        t_s = float(k * dt_ns) / 1e9
        fault = 0
        if ek.reference_eval_kernel(ref_p, ref_c, t_s, ref) < 0:
            fault |= FAULT_REFERENCE
        if enc_normals.shape[0] > 0:
            noise[0] = enc_normals[j, 0]
            noise[1] = enc_normals[j, 1]
        fault |= tk.sense_kernel(enc_p, x, noise, enc_out)
        inputs[0] = enc_out[se.OUT_Q]
        inputs[1] = enc_out[se.OUT_Q + 1]
        for i in range(6):
            inputs[2 + i] = ref[i]
        _controller_step(kind, ctl_p, ctl, inputs, dt_s, out)
        if out[cl.OUT_FAULT] > 0.5:
            fault |= FAULT_CONTROLLER
        u[0] = out[cl.OUT_EFFORT]
        u[1] = out[cl.OUT_EFFORT + 1]
        fault |= tk.actuate_kernel(act_p, chen_p, wind_p, use_chen, use_wind, u, x, chen, wind,
                                   act_out, wind_out, eta, plant_in)
        tk.energy_terms_kernel(act_out, x, terms)
        # Metrics at full rate: true state at t_k, the command applied over [t_k, t_k+1].
        q_ref[0] = ref[0]
        q_ref[1] = ref[1]
        for i in range(4):
            x_hat[i] = out[cl.OUT_X_HAT + i]
        if k >= 0:
            mt.accumulate_kernel(acc, dt_s, t_s, settle_s, x, q_ref, x_hat, terms)
            mt.dni_loss_kernel(loss, dt_s, t_s, settle_s, x, q_ref, mt.dni_at_kernel(dni_p, t_s))
        if k >= 0 and (k % decimation == 0 or k == k_last) and rows < log.shape[0]:
            row = log[rows]
            row[L_STEP] = k
            row[L_Q_MEAS] = inputs[0]
            row[L_Q_MEAS + 1] = inputs[1]
            for i in range(4):
                row[L_X + i] = x[i]
            for i in range(el.N_OUT):
                row[L_REF + i] = ref[i]
            ek.sun_eval_kernel(ref_p, ref_c, t_s, sun)
            for i in range(el.N_SUN_OUT):
                row[L_SUN + i] = sun[i]
            for i in range(cl.N_OUT):
                row[L_CTRL + i] = out[i]
            for i in range(sa.N_OUT):
                row[L_ACT + i] = act_out[i]
            row[L_ETA] = eta[0]
            row[L_ETA + 1] = eta[1]
            row[L_WIND] = wind_out[sw.OUT_TAU]
            row[L_WIND + 1] = wind_out[sw.OUT_TAU + 1]
            for i in range(mt.N_ACC):
                row[L_ACC + i] = acc[i]
            row[L_FAULTS] = fault
            row[L_TAU_PREV] = tau_prev1
            row[L_TAU_PREV + 1] = tau_prev2
            for i in range(mt.N_LOSS):
                row[L_LOSS + i] = loss[i]
            rows += 1
        tau_prev1 = act_out[sa.OUT_TAU]
        tau_prev2 = act_out[sa.OUT_TAU + 1]
        if use_wind:
            wn[0] = wind_normals[j, 0]
            wn[1] = wind_normals[j, 1]
        status = tk.advance_kernel(plant_p, chen_p, wind_p, use_chen, use_wind, x, plant_in,
                                   chen, wind, wn, dt_s)
        if status != 0:
            faults[0] |= fault | FAULT_PLANT
            return rows
        faults[0] |= fault
        tau_prev[0] = tau_prev1
        tau_prev[1] = tau_prev2
    return rows


class Chunk(NamedTuple):
    """Log rows of one chunk, for a sink."""

    index: int              # chunk number
    k0: int                 # first tick of the chunk
    n_steps: int            # ticks run
    rows: np.ndarray        # (n, N_LOG)


class RunResult(NamedTuple):
    """Outcome of one run."""

    scenario: Scenario
    metrics: mt.Metrics     # integrated at every sample over the whole window
    metrics_settled: mt.Metrics  # the same from scenario.settle_s on
    acc: np.ndarray         # final accumulator
    faults: int             # bit field of every fault seen (FAULT_*)
    steps: int              # ticks run
    wall_s: float           # wall time of the loop
    log: Optional[np.ndarray]  # all log rows when no sink was given
    dni_loss_wh_m2: tuple = (math.nan, math.nan)  # collector loss (whole, settled) [Wh/m^2]


def run(scenario, sink=None, progress=None, clock=None, initial=None):
    """
    Run a scenario through the jitted loop.

    Parameters
    ----------
    scenario : Scenario or Assembly
        The run (an Assembly reuses already-built tables and configs).
    sink : callable, optional
        ``sink(assembly, chunk)`` receives every chunk's log rows (e.g. a bag writer); if None,
        the rows are concatenated into ``RunResult.log``.
    progress : callable, optional
        ``progress(done_steps, total_steps)`` after every chunk.
    clock : callable, optional
        Wall clock for ``wall_s`` (default ``time.perf_counter``); the loop never reads it.
    initial : RunState, optional
        Start from these arrays instead of :func:`initial_state` (e.g. a controller whose
        state was held while the mount moved; solartrack_engine.recovery).

    Returns
    -------
    RunResult
        Final metrics, faults and, without a sink, the log.

    """
    import time

    clock = clock or time.perf_counter
    assembly = scenario if isinstance(scenario, Assembly) else assemble(scenario)
    sc_ = assembly.scenario
    a = assembly.arrays
    st = initial_state(assembly) if initial is None else initial
    total = sc_.n_steps
    chunk_steps = max(1, int(round(sc_.chunk_s / sc_.dt_s)))
    dec = sc_.decimation
    rng_enc = np.random.default_rng([sc_.seed, 1])
    rng_wind = np.random.default_rng([sc_.seed, 2])
    use_noise = assembly.encoder_config.noise_std_rad > 0.0
    use_wind = assembly.wind_config is not None
    use_chen = assembly.chen_config is not None
    logs = []
    t_start = clock()

    def chunk(k, n, n_rows, rng_e, rng_w):
        log = np.empty((n_rows, N_LOG))
        enc_normals = rng_e.standard_normal((n, 2)) if use_noise else np.empty((0, 2))
        wind_normals = rng_w.standard_normal((n, 2)) if use_wind else np.empty((0, 2))
        rows = run_chunk_kernel(
            assembly.kind_id, k, n, total - 1, sc_.dt_s, sc_.dt_ns, dec, sc_.settle_s, use_chen,
            use_wind,
            a['ref_p'], a['ref_c'], a['enc_p'], a['ctl_p'], a['act_p'], a['plant_p'],
            a['chen_p'], a['wind_p'], st.x, st.ctl, st.chen, st.wind, st.acc, st.faults,
            st.tau_prev, enc_normals, wind_normals, log, a['dni_p'], st.loss)
        if st.faults[0] & FAULT_PLANT:
            raise EngineError(f'{sc_.name}: the plant integration failed in the chunk from '
                              f't = {k * sc_.dt_s:.3f} s (state {st.x.tolist()})')
        return log[:rows]

    n_warm = int(round(sc_.warmup_s / sc_.dt_s))
    if n_warm:
        # Own random streams, so that a warm-up leaves the window's noise and gusts unchanged.
        chunk(-n_warm, n_warm, 0, np.random.default_rng([sc_.seed, 3]),
              np.random.default_rng([sc_.seed, 4]))
    k = 0
    index = 0
    while k < total:
        n = min(chunk_steps, total - k)
        first = -(-k // dec) * dec          # first multiple of dec >= k
        n_rows = 0 if first >= k + n else (k + n - 1 - first) // dec + 1
        if k + n == total and (total - 1) % dec:
            n_rows += 1                     # the last tick is always logged
        log = chunk(k, n, n_rows, rng_enc, rng_wind)
        if sink is not None:
            sink(assembly, Chunk(index, k, n, log))
        else:
            logs.append(log)
        k += n
        index += 1
        if progress is not None:
            progress(k, total)
    wall = clock() - t_start
    full_log = None if sink is not None else (np.concatenate(logs) if logs
                                              else np.empty((0, N_LOG)))
    return RunResult(sc_, mt.decode(st.acc), mt.decode(st.acc, 1), st.acc.copy(),
                     int(st.faults[0]), k, wall, full_log, mt.decode_loss(st.loss))
