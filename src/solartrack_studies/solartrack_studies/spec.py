"""
Parse a study spec into points, refusing invalid axes or values before anything runs.

A spec is a YAML mapping::

    base: {config: config/paper.yaml, start: "11:00", end: "11:10"}   # any simulate option
    grid: {controller: [aadrc, pid], day_of_year: [93, 180]}          # cartesian product

``base`` takes every ``solartrack simulate`` scenario option (``config`` a scenario file; a
list of controllers or cases there is an axis of its own) and the axes below as fixed values.
The points come from one of ``grid`` (cartesian product), ``list`` (a list of mappings, one per
point) or ``sample`` (``{n, method: random|lhs, seed, axes: {axis: [low, high]} or
{axis: {choices: [...]}}}``), times the base's lists. ``bags`` (a list of mappings of axis
values) names the points whose bags are kept; ``error_bound_deg`` the report's error bound.

Axes: the scenario options (``controller``, ``case``, ``seed``, ``start``, ``end``,
``algorithm``, ``night``, ``sensor``, ``noise_deg``, ``settle``, ``warmup``), the site and day
(``latitude_deg``, ``longitude_deg``, ``day_of_year``), ``window: sunrise-sunset`` (Cooper's
geometric sunrise to sunset at the point's site and day, the night policy applying outside),
``<controller>.<field>`` for any field of that controller's configuration class (for example
``aadrc.l1``, ``pid.kp_nm_rad``; it applies to the points of that controller only), the derived
``aadrc.k_poles_rad_s: [a, b]`` (K^T with poles -a, -b on both axes: kp = a b, kd = a + b) and
``aadrc.l_star_ab: [l_a, l_b]`` (L* = l_a, l_b on both axes), and ``plant.<field>``,
``actuator.<field>``, ``encoder.<field>``, ``wind.<field>``, ``chen.<field>`` for the plant
side's configuration classes. Values are in the configuration classes' units (SI), degrees
and HH:MM only where the name says so.
"""

import dataclasses
import itertools
import math

from solartrack_cli.errors import ScenarioError
from solartrack_studies.point import PLANT_SECTIONS, Point, sunrise_sunset_h


class SpecError(ScenarioError):
    """An invalid spec; the message names the field (and the point) and the value."""


#: Scenario options of solartrack simulate that a spec may set or vary.
SCENARIO_AXES = ('controller', 'case', 'start', 'end', 'seed', 'algorithm', 'night', 'sensor',
                 'noise_deg', 'settle', 'warmup')
SITE_AXES = ('latitude_deg', 'longitude_deg', 'day_of_year', 'window')
#: Derived controller fields: name -> builder of the configuration class's fields.
DERIVED = {
    'k_poles_rad_s': lambda a, b: {'k_t': ((a * b, 0.0, a + b, 0.0), (0.0, a * b, 0.0, a + b))},
    'l_star_ab': lambda la, lb: {'l_star': ((la, 0.0), (0.0, la), (lb, 0.0), (0.0, lb))},
}
_DERIVED_FOR = ('aadrc', 'assc')
_TOP_KEYS = ('base', 'grid', 'list', 'sample', 'bags', 'error_bound_deg')


@dataclasses.dataclass(frozen=True)
class Study:
    """
    A parsed spec.

    Attributes
    ----------
    points : tuple of Point
        Every point, duplicates (the same configuration) removed, in spec order.
    params : tuple of dict
        Per point, the spec's value of every axis (None where it does not apply).
    axes : tuple of str
        The varied axes (the columns the report studies).
    bags : tuple of bool
        Per point, whether its bag is kept.
    error_bound_deg : float
        The report's bound on the settled max pointing error. [deg]

    """

    points: tuple
    params: tuple
    axes: tuple
    bags: tuple
    error_bound_deg: float


def _fail(field, value, requirement):
    raise SpecError(f'{field}={value!r}: {requirement}')


def _known_axis(name):
    if name in SCENARIO_AXES or name in SITE_AXES:
        return True
    section, dot, field = name.partition('.')
    return bool(dot) and bool(field) and section in (*_controller_names(), *PLANT_SECTIONS)


