"""
The simulated cases: which plant, actuator, encoder and disturbances make up each one.

Both the offline engine and the plant node build their plant from here, so a case means the
same thing in ``solartrack simulate`` and in the live graph.

- ``'undisturbed'``: Section 4.2, first test: Eq. (38) with no external disturbance;
- ``'disturbed'``: Section 4.2, second test: 0.01 x the first state of a Chen system at the
  plant's disturbance level;
- ``'test_bed'``: our model of the Section 4.3 hardware: payload, friction, rotor inertia,
  voltage-mode drive and wind (docs/sim.md).

Sensors: ``'encoder'`` (1440 counts/rev on the joint shaft, docs/sim.md section 6) or
``'ideal'``, each with optional Gaussian angle noise.
"""

import dataclasses
import math
from typing import NamedTuple, Optional

import numpy as np
from solartrack_sim import actuator as sa
from solartrack_sim.actuator import ActuatorConfig
from solartrack_sim.chen import ChenConfig
from solartrack_sim.encoder import EncoderConfig
from solartrack_sim.errors import ConfigError
from solartrack_sim.plant import PlantConfig
from solartrack_sim.wind import WindConfig

CASES = ('undisturbed', 'disturbed', 'test_bed')
SENSORS = ('encoder', 'ideal')


class PlantSetup(NamedTuple):
    """The configured plant side of a run, with its kernels' parameter arrays packed once."""

    case: str
    sensor: str
    plant_config: PlantConfig
    actuator_config: ActuatorConfig
    encoder_config: EncoderConfig
    chen_config: Optional[ChenConfig]
    wind_config: Optional[WindConfig]
    arrays: dict           # plant_p (with back-EMF), act_p, enc_p, chen_p, wind_p

    @property
    def use_chen(self):
        """Return whether the Chen load acts."""
        return self.chen_config is not None

    @property
    def use_wind(self):
        """Return whether the wind acts."""
        return self.wind_config is not None

    def known_model(self, drive=None):
        """
        Return what a tracker builder knows of this mount beyond Table 1, as model fields.

        The reflected rotor inertia of each axis (the motor's datasheet and the gear ratio) and
        its linear damping: the gearbox's viscous friction plus, in voltage mode, the back-EMF
        damping N^2 eta Kt Ke / R. The controllers' nominal model takes these as
        ``rotor_inertia_kg_m2`` and ``damping_nm_s_rad`` (the service preset,
        docs/control.md); the payload, the Coulomb friction and the wind stay unknown.

        Parameters
        ----------
        drive : {None, 'torque', 'voltage'}
            The drive behind the controller: None, the setup's own; ``'torque'``, a current
            loop (a board's default drive: no back-EMF damping); ``'voltage'``, the test bed's
            voltage-mode driver (a board's PWM duty drive: back-EMF damping).

        Returns
        -------
        dict
            ``{'rotor_inertia_kg_m2': (az, el), 'damping_nm_s_rad': (az, el)}``.

        """
        if drive not in (None, 'torque', 'voltage'):
            raise ConfigError(f'drive={drive!r} must be None, torque or voltage')
        actuator = {None: self.actuator_config, 'torque': ActuatorConfig.paper(),
                    'voltage': ActuatorConfig.test_bed()}[drive]
        driven = sa.with_back_emf(self.plant_config, actuator)
        return {'rotor_inertia_kg_m2': tuple(float(v) for v in
                                             self.plant_config.rotor_inertia_kg_m2),
                'damping_nm_s_rad': tuple(float(v) for v in driven.viscous_nm_s_rad)}

    @property
    def use_noise(self):
        """Return whether the encoders add Gaussian noise (a random stream is drawn)."""
        return self.encoder_config.noise_std_rad > 0.0


DRIVES = ('case', 'voltage')


