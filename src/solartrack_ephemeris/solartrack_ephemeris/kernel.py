"""
Evaluate a reference table inside jitted loops: the per-tick part of the sun reference.

The kernels read one row of the table's coefficients, evaluate the quintic pieces with
Horner's rule and write fixed-layout outputs (solartrack_ephemeris.layout). They allocate
nothing and read no clock: the offline engine, the lockstep simulation and the node call the
same code. Measured cost: see docs/ephemeris.md (tens of nanoseconds inside a jitted loop).

Outside the table's window [0, n h] the kernels hold the position at the nearest end with zero
rate and acceleration and return STATUS_CLAMPED; a NaN time writes NaN everywhere and returns
STATUS_NAN. Nothing is extrapolated.
"""

import math

import numpy as np
from solartrack_core import jit
from solartrack_ephemeris import layout as lo

_TWO_PI = 2.0 * math.pi


@jit.njit(cache=True, error_model='numpy')
def _locate(params, t_s):
    n = int(params[lo.P_N_SEGMENTS])
    x = t_s * params[lo.P_INV_STEP]
    if x < 0.0:
        return 0, 0.0, lo.STATUS_CLAMPED
    if x > n:
        return n - 1, 1.0, lo.STATUS_CLAMPED
    i = int(x)
    if i >= n:
        i = n - 1
    return i, x - i, lo.STATUS_OK


@jit.njit(cache=True, error_model='numpy')
def _value(coeffs, i, base, u):
    return (coeffs[i, base] + u * (coeffs[i, base + 1] + u * (coeffs[i, base + 2] + u * (
        coeffs[i, base + 3] + u * (coeffs[i, base + 4] + u * coeffs[i, base + 5])))))


@jit.njit(cache=True, error_model='numpy')
def _sun_up(params, coeffs, i, u):
    up = _value(coeffs, i, lo.C_SUN_U, u)
    sin_h = params[lo.P_SIN_HORIZON]
    if sin_h == 0.0:
        return up > 0.0
    east = _value(coeffs, i, lo.C_SUN_E, u)
    north = _value(coeffs, i, lo.C_SUN_N, u)
    # elevation > horizon  <=>  up cos(h) - |horizontal| sin(h) > 0 (any vector length).
    return up * params[lo.P_COS_HORIZON] - math.sqrt(east * east + north * north) * sin_h > 0.0


@jit.njit(cache=True, error_model='numpy')
def reference_eval_kernel(params, coeffs, t_s, out):
    """
    Write the joint reference of a table at a time since its start.

    Parameters
    ----------
    params : numpy.ndarray
        The table's ``params`` (layout ``P_*``). [mixed]
    coeffs : numpy.ndarray
        The table's ``coeffs`` (layout ``C_*``). [mixed]
    t_s : float
        Time since the table's start ``t0_ns``. [s]
    out : numpy.ndarray
        At least 8 float64: ``[q1*, q2*, qd1*, qd2*, qdd1*, qdd2*, sun_up, mode]`` in rad,
        rad/s, rad/s^2, 1.0/0.0 and the MODE_* number. [mixed]

    Returns
    -------
    int
        STATUS_OK, STATUS_CLAMPED (outside the window: end position held, zero rates) or
        STATUS_NAN (``t_s`` is NaN: all outputs NaN).

    """
    if t_s != t_s:
        for k in range(lo.N_OUT):
            out[k] = np.nan
        return lo.STATUS_NAN
    i, u, status = _locate(params, t_s)
    inv_h = params[lo.P_INV_STEP]
    for axis in range(2):
        b = lo.C_Q1 + 6 * axis
        c0 = coeffs[i, b]
        c1 = coeffs[i, b + 1]
        c2 = coeffs[i, b + 2]
        c3 = coeffs[i, b + 3]
        c4 = coeffs[i, b + 4]
        c5 = coeffs[i, b + 5]
        out[axis] = c0 + u * (c1 + u * (c2 + u * (c3 + u * (c4 + u * c5))))
        if status == lo.STATUS_OK:
            out[2 + axis] = (c1 + u * (2.0 * c2 + u * (3.0 * c3 + u * (4.0 * c4 + u * 5.0 * c5)))
                             ) * inv_h
            out[4 + axis] = (2.0 * c2 + u * (6.0 * c3 + u * (12.0 * c4 + u * 20.0 * c5))
                             ) * inv_h * inv_h
        else:
            out[2 + axis] = 0.0
            out[4 + axis] = 0.0
    out[lo.OUT_SUN_UP] = 1.0 if _sun_up(params, coeffs, i, u) else 0.0
    out[lo.OUT_MODE] = coeffs[i, lo.C_MODE]
    return status


