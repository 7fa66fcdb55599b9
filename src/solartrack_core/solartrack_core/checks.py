"""
The field checks of the configuration dataclasses, one copy for every core.

A package makes its checks once, with its own error class (a ``ValueError`` subclass):
``checks = Checks(ConfigError)``; then ``checks.positive('dt_s', value)`` returns the value
as a float or raises that error with a message that names the field, the value and what it
must be: ``dt_s=-1.0: must be > 0``. Nothing here is called on the tick path.
"""

import math

import numpy as np


class Checks:
    """
    Field checks that raise one error class.

    Parameters
    ----------
    error : type
        The exception raised (``error(message)``), e.g. a package's ConfigError.

    """

    def __init__(self, error):
        self.error = error

    def fail(self, field, value, requirement):
        """Raise the error naming the field, the value and the requirement."""
        raise self.error(f'{field}={value!r}: {requirement}')

    def real(self, field, value):
        """Return ``value`` as a finite float (not a bool, not a string) or raise."""
        if isinstance(value, bool):
            self.fail(field, value, 'must be a finite real number, not a bool')
        if isinstance(value, (str, bytes)):
            self.fail(field, value, 'must be a finite real number, not a string')
        try:
            number = float(value)
        except (TypeError, ValueError):
            self.fail(field, value, 'must be a finite real number')
        if not math.isfinite(number):
            self.fail(field, value, 'must be finite')
        return number

    def positive(self, field, value):
        """Return ``value`` as a finite float > 0 or raise."""
        number = self.real(field, value)
        if number <= 0.0:
            self.fail(field, value, 'must be > 0')
        return number

    def non_negative(self, field, value):
        """Return ``value`` as a finite float >= 0 or raise."""
        number = self.real(field, value)
        if number < 0.0:
            self.fail(field, value, 'must be >= 0')
        return number

    def positive_or_inf(self, field, value):
        """Return ``value`` as a float > 0, ``math.inf`` allowed (no limit), or raise."""
        if isinstance(value, (int, float)) and not isinstance(value, bool) and value == math.inf:
            return math.inf
        return self.positive(field, value)

    def in_range(self, field, value, low, high, low_open=False):
        """Return ``value`` as a finite float in [low, high] ((low, high] if low_open)."""
        number = self.real(field, value)
        if not low <= number <= high or (low_open and number == low):
            self.fail(field, value, f'must be in {"(" if low_open else "["}{low}, {high}]')
        return number

    def choice(self, field, value, options):
        """Return ``value`` if it is one of ``options`` or raise."""
        if value not in options:
            self.fail(field, value, f'must be one of {options}')
        return value

    def integer(self, field, value, minimum=None, allowed=None):
        """Return ``value`` as an int (numpy integers too), >= minimum or in allowed."""
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
            self.fail(field, value, 'must be an integer')
        if allowed is not None and value not in allowed:
            self.fail(field, value, f'must be one of {allowed}')
        if minimum is not None and value < minimum:
            self.fail(field, value, f'must be >= {minimum}')
        return int(value)

    def pair(self, field, value, check=None, scalar=False):
        """
        Return a per-axis value (azimuth, elevation) as a tuple of two checked items.

        Parameters
        ----------
        field : str
            Field name; the items are named ``field[0]`` and ``field[1]``.
        value : object
            Two items, or with ``scalar`` a single number used for both axes.
        check : callable, optional
            ``check(name, item)`` for each item (default :meth:`real`).
        scalar : bool
            Take a number for both axes.

        Returns
        -------
        tuple

        """
        check = self.real if check is None else check
        if scalar and isinstance(value, (int, float, np.integer, np.floating)) and not \
                isinstance(value, bool):
            number = check(field, value)
            return (number, number)
        try:
            items = tuple(value)
        except TypeError:
            self.fail(field, value, 'must be a pair (azimuth, elevation)'
                      + (' or a number' if scalar else ''))
        if len(items) != 2:
            self.fail(field, value, 'must have 2 elements (azimuth, elevation)')
        return tuple(check(f'{field}[{i}]', v) for i, v in enumerate(items))

    def matrix(self, field, value, shape):
        """Return a finite float matrix of ``shape`` given as nested sequences, or raise."""
        try:
            array = np.array(value, dtype=float)
        except (TypeError, ValueError):
            self.fail(field, value, f'must be a {shape[0]}x{shape[1]} matrix')
        if array.shape != shape:
            self.fail(field, value, f'must be a {shape[0]}x{shape[1]} matrix, got shape '
                      f'{array.shape}')
        if not np.all(np.isfinite(array)):
            self.fail(field, value, 'must be finite')
        return array
