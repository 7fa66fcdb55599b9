"""
The supervisor's core: which reference the controller follows, mode by mode.

Modes (docs/operations.md): TRACK (the sun reference), STOW (the stow pose: night, wind or
an operator), MANUAL (an operator's goto or jog), HOLD (stay at rest where the mount was
brought), FAULT (no reference: the controller's safe command; only an operator reset leaves
it). FAULT overrides every mode; a stow condition overrides TRACK and MANUAL (not an
operator's HOLD, decided in docs/decisions.md).

Every change of mode (except into FAULT, which is immediate) moves the reference along a
rate- and acceleration-limited quintic bridge from the reference's state at the switching
instant (solartrack_supervisor.shaping), so q*, q*' and q*'' have no step; bridges and
targets stay inside the soft joint limits.

Wind stow with hysteresis and dwell: stow when the running mean of the wind speed over
``wind_gust_window_s`` (the 3 s gust) reaches ``wind_stow_gust_m_s`` or the longer running
mean over ``wind_mean_window_s`` reaches ``wind_stow_mean_m_s``; release only after that
longer mean stayed below ``wind_release_mean_m_s`` (and the gust below the stow threshold)
for ``wind_release_dwell_s``.

:func:`step` has the project's shape ``step(config, state, inputs, dt_s) -> (state,
output)``; :func:`request` answers an operator's request the same way. Neither reads a
clock: time comes in ``inputs.t_s`` (table time of the sun reference, seconds).
"""

import dataclasses
import math
from typing import NamedTuple, Optional

import numpy as np
from solartrack_cli.errors import ToolsError
from solartrack_core.checks import Checks
from solartrack_supervisor import shaping

TRACK, STOW, MANUAL, HOLD, FAULT = range(5)
MODE_NAMES = ('TRACK', 'STOW', 'MANUAL', 'HOLD', 'FAULT')
#: Segments that ended longer ago than this are dropped from the plan. [s]
HISTORY_S = 30.0


class SupervisorError(ToolsError, ValueError):
    """A supervisor configuration field or input is invalid (the message names it)."""


#: The shared field checks (solartrack_core.checks), raising SupervisorError.
_CHECKS = Checks(SupervisorError)


def _number(name, value, low=-math.inf, high=math.inf, low_open=False):
    return _CHECKS.in_range(name, value, low, high, low_open)


def _pair(name, value, low=-math.inf, high=math.inf, low_open=False):
    return _CHECKS.pair(name, value, lambda n, v: _number(n, v, low, high, low_open))