@jit.njit(cache=True, error_model='numpy')
def sun_eval_kernel(params, coeffs, t_s, out):
    """
    Write the apparent sun direction of a table at a time since its start.

    This is where the sun is, not where the mount is told to point (they differ in stow,
    transitions and the keyhole): the engine's great-circle pointing error uses it with
    :func:`solartrack_ephemeris.geometry.pointing_error_kernel`.

    Parameters
    ----------
    params : numpy.ndarray
        The table's ``params``. [mixed]
    coeffs : numpy.ndarray
        The table's ``coeffs``. [mixed]
    t_s : float
        Time since the table's start. [s]
    out : numpy.ndarray
        At least 3 float64: ``[azimuth in [0, 2 pi), apparent elevation, sun_up]``. [rad, rad,
        1.0/0.0]

    Returns
    -------
    int
        STATUS_OK, STATUS_CLAMPED (outside the window: the sun at the nearest end) or
        STATUS_NAN.

    """
    if t_s != t_s:
        for k in range(lo.N_SUN_OUT):
            out[k] = np.nan
        return lo.STATUS_NAN
    i, u, status = _locate(params, t_s)
    east = _value(coeffs, i, lo.C_SUN_E, u)
    north = _value(coeffs, i, lo.C_SUN_N, u)
    up = _value(coeffs, i, lo.C_SUN_U, u)
    horizontal = math.sqrt(east * east + north * north)
    az = math.atan2(east, north)
    if az < 0.0:
        az += _TWO_PI
    out[lo.SUN_OUT_AZIMUTH] = az
    out[lo.SUN_OUT_ELEVATION] = math.atan2(up, horizontal)
    out[lo.SUN_OUT_UP] = 1.0 if _sun_up(params, coeffs, i, u) else 0.0
    return status


@jit.njit(cache=True, error_model='numpy')
def reference_eval_many(params, coeffs, t_s, out, status):
    """
    Evaluate :func:`reference_eval_kernel` at many times (the Python-level helper's loop).

    Parameters
    ----------
    params : numpy.ndarray
        The table's ``params``. [mixed]
    coeffs : numpy.ndarray
        The table's ``coeffs``. [mixed]
    t_s : numpy.ndarray
        Times since the table's start, shape (m,). [s]
    out : numpy.ndarray
        Output, shape (m, 8). [mixed]
    status : numpy.ndarray
        Output statuses, int64, shape (m,).

    """
    for k in range(t_s.shape[0]):
        status[k] = reference_eval_kernel(params, coeffs, t_s[k], out[k])


@jit.njit(cache=True, error_model='numpy')
def sun_eval_many(params, coeffs, t_s, out, status):
    """
    Evaluate :func:`sun_eval_kernel` at many times.

    Parameters
    ----------
    params : numpy.ndarray
        The table's ``params``. [mixed]
    coeffs : numpy.ndarray
        The table's ``coeffs``. [mixed]
    t_s : numpy.ndarray
        Times since the table's start, shape (m,). [s]
    out : numpy.ndarray
        Output, shape (m, 3). [mixed]
    status : numpy.ndarray
        Output statuses, int64, shape (m,).

    """
    for k in range(t_s.shape[0]):
        status[k] = sun_eval_kernel(params, coeffs, t_s[k], out[k])