def _controller_names():
    from solartrack_control import CONTROLLERS

    return tuple(CONTROLLERS)


def _check_axis(name):
    if not isinstance(name, str) or not _known_axis(name):
        _fail('axis', name, 'unknown (known: ' + ', '.join(SCENARIO_AXES + SITE_AXES)
              + ', <controller>.<field>, ' + ', '.join(f'{s}.<field>' for s in PLANT_SECTIONS)
              + ')')
    section, dot, field = name.partition('.')
    if not dot:
        return
    if section in PLANT_SECTIONS:
        from solartrack_sim import cases as scases

        setup = scases.plant_setup('test_bed') if section == 'wind' else (
            scases.plant_setup('disturbed'))
        cls = type(getattr(setup, PLANT_SECTIONS[section]))
    else:
        from solartrack_control import CONTROLLERS

        cls = CONTROLLERS[section].config_class
        if field in DERIVED and section in _DERIVED_FOR:
            return
    names = [f.name for f in dataclasses.fields(cls) if f.init and not f.name.startswith('_')]
    if field not in names:
        _fail('axis', name, f'{cls.__name__} has no field {field!r} (fields: '
              f'{", ".join(names)})')


def _tuples(value):
    if isinstance(value, list):
        return tuple(_tuples(v) for v in value)
    return value


def _base_values(base):
    from solartrack_cli.errors import ArgumentError
    from solartrack_engine import simulate

    values = dict(simulate.DEFAULTS)
    fixed = {}
    if not isinstance(base, dict):
        _fail('base', base, 'must be a mapping of simulate options')
    base = {str(k).replace('-', '_'): v for k, v in base.items()}
    if 'config' in base:
        try:
            values.update(simulate._config_values(base.pop('config')))
        except ArgumentError as error:
            raise SpecError(f'base.config: {error}') from None
    for key, value in base.items():
        if key in ('log_rate', 'topic_rate'):
            values[key] = value
            continue
        _check_axis(key)
        if key in simulate.DEFAULTS:
            values[key] = value
        else:
            fixed[key] = value
    axes = {}
    for key in ('controller', 'case'):
        value = values[key]
        names = value if isinstance(value, list) else str(value).split(',')
        names = [str(n).strip() for n in names if str(n).strip()]
        if len(names) > 1:
            axes[key] = names
        else:
            values[key] = names[0] if names else value
    fixed.update({k: v for k, v in values.items() if k in SCENARIO_AXES and k not in axes})
    return fixed, axes, values


def _grid(grid):
    if not isinstance(grid, dict) or not grid:
        _fail('grid', grid, 'must be a non-empty mapping axis -> list of values')
    for name, values in grid.items():
        _check_axis(name)
        if not isinstance(values, list) or not values:
            _fail(f'grid.{name}', values, 'must be a non-empty list')
    names = list(grid)
    return names, [dict(zip(names, combo)) for combo in itertools.product(*grid.values())]


def _explicit(items):
    if not isinstance(items, list) or not items:
        _fail('list', items, 'must be a non-empty list of mappings axis -> value')
    names = []
    for i, item in enumerate(items):
        if not isinstance(item, dict):
            _fail(f'list[{i}]', item, 'must be a mapping axis -> value')
        for name in item:
            _check_axis(name)
            if name not in names:
                names.append(name)
    return names, [dict(item) for item in items]


_INTEGER_AXES = ('seed', 'day_of_year')