#: The tracker's mechanical end stops in every case (PlantConfig.end_stops_rad, inelastic):
#: azimuth a quarter turn beyond the supervisor's cable wrap [0, 2 pi]; elevation from
#: straight down (the arm resting against the base) to 151 deg, folded past the zenith, so
#: that the recovery study's starts (up to 1 rad above the 12:00 reference, 133 deg) are
#: inside. No run of the paper's scenarios reaches them: inside, the plant is Eq. (38) bit
#: for bit (docs/sim.md, "End stops"). [rad]
END_STOPS_RAD = ((-0.5 * math.pi, 2.5 * math.pi), (-0.5 * math.pi, math.pi - 0.5))


def plant_setup(case='undisturbed', sensor='encoder', noise_std_rad=0.0, drive='case'):
    """
    Configure the plant side of a case.

    Parameters
    ----------
    case : str
        One of :data:`CASES`.
    sensor : str
        One of :data:`SENSORS`.
    noise_std_rad : float
        Standard deviation of additive Gaussian angle noise before quantisation. [rad]
    drive : {'case', 'voltage'}
        ``'case'``: the case's drive (torque for the paper's cases, voltage for test_bed);
        ``'voltage'``: the test bed's voltage-mode driver whatever the case (what a board
        behind the serial link drives: the PWM duty sets the voltage, docs/hardware.md).

    Returns
    -------
    PlantSetup
        Configurations and packed parameter arrays.

    Raises
    ------
    ConfigError
        If a name is unknown or the noise is negative or not finite (naming the field).

    """
    if case not in CASES:
        raise ConfigError(f'case={case!r} must be one of {list(CASES)}')
    if sensor not in SENSORS:
        raise ConfigError(f'sensor={sensor!r} must be one of {list(SENSORS)}')
    if drive not in DRIVES:
        raise ConfigError(f'drive={drive!r} must be one of {list(DRIVES)}')
    if isinstance(noise_std_rad, bool) or not isinstance(noise_std_rad, (int, float)) \
            or not math.isfinite(noise_std_rad) or noise_std_rad < 0.0:
        raise ConfigError(f'noise_std_rad={noise_std_rad!r} must be a finite number >= 0')
    if case == 'test_bed':
        plant_config = PlantConfig.test_bed()
        actuator_config = ActuatorConfig.test_bed()
        wind_config = WindConfig.test_bed()
        chen_config = None
    else:
        plant_config = PlantConfig.paper()
        actuator_config = ActuatorConfig.paper()
        wind_config = None
        chen_config = ChenConfig.paper() if case == 'disturbed' else None
    plant_config = dataclasses.replace(plant_config, end_stops_rad=END_STOPS_RAD)
    if drive == 'voltage':
        actuator_config = ActuatorConfig.test_bed()
    if sensor == 'encoder':
        encoder_config = EncoderConfig.test_bed(noise_std_rad=float(noise_std_rad))
    else:
        encoder_config = dataclasses.replace(EncoderConfig.ideal(),
                                             noise_std_rad=float(noise_std_rad))
    arrays = {
        'plant_p': sa.with_back_emf(plant_config, actuator_config).params(),
        'act_p': actuator_config.params(),
        'enc_p': encoder_config.params(),
        'chen_p': (chen_config or ChenConfig.paper()).params(),
        'wind_p': (wind_config or WindConfig.calm()).params(),
    }
    for array in arrays.values():
        array.setflags(write=False)
    return PlantSetup(case, sensor, plant_config, actuator_config, encoder_config, chen_config,
                      wind_config, arrays)


#: Random streams of a run, as ``numpy.random.default_rng([seed, STREAM])``: the window's
#: encoder noise and gusts, and the warm-up's own (so a warm-up leaves the window's unchanged).
STREAM_ENCODER = 1
STREAM_WIND = 2
STREAM_ENCODER_WARMUP = 3
STREAM_WIND_WARMUP = 4


def first_noise(seed, warmup):
    """
    Return the encoder noise sample of a run's first tick (bumpless controller start).

    Parameters
    ----------
    seed : int
        The run's seed.
    warmup : bool
        Whether the run starts with a warm-up (the warm-up stream draws first).

    Returns
    -------
    numpy.ndarray
        float64[2] standard normal samples.

    """
    stream = STREAM_ENCODER_WARMUP if warmup else STREAM_ENCODER
    return np.random.default_rng([seed, stream]).standard_normal((1, 2))[0]
