"""
Functional API shared by the four controllers, the registry, and a thin object wrapper.

The kernels (``spec.kernel``) are the single source of truth; :func:`step` wraps them for Python
callers and returns a :class:`ControlOutput`. :class:`Controller` preallocates its arrays for
the 1 kHz node.
"""

from dataclasses import dataclass
from typing import Callable, NamedTuple

import numpy as np
from solartrack_control import adaptive, ladrc, layout, pid
from solartrack_control.errors import ConfigError, MeasurementError


class ControlOutput(NamedTuple):
    """
    Decoded outputs of one controller step (the fields of solartrack_msgs/ControllerState).

    Attributes
    ----------
    effort_nm : numpy.ndarray
        Command after saturation, fed to the observer. [N m]
    effort_unsaturated_nm : numpy.ndarray
        Control law output before saturation. [N m]
    saturated : numpy.ndarray
        bool[2], effort_nm != effort_unsaturated_nm.
    x_hat : numpy.ndarray
        Estimated state at the measurement instant [q1 rad, q2 rad, q1dot rad/s, q2dot rad/s].
    xi_hat_rad_s2 : numpy.ndarray
        Generalised disturbance estimate used by the control law. [rad/s^2]
    observer_gain : numpy.ndarray
        Observer gain, shape (rows, 2): L(t) (4 rows) or the ESO gains (6 rows); (0, 2) for PID.
    lambda_hat : numpy.ndarray
        Lambda-hat, shape (2, cols): 5 columns (AADRC), 4 (ASSC), 0 otherwise.
    gram_condition_number : float
        Condition number of the regularised windowed Gram matrix (0.0 where not applicable).
    tracking_error_rad : numpy.ndarray
        q_meas - q*. [rad]
    fault : bool
        True when the step produced the safe command.

    """

    effort_nm: np.ndarray
    effort_unsaturated_nm: np.ndarray
    saturated: np.ndarray
    x_hat: np.ndarray
    xi_hat_rad_s2: np.ndarray
    observer_gain: np.ndarray
    lambda_hat: np.ndarray
    gram_condition_number: float
    tracking_error_rad: np.ndarray
    fault: bool


def decode(out):
    """
    Decode a kernel output vector into a :class:`ControlOutput` (copies).

    Parameters
    ----------
    out : numpy.ndarray
        float64[layout.N_OUT].

    Returns
    -------
    ControlOutput
        The named fields.

    """
    rows = int(out[layout.OUT_OBSERVER_ROWS])
    cols = int(out[layout.OUT_LAMBDA_COLS])
    return ControlOutput(
        effort_nm=out[layout.OUT_EFFORT_SL].copy(),
        effort_unsaturated_nm=out[layout.OUT_EFFORT_UNSAT_SL].copy(),
        saturated=out[layout.OUT_SATURATED_SL] > 0.5,
        x_hat=out[layout.OUT_X_HAT_SL].copy(),
        xi_hat_rad_s2=out[layout.OUT_XI_HAT_SL].copy(),
        observer_gain=out[layout.OUT_OBSERVER_GAIN:layout.OUT_OBSERVER_GAIN + 2 * rows]
        .reshape(rows, 2).copy(),
        lambda_hat=out[layout.OUT_LAMBDA_HAT:layout.OUT_LAMBDA_HAT + 2 * cols]
        .reshape(2, cols).copy(),
        gram_condition_number=float(out[layout.OUT_GRAM_COND]),
        tracking_error_rad=out[layout.OUT_TRACKING_ERROR_SL].copy(),
        fault=bool(out[layout.OUT_FAULT] > 0.5),
    )


