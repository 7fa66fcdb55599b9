"""
The STM32 test bed's board, without I/O: its command state machine and a simulated board.

- :class:`Watchdog`: docs/protocol.md section 3, the rules the firmware's ``watchdog.c``
  implements too (both are tested against the vectors' scenarios): command accept/reject,
  CLEAR_FAULTS, ENABLE, clamping, the watchdog on the board's u32 microsecond clock, the
  over-current, driver and supply checks, CONFIG only while disabled.
- :class:`VirtualBoard`: the board as the virtual board process (``solartrack board``) runs
  it: a :class:`solartrack_sim.loop.PlantLoop` (the offline engine's plant kernels) behind the
  test bed's voltage-mode driver, encoders giving counts, the current the driver would sense,
  and the watchdog. One period is ``sample()`` (latch the encoders and the current at the
  period start, run the watchdog tick) then ``actuate()`` (put the current duty on the
  bridges for the period and integrate).

The driver: a duty d in [-1, 1] puts d V_s on the motor; the actuator kernel's voltage mode
takes the torque at standstill, u = d V_s N eta Kt / R = d x stall torque
(solartrack_sim.actuator), and the plant integrates the back-EMF damping.

The paper's plant has no rotor inertia: behind a voltage-mode driver its azimuth's
mechanical time constant d11 R / (N^2 eta Kt Ke) is 16 us, far below the 1 ms period, and
RK4 needs steps below 43 us. The board integrates each period in as many equal sub-steps as
the damping needs (``substeps``; 1 for the test_bed case, whose reflected rotor inertia makes
it 8 ms), holding the inputs, so the simulated mount is the paper's mount behind a real
driver. Only the Chen load's ODE is sub-stepped with it; a case with wind needs no sub-steps.
"""

import dataclasses
import math

from solartrack_sim import actuator as sa
from solartrack_sim import encoder as se
from solartrack_sim import plant as sp
from solartrack_sim import tick
from solartrack_sim.errors import ConfigError, IntegrationError
from solartrack_sim.link import protocol as p
from solartrack_sim.loop import PlantLoop

#: Supply voltage below which SUPPLY_LOW holds the duties at zero. [mV]
SUPPLY_LOW_MV = 9000


def _elapsed_us(t_us, since_us):
    return (t_us - since_us) % p.T_US_MOD


