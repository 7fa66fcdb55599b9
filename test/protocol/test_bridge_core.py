"""
The bridge's conversions (solartrack_sim.link.bridge) against the actuator model and the board.

The actuator kernel (voltage mode) is the independent reference: the duty the bridge computes
for a torque must make the kernel apply that torque at standstill, and the power the bridge
computes from the measured duty and current must be the kernel's supply power.
"""

import math

import numpy as np
import pytest
from solartrack_sim import actuator as sa
from solartrack_sim import cases
from solartrack_sim.errors import ConfigError
from solartrack_sim.link import board as sb
from solartrack_sim.link import protocol as p
from solartrack_sim.link.bridge import BridgeConfig, ClockMap, SpeedEstimator


def kernel(config, volts, qd):
    """Drive the actuator kernel at a terminal voltage (via its torque-at-standstill input)."""
    out = np.zeros(sa.N_OUT)
    u = np.array([volts * config.joint_torque_per_amp_nm_a / config.resistance_ohm, 0.0])
    sa.actuator_kernel(config.params(), u, np.array([qd, 0.0]), out)
    return out


@pytest.mark.parametrize('tau', [-1.5, -0.3, 0.0, 0.05, 0.3, 1.2])
def test_duty_gives_the_torque_at_standstill(tau):
    cfg = BridgeConfig()
    duty, saturated = cfg.duty(0, tau, 0.0, 12.0)
    assert not saturated
    out = kernel(cfg.actuator, duty / p.DUTY_FULL * 12.0, 0.0)
    assert out[sa.OUT_TAU] == pytest.approx(tau, abs=cfg.actuator.stall_torque_nm / p.DUTY_FULL)


@pytest.mark.parametrize('qd', [-0.5, -0.01, 0.02, 0.4])
def test_back_emf_compensation_applies_the_commanded_torque_at_the_measured_speed(qd):
    cfg = BridgeConfig(back_emf_compensation=True)
    duty, _ = cfg.duty(1, 0.3, qd, 12.0)
    out = kernel(cfg.actuator, duty / p.DUTY_FULL * 12.0, qd)
    tolerance = 2 * cfg.actuator.stall_torque_nm / p.DUTY_FULL
    assert out[sa.OUT_TAU] == pytest.approx(0.3, abs=tolerance)


def test_duty_is_clipped_signed_and_safe_on_nan():
    cfg = BridgeConfig(sign=(-1, 1), duty_limit=5000)
    assert cfg.duty(0, 0.5, 0.0, 12.0) == (-int(round(0.5 * 8.3333333 / 4.4129925 / 12 * 1e4)),
                                           False)
    assert cfg.duty(1, 100.0, 0.0, 12.0) == (5000, True)
    assert cfg.duty(1, -100.0, 0.0, 12.0) == (-5000, True)
    assert cfg.duty(1, math.nan, 0.0, 12.0) == (0, True)


def test_power_from_measurements_is_the_models_supply_power():
    cfg = BridgeConfig()
    volts, qd = 3.0, 0.1
    out = kernel(cfg.actuator, volts, qd)
    duty = volts / 12.0 * p.DUTY_FULL
    assert cfg.supply_power_w(12.0, duty, out[sa.OUT_I]) == pytest.approx(out[sa.OUT_P_SUPPLY])
    assert cfg.torque_nm(0, out[sa.OUT_I]) == pytest.approx(out[sa.OUT_TAU])


def test_counts_to_angle_and_homing():
    cfg = BridgeConfig(sign=(1, -1), zero_offset_counts=(100, -20))
    assert cfg.angle_rad(0, 460) == pytest.approx(math.pi / 2)
    assert cfg.angle_rad(1, -380) == pytest.approx(math.pi / 2)
    zero = cfg.zero_offset_for(1, 1234, 0.5)
    assert -(1234 - zero) * 2 * math.pi / 1440 == pytest.approx(0.5, abs=2 * math.pi / 1440)
    # The homed offset, as the node reads every sample after homing.
    assert cfg.angle_rad(1, 1234, zero) == pytest.approx(0.5, abs=2 * math.pi / 1440)
    assert cfg.angle_rad(1, 1234, zero) == -(1234 - zero) * 2 * math.pi / 1440


def test_board_encoder_counts_read_back_as_the_plant_encoder():
    """The virtual board's counts, read by the bridge, are the simulated encoder's reading."""
    board = sb.VirtualBoard(cases.plant_setup('undisturbed', drive='voltage'), (2.0, 0.7))
    tel = board.sample()
    cfg = BridgeConfig()
    reading = board.plant.enc_out
    assert cfg.angle_rad(0, tel.counts0) == pytest.approx(reading[0], abs=1e-12)
    assert cfg.angle_rad(1, tel.counts1) == pytest.approx(reading[1], abs=1e-12)
    assert 0.0 <= 2.0 - cfg.angle_rad(0, tel.counts0) < 2 * math.pi / 1440


@pytest.mark.parametrize('bad', [{'sign': (1, 0)}, {'counts_per_rev': (1440,)},
                                 {'speed_window': 0}, {'duty_limit': 10001}])
def test_invalid_configuration_is_refused_with_the_field(bad):
    with pytest.raises(ConfigError, match=next(iter(bad))):
        BridgeConfig(**bad)


def test_speed_estimator_and_clock_map():
    est = SpeedEstimator(2)
    assert est.update(0, 0.0, 0.0) == (0.0, 0.0)
    est.update(1000, 0.001, 0.0)
    assert est.update(2000, 0.002, -0.004) == pytest.approx((1.0, -2.0))
    clock = ClockMap(drift_ppm=0.0)
    base = 10 ** 15
    frames = [(2 ** 32 - 1000, 500), (2 ** 32 - 1, 300), (1000, 700)]   # t_us, delay us
    stamps = []
    for n, (t_us, delay_us) in enumerate(frames):
        unwrapped = t_us + (2 ** 32 if n == 2 else 0)
        stamps.append(clock.host_ns(clock.board_ns(t_us), base + (unwrapped + delay_us) * 1000))
    # The least delay seen so far is taken out: 500 us, then 300 us, then still 300 us.
    assert [s - base for s in stamps] == [(2 ** 32 - 1000 + 500) * 1000,
                                          (2 ** 32 - 1 + 300) * 1000,
                                          (2 ** 32 + 1000 + 300) * 1000]
