"""
solartrack_core.checks: the one copy of the configuration field checks.

Each check returns the value in its checked type or raises the error class it was made with,
naming the field, the value and the requirement. control's _checks, sim's _validate and the
supervisor's core build on it; their own tests check the fields of their configurations.
"""

import math
import re

import numpy as np
import pytest
from solartrack_core.checks import Checks


class OwnError(ValueError):
    pass


C = Checks(OwnError)


@pytest.mark.parametrize('value', [True, 'nope', '1.5', None, [1.0], math.nan, math.inf,
                                   -math.inf, object()])
def test_real_refuses_what_is_not_a_finite_number(value):
    with pytest.raises(OwnError, match=r'^dt_s=') as info:
        C.real('dt_s', value)
    assert repr(value) in str(info.value)


@pytest.mark.parametrize('value, expected', [(1, 1.0), (2.5, 2.5), (np.float32(0.5), 0.5),
                                             (np.int64(3), 3.0), (-0.0, -0.0)])
def test_real_takes_numbers_as_floats(value, expected):
    got = C.real('x', value)
    assert type(got) is float and got == expected


def test_signs_and_limits():
    assert C.positive('a', 1e-300) == 1e-300
    assert C.non_negative('a', 0) == 0.0
    assert C.positive_or_inf('a', math.inf) == math.inf
    for check, value in ((C.positive, 0.0), (C.non_negative, -1e-300),
                         (C.positive_or_inf, -math.inf)):
        with pytest.raises(OwnError, match='must be'):
            check('a', value)


def test_in_range_closed_and_half_open():
    assert C.in_range('q', -0.1, -0.1, 1.0) == -0.1
    assert C.in_range('q', 1.0, -0.1, 1.0) == 1.0
    with pytest.raises(OwnError, match=re.escape('q=0.0: must be in (0.0, 1.0]')):
        C.in_range('q', 0.0, 0.0, 1.0, low_open=True)
    with pytest.raises(OwnError, match=re.escape('q=1.5: must be in [-0.1, 1.0]')):
        C.in_range('q', 1.5, -0.1, 1.0)


def test_choice_and_integer():
    assert C.choice('mode', 'torque', ('torque', 'voltage')) == 'torque'
    with pytest.raises(OwnError, match='must be one of'):
        C.choice('mode', 'speed', ('torque', 'voltage'))
    assert C.integer('n', np.int32(4), minimum=1) == 4
    assert type(C.integer('n', np.int32(4))) is int
    for value in (True, 2.0, '3'):
        with pytest.raises(OwnError, match='must be an integer'):
            C.integer('n', value)
    with pytest.raises(OwnError, match='must be >= 2'):
        C.integer('n', 1, minimum=2)
    with pytest.raises(OwnError, match=re.escape('must be one of (1, 2)')):
        C.integer('n', 3, allowed=(1, 2))


def test_pair_names_the_item_and_takes_a_scalar_only_when_asked():
    assert C.pair('u', [1, 2.5]) == (1.0, 2.5)
    assert C.pair('u', 2.0, C.positive, scalar=True) == (2.0, 2.0)
    with pytest.raises(OwnError, match=re.escape('u[1]=-1.0: must be > 0')):
        C.pair('u', (1.0, -1.0), C.positive)
    with pytest.raises(OwnError, match='must be a pair'):
        C.pair('u', 2.0)
    with pytest.raises(OwnError, match='must have 2 elements'):
        C.pair('u', (1.0, 2.0, 3.0))


def test_matrix_shape_and_finiteness():
    np.testing.assert_array_equal(C.matrix('L', [[1, 2], [3, 4]], (2, 2)), [[1, 2], [3, 4]])
    with pytest.raises(OwnError, match='must be a 2x2 matrix, got shape'):
        C.matrix('L', [[1, 2, 3]], (2, 2))
    with pytest.raises(OwnError, match='must be finite'):
        C.matrix('L', [[1, math.nan], [3, 4]], (2, 2))
    with pytest.raises(OwnError, match='must be a 2x2 matrix'):
        C.matrix('L', [[1, 2], [3]], (2, 2))


def test_the_packages_use_this_copy():
    from solartrack_control import _checks
    from solartrack_control.errors import ConfigError as ControlError
    from solartrack_sim import _validate
    from solartrack_sim.errors import ConfigError as SimError
    assert _checks.CHECKS.error is ControlError and _validate.CHECKS.error is SimError
    with pytest.raises(ControlError):
        _checks.positive('k', -1.0)
    with pytest.raises(SimError):
        _validate.positive('k', -1.0)
    assert _validate.pair('k', 2.0, _validate.positive) == (2.0, 2.0)
    with pytest.raises(ControlError):
        _checks.pair('k', 2.0)
