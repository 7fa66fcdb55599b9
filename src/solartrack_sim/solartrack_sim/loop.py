"""
The plant node's tick, without ROS: the offline engine's plant side, one call at a time.

:class:`PlantLoop` holds the state of a simulated plant (mount, Chen and gust states, energy
integrals, the seeded random streams) and calls :mod:`solartrack_sim.tick`'s kernels, the
ones the offline engine's jitted loop calls, in the same order:

    measure() -> (the controller) -> apply(u) -> advance()

Random streams are drawn exactly as the engine draws them (``default_rng([seed, STREAM])``,
the warm-up on its own streams), in blocks; numpy's Generator yields the same sequence
whatever the block size, so tick k sees the engine's sample k.

Time is the tick index k; tick 0 is the window's start, k < 0 the warm-up (no energy is
integrated there, as the engine integrates no metrics). The node maps k to stamps.
"""

import math

import numpy as np
from solartrack_sim import actuator as sa
from solartrack_sim import cases, tick
from solartrack_sim import encoder as se
from solartrack_sim import plant as sp
from solartrack_sim import wind as sw
from solartrack_sim.errors import InputError, IntegrationError

#: Commands a plant accepts: two finite torques. Anything else is replaced by this safe
#: command (both bridges off) and reported.
SAFE_COMMAND_NM = (0.0, 0.0)

# Problems validate_command() reports.
WRONG_LENGTH = 'wrong_length_command'
NON_FINITE = 'non_finite_command'


def validate_command(values):
    """
    Return a command's two torques, or the safe command and the problem.

    Parameters
    ----------
    values : sequence of float
        The received array (``Float64MultiArray.data``).

    Returns
    -------
    tuple
        ``(u1, u2, problem)``: problem None, WRONG_LENGTH or NON_FINITE. [N m]

    """
    if len(values) != 2:
        return SAFE_COMMAND_NM[0], SAFE_COMMAND_NM[1], WRONG_LENGTH
    u1, u2 = values
    if not (math.isfinite(u1) and math.isfinite(u2)):
        return SAFE_COMMAND_NM[0], SAFE_COMMAND_NM[1], NON_FINITE
    return u1, u2, None


class _Stream:
    """Standard normal pairs from one seeded stream, drawn in blocks."""

    def __init__(self, seed, stream, block):
        self.rng = np.random.default_rng([seed, stream])
        self.block = block
        self.samples = np.zeros((0, 2))
        self.index = 0

    def draw(self):
        if self.index >= self.samples.shape[0]:
            self.samples = self.rng.standard_normal((self.block, 2))
            self.index = 0
        sample = self.samples[self.index]
        self.index += 1
        return sample


