"""
Validation helpers of the configuration dataclasses: solartrack_core.checks with ConfigError.

Each helper raises :class:`~solartrack_sim.errors.ConfigError` with a message that names the
field and the offending value; nothing here is called on the tick path.
"""

from solartrack_core.checks import Checks
from solartrack_sim.errors import ConfigError

#: The shared checks, raising this package's ConfigError.
CHECKS = Checks(ConfigError)
fail = CHECKS.fail
real = CHECKS.real
positive = CHECKS.positive
non_negative = CHECKS.non_negative
positive_or_inf = CHECKS.positive_or_inf
in_range = CHECKS.in_range
choice = CHECKS.choice


def pair(field, value, check):
    """Return a per-axis pair, each item checked with ``check``; a number serves both axes."""
    return CHECKS.pair(field, value, check, scalar=True)


def integer(field, value, allowed=None):
    """Return ``value`` as an int, one of ``allowed`` if given, else >= 1."""
    return CHECKS.integer(field, value, minimum=None if allowed is not None else 1,
                          allowed=allowed)
