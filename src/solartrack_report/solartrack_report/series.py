"""
Extract the time series the report's figures draw from a loaded run.

Each function returns arrays in SI units on the report's time axis (hours) or raises
:class:`MissingData` naming the topics it would need. Degrees and watt-hours are applied by
the figures, at the human edge.
"""

from typing import NamedTuple

import numpy as np
from solartrack_bag import topics

#: Names of the observer's state rows, per ControllerState.msg: 4 rows for AADRC and ASSC,
#: 6 for the LADRC extended state observer.
GAIN_ROW_NAMES = ('q1', 'q2', 'q1dot', 'q2dot', 'xi1', 'xi2')

#: Unit of an observer-gain entry by row: the injection of a position error [rad] into the
#: derivative of a position [rad/s], a rate [rad/s^2] or an acceleration-level disturbance
#: estimate [rad/s^3].
GAIN_ROW_UNITS = {'q1': '1/s', 'q2': '1/s', 'q1dot': '1/s²', 'q2dot': '1/s²', 'xi1': '1/s³',
                  'xi2': '1/s³'}


class MissingData(Exception):
    """
    A run lacks a topic (or field) a figure needs.

    Attributes
    ----------
    topics : tuple of str
        What was needed; alternatives joined by ``or`` in the message.

    """

    def __init__(self, message, topics=()):
        super().__init__(message)
        self.topics = tuple(topics)


class Series(NamedTuple):
    """A per-run time series."""

    t_h: np.ndarray       # (N,) report time axis [h]
    values: np.ndarray    # (N, ...) SI values
    kind: str             # 'true error' / 'measured error' for the tracking error, else ''
    source: str           # where it comes from (topic and field)


def wrap_rad(angle_rad):
    """
    Wrap angles to [-pi, pi).

    Parameters
    ----------
    angle_rad : numpy.ndarray
        Angles. [rad]

    Returns
    -------
    numpy.ndarray
        The same angles modulo 2 pi, in [-pi, pi). [rad]

    """
    return np.mod(np.asarray(angle_rad, dtype=np.float64) + np.pi, 2.0 * np.pi) - np.pi


def _pair(data, field, topic):
    try:
        values = np.asarray(data[field], dtype=np.float64)
    except (KeyError, ValueError, TypeError):
        raise MissingData(f'{topic} has no usable field {field}', (topic,)) from None
    if values.ndim != 2 or values.shape[1] < 2:
        raise MissingData(f'{topic} field {field} does not hold two axes', (topic,))
    return values[:, :2]


def _at_times(t_ns, ref_t_ns, ref_values):
    """Return reference values at the given times (exact when the stamps coincide)."""
    if len(t_ns) == len(ref_t_ns) and np.array_equal(t_ns, ref_t_ns):
        return ref_values
    t = (t_ns - ref_t_ns[0]).astype(np.float64)
    tr = (ref_t_ns - ref_t_ns[0]).astype(np.float64)
    return np.column_stack([np.interp(t, tr, ref_values[:, i], left=np.nan, right=np.nan)
                            for i in range(ref_values.shape[1])])