def _sample(sample):
    import numpy as np

    if not isinstance(sample, dict):
        _fail('sample', sample, 'must be a mapping {n, method, seed, axes}')
    unknown = set(sample) - {'n', 'method', 'seed', 'axes'}
    if unknown:
        _fail('sample', sorted(unknown)[0], 'unknown key (known: n, method, seed, axes)')
    n = sample.get('n')
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        _fail('sample.n', n, 'must be a whole number >= 1')
    method = sample.get('method', 'lhs')
    if method not in ('random', 'lhs'):
        _fail('sample.method', method, "must be 'random' or 'lhs' (Latin hypercube)")
    seed = sample.get('seed', 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        _fail('sample.seed', seed, 'must be a whole number >= 0')
    axes = sample.get('axes')
    if not isinstance(axes, dict) or not axes:
        _fail('sample.axes', axes, 'must be a non-empty mapping axis -> [low, high] or '
              '{choices: [...]}')
    for name, rng in axes.items():
        _check_axis(name)
        if isinstance(rng, dict):
            if set(rng) != {'choices'} or not isinstance(rng['choices'], list) \
                    or not rng['choices']:
                _fail(f'sample.axes.{name}', rng, 'must be {choices: [non-empty list]}')
        elif not (isinstance(rng, list) and len(rng) == 2
                  and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                          and math.isfinite(v) for v in rng) and rng[0] < rng[1]):
            _fail(f'sample.axes.{name}', rng, 'must be [low, high] with low < high')
    names = list(axes)
    if method == 'lhs':
        from scipy.stats import qmc

        u = qmc.LatinHypercube(d=len(names), seed=seed).random(n)
    else:
        u = np.random.default_rng(seed).random((n, len(names)))
    points = []
    for row in u:
        point = {}
        for name, x in zip(names, row):
            rng = axes[name]
            if isinstance(rng, dict):
                choices = rng['choices']
                point[name] = choices[min(int(x * len(choices)), len(choices) - 1)]
            else:
                value = rng[0] + float(x) * (rng[1] - rng[0])
                point[name] = int(round(value)) if name in _INTEGER_AXES else value
        points.append(point)
    return names, points


def _number(field, value, integer=False):
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value) or (integer and not isinstance(value, int)):
        _fail(field, value, 'must be a whole number' if integer else 'must be a finite number')
    return value


def _point(values, site, overrides):
    """Build one Point from merged simulate values, site values and field overrides."""
    from solartrack_cli.errors import ArgumentError
    from solartrack_engine import simulate
    from solartrack_ephemeris import paper as ep
    from solartrack_studies.point import YEAR  # noqa: F401 (documents the date's year)

    lat = math.radians(_number('latitude_deg', site.get('latitude_deg',
                                                        math.degrees(ep.PAPER_LATITUDE_RAD))))
    lon = math.radians(_number('longitude_deg', site.get('longitude_deg',
                                                         math.degrees(ep.PAPER_LONGITUDE_RAD))))
    doy = _number('day_of_year', site.get('day_of_year', ep.PAPER_DAY_NUMBER), integer=True)
    window = site.get('window')
    values = dict(values)
    if window is not None:
        if window != 'sunrise-sunset':
            _fail('window', window, "must be 'sunrise-sunset' (or give start and end)")
        rise, set_ = sunrise_sunset_h(lat, doy)
        values['start'] = _hhmm(rise, up=True)
        values['end'] = _hhmm(set_, up=False)
    args = _Namespace(values)
    try:
        scenarios, _ = simulate.scenarios_from_args(args)
    except ArgumentError as error:
        raise SpecError(str(error).replace('argument --', '').replace('-', '_', 1)) from None
    scenario = scenarios[0]
    controller_fields = {}
    plant_fields = []
    for name, value in overrides.items():
        section, _, field = name.partition('.')
        if section in PLANT_SECTIONS:
            plant_fields.append((section, field, _tuples(value)))
        elif section == scenario.controller.partition(':')[0]:
            if field in DERIVED:
                if not (isinstance(value, list) and len(value) == 2):
                    _fail(name, value, 'must be a list of two numbers')
                for v in value:
                    _number(name, v)
                controller_fields.update(DERIVED[field](*(float(v) for v in value)))
            else:
                controller_fields[field] = _tuples(value)
    return Point(scenario, lat, lon, doy, tuple(sorted(controller_fields.items())),
                 tuple(sorted(plant_fields)))


def _hhmm(hours, up):
    """Format solar time as HH:MM:SS rounded inwards to whole seconds (simulate's syntax)."""
    seconds = math.ceil(hours * 3600.0) if up else math.floor(hours * 3600.0)
    return f'{seconds // 3600:02d}:{(seconds % 3600) / 60.0:.6f}'


class _Namespace:
    """The attributes simulate.scenarios_from_args reads, from a dict of resolved values."""

    def __init__(self, values):
        self.__dict__.update(values)
        self.config = None


