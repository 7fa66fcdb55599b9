"""
The STM32 bridge's judgements (solartrack_sim.link.safety), tested directly, without a node.

The stuck-encoder detector against a hand computation of the back-EMF; the homing and its loss
at a board reset; the safe-command policy's order of reasons; the watchdog recovery's
conditions. The bridge node only feeds them samples and times (test/graph/test_board_graph.py
runs them through the node and the virtual board).
"""

import math

import pytest
from solartrack_sim.actuator import ActuatorConfig
from solartrack_sim.link import protocol as p
from solartrack_sim.link import safety
from solartrack_sim.link.bridge import BridgeConfig

ACT = ActuatorConfig()
SUPPLY_V = 12.0
MS = 1_000_000


def duty_for(speed_rad_s, current_a=0.0):
    """Return the duty whose back-EMF implies ``speed_rad_s`` at the joint (by hand)."""
    emf = speed_rad_s * ACT.torque_constant_nm_a * ACT.gear_ratio
    return round((emf + ACT.resistance_ohm * current_a) / SUPPLY_V * p.DUTY_FULL)


def feed(check, duty, counts_of, periods, start=0):
    """Feed one sample a millisecond; return the period the fault was declared at, or None."""
    for k in range(start, start + periods):
        if check.update(ACT, SUPPLY_V, (duty, 0), (0.0, 0.0), (counts_of(k), 0), k * MS):
            return k
    return None


def test_a_turning_joint_whose_count_stands_still_is_declared_after_check_s():
    check = safety.EncoderCheck(limit_rad_s=0.2, check_s=0.3)
    stuck = feed(check, duty_for(0.5), lambda k: 100, 1000)
    # First suspect at period 1 (period 0 saw the count first), declared 0.3 s later.
    assert stuck == 301 and check.faulted
    # Latched: declared once.
    assert feed(check, duty_for(0.5), lambda k: 100, 100, start=1000) is None and check.faulted
    check.clear()
    assert not check.faulted


def test_a_moving_count_or_a_slow_joint_is_no_fault():
    moving = safety.EncoderCheck(limit_rad_s=0.2, check_s=0.3)
    assert feed(moving, duty_for(0.5), lambda k: k // 10, 2000) is None
    slow = safety.EncoderCheck(limit_rad_s=0.2, check_s=0.3)
    assert feed(slow, duty_for(0.15), lambda k: 100, 2000) is None
    off = safety.EncoderCheck(limit_rad_s=0.0, check_s=0.3)
    assert feed(off, duty_for(5.0), lambda k: 100, 2000) is None


def test_the_current_takes_the_resistive_drop_out_of_the_emf():
    # The same duty, but most of the voltage drops across the winding: no speed implied.
    check = safety.EncoderCheck(limit_rad_s=0.2, check_s=0.3)
    duty = duty_for(0.5)
    current = duty / p.DUTY_FULL * SUPPLY_V / ACT.resistance_ohm
    for k in range(1000):
        assert not check.update(ACT, SUPPLY_V, (duty, 0), (current, 0.0), (100, 0), k * MS)


def test_homing_and_its_loss_at_a_board_reset():
    cfg = BridgeConfig()
    homing = safety.Homing(list(cfg.zero_offset_counts), homed=False)
    homing.home(cfg, (1000, -200), (math.pi, 0.5))
    assert homing.homed and not homing.lost
    assert cfg.angle_rad(0, 1000, homing.zero[0]) == pytest.approx(math.pi, abs=2e-3)
    # A reset before any command, or one the bridge asked for, keeps the home.
    assert not homing.on_status(p.ST_RESET, True, 0, False)
    assert not homing.on_status(p.ST_RESET, True, 5, True)
    assert not homing.on_status(p.ST_RESET, False, 5, False)     # homing: absolute
    assert homing.on_status(p.ST_RESET, True, 5, False)
    assert homing.lost and not homing.homed
    homing.home(cfg, (0, 0), (0.0, 0.0))
    assert homing.homed and not homing.lost


def reason(**kw):
    args = {'encoder_faulted': False, 'homing': safety.Homing([0, 0], True), 'status': 0,
            'clear_pending': False, 'lockstep': False, 'stale_after_s': 0.1, 'rx_age_ns': MS,
            'sample_age_ns': MS}
    args.update(kw)
    return safety.unsafe_reason(**args)


def test_the_safe_command_policy_and_its_order():
    assert reason() is None
    assert reason(encoder_faulted=True, status=p.ST_WATCHDOG) == 'encoder fault'
    assert reason(homing=safety.Homing([0, 0], False)) == 'not homed'
    assert reason(homing=safety.Homing([0, 0], True, lost=True)) == 'not homed'
    assert reason(rx_age_ns=None) == 'stale'
    assert reason(rx_age_ns=200 * MS) == 'stale'
    assert reason(rx_age_ns=200 * MS, lockstep=True) is None      # lockstep: no wall clock
    assert reason(rx_age_ns=None, lockstep=True) == 'stale'         # but never without a frame
    assert reason(sample_age_ns=200 * MS) == 'stale sample'
    assert reason(status=p.ST_OVERCURRENT) == 'board fault latched'
    assert reason(status=p.ST_OVERCURRENT, clear_pending=True) is None
    assert reason(status=p.ST_SUPPLY_LOW | p.ST_ENABLED) is None


def test_the_watchdog_recovery_conditions():
    def recover(**kw):
        args = {'status': p.ST_WATCHDOG, 'rx_age_ns': 10 * MS, 'link_age_ns': 2_000 * MS,
                'recover_after_s': 1.0, 'clear_pending': False, 'encoder_faulted': False}
        args.update(kw)
        return safety.recover_watchdog(**args)
    assert recover()
    assert not recover(status=0)
    assert not recover(status=p.ST_WATCHDOG | p.ST_OVERCURRENT)
    assert not recover(status=p.ST_WATCHDOG | p.ST_DRIVER_FAULT)
    assert not recover(rx_age_ns=60 * MS) and not recover(rx_age_ns=None)
    assert not recover(link_age_ns=500 * MS) and not recover(link_age_ns=None)
    assert not recover(clear_pending=True)
    assert not recover(encoder_faulted=True)