@dataclass(frozen=True)
class ControllerSpec:
    """
    Registry entry of one controller.

    Attributes
    ----------
    name : str
        Registry key.
    config_class : type
        Its frozen configuration dataclass.
    kernel : Callable
        ``kernel(params, state, inputs, dt_s, state_out, out)``, numba-jitted.
    init_state : Callable
        ``init_state(config, q_meas_rad) -> state``.
    kind_id : int
        Integer the offline engine dispatches on inside numba (0..3).
    paper : Callable
        Returns the paper's configuration (with the decisions of docs/control.md).
    presets : tuple of str
        Presets a user can name as ``name:preset``; the first, ``paper``, is what the plain
        name means.
    service_preset : str
        The preset the live graph, the supervisor and the STM32 bridge run by default.
    model_presets : tuple of str
        Presets that take the mount's known model (``model=``: rotor inertia and damping)
        from the run's plant, as a tracker builder would enter it.

    """

    name: str
    config_class: type
    kernel: Callable
    init_state: Callable
    kind_id: int
    paper: Callable
    presets: tuple = ('paper',)
    service_preset: str = 'paper'
    model_presets: tuple = ()

    def configure(self, preset='paper', **fields):
        """
        Build the configuration of one preset, with fields changed.

        Parameters
        ----------
        preset : str
            One of :attr:`presets`.
        **fields
            Configuration fields to change (checked by the configuration class).

        Returns
        -------
        object
            The frozen configuration.

        """
        if preset not in self.presets:
            raise ConfigError(f'preset={preset!r} is not a preset of {self.name} '
                              f'({", ".join(self.presets)})')
        if preset == 'paper':
            return self.paper(**fields)
        return self.config_class.preset(preset, **fields)


KIND_AADRC = 0
KIND_ASSC = 1
KIND_LADRC = 2
KIND_PID = 3

CONTROLLERS = {
    'aadrc': ControllerSpec('aadrc', adaptive.AadrcConfig, adaptive.adaptive_kernel,
                            adaptive.init_state, KIND_AADRC, adaptive.AadrcConfig.paper,
                            ('paper', 'service', 'printed_k', 'l_star_printed',
                             'l_star_formula'), 'service', ('service',)),
    'assc': ControllerSpec('assc', adaptive.AsscConfig, adaptive.adaptive_kernel,
                           adaptive.init_state, KIND_ASSC, adaptive.AsscConfig.paper),
    'ladrc': ControllerSpec('ladrc', ladrc.LadrcConfig, ladrc.ladrc_kernel, ladrc.init_state,
                            KIND_LADRC, ladrc.LadrcConfig.paper, ('paper', 'printed_k')),
    'pid': ControllerSpec('pid', pid.PidConfig, pid.pid_kernel, pid.init_state, KIND_PID,
                          pid.PidConfig.paper),
}

#: Separator of a controller name and its preset: ``aadrc:service``.
PRESET_SEPARATOR = ':'


def parse_controller(name):
    """
    Split a controller name into its registry entry and preset.

    Parameters
    ----------
    name : str
        ``algorithm`` (its ``paper`` preset, docs/control.md) or ``algorithm:preset``.

    Returns
    -------
    tuple
        (ControllerSpec, preset name).

    """
    if not isinstance(name, str):
        raise ConfigError(f'controller={name!r} must be a name such as aadrc or aadrc:service')
    algorithm, _, preset = name.partition(PRESET_SEPARATOR)
    if algorithm not in CONTROLLERS:
        raise ConfigError(f'controller={name!r}: {algorithm!r} is not one of '
                          f'{", ".join(CONTROLLERS)}')
    spec = CONTROLLERS[algorithm]
    preset = preset or 'paper'
    if preset not in spec.presets:
        raise ConfigError(f'controller={name!r}: {preset!r} is not a preset of {algorithm} '
                          f'({", ".join(spec.presets)})')
    return spec, preset


def controller_names():
    """Return every name a user can give: each algorithm, and each ``algorithm:preset``."""
    names = []
    for algorithm, spec in CONTROLLERS.items():
        names.append(algorithm)
        names.extend(f'{algorithm}{PRESET_SEPARATOR}{preset}' for preset in spec.presets)
    return tuple(names)


def service_name(algorithm):
    """Return ``algorithm:preset`` for the preset the live graph runs by default."""
    spec, _ = parse_controller(algorithm)
    return f'{spec.name}{PRESET_SEPARATOR}{spec.service_preset}'


def configure(name, **fields):
    """
    Build the configuration a controller name stands for, with fields changed.

    Parameters
    ----------
    name : str
        ``algorithm`` or ``algorithm:preset`` (:func:`parse_controller`).
    **fields
        Configuration fields to change.

    Returns
    -------
    object
        The frozen configuration.

    """
    spec, preset = parse_controller(name)
    return spec.configure(preset, **fields)


