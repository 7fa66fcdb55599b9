"""Field validators of the configuration dataclasses (ConfigError), and the start pose check."""

import math

import numpy as np
from solartrack_control.errors import ConfigError, MeasurementError


def start_pose(q_meas_rad):
    """
    Return the measured start pose of a controller's ``init_state`` as float64[2].

    Parameters
    ----------
    q_meas_rad : sequence of float
        Measured joint positions. [rad]

    Returns
    -------
    numpy.ndarray
        float64[2].

    Raises
    ------
    MeasurementError
        If the measurement is not two finite numbers.

    """
    q = np.asarray(q_meas_rad, dtype=float).reshape(-1)
    if q.shape != (2,) or not np.all(np.isfinite(q)):
        raise MeasurementError(f'q_meas_rad={q_meas_rad!r} must be two finite numbers')
    return q


def finite(name, value):
    """
    Return ``value`` as a float after checking that it is a finite real number.

    Parameters
    ----------
    name : str
        Field name used in the error message.
    value : object
        Candidate value.

    Returns
    -------
    float
        The value.

    Raises
    ------
    ConfigError
        If the value is not a finite real number.

    """
    if isinstance(value, bool):
        raise ConfigError(f'{name}={value!r} must be a finite real number, not a bool')
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f'{name}={value!r} must be a finite real number') from None
    if not math.isfinite(number):
        raise ConfigError(f'{name}={value!r} must be finite')
    return number


def positive(name, value):
    """
    Return ``value`` as a float after checking that it is finite and > 0.

    Parameters
    ----------
    name : str
        Field name used in the error message.
    value : object
        Candidate value.

    Returns
    -------
    float
        The value.

    """
    number = finite(name, value)
    if number <= 0.0:
        raise ConfigError(f'{name}={value!r} must be > 0')
    return number


def non_negative(name, value):
    """
    Return ``value`` as a float after checking that it is finite and >= 0.

    Parameters
    ----------
    name : str
        Field name used in the error message.
    value : object
        Candidate value.

    Returns
    -------
    float
        The value.

    """
    number = finite(name, value)
    if number < 0.0:
        raise ConfigError(f'{name}={value!r} must be >= 0')
    return number


def count(name, value, minimum):
    """
    Return ``value`` as an int after checking that it is an integer >= ``minimum``.

    Parameters
    ----------
    name : str
        Field name used in the error message.
    value : object
        Candidate value.
    minimum : int
        Smallest accepted value.

    Returns
    -------
    int
        The value.

    """
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ConfigError(f'{name}={value!r} must be an integer')
    if value < minimum:
        raise ConfigError(f'{name}={value!r} must be >= {minimum}')
    return int(value)


def pair(name, value, check=finite):
    """
    Return a per-axis pair as a tuple of two floats, each checked with ``check``.

    Parameters
    ----------
    name : str
        Field name used in the error message.
    value : object
        Candidate sequence of two numbers (azimuth, elevation).
    check : callable
        Validator applied to each element, e.g. :func:`positive`.

    Returns
    -------
    tuple of float
        The two values.

    """
    try:
        items = tuple(value)
    except TypeError:
        raise ConfigError(f'{name}={value!r} must be a pair (azimuth, elevation)') from None
    if len(items) != 2:
        raise ConfigError(f'{name}={value!r} must have 2 elements (azimuth, elevation)')
    return tuple(check(f'{name}[{i}]', v) for i, v in enumerate(items))


def matrix(name, value, shape):
    """
    Return a finite matrix given as nested sequences, checked for its shape.

    Parameters
    ----------
    name : str
        Field name used in the error message.
    value : object
        Nested sequences (rows).
    shape : tuple of int
        Expected (rows, columns).

    Returns
    -------
    numpy.ndarray
        A float64 copy.

    """
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(f'{name}={value!r} must be a {shape[0]}x{shape[1]} matrix') from None
    if array.shape != shape:
        raise ConfigError(f'{name}={value!r} must be a {shape[0]}x{shape[1]} matrix, '
                          f'got shape {array.shape}')
    if not np.all(np.isfinite(array)):
        raise ConfigError(f'{name}={value!r} must be finite')
    return array


def as_nested_tuple(array):
    """
    Convert a matrix to nested tuples of floats (hashable, immutable config storage).

    Parameters
    ----------
    array : numpy.ndarray
        Two-dimensional array.

    Returns
    -------
    tuple of tuple of float
        The rows.

    """
    return tuple(tuple(float(v) for v in row) for row in np.asarray(array))