def tracking_error(run):
    """
    Return the tracking error e = q - q* per axis.

    The true error (ground truth minus the reference) when the bag has
    ``/solartrack/sim/ground_truth`` and ``/solartrack/sun_reference``; else the measured error
    ``tracking_error_rad`` of ``/solartrack/controller_state``; else the measured
    ``/joint_states`` positions minus the reference. The reference is interpolated to the
    angle's times when the stamps differ.

    Parameters
    ----------
    run : solartrack_report.runs.Run
        The run.

    Returns
    -------
    Series
        ``values`` (N, 2), wrapped to [-pi, pi). [rad]

    Raises
    ------
    MissingData
        If none of the three sources is in the bag.

    """
    if run.has(topics.GROUND_TRUTH) and run.has(topics.SUN_REFERENCE):
        truth, sun = run.topics[topics.GROUND_TRUTH], run.topics[topics.SUN_REFERENCE]
        q = _pair(truth, 'position', topics.GROUND_TRUTH)
        q_ref = _at_times(truth.t_ns, sun.t_ns, _pair(sun, 'q_ref_rad', topics.SUN_REFERENCE))
        return Series(run.hours(truth.t_ns), wrap_rad(q - q_ref), 'true error',
                      f'{topics.GROUND_TRUTH} position - {topics.SUN_REFERENCE} q_ref_rad')
    if run.has(topics.CONTROLLER_STATE):
        state = run.topics[topics.CONTROLLER_STATE]
        return Series(run.hours(state.t_ns),
                      wrap_rad(_pair(state, 'tracking_error_rad', topics.CONTROLLER_STATE)),
                      'measured error', f'{topics.CONTROLLER_STATE} tracking_error_rad')
    if run.has(topics.JOINT_STATES) and run.has(topics.SUN_REFERENCE):
        joints, sun = run.topics[topics.JOINT_STATES], run.topics[topics.SUN_REFERENCE]
        q = _pair(joints, 'position', topics.JOINT_STATES)
        q_ref = _at_times(joints.t_ns, sun.t_ns, _pair(sun, 'q_ref_rad', topics.SUN_REFERENCE))
        return Series(run.hours(joints.t_ns), wrap_rad(q - q_ref), 'measured error',
                      f'{topics.JOINT_STATES} position - {topics.SUN_REFERENCE} q_ref_rad')
    raise MissingData(f'no {topics.GROUND_TRUTH} + {topics.SUN_REFERENCE}, no '
                      f'{topics.CONTROLLER_STATE} and no {topics.JOINT_STATES} + '
                      f'{topics.SUN_REFERENCE}',
                      (topics.GROUND_TRUTH, topics.CONTROLLER_STATE, topics.JOINT_STATES))


def control_input(run):
    """
    Return the control input u (the command sent, after saturation) per axis.

    Parameters
    ----------
    run : solartrack_report.runs.Run
        The run.

    Returns
    -------
    Series
        ``values`` (N, 2) from ``effort_nm`` of ``/solartrack/controller_state``, else from
        ``/effort_controller/commands``. [N m]

    Raises
    ------
    MissingData
        If neither topic is in the bag.

    """
    if run.has(topics.CONTROLLER_STATE):
        state = run.topics[topics.CONTROLLER_STATE]
        return Series(run.hours(state.t_ns), _pair(state, 'effort_nm', topics.CONTROLLER_STATE),
                      '', f'{topics.CONTROLLER_STATE} effort_nm')
    if run.has(topics.EFFORT_COMMANDS):
        commands = run.topics[topics.EFFORT_COMMANDS]
        return Series(run.hours(commands.t_ns), _pair(commands, 'data', topics.EFFORT_COMMANDS),
                      '', f'{topics.EFFORT_COMMANDS} data')
    raise MissingData(f'no {topics.CONTROLLER_STATE} and no {topics.EFFORT_COMMANDS}',
                      (topics.CONTROLLER_STATE, topics.EFFORT_COMMANDS))


def energy(run):
    """
    Return the cumulative energy measures per actuator.

    Parameters
    ----------
    run : solartrack_report.runs.Run
        The run.

    Returns
    -------
    tuple of Series
        ``(effort, mechanical, electrical)``: integral u^2 dt [N^2 m^2 s], integral
        abs(u qdot) dt [J] and integral P_supply dt [J], each (N, 2), as integrated by the
        producer at every control sample.

    Raises
    ------
    MissingData
        If the bag has no ``/solartrack/energy``.

    """
    if not run.has(topics.ENERGY):
        raise MissingData(f'no {topics.ENERGY}', (topics.ENERGY,))
    data = run.topics[topics.ENERGY]
    t_h = run.hours(data.t_ns)
    return (Series(t_h, _pair(data, 'control_effort_nm2_s', topics.ENERGY), '',
                   f'{topics.ENERGY} control_effort_nm2_s'),
            Series(t_h, _pair(data, 'mechanical_energy_j', topics.ENERGY), '',
                   f'{topics.ENERGY} mechanical_energy_j'),
            Series(t_h, _pair(data, 'electrical_energy_j', topics.ENERGY), '',
                   f'{topics.ENERGY} electrical_energy_j'))