class PlantLoop:
    """
    A simulated plant stepped one tick at a time.

    Parameters
    ----------
    setup : solartrack_sim.cases.PlantSetup
        The case (:func:`solartrack_sim.cases.plant_setup`).
    q0_rad : sequence of float
        Initial joint angles; the mount starts at rest. [rad]
    dt_s : float
        Sample time. [s]
    seed : int
        Seed of the noise and gust streams.
    k_start : int
        First tick: ``-n`` for a warm-up of n ticks, else 0.
    block : int
        Random samples drawn at a time.

    """

    def __init__(self, setup, q0_rad, dt_s, seed=0, k_start=0, block=1000):
        q0 = np.asarray(q0_rad, dtype=float).reshape(-1)
        if q0.shape != (2,) or not np.all(np.isfinite(q0)):
            raise InputError(f'q0_rad={q0_rad!r} must be two finite angles')
        if not (math.isfinite(dt_s) and dt_s > 0.0):
            raise InputError(f'dt_s={dt_s!r} must be a positive number')
        self.setup = setup
        self.dt_s = float(dt_s)
        self.k = int(k_start)
        a = setup.arrays
        self._enc_p, self._act_p, self._plant_p = a['enc_p'], a['act_p'], a['plant_p']
        self._chen_p, self._wind_p = a['chen_p'], a['wind_p']
        self.use_chen, self.use_wind = setup.use_chen, setup.use_wind
        self.x = np.array([q0[0], q0[1], 0.0, 0.0])
        self.chen = (setup.chen_config.initial() if setup.use_chen
                     else np.zeros(3)).astype(float)
        self.wind = np.zeros(sw.N_STATE)
        self.enc_out = np.zeros(se.N_OUT)
        self.act_out = np.zeros(sa.N_OUT)
        self.wind_out = np.zeros(sw.N_OUT)
        self.eta = np.zeros(2)
        self.plant_in = np.zeros(tick.N_PLANT_IN)
        self.terms = np.zeros(tick.N_TERMS)
        self.energy = np.zeros(6)       # integrals of u^2, |u qdot|, P per axis since tick 0
        self._u = np.zeros(2)
        self._zero = np.zeros(2)
        self._noise = self._zero
        self._streams = {}
        self._seed = int(seed)
        self._block = int(block)
        self.faults = 0

    def set_drive(self, act_p, plant_p):
        """
        Change the drive from the next apply() on: actuator and matching plant parameters.

        A board switches between its voltage-mode driver and its current loop
        (solartrack_sim.link.board); the two need different plants (the back-EMF damping is in the
        plant only in voltage mode, solartrack_sim.actuator.with_back_emf).
        """
        self._act_p = act_p
        self._plant_p = plant_p

    def _stream(self, which):
        warm = self.k < 0
        key = (which, warm)
        stream = self._streams.get(key)
        if stream is None:
            number = {('enc', False): cases.STREAM_ENCODER, ('wind', False): cases.STREAM_WIND,
                      ('enc', True): cases.STREAM_ENCODER_WARMUP,
                      ('wind', True): cases.STREAM_WIND_WARMUP}[key]
            stream = self._streams[key] = _Stream(self._seed, number, self._block)
        return stream.draw()

    def measure(self):
        """
        Read the encoders at the current tick.

        Returns
        -------
        tuple
            ``(q1, q2, fault)``: the reading and tick.FAULT_ENCODER or 0. [rad]

        """
        noise = self._stream('enc') if self.setup.use_noise else self._zero
        fault = tick.sense_kernel(self._enc_p, self.x, noise, self.enc_out)
        self.faults |= fault
        return self.enc_out[se.OUT_Q], self.enc_out[se.OUT_Q + 1], fault

    def apply(self, u1, u2):
        """
        Apply a command over the current sample: actuator, disturbances, energy.

        Parameters
        ----------
        u1, u2 : float
            Commanded joint torques (held over the sample). [N m]

        Returns
        -------
        int
            tick.FAULT_ACTUATOR or 0.

        """
        u = self._u
        u[0] = u1
        u[1] = u2
        fault = tick.actuate_kernel(self._act_p, self._chen_p, self._wind_p, self.use_chen,
                                    self.use_wind, u, self.x, self.chen, self.wind,
                                    self.act_out, self.wind_out, self.eta, self.plant_in)
        tick.energy_terms_kernel(self.act_out, self.x, self.terms)
        if self.k >= 0:
            tick.energy_accumulate_kernel(self.energy, 0, self.dt_s, self.terms)
        self.faults |= fault
        return fault

    def advance(self):
        """
        Integrate over the sample with the applied inputs held; the tick index advances.

        Raises
        ------
        IntegrationError
            If the plant integration failed (the state is left as it was).

        """
        normals = self._stream('wind') if self.use_wind else self._zero
        status = tick.advance_kernel(self._plant_p, self._chen_p, self._wind_p, self.use_chen,
                                     self.use_wind, self.x, self.plant_in, self.chen,
                                     self.wind, normals, self.dt_s)
        if status != sp.STATUS_OK:
            self.faults |= tick.FAULT_PLANT
            sp.raise_for_status(status, f'tick {self.k}')
            raise IntegrationError(f'plant status {status} at tick {self.k}')
        self.k += 1

    @property
    def tau_applied(self):
        """Return the applied joint torque at the sampled speed (two floats). [N m]."""
        return self.act_out[sa.OUT_TAU], self.act_out[sa.OUT_TAU + 1]

    @property
    def tau_drive(self):
        """Return the torque fed to the plant over the sample (two floats). [N m]."""
        return self.act_out[sa.OUT_TAU_DRIVE], self.act_out[sa.OUT_TAU_DRIVE + 1]