def spec_for(config):
    """
    Return the registry entry of a configuration object.

    Parameters
    ----------
    config : object
        One of the four configuration classes.

    Returns
    -------
    ControllerSpec
        Its entry.

    """
    for spec in CONTROLLERS.values():
        if type(config) is spec.config_class:
            return spec
    raise ConfigError(f'config={config!r} is not a solartrack_control configuration')


def init_state(config, q_meas_rad):
    """
    Return the initial state of any controller (bumpless start from the measurement).

    Calling it again implements ``reset``: the estimates restart from the given measurement,
    the adaptive gains from S(0), L(0), Lambda-hat from zero with an empty window.

    Parameters
    ----------
    config : object
        Configuration.
    q_meas_rad : sequence of float
        Measured joint positions. [rad]

    Returns
    -------
    numpy.ndarray
        float64[config.state_size()].

    """
    return spec_for(config).init_state(config, q_meas_rad)


def _inputs_array(inputs):
    """Convert the controller inputs to a contiguous float64[8] (NaN is allowed: a fault)."""
    try:
        array = np.ascontiguousarray(inputs, dtype=float)
    except (TypeError, ValueError):
        array = None
    if array is None or array.shape != (layout.N_IN,):
        raise MeasurementError(f'inputs={inputs!r} must have {layout.N_IN} elements: q_meas (2), '
                               'q_ref (2), qd_ref (2), qdd_ref (2)')
    return array


def step(config, state, inputs, dt_s):
    """
    Advance a controller by one sample: ``(state, inputs) -> (new state, outputs)``.

    Pure: ``state`` is not modified. A non-finite input yields the safe command with
    ``fault=True`` and a state that differs from ``state`` only in its fault counter.

    Parameters
    ----------
    config : object
        Configuration (AadrcConfig, AsscConfig, LadrcConfig or PidConfig).
    state : numpy.ndarray
        Current state.
    inputs : array_like
        float64[8]: q_meas (2) [rad], q* (2) [rad], q*' (2) [rad/s], q*'' (2) [rad/s^2].
    dt_s : float
        Sample length. [s]

    Returns
    -------
    tuple
        (new state, ControlOutput).

    """
    spec = spec_for(config)
    state = np.asarray(state, dtype=float)
    if state.shape != (config.state_size(),):
        raise MeasurementError(f'state has shape {state.shape}, expected '
                               f'({config.state_size()},) for {spec.name}')
    new_state = state.copy()
    out = np.zeros(layout.N_OUT)
    spec.kernel(config.params(), new_state, _inputs_array(inputs), float(dt_s), new_state, out)
    return new_state, decode(out)


class Controller:
    """
    Object wrapper for nodes: preallocated arrays around the functional API.

    Parameters
    ----------
    config : object
        Configuration.
    q_meas_rad : sequence of float
        First measurement (bumpless start). [rad]

    """

    def __init__(self, config, q_meas_rad):
        self.config = config
        self.spec = spec_for(config)
        self._params = config.params()
        self._inputs = np.zeros(layout.N_IN)
        self.out = np.zeros(layout.N_OUT)
        self.state = self.spec.init_state(config, q_meas_rad)

    def reset(self, q_meas_rad):
        """
        Restart from a measurement, exactly as a freshly built controller.

        Parameters
        ----------
        q_meas_rad : sequence of float
            Measured joint positions. [rad]

        """
        self.state = self.spec.init_state(self.config, q_meas_rad)

    def step_raw(self, inputs, dt_s):
        """
        Advance in place and return the raw output vector (no allocation).

        Parameters
        ----------
        inputs : numpy.ndarray
            float64[8].
        dt_s : float
            Sample length. [s]

        Returns
        -------
        numpy.ndarray
            The internal float64[layout.N_OUT] (overwritten by the next call).

        """
        self._inputs[:] = inputs
        self.spec.kernel(self._params, self.state, self._inputs, dt_s, self.state, self.out)
        return self.out

    def step(self, inputs, dt_s):
        """
        Advance in place and return the decoded outputs.

        Parameters
        ----------
        inputs : array_like
            float64[8].
        dt_s : float
            Sample length. [s]

        Returns
        -------
        ControlOutput
            The outputs of this sample.

        """
        return decode(self.step_raw(inputs, dt_s))
