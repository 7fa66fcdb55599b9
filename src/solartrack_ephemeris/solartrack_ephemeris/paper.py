"""
Build the paper's reference scenario: Section 4.1 of Palomino-Resendiz et al. (2021).

Site latitude 19.12 deg, longitude -99.12 deg (the text labels them the other way round; see
docs/ephemeris.md), day number n = 93, taken in 2021 (the paper's year: 2021-04-03, a Saturday,
when Mexico City kept CST, UTC-6, daylight saving time starting on 2021-04-04), and the time t
from 8 to 20 h of local apparent solar time. The sun sets near 18:07 solar time, so the last
two hours of the paper's window are below the horizon (q2* reaches -26.3 deg at 20:00): the
paper's scenario needs ``night='follow'``.
"""

import math

import numpy as np
from solartrack_ephemeris import cooper
from solartrack_ephemeris.errors import InputError
from solartrack_ephemeris.table import build_reference_table, ReferenceConfig

#: The paper's site latitude, 19.12 deg. [rad]
PAPER_LATITUDE_RAD = math.radians(19.12)
#: The paper's site longitude, -99.12 deg (east positive). [rad]
PAPER_LONGITUDE_RAD = math.radians(-99.12)
#: The paper's day number n.
PAPER_DAY_NUMBER = 93
#: The local date of day 93 in the paper's year.
PAPER_DATE = (2021, 4, 3)
#: Mexico City's civil time offset on that date (CST). [h]
PAPER_UTC_OFFSET_H = -6.0
#: The paper's window of local solar time. [h]
PAPER_START_H = 8.0
PAPER_END_H = 20.0


def paper_start_ns(solar_time_h=PAPER_START_H):
    """
    Return the UTC instant of a local apparent solar time on the paper's day at its site.

    Parameters
    ----------
    solar_time_h : float, optional
        Local apparent solar time on 2021-04-03 at longitude -99.12 deg, in [0, 24). [h]

    Returns
    -------
    int
        Nanoseconds since the Unix epoch (UTC) (08:00 solar time is 14:40:17.8 UTC). [ns]

    """
    if not (math.isfinite(solar_time_h) and 0.0 <= solar_time_h < 24.0):
        raise InputError(f'solar_time_h must be in [0, 24), got {solar_time_h!r}')
    t = cooper.utc_of_solar_time(*PAPER_DATE, solar_time_h, PAPER_LONGITUDE_RAD)
    return int(round(t * 1e9))


def paper_config(algorithm='cooper', night='follow', **overrides):
    """
    Return the reference configuration of the paper's scenario.

    Parameters
    ----------
    algorithm : str, optional
        ``'cooper'``: the paper's formulas (``cooper_time='paper'``, geometric elevation, no
        refraction); ``'spa'``: NREL SPA for the same site (apparent elevation, standard
        atmosphere 1013.25 hPa and 12 deg C, sea level: the paper gives no altitude).
    night : str, optional
        ``'follow'`` (the paper) or ``'stow'``.
    **overrides
        Other :class:`ReferenceConfig` fields.

    Returns
    -------
    ReferenceConfig
        The configuration.

    """
    fields = {'latitude_rad': PAPER_LATITUDE_RAD, 'longitude_rad': PAPER_LONGITUDE_RAD,
              'algorithm': algorithm, 'night': night}
    if algorithm == 'cooper':
        fields.update(cooper_time='paper', refraction=False)
    fields.update(overrides)
    return ReferenceConfig(**fields)


def paper_reference_table(algorithm='cooper', night='follow', start_h=PAPER_START_H,
                          end_h=PAPER_END_H, **overrides):
    """
    Build the reference table of the paper's scenario.

    Parameters
    ----------
    algorithm : str, optional
        ``'cooper'`` (the paper's formulas) or ``'spa'``; see :func:`paper_config`.
    night : str, optional
        ``'follow'`` (the paper: the formula below the horizon) or ``'stow'``.
    start_h : float, optional
        Start, local apparent solar time on 2021-04-03. [h]
    end_h : float, optional
        End, local apparent solar time (may exceed 24 for a longer window). [h]
    **overrides
        Other :class:`ReferenceConfig` fields (``grid_step_s``, limits, stow pose...).

    Returns
    -------
    ReferenceTable
        The table; its ``t0_ns`` is the UTC instant of ``start_h``.

    """
    if not (math.isfinite(end_h) and end_h > start_h):
        raise InputError(f'end_h must be finite and after start_h={start_h!r}, got {end_h!r}')
    config = paper_config(algorithm, night, **overrides)
    return build_reference_table(config, paper_start_ns(start_h), (end_h - start_h) * 3600.0)


def paper_table_end_h(start_h, end_h):
    """
    Return the end of the table a run of the paper's scenario builds for its window.

    The table needs a few grid steps (at least two minutes); a longer table than the window
    costs nothing. The offline engine and the sun reference node both use this, so they
    build the same table.

    Parameters
    ----------
    start_h, end_h : float
        The run's window, local apparent solar time. [h]

    Returns
    -------
    float
        End of the table. [h]

    """
    return max(end_h, start_h + 120.0 / 3600.0)


def paper_solar_time_h(table, t_s):
    """
    Return the paper's time t (local apparent solar time) of table times.

    Parameters
    ----------
    table : ReferenceTable
        A table built by :func:`paper_reference_table`.
    t_s : array_like
        Seconds since the table's start. [s]

    Returns
    -------
    numpy.ndarray
        Solar time t = t(start) + t_s / 3600 (not folded into [0, 24)). [h]

    """
    start_h = float(cooper.solar_time_h(table.t0_ns * 1e-9, PAPER_LONGITUDE_RAD))
    return start_h + np.asarray(t_s, dtype=float) / 3600.0
