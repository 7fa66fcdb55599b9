"""
Incremental quadrature encoders: true joint angle to the quantised angle the controller sees.

Section 4.3: "incremental encoders with 1440 pulses per revolution ... decoded by means of two
digital inputs implementing a gray code reading routine". The default (docs/sim.md gives the
reasons) is an encoder on the joint (output) shaft with 1440 counts per revolution after
decoding, i.e. 360 lines decoded x4 (every transition of the 2-bit Gray code A/B), one count
0.25 deg:

- the reported tracking errors, bounded by about 0.5 deg, are two counts at this resolution;
  behind the 1:139 gear a count would be 0.0018 deg at the joint;
- a Gray-code routine polled at the 1 ms control sample follows at most one transition per
  poll, 1000 counts/s: 4.4 rad/s at the joint shaft, but only 0.031 rad/s of joint motion for
  a motor-shaft encoder, too slow for any slewing move.

An incremental counter is a function of position: the count is floor((q - offset) / quantum),
with count edges at offset + k quantum. The reading is ``offset + count * quantum`` (error in
(-quantum, 0]) or, with ``centre_counts``, half a count more (error in (-quantum/2,
quantum/2]). Optional Gaussian noise (``noise_std_rad``, at the encoder's own shaft) is added
before quantisation (vibration and edge jitter: the count toggles only near an edge) or, with
``noise_stage='post'``, to the reading. The engine owns the random stream and passes standard
normal samples in, so the kernel is deterministic.

Reference: S. I. Palomino-Resendiz et al., Mathematics 9 (2021) 2871, Section 4.3,
doi:10.3390/math9222871.
"""

import dataclasses
import math
from typing import NamedTuple

import numpy as np
from solartrack_core import jit
from solartrack_sim import _validate
from solartrack_sim.errors import InputError
from solartrack_sim.motor import GEAR_RATIO

# Parameter layout (float64[N_PARAMS]).
E_QUANTUM = 0        # joint angle per count, 0 for an ideal (unquantised) sensor [rad]
E_OFFSET1 = 1        # position of a count edge, azimuth [rad]
E_OFFSET2 = 2        # position of a count edge, elevation [rad]
E_CENTRE = 3         # 1: report the centre of the count interval
E_NOISE = 4          # noise standard deviation at the joint [rad]
E_STAGE = 5          # 0: noise before quantisation, 1: after
N_PARAMS = 6

# Output layout (float64[N_OUT]).
OUT_Q = 0            # 2: measured angles [rad]
OUT_COUNT = 2        # 2: counter values (0 for an ideal sensor) [-]
OUT_FAULT = 4        # 2: 1 where the true angle or the noise sample was non-finite
N_OUT = 6

_PLACEMENTS = ('joint', 'motor')
_STAGES = ('pre', 'post')


@dataclasses.dataclass(frozen=True)
class EncoderConfig:
    """
    Incremental encoder on each axis (both axes alike except for the offsets).

    Attributes
    ----------
    lines_per_rev : int
        Optical lines (pulses per channel) per revolution of the encoder's shaft.
    decoding : {1, 2, 4}
        Counts per line: x1, x2, or x4 (every Gray-code transition).
    placement : {'joint', 'motor'}
        Shaft carrying the encoder; on the motor shaft one joint revolution is
        ``gear_ratio`` encoder revolutions.
    gear_ratio : float
        Motor / joint speed ratio, used for ``placement='motor'``.
    offset_rad : float or (float, float)
        Joint angle of a count edge per axis (the count's zero relative to the joint's).
        [rad]
    centre_counts : bool
        Report the centre of the count interval instead of its lower edge.
    noise_std_rad : float
        Standard deviation of Gaussian angle noise at the encoder's shaft. [rad]
    noise_stage : {'pre', 'post'}
        Add the noise before quantisation (physical) or to the quantised reading.
    quantise : bool
        ``False`` gives an ideal sensor (noise still applies).

    """

    lines_per_rev: int = 360
    decoding: int = 4
    placement: str = 'joint'
    gear_ratio: float = GEAR_RATIO
    offset_rad: tuple = (0.0, 0.0)
    centre_counts: bool = False
    noise_std_rad: float = 0.0
    noise_stage: str = 'pre'
    quantise: bool = True

    def __post_init__(self):
        _validate.integer('lines_per_rev', self.lines_per_rev)
        _validate.integer('decoding', self.decoding, allowed=(1, 2, 4))
        _validate.choice('placement', self.placement, _PLACEMENTS)
        object.__setattr__(self, 'gear_ratio', _validate.positive('gear_ratio', self.gear_ratio))
        object.__setattr__(self, 'offset_rad', _validate.pair(
            'offset_rad', self.offset_rad, _validate.real))
        for name in ('centre_counts', 'quantise'):
            if not isinstance(getattr(self, name), bool):
                _validate.fail(name, getattr(self, name), 'must be a bool')
        object.__setattr__(self, 'noise_std_rad', _validate.non_negative(
            'noise_std_rad', self.noise_std_rad))
        _validate.choice('noise_stage', self.noise_stage, _STAGES)

    @classmethod
    def test_bed(cls, noise_std_rad=0.0):
        """
        Return the test bed's encoders: joint shaft, 360 lines x4 = 1440 counts/rev.

        Parameters
        ----------
        noise_std_rad : float
            Optional noise at the encoder shaft. [rad]

        Returns
        -------
        EncoderConfig
            The configuration.

        """
        return cls(noise_std_rad=noise_std_rad)

    @classmethod
    def ideal(cls):
        """
        Return an ideal sensor (the paper's simulation measures q exactly).

        Returns
        -------
        EncoderConfig
            The configuration.

        """
        return cls(quantise=False)

    @property
    def counts_per_rev(self):
        """Return the counts per revolution of the encoder's own shaft."""
        return self.lines_per_rev * self.decoding

    @property
    def shaft_ratio(self):
        """Return the encoder shaft revolutions per joint revolution."""
        return self.gear_ratio if self.placement == 'motor' else 1.0

    @property
    def quantum_rad(self):
        """Joint angle of one count (0 for an ideal sensor). [rad]."""
        if not self.quantise:
            return 0.0
        return 2.0 * math.pi / (self.counts_per_rev * self.shaft_ratio)

    def params(self):
        """
        Pack the configuration into the kernel's parameter array.

        Returns
        -------
        numpy.ndarray
            float64[N_PARAMS], layout ``E_*``.

        """
        p = np.zeros(N_PARAMS)
        p[E_QUANTUM] = self.quantum_rad
        p[E_OFFSET1], p[E_OFFSET2] = self.offset_rad
        p[E_CENTRE] = 1.0 if self.centre_counts else 0.0
        p[E_NOISE] = self.noise_std_rad / self.shaft_ratio
        p[E_STAGE] = 1.0 if self.noise_stage == 'post' else 0.0
        return p