@dataclasses.dataclass(frozen=True)
class SupervisorConfig:
    """
    Thresholds, poses and limits of the supervisor (docs/operations.md gives the reasons).

    Attributes
    ----------
    tick_s : float
        Period of :func:`step`. [s]
    wind_gust_window_s : float
        Window of the gust (running mean; 3 s is the WMO gust). [s]
    wind_mean_window_s : float
        Window of the mean wind the release is judged on. [s]
    wind_stow_gust_m_s : float
        Stow when the gust reaches this. [m/s]
    wind_stow_mean_m_s : float
        Stow when the mean reaches this. [m/s]
    wind_release_mean_m_s : float
        Release only while the mean is below this (lower than both stow thresholds). [m/s]
    wind_release_dwell_s : float
        ... for this long without interruption. [s]
    wind_timeout_s : float
        No wind sample for this long stows the mount (0: no anemometer required). [s]
    night_stow : bool
        Stow while the sun reference's elevation is below ``night_elevation_rad``.
    night_elevation_rad : float
        Night threshold on the sun reference's elevation joint. [rad]
    stow_azimuth_rad, stow_elevation_rad : float
        The stow pose (azimuth as an unwrapped joint angle: the cable wrap decides). [rad]
    q_min_rad, q_max_rad : tuple of float
        Soft joint limits (azimuth unwrapped, elevation). [rad]
    rate_limit_rad_s : tuple of float
        Largest reference rate of a bridge. [rad/s]
    accel_limit_rad_s2 : tuple of float
        Largest reference acceleration of a bridge. [rad/s^2]
    min_bridge_s : float
        Shortest bridge. [s]
    knot_step_s : float
        Lattice of bridge boundaries (must divide the sun table's grid step). [s]
    lead_s : float
        A bridge starts at the first lattice time at least this far ahead, so the
        controller has the new reference before it differs from the old one. [s]
    joint_states_timeout_s : float
        No ``/joint_states`` for this long latches FAULT. [s]
    controller_stale_s : float
        The controller's stale-measurement faults (FAULT_STALE_MEASUREMENT,
        FAULT_NO_MEASUREMENT) latch FAULT once seen this long without a good state between.
        A realtime controller flags a single late measurement (a stall of the machine);
        that is not a fault of the mount. Its measurement faults (NaN, out of range,
        malformed, a kernel refusal) latch FAULT at once, its reference faults never (the
        supervisor's own FAULT expires the reference). [s]
    limit_lookahead_s : float
        TRACK holds when the sun reference will leave the soft limits within this time. [s]

    """

    tick_s: float = 0.02
    wind_gust_window_s: float = 3.0
    wind_mean_window_s: float = 600.0
    wind_stow_gust_m_s: float = 15.0
    wind_stow_mean_m_s: float = 11.0
    wind_release_mean_m_s: float = 8.0
    wind_release_dwell_s: float = 600.0
    wind_timeout_s: float = 0.0
    night_stow: bool = True
    night_elevation_rad: float = 0.0
    stow_azimuth_rad: float = math.pi
    stow_elevation_rad: float = math.pi / 2.0
    q_min_rad: tuple = (0.0, -0.1)
    q_max_rad: tuple = (2.0 * math.pi, math.pi / 2.0 + 0.05)
    rate_limit_rad_s: tuple = (0.1, 0.1)
    accel_limit_rad_s2: tuple = (0.1, 0.1)
    min_bridge_s: float = 2.0
    knot_step_s: float = 0.1
    lead_s: float = 0.5
    joint_states_timeout_s: float = 0.5
    controller_stale_s: float = 0.5
    limit_lookahead_s: float = 30.0

    def __post_init__(self):
        """Validate every field; raise SupervisorError naming the field and the value."""
        def put(name, value):
            object.__setattr__(self, name, value)

        put('tick_s', _number('tick_s', self.tick_s, 0.0, 10.0, low_open=True))
        for name in ('wind_gust_window_s', 'wind_mean_window_s'):
            put(name, _number(name, getattr(self, name), self.tick_s, 86400.0))
        for name in ('wind_stow_gust_m_s', 'wind_stow_mean_m_s', 'wind_release_mean_m_s'):
            put(name, _number(name, getattr(self, name), 0.0, 100.0, low_open=True))
        for name in ('wind_stow_gust_m_s', 'wind_stow_mean_m_s'):
            if not self.wind_release_mean_m_s < getattr(self, name):
                raise SupervisorError(
                    f'wind_release_mean_m_s must be below {name} ({getattr(self, name)!r}) '
                    f'for hysteresis, got {self.wind_release_mean_m_s!r}')
        put('wind_release_dwell_s', _number('wind_release_dwell_s', self.wind_release_dwell_s,
                                            0.0, 86400.0))
        put('wind_timeout_s', _number('wind_timeout_s', self.wind_timeout_s, 0.0, 3600.0))
        if not isinstance(self.night_stow, (bool, np.bool_)):
            raise SupervisorError(f'night_stow must be True or False, got {self.night_stow!r}')
        put('night_stow', bool(self.night_stow))
        put('night_elevation_rad', _number('night_elevation_rad', self.night_elevation_rad,
                                           -0.5, 0.5))
        put('q_min_rad', _pair('q_min_rad', self.q_min_rad, -8.0 * math.pi, 8.0 * math.pi))
        put('q_max_rad', _pair('q_max_rad', self.q_max_rad, -8.0 * math.pi, 8.0 * math.pi))
        for i in range(2):
            if not self.q_min_rad[i] < self.q_max_rad[i]:
                raise SupervisorError(f'q_max_rad[{i}] must be above q_min_rad[{i}] '
                                      f'({self.q_min_rad[i]!r}), got {self.q_max_rad[i]!r}')
        put('stow_azimuth_rad', _number('stow_azimuth_rad', self.stow_azimuth_rad,
                                        self.q_min_rad[0], self.q_max_rad[0]))
        put('stow_elevation_rad', _number('stow_elevation_rad', self.stow_elevation_rad,
                                          self.q_min_rad[1], self.q_max_rad[1]))
        put('rate_limit_rad_s', _pair('rate_limit_rad_s', self.rate_limit_rad_s, 0.0, 10.0,
                                      low_open=True))
        put('accel_limit_rad_s2', _pair('accel_limit_rad_s2', self.accel_limit_rad_s2, 0.0,
                                        100.0, low_open=True))
        put('min_bridge_s', _number('min_bridge_s', self.min_bridge_s, 0.0, 3600.0))
        put('knot_step_s', _number('knot_step_s', self.knot_step_s, 1e-3, 10.0))
        put('lead_s', _number('lead_s', self.lead_s, 0.0, 60.0))
        put('joint_states_timeout_s', _number('joint_states_timeout_s',
                                              self.joint_states_timeout_s, 0.0, 60.0,
                                              low_open=True))
        put('controller_stale_s', _number('controller_stale_s', self.controller_stale_s, 0.0,
                                          60.0))
        put('limit_lookahead_s', _number('limit_lookahead_s', self.limit_lookahead_s, 0.0,
                                         3600.0))

    @property
    def limits(self):
        """Return the shaping limits."""
        return shaping.Limits(self.q_min_rad, self.q_max_rad, self.rate_limit_rad_s,
                              self.accel_limit_rad_s2, self.min_bridge_s, self.knot_step_s)

    @property
    def gust_samples(self):
        """Return the ticks of the gust window."""
        return max(1, int(round(self.wind_gust_window_s / self.tick_s)))

    @property
    def mean_samples(self):
        """Return the ticks of the mean window."""
        return max(1, int(round(self.wind_mean_window_s / self.tick_s)))