def parse(doc):
    """
    Parse a spec mapping into a :class:`Study`.

    Parameters
    ----------
    doc : dict
        The spec (YAML loaded).

    Returns
    -------
    Study
        Points (validated: every scenario and configuration is built once), their parameters.

    Raises
    ------
    SpecError
        Naming the field (and the point: ``point 3 (aadrc.l1=-1.0): ...``) and the value.

    """
    from solartrack_studies.point import configure

    if not isinstance(doc, dict):
        _fail('spec', doc, 'must be a mapping with base and one of grid, list, sample')
    for key in doc:
        if key not in _TOP_KEYS:
            _fail('spec', key, f'unknown key (known: {", ".join(_TOP_KEYS)})')
    sources = [k for k in ('grid', 'list', 'sample') if k in doc]
    if len(sources) > 1:
        _fail('spec', sources, 'give one of grid, list, sample')
    fixed, base_axes, values = _base_values(doc.get('base', {}))
    names, rows = [], [{}]
    if sources:
        names, rows = {'grid': _grid, 'list': _explicit, 'sample': _sample}[sources[0]](
            doc[sources[0]])
    # A base list the spec's own points vary too is overridden by them, not multiplied.
    base_axes = {k: v for k, v in base_axes.items() if k not in names}
    if base_axes:
        base_names, base_rows = _grid(base_axes)
        names = base_names + [n for n in names if n not in base_names]
        rows = [{**b, **r} for b in base_rows for r in rows]
    bound = doc.get('error_bound_deg', 0.5)
    _number('error_bound_deg', bound)
    if bound <= 0:
        _fail('error_bound_deg', bound, 'must be > 0')
    bag_filters = doc.get('bags', [])
    if not isinstance(bag_filters, list) or not all(isinstance(f, dict) for f in bag_filters):
        _fail('bags', bag_filters, 'must be a list of mappings axis -> value')
    for f in bag_filters:
        for name in f:
            _check_axis(name)
    config_axes = sorted({n for r in rows for n in r if '.' in n}
                         | {n for n in fixed if '.' in n})
    points, params, bags, seen = [], [], [], set()
    for i, row in enumerate(rows):
        merged = {**fixed, **row}
        label = ', '.join(f'{k}={v!r}' for k, v in row.items())
        try:
            scenario_values = dict(values)
            scenario_values.update({k: v for k, v in merged.items() if k in SCENARIO_AXES})
            site = {k: v for k, v in merged.items() if k in SITE_AXES}
            overrides = {k: v for k, v in merged.items() if '.' in k}
            point = _point(scenario_values, site, overrides)
            configure(point)
        except ValueError as error:
            raise SpecError(f'point {i} ({label}): {error}') from None
        config = point.config_dict()
        ident = repr(config)
        if ident in seen:
            continue
        seen.add(ident)
        param = {k: merged.get(k) for k in names}
        for name in config_axes:
            section = name.partition('.')[0]
            algorithm = point.scenario.controller.partition(':')[0]
            applies = section in PLANT_SECTIONS or section == algorithm
            param[name] = merged.get(name) if applies else None
        points.append(point)
        params.append(param)
        bags.append(any(all(merged.get(k, values.get(k)) == v for k, v in f.items())
                        for f in bag_filters))
    return Study(tuple(points), tuple(params), tuple(dict.fromkeys(names + config_axes)),
                 tuple(bags), float(bound))


def load(path):
    """
    Read and parse a spec file.

    Parameters
    ----------
    path : path-like
        The YAML file.

    Returns
    -------
    Study
        The parsed spec.

    Raises
    ------
    SpecError
        If the file cannot be read or parsed, or the spec is invalid.

    """
    import yaml

    try:
        with open(path, encoding='utf-8') as stream:
            doc = yaml.safe_load(stream)
    except OSError as error:
        raise SpecError(f'spec={str(path)!r}: cannot read: {error.strerror}') from None
    except yaml.YAMLError as error:
        mark = getattr(error, 'problem_mark', None)
        line = f' (line {mark.line + 1})' if mark is not None else ''
        raise SpecError(f'spec={str(path)!r}: not valid YAML{line}') from None
    return parse(doc)
