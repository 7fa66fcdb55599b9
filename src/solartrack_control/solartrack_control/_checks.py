"""Field validators of the configuration dataclasses (ConfigError), and the start pose check."""

import numpy as np
from solartrack_control.errors import ConfigError, MeasurementError
from solartrack_core.checks import Checks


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


#: The shared checks (solartrack_core.checks), raising this package's ConfigError.
CHECKS = Checks(ConfigError)
finite = CHECKS.real
positive = CHECKS.positive
non_negative = CHECKS.non_negative
matrix = CHECKS.matrix


def count(name, value, minimum):
    """Return ``value`` as an int >= ``minimum`` (solartrack_core.checks.Checks.integer)."""
    return CHECKS.integer(name, value, minimum=minimum)


def pair(name, value, check=finite):
    """Return a per-axis pair, each item checked with ``check`` (no scalar shorthand)."""
    return CHECKS.pair(name, value, check)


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