class Inputs(NamedTuple):
    """
    What the supervisor sees at one tick.

    Attributes
    ----------
    t_s : float
        Table time of the sun reference. [s]
    wind_m_s : float
        The latest wind speed sample (NaN: none yet). [m/s]
    wind_age_s : float
        Its age (NaN: none yet). [s]
    joint_states_age_s : float
        Age of the latest ``/joint_states`` (NaN: none yet, not a fault). [s]
    q_meas_rad : tuple
        The latest measured joint angles. [rad]
    controller_fault_code : int
        The fault code of the controller's latest state (ControllerState.FAULT_*; 0 when
        its fault flag is clear).
    sun : solartrack_supervisor.shaping.SunReference or None
        The sun reference.
    device_faults : tuple of str
        Faults the plant or the hardware bridge reports (their ERROR diagnostics), one text
        each; empty when there is none.
    now_s : float
        The graph's newest time the caller knows, in table time (NaN: ``t_s``). A tick taken
        late (a catch-up after the caller fell behind) decides at ``t_s`` but its bridge
        starts ``lead_s`` after ``now_s``, so the controller never gets a bridge that has
        already begun. [s]

    """

    t_s: float
    wind_m_s: float = math.nan
    wind_age_s: float = math.nan
    joint_states_age_s: float = math.nan
    q_meas_rad: tuple = (math.nan, math.nan)
    controller_fault_code: int = 0
    sun: object = None
    device_faults: tuple = ()
    now_s: float = math.nan


#: ControllerState.FAULT_* codes by what the supervisor does with them: measurement faults
#: latch FAULT at once; stale ones after controller_stale_s; the reference's never.
CONTROLLER_MEASUREMENT_FAULTS = {1: 'NaN measurement', 2: 'measurement out of range',
                                 5: 'malformed measurement', 8: 'the kernel refused the step'}
CONTROLLER_STALE_FAULTS = {3: 'stale measurement', 4: 'no measurement'}
CONTROLLER_REFERENCE_FAULTS = {6: 'no reference', 7: 'reference expired'}


class Transition(NamedTuple):
    """One change of mode (or a new MANUAL move), with its cause."""

    t_s: float
    previous: int
    mode: int
    cause: str


class Output(NamedTuple):
    """What one call produced."""

    mode: int
    reference: Optional[np.ndarray]     # (2, 3) at t_s, None in FAULT
    transitions: tuple
    plan_changed: bool
    gust_m_s: float
    mean_m_s: float
    stow_causes: tuple


class Reply(NamedTuple):
    """An operator request's answer."""

    accepted: bool
    message: str
    arrival_s: float = math.nan


@dataclasses.dataclass(frozen=True)
class State:
    """The supervisor's state (returned, never modified in place)."""

    t_s: float
    mode: int
    requested: int
    plan: shaping.Plan
    wind: np.ndarray
    n_wind: int = 0
    wind_stowed: bool = False
    wind_cause: str = ''
    calm_s: float = 0.0
    night: bool = False
    fault_cause: str = ''
    controller_stale_since_s: float = math.nan
    transitions: int = 0
    last_cause: str = 'start'
    gust_m_s: float = math.nan
    mean_m_s: float = math.nan


def initial_state(config, t_s):
    """
    Return the state at start: TRACK on the sun reference.

    Parameters
    ----------
    config : SupervisorConfig
        The configuration.
    t_s : float
        Table time of the start. [s]

    """
    plan = shaping.Plan((shaping.Segment('sun', -math.inf, math.inf),))
    return State(float(t_s), TRACK, TRACK, plan, np.full(config.mean_samples, math.nan))


def _means(config, wind, n):
    """Return (gust, mean) of the held samples, NaN-aware; NaN without samples."""
    size = wind.size
    if n == 0:
        return math.nan, math.nan
    last = np.arange(n - min(n, config.gust_samples), n) % size
    every = np.arange(max(0, n - size), n) % size

    def mean(index):
        values = wind[index]
        values = values[np.isfinite(values)]
        return float(np.mean(values)) if values.size else math.nan
    return mean(last), mean(every)


