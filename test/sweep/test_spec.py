"""Spec parsing: points, validation errors naming the field, sampling, sunrise-sunset."""

import math

import numpy as np
import pytest
from solartrack_ephemeris import cooper
from solartrack_studies import spec

ISSUE_SPEC = {'base': {'config': 'config/paper.yaml', 'start': '11:00', 'end': '11:10'},
              'grid': {'controller': ['aadrc', 'pid'], 'day_of_year': [93, 180]}}


@pytest.fixture(autouse=True)
def _repo_cwd(monkeypatch):
    import os

    monkeypatch.chdir(os.path.dirname(os.path.dirname(os.path.dirname(__file__))))


def test_issue_example_is_the_cartesian_product_with_the_files_cases():
    study = spec.parse(ISSUE_SPEC)
    # paper.yaml lists both cases: an axis of its own, times the grid's 2 x 2.
    assert len(study.points) == 8
    combos = {(p.scenario.controller, p.scenario.case, p.day_of_year) for p in study.points}
    assert combos == {(c, k, d) for c in ('aadrc', 'pid') for k in ('undisturbed', 'disturbed')
                      for d in (93, 180)}
    for p in study.points:
        assert p.scenario.start_h == 11.0
        assert p.scenario.end_h == pytest.approx(11.0 + 10.0 / 60.0)
        assert p.latitude_rad == pytest.approx(math.radians(19.12))
    assert len({p.key('v') for p in study.points}) == 8


@pytest.mark.parametrize('doc, needle', [
    ({'grid': {'payload': [1]}}, "axis='payload'"),
    ({'grid': {'aadrc.bogus': [1]}}, "AadrcConfig has no field 'bogus'"),
    ({'grid': {'plant.bogus': [1]}}, "PlantConfig has no field 'bogus'"),
    ({'grid': {'aadrc.l1': [0.1, -1.0]}}, 'point 1 (aadrc.l1=-1.0): l1=-1.0'),
    ({'grid': {'day_of_year': [0]}}, 'day_of_year=0'),
    ({'grid': {'controller': ['aadrc', 'mpc']}}, "controller: 'mpc' is not one of"),
    ({'base': {'start': 1100}}, 'start: expected "HH:MM"'),
    ({'grid': {'plant.payload_kg': [-2.0]}}, 'payload_kg'),
    ({'grid': {'wind.mean_speed_m_s': [3.0]}}, "wind.mean_speed_m_s: case='undisturbed'"),
    ({'base': {'latitude_deg': 89.0, 'day_of_year': 172, 'window': 'sunrise-sunset'}},
     'no sunrise'),
    ({'grid': {'seed': [1]}, 'list': [{'seed': 2}]}, 'give one of grid, list, sample'),
    ({'sample': {'n': 3, 'axes': {'aadrc.l1': [1.0, 0.5]}}}, 'sample.axes.aadrc.l1'),
    ({'grdi': {}}, "spec='grdi'"),
])
def test_invalid_specs_are_refused_naming_the_field(doc, needle):
    with pytest.raises(ValueError) as info:
        spec.parse(doc)
    assert needle in str(info.value)


def test_a_field_of_another_controller_does_not_multiply_its_points():
    study = spec.parse({'grid': {'controller': ['aadrc', 'pid'], 'aadrc.l1': [0.05, 0.1, 0.2]}})
    names = [p.scenario.controller for p in study.points]
    assert names.count('aadrc') == 3 and names.count('pid') == 1
    pid = study.params[names.index('pid')]
    assert pid['aadrc.l1'] is None
    assert sorted(dict(p.controller_fields)['l1'] for p in study.points
                  if p.scenario.controller == 'aadrc') == [0.05, 0.1, 0.2]


def test_derived_gains_build_the_matrices():
    study = spec.parse({'list': [{'aadrc.k_poles_rad_s': [0.5, 20.0],
                                  'aadrc.l_star_ab': [30.0, 900.0]}]})
    fields = dict(study.points[0].controller_fields)
    # Poles -a, -b of s^2 + kd s + kp: kp = a b, kd = a + b.
    assert np.allclose(fields['k_t'], [[10.0, 0, 20.5, 0], [0, 10.0, 0, 20.5]])
    assert np.allclose(fields['l_star'], [[30.0, 0], [0, 30.0], [900.0, 0], [0, 900.0]])


@pytest.mark.parametrize('method', ['lhs', 'random'])
def test_samples_are_in_bounds_and_reproducible(method):
    doc = {'sample': {'n': 8, 'method': method, 'seed': 3,
                      'axes': {'aadrc.l1': [0.05, 0.4], 'day_of_year': [1, 365],
                               'case': {'choices': ['undisturbed', 'disturbed']}}}}
    a, b = spec.parse(doc), spec.parse(doc)
    assert [p.key('v') for p in a.points] == [p.key('v') for p in b.points]
    l1 = np.array([dict(p.controller_fields)['l1'] for p in a.points])
    assert len(a.points) == 8 and np.all((l1 >= 0.05) & (l1 <= 0.4))
    assert all(isinstance(p.day_of_year, int) for p in a.points)
    if method == 'lhs':
        # Latin hypercube: each of the n equal strata of the range holds exactly one sample.
        strata = np.floor((l1 - 0.05) / 0.35 * 8).astype(int)
        assert sorted(strata) == list(range(8))


def test_sunrise_sunset_window_starts_and_ends_with_the_sun_on_the_horizon():
    study = spec.parse({'base': {'window': 'sunrise-sunset', 'night': 'stow'},
                        'grid': {'day_of_year': [15, 172, 350]}})
    lat = math.radians(19.12)
    for p in study.points:
        delta = cooper.declination_rad(p.day_of_year)
        for t_h in (p.scenario.start_h, p.scenario.end_h):
            omega = math.radians(15.0 * (t_h - 12.0))
            elevation = math.asin(math.sin(lat) * math.sin(delta)
                                  + math.cos(lat) * math.cos(delta) * math.cos(omega))
            assert abs(math.degrees(elevation)) < 0.01
        assert p.scenario.night == 'stow'
    lengths = [p.scenario.end_h - p.scenario.start_h for p in study.points]
    assert lengths[1] > lengths[0] and lengths[1] > lengths[2]   # June days are longest


def test_bags_select_points():
    study = spec.parse({'grid': {'controller': ['aadrc', 'pid']},
                        'bags': [{'controller': 'pid'}]})
    assert list(study.bags) == [p.scenario.controller == 'pid' for p in study.points]