class Watchdog:
    """
    The board's command state machine (docs/protocol.md section 3).

    Parameters
    ----------
    config : solartrack_sim.link.protocol.Config
        Initial configuration (must be in range).
    simulated : bool
        Whether to report the SIMULATED status bit.

    """

    def __init__(self, config=p.Config(), simulated=False):
        result, field = p.check_config(config)
        if result != p.ACK_OK:
            raise ConfigError(f'{p.CONFIG_RANGES[field][0]}={config[field]!r} is out of '
                              f'range {p.CONFIG_RANGES[field][1:]}')
        self.config = p.Config(*config)
        self.enabled = False
        self.latched = p.ST_RESET           # latched bits: faults and RESET
        self.no_command = True
        self.rejected = False
        self.supply_low = False
        self.accepted_duty = (0, 0)
        self.current_mode = False
        self.last_cmd_seq = 0
        self.last_cmd_us = 0
        self.simulated = simulated

    @property
    def faulted(self):
        """Return whether a fault is latched."""
        return bool(self.latched & p.ST_FAULTS)

    @property
    def status(self):
        """Return the status word of TELEMETRY."""
        s = self.latched
        if self.enabled:
            s |= p.ST_ENABLED
        if self.supply_low:
            s |= p.ST_SUPPLY_LOW
        if self.no_command:
            s |= p.ST_NO_COMMAND
        if self.rejected:
            s |= p.ST_CMD_REJECTED
        if self.simulated:
            s |= p.ST_SIMULATED
        if self.current_mode:
            s |= p.ST_CURRENT_MODE
        return s

    @property
    def duty(self):
        """Return the setpoints now (duty 1e-4, current 0.1 mA): zero unless enabled, supplied."""
        if not self.enabled or self.supply_low:
            return (0, 0)
        return self.accepted_duty

    def command(self, t_us, seq, command):
        """Take a well-formed COMMAND received at board time t_us (section 3, steps 1-3)."""
        flags, d0, d1 = command
        full = p.SETPOINT_FULL
        if (flags & ~p.COMMAND_FLAGS) or not (-full <= d0 <= full and -full <= d1 <= full):
            self.rejected = True
            return
        self.last_cmd_seq = seq
        self.no_command = False
        self.rejected = False
        self.last_cmd_us = t_us
        self.current_mode = bool(flags & p.CURRENT)
        if flags & p.CLEAR_FAULTS:
            self.latched = 0
        if flags & p.ENABLE:
            if self.faulted:
                self._disable()
                self.rejected = True
                return
            self.enabled = True
            if self.current_mode:
                self.accepted_duty = (d0, d1)
            else:
                lim = self.config.duty_limit
                self.accepted_duty = (max(-lim, min(lim, d0)), max(-lim, min(lim, d1)))
        else:
            self._disable()

    def configure(self, config):
        """Take a CONFIG; return (result, field) for its CONFIG_ACK."""
        if self.enabled:
            return p.ACK_BUSY, p.ACK_NO_FIELD
        result, field = p.check_config(config)
        if result == p.ACK_OK:
            self.config = p.Config(*config)
        return result, field

    def tick(self, t_us, current_ma=(0, 0), supply_mv=0, driver_fault=False):
        """Run the period-start checks at board time t_us (section 3)."""
        if self.enabled:
            if _elapsed_us(t_us, self.last_cmd_us) > 1000 * self.config.watchdog_ms:
                self._trip(p.ST_WATCHDOG)
            limit = self.config.current_limit_ma
            if limit and (abs(current_ma[0]) > limit or abs(current_ma[1]) > limit):
                self._trip(p.ST_OVERCURRENT)
            if driver_fault:
                self._trip(p.ST_DRIVER_FAULT)
        self.supply_low = 0 < supply_mv < SUPPLY_LOW_MV

    def _trip(self, bit):
        self.latched |= bit
        self._disable()

    def _disable(self):
        self.enabled = False
        self.accepted_duty = (0, 0)