def _wind(config, state, inputs, dt_s):
    """Advance the wind buffers and the stow hysteresis; return the replaced fields."""
    wind = state.wind.copy()
    value = float(inputs.wind_m_s)
    if config.wind_timeout_s > 0.0 and not inputs.wind_age_s <= config.wind_timeout_s:
        value = math.nan
    wind[state.n_wind % wind.size] = value
    n = state.n_wind + 1
    gust, mean = _means(config, wind, n)
    stowed, cause, calm = state.wind_stowed, state.wind_cause, state.calm_s
    lost = config.wind_timeout_s > 0.0 and not inputs.wind_age_s <= config.wind_timeout_s
    if not stowed:
        if gust >= config.wind_stow_gust_m_s:
            stowed, cause = True, (f'wind: {config.wind_gust_window_s:g} s gust {gust:.2f} m/s'
                                   f' >= {config.wind_stow_gust_m_s:g} m/s')
        elif mean >= config.wind_stow_mean_m_s:
            stowed, cause = True, (f'wind: {config.wind_mean_window_s:g} s mean {mean:.2f} m/s'
                                   f' >= {config.wind_stow_mean_m_s:g} m/s')
        elif lost:
            stowed, cause = True, (f'wind: no wind sample for more than '
                                   f'{config.wind_timeout_s:g} s')
        calm = 0.0
    else:
        quiet = (mean < config.wind_release_mean_m_s and gust < config.wind_stow_gust_m_s
                 and not lost)
        calm = calm + dt_s if quiet else 0.0
        if calm >= config.wind_release_dwell_s - 1e-9:
            stowed, cause = False, (f'wind released: mean below '
                                    f'{config.wind_release_mean_m_s:g} m/s for '
                                    f'{config.wind_release_dwell_s:g} s')
    return {'wind': wind, 'n_wind': n, 'wind_stowed': stowed, 'wind_cause': cause,
            'calm_s': calm, 'gust_m_s': gust, 'mean_m_s': mean}


def stow_causes(config, state, sun_state):
    """Return the stow conditions present: 'wind', 'sun' (none), 'night', 'operator'."""
    causes = []
    if state.wind_stowed:
        causes.append('wind')
    if sun_state is None:
        causes.append('sun')
    elif config.night_stow and sun_state[1, 0] < config.night_elevation_rad:
        causes.append('night')
    if state.requested == STOW:
        causes.append('operator')
    return tuple(causes)


def _desired(state, causes):
    if state.fault_cause:
        return FAULT
    if state.requested == HOLD:
        return HOLD
    if causes:
        return STOW
    return state.requested


def _start_state(config, state, t_b, inputs):
    """Return (plan up to t_b, state at t_b) from which a bridge starts."""
    start = shaping.evaluate(state.plan, t_b, inputs.sun)
    if start is not None:
        return state.plan, start
    # From FAULT (or no reference): start at rest at the measured pose.
    q = np.asarray(inputs.q_meas_rad, dtype=float)
    if not np.all(np.isfinite(q)):
        return None, None
    t_hold = shaping.lattice_floor(inputs.t_s, config.knot_step_s)
    plan = shaping.switch(state.plan, t_hold,
                          [shaping.Segment('hold', t_hold, math.inf, 1.0, q)])
    return plan, shaping.rest_state(q)


def _bridge_to(config, mode, t_b, start, inputs):
    """Return the new segments from t_b for a mode, or None if no bridge fits."""
    limits = config.limits
    sun = inputs.sun
    if mode == TRACK:
        if sun is None:
            return None
        bridge = shaping.fit_bridge(t_b, start, sun.state, limits)
        if bridge is None:
            return None
        return [bridge, shaping.Segment('sun', bridge.t1_s, math.inf)]
    if mode == STOW:
        stow = (config.stow_azimuth_rad, config.stow_elevation_rad)
        target = shaping.rest_state(stow)
        bridge = (shaping.fit_bridge(t_b, start, lambda t: target, limits)
                  or shaping.fit_bridge(t_b, start, lambda t: target, limits,
                                        check_positions=False))
        if bridge is None:
            return None
        return [bridge, shaping.Segment('hold', bridge.t1_s, math.inf, 1.0, np.array(stow))]
    # HOLD and MANUAL without a target: come to rest without reversing.
    bridge = (shaping.fit_bridge(t_b, start, lambda t: shaping.stop_target(start, t - t_b),
                                 limits)
              or shaping.fit_bridge(t_b, start,
                                    lambda t: shaping.stop_target(start, t - t_b), limits,
                                    check_positions=False))
    if bridge is None:
        return None
    pose = shaping.evaluate_segment(bridge, bridge.t1_s, None)[:, 0]
    return [bridge, shaping.Segment('hold', bridge.t1_s, math.inf, 1.0, pose)]


