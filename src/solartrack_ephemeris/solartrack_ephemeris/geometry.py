"""
Convert sun direction vectors to azimuth and elevation, with exact time derivatives.

The local frame is east-north-up (ENU). Azimuth is measured clockwise from geographic north
(towards east), elevation upwards from the horizontal plane; both in radians. These are the
mount's joint conventions (docs/design.md, "Frames and joints").

The derivatives are the exact chain rule of ``azimuth = atan2(E, N)`` and
``elevation = atan2(U, hypot(E, N))``, so they hold for vectors that are not exactly unit
length (an interpolated vector) as well. They are singular where the vector is vertical (the
zenith keyhole): there the horizontal norm is zero and the azimuth is undefined, and the
functions return non-finite values that the reference builder treats as keyhole samples.
"""

import math
from typing import NamedTuple

import numpy as np
from solartrack_core import jit


class Horizontal(NamedTuple):
    """
    Azimuth and elevation with their first and second time derivatives.

    Attributes
    ----------
    azimuth_rad : numpy.ndarray
        Azimuth, clockwise from north, in [0, 2 pi). [rad]
    elevation_rad : numpy.ndarray
        Elevation above the horizontal plane. [rad]
    azimuth_rate_rad_s : numpy.ndarray
        First time derivative of the azimuth. [rad/s]
    elevation_rate_rad_s : numpy.ndarray
        First time derivative of the elevation. [rad/s]
    azimuth_accel_rad_s2 : numpy.ndarray
        Second time derivative of the azimuth. [rad/s^2]
    elevation_accel_rad_s2 : numpy.ndarray
        Second time derivative of the elevation. [rad/s^2]

    """

    azimuth_rad: np.ndarray
    elevation_rad: np.ndarray
    azimuth_rate_rad_s: np.ndarray
    elevation_rate_rad_s: np.ndarray
    azimuth_accel_rad_s2: np.ndarray
    elevation_accel_rad_s2: np.ndarray


def horizontal_from_enu(vec, vec_rate, vec_accel):
    """
    Compute azimuth and elevation and their time derivatives from an ENU vector.

    Parameters
    ----------
    vec : array_like, shape (..., 3)
        Direction (east, north, up); any positive length. [1]
    vec_rate : array_like, shape (..., 3)
        Its first time derivative. [1/s]
    vec_accel : array_like, shape (..., 3)
        Its second time derivative. [1/s^2]

    Returns
    -------
    Horizontal
        Azimuth in [0, 2 pi) and elevation, with first and second derivatives. Where the
        vector is vertical the azimuth and its derivatives are NaN.

    """
    vec = np.asarray(vec, dtype=float)
    vec_rate = np.asarray(vec_rate, dtype=float)
    vec_accel = np.asarray(vec_accel, dtype=float)
    e, n, u = vec[..., 0], vec[..., 1], vec[..., 2]
    ed, nd, ud = vec_rate[..., 0], vec_rate[..., 1], vec_rate[..., 2]
    edd, ndd, udd = vec_accel[..., 0], vec_accel[..., 1], vec_accel[..., 2]

    h2 = e * e + n * n
    with np.errstate(divide='ignore', invalid='ignore'):
        h = np.sqrt(h2)
        r2 = h2 + u * u
        azimuth = np.where(h2 > 0.0, np.mod(np.arctan2(e, n), 2.0 * np.pi), np.nan)
        elevation = np.arctan2(u, h)
        # d/dt atan2(E, N) = (N E' - E N') / h^2, differentiated once more.
        cross = n * ed - e * nd
        radial = e * ed + n * nd
        az_rate = cross / h2
        az_accel = (n * edd - e * ndd) / h2 - 2.0 * cross * radial / (h2 * h2)
        # d/dt atan2(U, h) = (h U' - U h') / r^2 with h' = (E E' + N N') / h.
        hd = radial / h
        hdd = (ed * ed + nd * nd + e * edd + n * ndd) / h - radial * radial / (h2 * h)
        num = h * ud - u * hd
        rrd = radial + u * ud
        el_rate = num / r2
        el_accel = (h * udd - u * hdd) / r2 - num * 2.0 * rrd / (r2 * r2)
    return Horizontal(azimuth, elevation, az_rate, el_rate, az_accel, el_accel)


def enu_from_horizontal(azimuth_rad, elevation_rad):
    """
    Return the unit ENU vector of a direction given by azimuth and elevation.

    Parameters
    ----------
    azimuth_rad : array_like
        Azimuth, clockwise from north. [rad]
    elevation_rad : array_like
        Elevation above the horizontal plane. [rad]

    Returns
    -------
    numpy.ndarray, shape (..., 3)
        (east, north, up). [1]

    """
    az = np.asarray(azimuth_rad, dtype=float)
    el = np.asarray(elevation_rad, dtype=float)
    cos_el = np.cos(el)
    return np.stack([cos_el * np.sin(az), cos_el * np.cos(az), np.sin(el)], axis=-1)


@jit.njit(cache=True, error_model='numpy')
def pointing_error_kernel(az1_rad, el1_rad, az2_rad, el2_rad):
    """
    Return the great-circle angle between two directions (scalar, jitted).

    Uses the atan2 form of the Vincenty great-circle formula (elevation as latitude, azimuth
    as longitude), which keeps full precision for angles near 0 and near pi, unlike
    ``arccos`` of a dot product.

    Parameters
    ----------
    az1_rad, el1_rad : float
        Azimuth and elevation of the first direction. [rad]
    az2_rad, el2_rad : float
        Azimuth and elevation of the second direction. [rad]

    Returns
    -------
    float
        The angle between the directions in [0, pi]; NaN if any input is NaN. [rad]

    """
    dlon = az2_rad - az1_rad
    s1 = math.sin(el1_rad)
    c1 = math.cos(el1_rad)
    s2 = math.sin(el2_rad)
    c2 = math.cos(el2_rad)
    sd = math.sin(dlon)
    cd = math.cos(dlon)
    a = c2 * sd
    b = c1 * s2 - s1 * c2 * cd
    return math.atan2(math.sqrt(a * a + b * b), s1 * s2 + c1 * c2 * cd)


@jit.vectorize(['float64(float64, float64, float64, float64)'], cache=True)
def _pointing_error_ufunc(az1_rad, el1_rad, az2_rad, el2_rad):
    return pointing_error_kernel(az1_rad, el1_rad, az2_rad, el2_rad)


def pointing_error_rad(az1_rad, el1_rad, az2_rad, el2_rad):
    """
    Return the great-circle angle between two directions given in azimuth and elevation.

    Vectorised (numpy broadcasting) wrapper of :func:`pointing_error_kernel`, the one
    implementation of the formula.

    Parameters
    ----------
    az1_rad, el1_rad : array_like
        Azimuth and elevation of the first direction(s). [rad]
    az2_rad, el2_rad : array_like
        Azimuth and elevation of the second direction(s). [rad]

    Returns
    -------
    float or numpy.ndarray
        The angle in [0, pi], NaN where any input is NaN. [rad]

    """
    result = _pointing_error_ufunc(np.asarray(az1_rad, dtype=float),
                                   np.asarray(el1_rad, dtype=float),
                                   np.asarray(az2_rad, dtype=float),
                                   np.asarray(el2_rad, dtype=float))
    return float(result) if np.ndim(result) == 0 else result
