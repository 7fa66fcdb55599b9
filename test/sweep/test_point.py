"""A point's run against a direct engine run, the DNI loss against pvlib called directly."""

import dataclasses
import math

import numpy as np
import pandas as pd
import pvlib
import pytest
from solartrack_engine import engine as E
from solartrack_ephemeris import cooper
from solartrack_studies import point as sp
from solartrack_studies import spec

WINDOW = {'start': '11:00', 'end': '11:00.25'}   # 15 s


def _point(**axes):
    return spec.parse({'base': dict(WINDOW), 'list': [axes]}).points[0]


@pytest.mark.parametrize('controller', ['aadrc', 'pid'])
def test_paper_site_point_equals_a_direct_engine_run(controller):
    p = _point(controller=controller, case='disturbed', seed=3, noise_deg=0.01)
    row = sp.run_point(p)
    direct = E.run(E.Scenario(controller=controller, case='disturbed', start_h=11.0,
                              end_h=11.0 + 0.25 / 60.0, seed=3,
                              noise_std_rad=math.radians(0.01)))
    m = direct.metrics
    assert row['pointing_error_rms_rad'] == m.pointing_error_rms_rad
    assert row['pointing_error_max_rad'] == m.pointing_error_max_rad
    assert row['error_rms_rad_az'] == m.error_rms_rad[0]
    assert row['electrical_energy_wh'] == pytest.approx(m.electrical_energy_j.sum() / 3600.0,
                                                        rel=1e-15)
    assert row['control_effort_nm2_s'] == pytest.approx(m.control_effort_nm2_s.sum(),
                                                        rel=1e-15)
    assert row['dni_loss_wh_m2'] == direct.dni_loss_wh_m2[0]


def test_overrides_reach_the_configurations():
    p = _point(**{'aadrc.l1': 0.3, 'plant.payload_kg': 0.2, 'case': 'test_bed',
                  'wind.mean_speed_m_s': 4.0})
    a = sp.assemble(p)
    assert a.controller_config.l1 == 0.3
    assert a.plant_config.payload_kg == 0.2
    assert a.wind_config.mean_speed_m_s == 4.0
    # The packed arrays are the overridden configurations' own.
    assert np.array_equal(a.arrays['wind_p'], a.wind_config.params())


def test_another_day_follows_coopers_sun():
    p = _point(day_of_year=180, latitude_deg=40.0, longitude_deg=-3.7)
    result = E.run(sp.assemble(p))
    row = result.log[0]
    delta = cooper.declination_rad(180)
    lat = math.radians(40.0)
    omega = math.radians(15.0 * (11.0 - 12.0))
    elevation = math.asin(math.sin(lat) * math.sin(delta)
                          + math.cos(lat) * math.cos(delta) * math.cos(omega))
    assert row[E.L_SUN + 1] == pytest.approx(elevation, abs=1e-6)


def test_dni_loss_equals_a_hand_computation_with_pvlib():
    p = _point(controller='pid', noise_deg=0.05, settle=5.0)
    scenario = dataclasses.replace(p.scenario, log_rate_hz=None)
    assembly = sp.assemble(dataclasses.replace(p, scenario=scenario))
    result = E.run(assembly)
    log = result.log
    assert len(log) == scenario.n_steps
    q = log[:, E.L_X:E.L_X + 2]
    ref = log[:, E.L_REF:E.L_REF + 2]

    def unit(az, el):
        return np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], -1)

    # 1 - cos p = |v - v*|^2 / 2 for unit vectors v, v*.
    one_minus_cos = 0.5 * np.sum((unit(q[:, 0], q[:, 1]) - unit(ref[:, 0], ref[:, 1])) ** 2, -1)
    t_ns = assembly.table.t0_ns + log[:, E.L_STEP].astype(np.int64) * scenario.dt_ns
    site = pvlib.location.Location(19.12, -99.12, altitude=0.0)
    times = pd.DatetimeIndex(t_ns.astype('datetime64[ns]'), tz='UTC')
    dni = site.get_clearsky(times, model='ineichen')['dni'].to_numpy()
    # Sea level (the project reads the paper's site without altitude): about 884 W/m^2.
    assert 850.0 < dni.min() < 950.0
    expected = np.sum(dni * one_minus_cos) * scenario.dt_s / 3600.0
    settled = log[:, E.L_STEP] * scenario.dt_s >= 5.0
    expected_settled = np.sum((dni * one_minus_cos)[settled]) * scenario.dt_s / 3600.0
    assert expected > 0.0
    # The engine interpolates a 60 s DNI table: far below 1e-5 of DNI near noon.
    assert result.dni_loss_wh_m2[0] == pytest.approx(expected, rel=1e-5)
    assert result.dni_loss_wh_m2[1] == pytest.approx(expected_settled, rel=1e-5)