def _bridge_after(inputs):
    """Return the time a bridge starts lead_s after: the decision's, or the graph's if later."""
    now = inputs.now_s
    return inputs.t_s if not now > inputs.t_s else now


def _transition(config, state, inputs, mode, cause, segments=None):
    """Switch to a mode along a bridge; return (state, transition) or (state, None)."""
    t = inputs.t_s
    if mode == FAULT:
        plan = shaping.switch(state.plan, t, [shaping.Segment('none', t, math.inf)])
    else:
        t_b = shaping.lattice_ceil(_bridge_after(inputs) + config.lead_s, config.knot_step_s)
        base, start = _start_state(config, state, t_b, inputs)
        if base is None:
            return state, None
        if segments is None:
            segments = _bridge_to(config, mode, t_b, start, inputs)
        if segments is None:
            return state, None
        plan = shaping.switch(base, t_b, segments)
    change = Transition(t, state.mode, mode, cause)
    return dataclasses.replace(state, mode=mode, plan=plan, transitions=state.transitions + 1,
                               last_cause=cause), change


def _resolve(config, state, inputs, cause_hint=''):
    """Bring the mode in line with the conditions; return (state, transitions)."""
    sun_state = None if inputs.sun is None else inputs.sun.state(inputs.t_s)
    causes = stow_causes(config, state, sun_state)
    if state.requested == MANUAL and ('wind' in causes or 'night' in causes
                                      or 'sun' in causes):
        state = dataclasses.replace(state, requested=TRACK)
    mode = _desired(state, causes)
    if mode == TRACK and _sun_leaves_limits(config, inputs):
        state = dataclasses.replace(state, requested=HOLD)
        mode = HOLD
        cause_hint = (f'soft limit: the sun reference leaves the joint limits within '
                      f'{config.limit_lookahead_s:g} s')
    if mode == state.mode:
        return state, ()
    cause = cause_hint or _cause(config, state, mode, causes)
    new, change = _transition(config, state, inputs, mode, cause)
    if change is None and mode == TRACK:
        # No bridge onto the sun fits (it left the limits): hold instead.
        new, change = _transition(config, dataclasses.replace(state, requested=HOLD), inputs,
                                  HOLD, cause + '; no bridge onto the sun fits the limits: '
                                  'HOLD')
    return new, (() if change is None else (change,))


def _sun_leaves_limits(config, inputs):
    """Return whether the sun reference is outside the soft limits limit_lookahead_s ahead."""
    if inputs.sun is None:
        return False
    ahead = inputs.sun.state(inputs.t_s + config.limit_lookahead_s)
    return ahead is not None and not shaping.position_ok(ahead[:, 0], config.limits)


def _cause(config, state, mode, causes):
    if mode == FAULT:
        return f'fault: {state.fault_cause}'
    if mode == STOW:
        if 'wind' in causes and state.wind_cause:
            return state.wind_cause
        if 'night' in causes:
            return 'night: the sun reference is below the night threshold'
        if 'sun' in causes:
            return 'no sun reference (expired or missing)'
        return 'operator: set_mode STOW'
    if state.mode == STOW:
        return state.wind_cause if state.wind_cause.startswith('wind released') \
            else 'stow conditions cleared'
    return 'requested'


def step(config, state, inputs, dt_s):
    """
    Advance the supervisor by one tick.

    Parameters
    ----------
    config : SupervisorConfig
        The configuration.
    state : State
        The state before the tick.
    inputs : Inputs
        What is seen at this tick (``t_s`` is the tick's time).
    dt_s : float
        The tick period (``config.tick_s``: the wind windows count ticks). [s]

    Returns
    -------
    tuple
        ``(state, Output)``.

    """
    if abs(dt_s - config.tick_s) > 1e-9 * max(1.0, config.tick_s):
        raise SupervisorError(f'dt_s must be the configured tick_s={config.tick_s!r}, '
                              f'got {dt_s!r}')
    wind = _wind(config, state, inputs, dt_s)
    state = dataclasses.replace(state, t_s=float(inputs.t_s), **wind)
    state, changes = _resolve(config, _faults(config, state, inputs), inputs)
    return _finish(config, state, inputs, changes)


def watch(config, state, inputs):
    """
    Check the faults between ticks, without advancing the wind filters.

    The node calls this as soon as a fault can be seen (a faulty controller state, a
    ``/joint_states`` gap on the steady clock), so FAULT does not wait for the next tick.

    Returns
    -------
    tuple
        ``(state, Output)``.

    """
    state = dataclasses.replace(state, t_s=float(inputs.t_s))
    state = _faults(config, state, inputs)
    if state.fault_cause and state.mode != FAULT:
        state, changes = _resolve(config, state, inputs)
    else:
        changes = ()
    return _finish(config, state, inputs, changes)


