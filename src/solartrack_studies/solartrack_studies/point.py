"""
One point of a study: a scenario with its site, day of year and configuration overrides.

A point is run by the offline engine's kernels (solartrack_engine.engine.run on an Assembly
built here); with no overrides, the paper's site and day 93 it is exactly
``engine.run(point.scenario)``. The day of year is a date of the paper's year 2021 (day 93 is
2021-04-03), the window is in local apparent solar time on that date at the site, as in the
paper.
"""

import dataclasses
import datetime
import hashlib
import json
import math
from pathlib import Path

import numpy as np
from solartrack_cli.errors import ScenarioError

#: Sections of plant-side overrides -> the attribute of solartrack_sim.cases.PlantSetup.
PLANT_SECTIONS = {'plant': 'plant_config', 'actuator': 'actuator_config',
                  'encoder': 'encoder_config', 'wind': 'wind_config', 'chen': 'chen_config'}
#: The year the day of year is taken in (the paper's).
YEAR = 2021


@dataclasses.dataclass(frozen=True)
class Point:
    """
    One run of a study.

    Attributes
    ----------
    scenario : solartrack_engine.engine.Scenario
        Controller, case, window (local solar time on the point's date), seed, options.
    latitude_rad, longitude_rad : float
        Site, north and east positive. [rad]
    day_of_year : int
        Day n of 2021, 1 to 365 (the paper: 93).
    controller_fields : tuple
        ``((field, value), ...)`` overrides of the controller's configuration class.
    plant_fields : tuple
        ``((section, field, value), ...)`` overrides of the plant side, section one of
        :data:`PLANT_SECTIONS`.

    """

    scenario: object
    latitude_rad: float
    longitude_rad: float
    day_of_year: int = 93
    controller_fields: tuple = ()
    plant_fields: tuple = ()

    def __post_init__(self):
        """Validate the site and the day; raise ScenarioError naming the field."""
        for name, bound in (('latitude_rad', math.pi / 2.0), ('longitude_rad', math.pi)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value) or abs(value) > bound:
                raise ScenarioError(f'{name}={value!r}: must be a finite number in '
                                    f'[-{bound:.6g}, {bound:.6g}] rad')
        doy = self.day_of_year
        if isinstance(doy, bool) or not isinstance(doy, int) or not 1 <= doy <= 365:
            raise ScenarioError(f'day_of_year={doy!r}: must be a whole number in [1, 365]')

    @property
    def date(self):
        """Return the local date of the day of year (in 2021)."""
        return datetime.date(YEAR, 1, 1) + datetime.timedelta(days=self.day_of_year - 1)

    def config_dict(self):
        """Return the point's whole configuration as plain JSON values."""
        return {'scenario': self.scenario.as_dict(), 'latitude_rad': self.latitude_rad,
                'longitude_rad': self.longitude_rad, 'day_of_year': self.day_of_year,
                'controller_fields': [[k, _plain(v)] for k, v in self.controller_fields],
                'plant_fields': [[s, k, _plain(v)] for s, k, v in self.plant_fields]}

    def key(self, version):
        """
        Return the point's key: a hash of its whole configuration and the software version.

        Parameters
        ----------
        version : str
            Software version (:func:`software_version`).

        Returns
        -------
        str
            16 hex digits.

        """
        text = json.dumps({'config': self.config_dict(), 'version': version}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def _plain(value):
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    return value


def sunrise_sunset_h(latitude_rad, day_of_year):
    """
    Return Cooper's sunrise and sunset, local apparent solar time (geometric, no refraction).

    The hour angle of sunset is arccos(-tan phi tan delta), delta Cooper's declination for
    the day (the paper's Section 4.1 formulas: hour angle 15 deg/h from solar noon).

    Parameters
    ----------
    latitude_rad : float
        Site latitude. [rad]
    day_of_year : int
        Day n.

    Returns
    -------
    tuple of float
        (sunrise, sunset). [h]

    Raises
    ------
    ScenarioError
        In a polar day or night (no sunrise), naming the window.

    """
    from solartrack_ephemeris import cooper

    delta = float(cooper.declination_rad(day_of_year))
    c = -math.tan(latitude_rad) * math.tan(delta)
    if not -1.0 < c < 1.0:
        raise ScenarioError(f'window=sunrise-sunset: no sunrise on day {day_of_year} at '
                            f'latitude {math.degrees(latitude_rad):.2f} deg')
    half_h = math.degrees(math.acos(c)) / 15.0
    return 12.0 - half_h, 12.0 + half_h


def configure(point):
    """
    Build (and so validate) the controller and plant configurations of a point.

    Parameters
    ----------
    point : Point
        The point.

    Returns
    -------
    tuple
        (controller config, solartrack_sim.cases.PlantSetup with the overrides applied and
        its arrays packed again).

    Raises
    ------
    ValueError
        A configuration class's error, naming the field and the value.

    """
    from solartrack_engine import engine
    from solartrack_sim import actuator as sa
    from solartrack_sim import cases as scases
    from solartrack_sim.chen import ChenConfig
    from solartrack_sim.wind import WindConfig

    sc = point.scenario
    if point.controller_fields:
        fields = dict(sc.controller_fields)
        fields.update(point.controller_fields)
        sc = dataclasses.replace(sc, controller_fields=tuple(fields.items()))
    setup = scases.plant_setup(sc.case, sc.sensor, sc.noise_std_rad)
    if not point.plant_fields:
        return engine.controller_config(sc, setup), setup
    configs = {section: getattr(setup, attr) for section, attr in PLANT_SECTIONS.items()}
    for section in PLANT_SECTIONS:
        fields = {k: v for s, k, v in point.plant_fields if s == section}
        if not fields:
            continue
        if configs[section] is None:
            raise ScenarioError(f'{section}.{next(iter(fields))}: case={sc.case!r} has no '
                                f'{section} (wind acts in test_bed, chen in disturbed)')
        configs[section] = dataclasses.replace(configs[section], **fields)
    arrays = {
        'plant_p': sa.with_back_emf(configs['plant'], configs['actuator']).params(),
        'act_p': configs['actuator'].params(),
        'enc_p': configs['encoder'].params(),
        'chen_p': (configs['chen'] or ChenConfig.paper()).params(),
        'wind_p': (configs['wind'] or WindConfig.calm()).params(),
    }
    setup = setup._replace(**{PLANT_SECTIONS[s]: c for s, c in configs.items()},
                           arrays=arrays)
    return engine.controller_config(sc, setup), setup


def reference_table(point):
    """
    Build the sun reference table of a point: its site, date and window.

    With the paper's site and day this is exactly solartrack_ephemeris.paper_reference_table
    (the same configuration and start instant).

    Parameters
    ----------
    point : Point
        The point.

    Returns
    -------
    solartrack_ephemeris.ReferenceTable
        The table.

    """
    from solartrack_engine.engine import table_end_h
    from solartrack_ephemeris import cooper
    from solartrack_ephemeris.paper import paper_config
    from solartrack_ephemeris.table import build_reference_table

    sc = point.scenario
    d = point.date
    config = paper_config(sc.algorithm, sc.night, latitude_rad=point.latitude_rad,
                          longitude_rad=point.longitude_rad)
    t0 = cooper.utc_of_solar_time(d.year, d.month, d.day, sc.start_h, point.longitude_rad)
    return build_reference_table(config, int(round(t0 * 1e9)),
                                 (table_end_h(sc) - sc.start_h) * 3600.0)


def assemble(point):
    """
    Assemble a point for solartrack_engine.engine.run.

    Parameters
    ----------
    point : Point
        The point.

    Returns
    -------
    solartrack_engine.engine.Assembly
        Tables, configurations and packed arrays.

    """
    from solartrack_control import parse_controller
    from solartrack_engine import engine

    controller_config, setup = configure(point)
    table = reference_table(point)
    sc = point.scenario
    arrays = {
        'ref_p': np.ascontiguousarray(table.params, dtype=np.float64),
        'ref_c': np.ascontiguousarray(table.coeffs, dtype=np.float64),
        'ctl_p': controller_config.params(),
        'dni_p': engine.dni_table(table, sc),
    }
    arrays.update(setup.arrays)
    return engine.Assembly(sc, table, controller_config, setup.plant_config,
                           setup.actuator_config, setup.encoder_config, setup.chen_config,
                           setup.wind_config, parse_controller(sc.controller)[0].kind_id,
                           arrays)


def flat_metrics(summary):
    """
    Flatten the metrics of a summary.json entry into table columns.

    Per-axis lists become ``<name>_az`` and ``<name>_el``, the settled block ``settled_<name>``;
    totals over both axes are added: ``electrical_energy_wh``, ``control_effort_nm2_s`` (sum)
    and ``mechanical_energy_j`` (sum).

    Parameters
    ----------
    summary : dict
        solartrack_engine.simulate.metrics_summary output.

    Returns
    -------
    dict
        Column -> float or int.

    """
    out = {}

    def put(prefix, items):
        for name, value in items:
            if isinstance(value, (list, tuple)):
                out[f'{prefix}{name}_az'] = float(value[0])
                out[f'{prefix}{name}_el'] = float(value[1])
            elif value is None:
                out[f'{prefix}{name}'] = math.nan
            else:
                out[f'{prefix}{name}'] = value

    put('', ((k, v) for k, v in summary.items() if k != 'settled'))
    settled = summary['settled']
    for name in ('error_rms_rad', 'error_max_abs_rad'):
        if settled[name] is None:
            settled = {**settled, name: [math.nan, math.nan]}
    put('settled_', settled.items())
    out['electrical_energy_wh'] = (out['electrical_energy_j_az']
                                   + out['electrical_energy_j_el']) / 3600.0
    out['control_effort_nm2_s'] = out['control_effort_nm2_s_az'] + out['control_effort_nm2_s_el']
    out['mechanical_energy_j'] = out['mechanical_energy_j_az'] + out['mechanical_energy_j_el']
    return out


def run_point(point, bag_dir=None):
    """
    Run one point through the offline engine and return its metrics row.

    Parameters
    ----------
    point : Point
        The point.
    bag_dir : path-like, optional
        Write the run's bag there (solartrack_engine.runbag, at the scenario's log rate).

    Returns
    -------
    dict
        Flattened metrics (:func:`flat_metrics`) and ``wall_s``, the whole run's wall time
        (tables, loop, bag). [s]

    """
    import time

    from solartrack_engine import engine
    from solartrack_engine.simulate import metrics_summary

    t0 = time.perf_counter()
    assembly = assemble(point)
    if bag_dir is None:
        result = engine.run(assembly)
    else:
        from solartrack_engine.runbag import RunBag

        with RunBag(Path(bag_dir), assembly) as bag:
            result = engine.run(assembly, sink=bag)
    wall = time.perf_counter() - t0
    return {**flat_metrics(metrics_summary(result, wall)), 'wall_s': wall}


#: The modules a run executes; the software version digests their import closure.
_RUN_MODULES = ('solartrack_studies.point', 'solartrack_engine.engine',
                'solartrack_engine.simulate', 'solartrack_engine.irradiance',
                'solartrack_engine.runbag')
_CLOSURE = """
import sys
for name in {modules!r}:
    __import__(name)
for name, module in sorted(sys.modules.items()):
    if name.split('.')[0].startswith('solartrack_') and getattr(module, '__file__', None):
        print(module.__file__)
"""
_VERSION = {}


def software_version():
    """
    Return the software version a result is keyed with.

    The package version and a digest of the source of every solartrack module a run imports
    (found by importing the run's modules in a fresh interpreter), so an edit to a kernel
    invalidates the results made with the old one and an edit elsewhere (a node, the report,
    the supervisor) does not. Computed once per process.

    Returns
    -------
    str
        ``<solartrack_cli version>+<12 hex digits>``.

    """
    import importlib.metadata
    import subprocess
    import sys

    if 'version' in _VERSION:
        return _VERSION['version']
    listing = subprocess.run([sys.executable, '-c', _CLOSURE.format(modules=_RUN_MODULES)],
                             capture_output=True, text=True, check=True).stdout
    digest = hashlib.sha256()
    for line in sorted(set(listing.split())):
        path = Path(line)
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    try:
        base = importlib.metadata.version('solartrack_cli')
    except importlib.metadata.PackageNotFoundError:
        base = 'unknown'
    _VERSION['version'] = f'{base}+{digest.hexdigest()[:12]}'
    return _VERSION['version']


def metric_columns():
    """
    Return the metric columns of a row, in order (:func:`flat_metrics` of any run).

    Returns
    -------
    list of str
        Column names.

    """
    from solartrack_engine import engine
    from solartrack_engine import metrics as mt
    from solartrack_engine.simulate import metrics_summary

    acc = np.zeros(mt.N_ACC)
    acc[mt.ACC_SAMPLES + mt.SETTLED] = 1.0
    fake = engine.RunResult(engine.Scenario(), mt.decode(acc), mt.decode(acc, 1), acc, 0, 0,
                            0.0, None, (0.0, 0.0))
    return list(flat_metrics(metrics_summary(fake, 1.0)))
