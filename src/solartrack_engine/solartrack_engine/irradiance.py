"""
Clear-sky direct normal irradiance of a run's window, for the collector-loss metric.

pvlib's Ineichen-Perez clear-sky model (P. Ineichen and R. Perez, "A new airmass independent
formulation for the Linke turbidity coefficient", Solar Energy 73 (2002) 151-157,
doi:10.1016/S0038-092X(02)00045-2) with the Linke turbidity of pvlib's monthly climatology at
the site, and pvlib's solar position (NREL SPA). The table is sampled every ``step_s`` and
interpolated linearly at each 1 ms tick by solartrack_engine.metrics.dni_at_kernel: DNI changes
by well under 1 % per minute while the sun is more than a few degrees up.
"""

import math
import warnings

import numpy as np

#: Spacing of the DNI table. [s]
DNI_STEP_S = 60.0


def clear_sky_dni(latitude_rad, longitude_rad, t_ns, altitude_m=0.0):
    """
    Return pvlib's Ineichen clear-sky DNI at UTC instants.

    Parameters
    ----------
    latitude_rad, longitude_rad : float
        Site, north and east positive. [rad]
    t_ns : array_like
        Instants, nanoseconds since the Unix epoch (UTC). [ns]
    altitude_m : float
        Site height above sea level. [m]

    Returns
    -------
    numpy.ndarray
        DNI, 0 with the sun below the horizon. [W/m^2]

    """
    import pandas as pd
    import pvlib

    times = pd.DatetimeIndex(np.asarray(t_ns, dtype=np.int64).astype('datetime64[ns]'),
                             tz='UTC')
    site = pvlib.location.Location(math.degrees(latitude_rad), math.degrees(longitude_rad),
                                   altitude=altitude_m)
    with warnings.catch_warnings():
        # pvlib 0.16 reads DatetimeIndex.dayofyear, which pandas 3 deprecates.
        warnings.simplefilter('ignore', FutureWarning)
        warnings.simplefilter('ignore', DeprecationWarning)
        dni = site.get_clearsky(times, model='ineichen')['dni'].to_numpy(dtype=np.float64)
    return np.nan_to_num(dni, nan=0.0)


def clear_sky_dni_table(latitude_rad, longitude_rad, t0_ns, duration_s, altitude_m=0.0,
                        step_s=DNI_STEP_S):
    """
    Sample the clear-sky DNI over a window for the engine's loop.

    Parameters
    ----------
    latitude_rad, longitude_rad : float
        Site, north and east positive. [rad]
    t0_ns : int
        Start of the window (UTC). [ns]
    duration_s : float
        Length of the window; the table covers it. [s]
    altitude_m : float
        Site height above sea level. [m]
    step_s : float
        Spacing of the samples. [s]

    Returns
    -------
    numpy.ndarray
        ``[step_s, v_0, v_1, ...]``, v_i the DNI at ``t0 + i step_s``. [s, W/m^2]

    """
    n = int(math.ceil(max(duration_s, 0.0) / step_s)) + 2
    t_ns = int(t0_ns) + np.round(np.arange(n) * step_s * 1e9).astype(np.int64)
    values = clear_sky_dni(latitude_rad, longitude_rad, t_ns, altitude_m)
    return np.concatenate(([float(step_s)], values))