def _faults(config, state, inputs):
    """
    Latch a fault seen in the inputs.

    Stale /joint_states (older than ``joint_states_timeout_s``), a fault the plant or the
    bridge reports, the controller's measurement faults at once, its stale-measurement
    faults once they lasted ``controller_stale_s``; not its reference faults.
    """
    if state.fault_cause:
        return state
    age = inputs.joint_states_age_s
    if age > config.joint_states_timeout_s:
        return dataclasses.replace(state, fault_cause=(
            f'stale /joint_states: none for {age:.3f} s (timeout '
            f'{config.joint_states_timeout_s:g} s)'))
    if inputs.device_faults:
        return dataclasses.replace(state, fault_cause='; '.join(inputs.device_faults))
    code = int(inputs.controller_fault_code)
    if code in CONTROLLER_MEASUREMENT_FAULTS:
        return dataclasses.replace(state, controller_stale_since_s=math.nan, fault_cause=(
            f'controller fault: {CONTROLLER_MEASUREMENT_FAULTS[code]} (code {code})'))
    if code not in CONTROLLER_STALE_FAULTS:
        if math.isnan(state.controller_stale_since_s):
            return state
        return dataclasses.replace(state, controller_stale_since_s=math.nan)
    since = state.controller_stale_since_s
    since = inputs.t_s if math.isnan(since) else since
    if inputs.t_s - since >= config.controller_stale_s - 1e-9:
        return dataclasses.replace(state, controller_stale_since_s=math.nan, fault_cause=(
            f'controller fault: measurements stale for {inputs.t_s - since:.3f} s (last: '
            f'{CONTROLLER_STALE_FAULTS[code]}, code {code})'))
    return dataclasses.replace(state, controller_stale_since_s=since)


def _finish(config, state, inputs, changes):
    state = dataclasses.replace(state, plan=shaping.forget(state.plan,
                                                           inputs.t_s - HISTORY_S))
    reference = shaping.evaluate(state.plan, inputs.t_s, inputs.sun)
    sun_state = None if inputs.sun is None else inputs.sun.state(inputs.t_s)
    return state, Output(state.mode, reference, tuple(changes), bool(changes),
                         state.gust_m_s, state.mean_m_s,
                         stow_causes(config, state, sun_state))


def _automatic_stow(config, state, inputs):
    sun_state = None if inputs.sun is None else inputs.sun.state(inputs.t_s)
    return tuple(c for c in stow_causes(config, state, sun_state) if c != 'operator')


def request(config, state, what, inputs):
    """
    Answer an operator request.

    Parameters
    ----------
    config : SupervisorConfig
        The configuration.
    state : State
        The current state.
    what : tuple
        ``('set_mode', name)``, ``('goto', azimuth_rad, elevation_rad, absolute)``,
        ``('jog', (rate_az, rate_el), duration_s)`` or ``('reset',)``.
    inputs : Inputs
        What is seen now (``t_s`` the request's time).

    Returns
    -------
    tuple
        ``(state, Reply, Output)``.

    """
    kind = what[0]
    state = dataclasses.replace(state, t_s=float(inputs.t_s))
    auto = _automatic_stow(config, state, inputs)
    refusal = None
    if kind == 'reset':
        new, reply, changes = _reset(config, state, inputs)
    elif state.mode == FAULT and not (kind == 'set_mode' and what[1] == 'FAULT'):
        refusal = f'refused: in FAULT ({state.fault_cause}); only ~/reset leaves it'
    elif kind == 'set_mode':
        new, reply, changes = _set_mode(config, state, what[1], inputs, auto)
    elif kind in ('goto', 'jog'):
        if auto:
            refusal = (f'refused: stowed ({_stow_text(state, auto)}); MANUAL moves wait '
                       'until the stow is released')
        elif kind == 'goto':
            new, reply, changes = _goto(config, state, inputs, *what[1:])
        else:
            new, reply, changes = _jog(config, state, inputs, *what[1:])
    else:
        raise SupervisorError(f'unknown request {what!r}')
    if refusal is not None:
        new, reply, changes = state, Reply(False, refusal), ()
    new, output = _finish(config, new, inputs, changes)
    return new, reply, output


def _stow_text(state, causes):
    parts = []
    for cause in causes:
        parts.append(state.wind_cause if cause == 'wind' and state.wind_cause else cause)
    return '; '.join(parts)