class VirtualBoard:
    """
    A simulated test bed board: plant, driver, encoders and the watchdog, one period at a time.

    Parameters
    ----------
    setup : solartrack_sim.cases.PlantSetup
        The plant side; its actuator must be in voltage mode
        (``plant_setup(..., drive='voltage')``) and its sensor an encoder.
    q0_rad : sequence of float
        Start pose. [rad]
    period_us : int
        Control period. [us]
    seed : int
        Seed of the noise and gust streams.
    supply_mv : int
        The supply voltage the board reports. [mV]

    """

    def __init__(self, setup, q0_rad, period_us=1000, seed=0, supply_mv=12000):
        if setup.actuator_config.mode != 'voltage':
            raise ConfigError('a board drives its motors by PWM duty: the plant setup needs '
                              "drive='voltage'")
        if setup.encoder_config.quantum_rad <= 0.0:
            raise ConfigError('a board reads encoder counts: the sensor must be an encoder')
        self.setup = setup
        self.period_us = int(period_us)
        self.seed = seed
        self.supply_mv = int(supply_mv)
        self.stall_torque_nm = setup.actuator_config.stall_torque_nm
        self.joint_torque_per_amp = setup.actuator_config.joint_torque_per_amp_nm_a
        self.supply_v = setup.actuator_config.supply_voltage_v
        # The two drives: the voltage-mode driver (the setup's) and the current loop (an
        # ideal current source within the supply voltage: the actuator's torque mode, the
        # paper's simulation), each with its plant.
        self.drives = {
            False: (setup.arrays['act_p'], setup.arrays['plant_p']),
            True: (dataclasses.replace(setup.actuator_config, mode='torque').params(),
                   setup.plant_config.params()),
        }
        for act_p, plant_p in self.drives.values():
            act_p.setflags(write=False)
            plant_p.setflags(write=False)
        self.mode = False
        dt_s = self.period_us * 1e-6
        max_dt = sa.with_back_emf(setup.plant_config, setup.actuator_config).max_stable_dt_s()
        self.substeps = max(1, math.ceil(dt_s / (0.5 * max_dt)))
        if self.substeps > 1 and setup.use_wind:
            raise ConfigError('a case with wind needs a plant that RK4 integrates in one step '
                              'per period')
        self.watchdog = Watchdog(p.Config(period_us=self.period_us), simulated=True)
        self.reset_plant(q0_rad)
        self.t_us = 0                 # board clock of the current period start
        self.counts = (0, 0)
        self.current_ma = (0, 0)
        self.duty_applied = (0, 0)
        self.stuck = [None, None]     # frozen counts of a stuck encoder (fault injection)

    def reset_plant(self, q0_rad):
        """Put the mount at rest at q0 (SIM_RESET); the clock and the watchdog go on."""
        self.plant = PlantLoop(self.setup, q0_rad, self.period_us * 1e-6, self.seed, 0)
        self.mode = False

    def sample(self):
        """
        Latch the period start: encoder counts, sensed current, the watchdog's tick.

        Returns
        -------
        solartrack_sim.link.protocol.Telemetry
            This period's TELEMETRY (rx_bad 0: the link layer fills it in).

        """
        plant = self.plant
        plant.measure()
        out = plant.enc_out
        # A 32-bit counter wraps (after 1.5 million revolutions at 1440 counts/rev).
        counts = [_wrap_i32(out[se.OUT_COUNT]), _wrap_i32(out[se.OUT_COUNT + 1])]
        for axis in range(2):
            if self.stuck[axis] is not None:
                counts[axis] = self.stuck[axis]
        self.counts = tuple(counts)
        self.watchdog.tick(self.t_us, self.current_ma, self.supply_mv)
        duty = self.duty_applied
        return p.Telemetry(self.t_us % p.T_US_MOD, counts[0], counts[1], self.current_ma[0],
                           self.current_ma[1], self.supply_mv, duty[0], duty[1],
                           self.watchdog.status, self.watchdog.last_cmd_seq, 0)

    def actuate(self):
        """
        Drive the current duties over the period and integrate; the clock advances.

        Returns
        -------
        solartrack_sim.link.protocol.SimTruth
            The period's truth: the state at its start and the torque applied over it.

        Raises
        ------
        solartrack_sim.errors.IntegrationError
            If the plant integration failed.

        """
        d0, d1 = self.watchdog.duty
        plant = self.plant
        current = self.watchdog.current_mode and self.watchdog.enabled
        if current != self.mode:
            self.mode = current
            plant.set_drive(*self.drives[current])
        if current:
            scale = self.joint_torque_per_amp * p.CURRENT_UNIT_A
        else:
            scale = self.stall_torque_nm / p.DUTY_FULL
        x = plant.x
        plant.apply(d0 * scale, d1 * scale)
        act = plant.act_out
        self.duty_applied = tuple(
            _clamp_i16(round(act[sa.OUT_V + axis] / self.supply_v * p.DUTY_FULL))
            for axis in range(2))
        truth = p.SimTruth(self.t_us % p.T_US_MOD, x[0], x[1], x[2], x[3],
                           act[sa.OUT_TAU], act[sa.OUT_TAU + 1])
        self.current_ma = tuple(_clamp_i16(round(1000.0 * act[sa.OUT_I + axis]))
                                for axis in range(2))
        if self.substeps == 1 or current:
            plant.advance()
        else:
            status = tick.advance_substeps_kernel(plant._plant_p, plant._chen_p, plant.use_chen,
                                                  plant.x, plant.plant_in, plant.chen,
                                                  plant.dt_s, self.substeps)
            if status != sp.STATUS_OK:
                sp.raise_for_status(status, f'period at {self.t_us} us')
                raise IntegrationError(f'plant status {status} at {self.t_us} us')
            plant.k += 1
        self.t_us += self.period_us
        return truth

    def set_stuck(self, axis, stuck):
        """Freeze (or release) an axis's encoder count at its present value."""
        self.stuck[axis] = self.counts[axis] if stuck else None


def _wrap_i32(value):
    if not math.isfinite(value):
        return 0
    return (int(value) + 0x80000000) % 0x100000000 - 0x80000000


def _clamp_i16(value):
    if not math.isfinite(value):
        return 0
    return max(-0x8000, min(0x7FFF, int(value)))
