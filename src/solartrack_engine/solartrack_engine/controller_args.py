"""
The controller options shared by ``simulate``, ``up`` and the sweeps' specs.

``--controller NAME`` names an algorithm or ``algorithm:preset`` (solartrack_control's
registry); ``--set CONTROLLER.FIELD=VALUE`` changes one field of that controller's
configuration (the sweep's ``<controller>.<field>`` syntax; VALUE is read as YAML, so a matrix
is ``[[400, 0, 40, 0], [0, 400, 0, 40]]``); ``--start-offset-deg AZ,EL`` starts the mount that
far from the reference. Every error names the option and fits on one line.
"""

import dataclasses
import math

from solartrack_cli.errors import ArgumentError

SET = '--set'
OFFSET = '--start-offset-deg'


def add_arguments(parser):
    """Declare ``--set`` and ``--start-offset-deg`` (simulate and up)."""
    parser.add_argument(SET, action='append', metavar='CONTROLLER.FIELD=VALUE',
                        help='change one controller configuration field (repeatable; VALUE '
                             'is YAML), e.g. aadrc.window_s=0.1')
    parser.add_argument(OFFSET, metavar='AZ,EL',
                        help='start the mount this far from the reference (default 0,0; a '
                             'negative first value as --start-offset-deg=-2,0) [deg]')


def _tuples(value):
    if isinstance(value, list):
        return tuple(_tuples(v) for v in value)
    return value


def config_fields(algorithm):
    """Return the settable fields of an algorithm's configuration (not its nested model)."""
    from solartrack_control import CONTROLLERS

    cls = CONTROLLERS[algorithm].config_class
    return tuple(f.name for f in dataclasses.fields(cls)
                 if f.init and not f.name.startswith('_') and f.name != 'model')


def parse_sets(items, controllers):
    """
    Parse ``--set`` items into per-algorithm field values.

    Parameters
    ----------
    items : list of str or None
        ``CONTROLLER.FIELD=VALUE`` items (CONTROLLER is the algorithm: aadrc, assc, ...).
    controllers : sequence of str
        The controller names of the run(s), each ``algorithm`` or ``algorithm:preset``.

    Returns
    -------
    dict
        algorithm -> {field: value}.

    """
    from solartrack_control import CONTROLLERS
    import yaml

    algorithms = {name.partition(':')[0] for name in controllers}
    out = {}
    for item in items or []:
        text = str(item)
        key, sep, raw = text.partition('=')
        algorithm, dot, field = key.strip().partition('.')
        if not sep or not dot or not field:
            raise ArgumentError(SET, f'expected CONTROLLER.FIELD=VALUE, got {text!r}')
        if algorithm not in CONTROLLERS:
            raise ArgumentError(SET, f'{text!r}: {algorithm!r} is not one of '
                                f'{", ".join(CONTROLLERS)}')
        if algorithm not in algorithms:
            raise ArgumentError(SET, f'{text!r}: no --controller of this run is {algorithm}')
        if field not in config_fields(algorithm):
            raise ArgumentError(SET, f'{text!r}: {algorithm} has no field {field!r} (fields: '
                                f'{", ".join(config_fields(algorithm))})')
        try:
            value = yaml.safe_load(raw)
        except yaml.YAMLError:
            raise ArgumentError(SET, f'{text!r}: the value is not valid YAML') from None
        if value is None:
            raise ArgumentError(SET, f'{text!r}: the value is empty')
        out.setdefault(algorithm, {})[field] = _tuples(value)
    return out


def fields_for(controller, sets):
    """Return the sorted (field, value) pairs of ``--set`` that apply to one controller."""
    return tuple(sorted(sets.get(controller.partition(':')[0], {}).items()))


def parse_offset(text):
    """
    Parse ``--start-offset-deg AZ,EL`` into radians.

    Parameters
    ----------
    text : str, list or None
        ``"AZ,EL"`` in degrees (a YAML list of two numbers in a --config file), or None.

    Returns
    -------
    tuple of float
        (azimuth, elevation) offset. [rad]

    """
    if text is None:
        return (0.0, 0.0)
    parts = text if isinstance(text, (list, tuple)) else str(text).split(',')
    try:
        if len(parts) != 2:
            raise ValueError
        values = tuple(float(p) for p in parts)
    except (TypeError, ValueError):
        raise ArgumentError(OFFSET, f'expected AZ,EL in degrees, got {text!r}') from None
    for value in values:
        if not math.isfinite(value) or abs(value) > 180.0:
            raise ArgumentError(OFFSET, f'each offset must be finite and within +-180 deg, '
                                f'got {text!r}')
    return tuple(math.radians(v) for v in values)