def _reset(config, state, inputs):
    if state.mode != FAULT:
        return state, Reply(False, f'refused: not in FAULT (mode {MODE_NAMES[state.mode]})'), ()
    age = inputs.joint_states_age_s
    if not age <= config.joint_states_timeout_s:
        return state, Reply(False, f'refused: /joint_states still stale (age {age:.3f} s)'), ()
    if inputs.device_faults:
        return state, Reply(False, 'refused: still reported: '
                            + '; '.join(inputs.device_faults)), ()
    code = int(inputs.controller_fault_code)
    if code in CONTROLLER_MEASUREMENT_FAULTS:
        return state, Reply(False, f'refused: the controller still reports '
                            f'{CONTROLLER_MEASUREMENT_FAULTS[code]} (code {code})'), ()
    cleared = dataclasses.replace(state, fault_cause='', requested=TRACK,
                                  controller_stale_since_s=math.nan)
    new, changes = _resolve(config, cleared, inputs, 'operator: reset')
    if not changes:
        return state, Reply(False, 'refused: no reference can be built from the measured '
                            'pose'), ()
    return new, Reply(True, f'reset: FAULT -> {MODE_NAMES[new.mode]}',
                      new.plan.settled_s), changes


def _set_mode(config, state, name, inputs, auto):
    if name not in MODE_NAMES:
        return state, Reply(False, f'refused: unknown mode {name!r} (one of '
                            f'{", ".join(MODE_NAMES)})'), ()
    mode = MODE_NAMES.index(name)
    if mode == FAULT:
        if state.mode == FAULT:
            return state, Reply(True, 'already in FAULT'), ()
        stopped = dataclasses.replace(state, fault_cause='operator stop (set_mode FAULT)')
        new, changes = _resolve(config, stopped, inputs)
        return new, Reply(True, 'FAULT: the controller sends its safe command'), changes
    if mode in (TRACK, MANUAL) and auto:
        return state, Reply(False, f'refused: {name} while stowed ({_stow_text(state, auto)})'
                            ), ()
    if mode == TRACK and inputs.sun is None:
        return state, Reply(False, 'refused: no sun reference'), ()
    if mode == TRACK and _sun_leaves_limits(config, inputs):
        return state, Reply(False, 'refused: the sun reference leaves the soft joint limits '
                            f'within {config.limit_lookahead_s:g} s'), ()
    if mode == state.mode and state.requested == mode:
        return state, Reply(True, f'already in {name}'), ()
    asked = dataclasses.replace(state, requested=mode)
    new, changes = _resolve(config, asked, inputs, f'operator: set_mode {name}')
    if mode == MANUAL and state.mode != MANUAL and not changes:
        return state, Reply(False, 'refused: no stopping bridge fits the limits'), ()
    if new.mode != mode:
        return new, Reply(True, f'{name} requested; active mode {MODE_NAMES[new.mode]} '
                          f'({_stow_text(new, auto) or new.last_cause})'), changes
    return new, Reply(True, f'{name}: the reference arrives at t = {new.plan.settled_s:.3f} '
                      's', new.plan.settled_s), changes


def _manual(config, state, inputs, segments, cause):
    t_b = shaping.lattice_ceil(_bridge_after(inputs) + config.lead_s, config.knot_step_s)
    base, start = _start_state(config, state, t_b, inputs)
    if base is None:
        return None
    if callable(segments):
        segments = segments(t_b, start)
    if segments is None:
        return None
    new, change = _transition(config, dataclasses.replace(state, requested=MANUAL, plan=base),
                              inputs, MANUAL, cause, segments)
    return new, change


def _goto(config, state, inputs, azimuth_rad, elevation_rad, absolute=False):
    limits = config.limits
    for name, value in (('azimuth_rad', azimuth_rad), ('elevation_rad', elevation_rad)):
        if not math.isfinite(value):
            return state, Reply(False, f'refused: {name}={value!r} is not finite'), ()
    current = shaping.evaluate(state.plan, inputs.t_s, inputs.sun)
    here = current[0, 0] if current is not None else inputs.q_meas_rad[0]
    if absolute:
        q1 = float(azimuth_rad)
    else:
        q1 = shaping.nearest_turn(azimuth_rad, here, limits.q_min_rad[0], limits.q_max_rad[0])
    target = (q1, float(elevation_rad))
    if q1 is None or not shaping.position_ok(target, limits):
        return state, Reply(False, f'refused: target ({azimuth_rad!r}, {elevation_rad!r}) '
                            f'rad is outside the soft limits {limits.q_min_rad} .. '
                            f'{limits.q_max_rad} (azimuth as the joint turns it: {q1!r})'), ()
    rest = shaping.rest_state(target)

    def segments(t_b, start):
        bridge = shaping.fit_bridge(t_b, start, lambda t: rest, limits)
        if bridge is None:
            return None
        return [bridge, shaping.Segment('hold', bridge.t1_s, math.inf, 1.0, np.array(target))]
    result = _manual(config, state, inputs, segments,
                     f'operator: goto ({target[0]:.4f}, {target[1]:.4f}) rad')
    if result is None or result[1] is None:
        return state, Reply(False, 'refused: no bridge to the target fits the limits'), ()
    new, change = result
    return new, Reply(True, f'goto: arrival at t = {new.plan.settled_s:.3f} s',
                      new.plan.settled_s), (change,)