def estimation_index(run):
    """
    Return the estimation index J(t) = integral of ||x - x_hat||^2 dt (paper, Section 4.2).

    Parameters
    ----------
    run : solartrack_report.runs.Run
        The run.

    Returns
    -------
    Series
        ``values`` (N,), NaN where the producer had no true state. [rad^2 s, mixed]

    Raises
    ------
    MissingData
        If the bag has no ``/solartrack/metrics``.

    """
    if not run.has(topics.METRICS):
        raise MissingData(f'no {topics.METRICS}', (topics.METRICS,))
    data = run.topics[topics.METRICS]
    try:
        values = np.asarray(data['estimation_index'], dtype=np.float64)
    except (KeyError, ValueError, TypeError):
        raise MissingData(f'{topics.METRICS} has no usable field estimation_index',
                          (topics.METRICS,)) from None
    return Series(run.hours(data.t_ns), values, '',
                  f'{topics.METRICS} estimation_index')


def observer_gains(run):
    """
    Return the observer injection gain L(t) (Eq. 8) of a run.

    Parameters
    ----------
    run : solartrack_report.runs.Run
        The run.

    Returns
    -------
    Series or None
        ``values`` (N, rows, 2): entry ``[k, r, j]`` is row r (``GAIN_ROW_NAMES[r]``), axis
        column j (0 = azimuth, 1 = elevation) at message k, per ControllerState.msg
        (row-major, ``observer_gain_rows`` x 2); NaN in messages with fewer rows. None when
        the controller publishes no gains (PID: 0 rows).

    Raises
    ------
    MissingData
        If the bag has no ``/solartrack/controller_state``.

    """
    if not run.has(topics.CONTROLLER_STATE):
        raise MissingData(f'no {topics.CONTROLLER_STATE}', (topics.CONTROLLER_STATE,))
    data = run.topics[topics.CONTROLLER_STATE]
    try:
        flat = data['observer_gain']
    except KeyError:
        raise MissingData(f'{topics.CONTROLLER_STATE} has no field observer_gain',
                          (topics.CONTROLLER_STATE,)) from None
    n = len(data)
    if flat.dtype != object:
        flat = np.asarray(flat, dtype=np.float64).reshape(n, -1)
        if flat.shape[1] == 0:
            return None
        rows = min(flat.shape[1] // 2, len(GAIN_ROW_NAMES))
        values = flat[:, :2 * rows].reshape(n, rows, 2)
    else:
        # Messages of different lengths (the controller changed): pad with NaN.
        lengths = [min(len(item) // 2, len(GAIN_ROW_NAMES)) for item in flat]
        rows = max(lengths, default=0)
        if rows == 0:
            return None
        values = np.full((n, rows, 2), np.nan)
        for k, (item, count) in enumerate(zip(flat, lengths)):
            values[k, :count] = np.asarray(item[:2 * count], dtype=np.float64).reshape(count, 2)
    return Series(run.hours(data.t_ns), values, '', f'{topics.CONTROLLER_STATE} observer_gain')


def mode_intervals(run):
    """
    Return the supervisor's modes other than TRACK as intervals of the report's time axis.

    Parameters
    ----------
    run : solartrack_report.runs.Run
        A run; a bag without ``/solartrack/supervisor/mode`` gives none.

    Returns
    -------
    list of tuple
        ``(start_h, end_h, mode_name)``, the last one open (``end_h`` infinite). [h]

    """
    if not run.has(topics.SUPERVISOR_MODE):
        return []
    data = run.topics[topics.SUPERVISOR_MODE]
    starts = run.hours(data.stamp_ns)
    names = [str(n) for n in data.fields['mode_name']]
    ends = list(starts[1:]) + [np.inf]
    return [(float(a), float(b), n) for a, b, n in zip(starts, ends, names) if n != 'TRACK']