@jit.njit(cache=True, error_model='numpy')
def encoder_kernel(params, q_true_rad, noise_std_normal, out):
    """
    Measure both joint angles.

    A non-finite true angle or noise sample gives a NaN reading and ``OUT_FAULT`` = 1 for
    that axis (the controllers turn a non-finite measurement into their safe command).

    Parameters
    ----------
    params : numpy.ndarray
        float64[N_PARAMS] from :meth:`EncoderConfig.params`.
    q_true_rad : numpy.ndarray
        float64[2] true joint angles. [rad]
    noise_std_normal : numpy.ndarray
        float64[2] standard normal samples (ignored without noise). [-]
    out : numpy.ndarray
        float64[N_OUT] receiving the outputs (layout ``OUT_*``).

    Returns
    -------
    int
        Number of axes in fault.

    """
    quantum = params[E_QUANTUM]
    sigma = params[E_NOISE]
    post = params[E_STAGE] != 0.0
    faults = 0
    for k in range(2):
        q = q_true_rad[k]
        n = noise_std_normal[k] if sigma > 0.0 else 0.0
        if not (math.isfinite(q) and math.isfinite(n)):
            faults += 1
            out[OUT_Q + k] = math.nan
            out[OUT_COUNT + k] = 0.0
            out[OUT_FAULT + k] = 1.0
            continue
        noise = sigma * n
        if not post:
            q += noise
        if quantum > 0.0:
            offset = params[E_OFFSET1 + k]
            count = math.floor((q - offset) / quantum)
            reading = offset + count * quantum
            if params[E_CENTRE] != 0.0:
                reading += 0.5 * quantum
        else:
            count = 0.0
            reading = q
        if post:
            reading += noise
        out[OUT_Q + k] = reading
        out[OUT_COUNT + k] = count
        out[OUT_FAULT + k] = 0.0
    return faults


class EncoderOutput(NamedTuple):
    """Decoded outputs of :func:`measure`, each float64[2] (azimuth, elevation)."""

    q_rad: np.ndarray       # measured angles [rad]
    count: np.ndarray       # counter values [-]
    fault: np.ndarray       # 1 where the input was non-finite [-]


def measure(config, q_true_rad, noise_std_normal=(0.0, 0.0)):
    """
    Measure both joint angles (wrapper of :func:`encoder_kernel`).

    Parameters
    ----------
    config : EncoderConfig
        Encoder configuration.
    q_true_rad : array_like
        Two true joint angles. [rad]
    noise_std_normal : array_like
        Two standard normal samples. [-]

    Returns
    -------
    EncoderOutput
        The outputs; non-finite inputs are reported in ``fault`` with a NaN reading.

    Raises
    ------
    InputError
        If the arrays do not hold two values each.

    """
    q = np.array(q_true_rad, dtype=np.float64).ravel()
    n = np.array(noise_std_normal, dtype=np.float64).ravel()
    if q.shape != (2,) or n.shape != (2,):
        message = (f'q_true_rad and noise_std_normal need two values each, got {q.shape}, '
                   f'{n.shape}')
        raise InputError(message)
    out = np.empty(N_OUT)
    encoder_kernel(config.params(), q, n, out)
    return EncoderOutput(out[0:2].copy(), out[2:4].copy(), out[4:6].copy())