def _jog(config, state, inputs, rate_rad_s, duration_s):
    limits = config.limits
    rate = np.asarray(rate_rad_s, dtype=float)
    if rate.shape != (2,) or not np.all(np.isfinite(rate)):
        return state, Reply(False, f'refused: jog rates {rate_rad_s!r} must be two finite '
                            'numbers'), ()
    if np.any(np.abs(rate) > LIMIT_FRACTION * np.asarray(limits.rate_rad_s)):
        return state, Reply(False, f'refused: jog rates {list(rate)} exceed '
                            f'{LIMIT_FRACTION:g} x the rate limits {limits.rate_rad_s}'), ()
    if not (math.isfinite(duration_s) and 0.0 < duration_s <= 3600.0):
        return state, Reply(False, f'refused: jog duration {duration_s!r} s must be in '
                            '(0, 3600]'), ()
    note = []

    def segments(t_b, start):
        ramp = shaping.fit_bridge(
            t_b, start, lambda t: _cruise(start, rate, t - t_b), limits,
            check_positions=False)
        if ramp is None:
            return None
        cruise_from = shaping.evaluate_segment(ramp, ramp.t1_s, None)[:, 0]
        stop = shaping.fit_bridge(0.0, _cruise(rest_at(cruise_from), rate, 0.0),
                                  lambda t: shaping.stop_target(
                                      _cruise(rest_at(cruise_from), rate, 0.0), t), limits,
                                  check_positions=False)
        if stop is None:
            return None
        overshoot = stop.h_s
        # Cruise time that keeps the final pose inside the soft limits, per axis.
        cruise = shaping.lattice_floor(duration_s, config.knot_step_s)
        for i in range(2):
            if rate[i] == 0.0:
                continue
            end_stop = cruise_from[i] + rate[i] * overshoot / 2.0
            # A micro-radian inside the limit: the lattice rounding never lands outside.
            room = ((limits.q_max_rad[i] - 1e-6 - end_stop) if rate[i] > 0
                    else (limits.q_min_rad[i] + 1e-6 - end_stop)) / rate[i]
            if room < cruise:
                cruise = shaping.lattice_floor(max(room, 0.0), config.knot_step_s)
                note.append(f'axis {i} stops at its soft limit')
        pieces = [ramp]
        t = ramp.t1_s
        q = cruise_from
        if cruise > 0.0:
            pieces.append(shaping.linear_segment(t, cruise, q, rate))
            t += cruise
            q = q + rate * cruise
        stop = shaping.poly_segment(t, overshoot, _cruise(rest_at(q), rate, 0.0),
                                    shaping.stop_target(_cruise(rest_at(q), rate, 0.0),
                                                        overshoot))
        pose = shaping.evaluate_segment(stop, stop.t1_s, None)[:, 0]
        if not all(shaping.within_positions(p, limits) for p in pieces + [stop]):
            return None
        return pieces + [stop, shaping.Segment('hold', stop.t1_s, math.inf, 1.0, pose)]
    result = _manual(config, state, inputs, segments,
                     f'operator: jog ({rate[0]:.4f}, {rate[1]:.4f}) rad/s for {duration_s:g} s')
    if result is None or result[1] is None:
        return state, Reply(False, 'refused: the jog would leave the soft limits or no '
                            'bridge fits the rate and acceleration limits'), ()
    new, change = result
    text = f'jog: at rest again at t = {new.plan.settled_s:.3f} s'
    if note:
        text += ' (' + '; '.join(note) + ')'
    return new, Reply(True, text, new.plan.settled_s), (change,)


#: A jog's rates may use at most this fraction of the rate limits (room for the ramps).
LIMIT_FRACTION = 0.9


def rest_at(q_rad):
    """Return the (2, 3) state at rest at a pose."""
    return shaping.rest_state(q_rad)


def _cruise(start, rate, duration_s):
    """Return the state reached at constant ``rate`` after a ramp of ``duration_s``."""
    start = np.asarray(start, dtype=float)
    end = np.zeros((2, 3))
    end[:, 0] = start[:, 0] + (start[:, 1] + rate) * duration_s / 2.0
    end[:, 1] = rate
    return end
