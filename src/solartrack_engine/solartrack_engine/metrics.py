"""
Tracking, estimation and energy metrics integrated at every control sample.

The accumulator is a flat float64 array so that the offline engine's jitted loop updates it
in place at full rate (43.2 M samples for the paper's day) while only decimated samples are
logged. The same kernel serves a recorder that sees every sample.

Definitions (docs/design.md, "Energy"; paper Section 4.2):

- tracking error e = q - q* per axis, on the true joint angle in simulation;
- pointing error: great-circle angle between the pointing direction (q1, q2) and the
  reference direction (q1*, q2*), both read as (azimuth, elevation)
  (solartrack_ephemeris.geometry.pointing_error_kernel, precise for tiny angles);
- estimation index J = integral of ||x - x_hat||^2 dt (Section 4.2, Fig. 9);
- control effort integral u^2 dt, mechanical energy integral |u qdot| dt, electrical energy
  integral P_supply dt, per actuator;
- collector loss from pointing error: integral DNI (1 - cos p) dt with the clear-sky direct
  normal irradiance DNI of the site (pvlib's Ineichen model, solartrack_engine.irradiance), in
  Wh/m^2 (not in the paper).
"""

import math
from typing import NamedTuple

import numpy as np
from solartrack_core import jit
from solartrack_ephemeris.geometry import pointing_error_kernel
from solartrack_sim.tick import energy_accumulate_kernel

# Accumulator layout: two blocks of N_BLOCK values, the whole window (block 0) and the part
# after the settling time (block 1, offset SETTLED). Offsets within a block:
ACC_SAMPLES = 0            # number of samples integrated
ACC_DURATION = 1           # integrated time [s]
ACC_SSE = 2                # 2: integral of e^2 dt per axis [rad^2 s]
ACC_MAXABS = 4             # 2: max |e| per axis [rad]
ACC_PSSE = 6               # integral of pointing error^2 dt [rad^2 s]
ACC_PMAX = 7               # max pointing error [rad]
ACC_J = 8                  # estimation index [mixed]
ACC_EFFORT = 9             # 2: integral u^2 dt [N^2 m^2 s]
ACC_MECH = 11              # 2: integral |u qdot| dt [J]
ACC_ELEC = 13              # 2: integral P dt [J]
N_BLOCK = 15
SETTLED = N_BLOCK          # offset of the settled block
N_ACC = 2 * N_BLOCK


@jit.njit(cache=True, error_model='numpy')
def _add(acc, base, dt_s, e1, e2, p, d2, terms):
    acc[base + ACC_SAMPLES] += 1.0
    acc[base + ACC_DURATION] += dt_s
    acc[base + ACC_SSE] += e1 * e1 * dt_s
    acc[base + ACC_SSE + 1] += e2 * e2 * dt_s
    if abs(e1) > acc[base + ACC_MAXABS]:
        acc[base + ACC_MAXABS] = abs(e1)
    if abs(e2) > acc[base + ACC_MAXABS + 1]:
        acc[base + ACC_MAXABS + 1] = abs(e2)
    acc[base + ACC_PSSE] += p * p * dt_s
    if p > acc[base + ACC_PMAX]:
        acc[base + ACC_PMAX] = p
    acc[base + ACC_J] += d2 * dt_s
    # The plant node integrates its Energy message with this same kernel.
    energy_accumulate_kernel(acc, base + ACC_EFFORT, dt_s, terms)


@jit.njit(cache=True, error_model='numpy')
def accumulate_kernel(acc, dt_s, t_s, settle_s, x_true, q_ref, x_hat, terms):
    """
    Integrate one control sample into the accumulator, in place.

    Rectangle rule over the sample: the command u is held over [t, t + dt_s] (ZOH), so
    integral u^2 dt is exact for the applied command; the state-dependent terms use the
    sample's values. Block 0 integrates every sample, block 1 those with t_s >= settle_s.

    Parameters
    ----------
    acc : numpy.ndarray
        Accumulator of length N_ACC, updated in place.
    dt_s : float
        Sample time. [s]
    t_s : float
        Time of the sample since the start of the window. [s]
    settle_s : float
        Start of the settled block. [s]
    x_true : numpy.ndarray
        True state [q1, q2, q1dot, q2dot] (4,); the tracking error uses its angles (the
        measured angles where no true state exists, e.g. on hardware). [rad, rad/s]
    q_ref : numpy.ndarray
        Joint reference (2,). [rad]
    x_hat : numpy.ndarray
        Estimated state (4,); NaN where unknown makes J NaN. [rad, rad/s]
    terms : numpy.ndarray
        Energy terms of the sample, float64[6]: u^2 (2), u qdot (2), supply power (2), u the
        applied joint torque (solartrack_sim.tick.energy_terms_kernel; the fields of
        Energy.msg). [N^2 m^2, W, W]

    """
    e1 = x_true[0] - q_ref[0]
    e2 = x_true[1] - q_ref[1]
    p = pointing_error_kernel(x_true[0], x_true[1], q_ref[0], q_ref[1])
    d2 = 0.0
    for i in range(4):
        d = x_true[i] - x_hat[i]
        d2 += d * d
    _add(acc, 0, dt_s, e1, e2, p, d2, terms)
    if t_s >= settle_s:
        _add(acc, SETTLED, dt_s, e1, e2, p, d2, terms)


class Metrics(NamedTuple):
    """Metrics decoded from an accumulator, SI units."""

    samples: int
    duration_s: float
    error_rms_rad: np.ndarray
    error_max_abs_rad: np.ndarray
    pointing_error_rms_rad: float
    pointing_error_max_rad: float
    estimation_index: float
    control_effort_nm2_s: np.ndarray
    mechanical_energy_j: np.ndarray
    electrical_energy_j: np.ndarray


def decode(acc, block=0):
    """
    Decode one block of an accumulator array into named metrics.

    Parameters
    ----------
    acc : numpy.ndarray
        Accumulator of length N_ACC, or an array of shape (N, N_ACC) of snapshots.
    block : int
        0: the whole window; 1: the samples after the settling time.

    Returns
    -------
    Metrics
        The metrics; fields are arrays along the first axis when `acc` is 2-D.

    """
    a = np.asarray(acc, dtype=np.float64)[..., block * N_BLOCK:(block + 1) * N_BLOCK]
    dur = a[..., ACC_DURATION]
    with np.errstate(invalid='ignore', divide='ignore'):
        inv = np.where(dur > 0.0, 1.0 / np.where(dur > 0.0, dur, 1.0), np.nan)
        rms = np.sqrt(a[..., ACC_SSE:ACC_SSE + 2] * inv[..., None])
        prms = np.sqrt(a[..., ACC_PSSE] * inv)
    return Metrics(
        samples=a[..., ACC_SAMPLES].astype(np.int64),
        duration_s=dur,
        error_rms_rad=rms,
        error_max_abs_rad=a[..., ACC_MAXABS:ACC_MAXABS + 2].copy(),
        pointing_error_rms_rad=prms,
        pointing_error_max_rad=a[..., ACC_PMAX],
        estimation_index=a[..., ACC_J],
        control_effort_nm2_s=a[..., ACC_EFFORT:ACC_EFFORT + 2].copy(),
        mechanical_energy_j=a[..., ACC_MECH:ACC_MECH + 2].copy(),
        electrical_energy_j=a[..., ACC_ELEC:ACC_ELEC + 2].copy(),
    )


# Collector loss from pointing error (not part of the paper): a separate two-value accumulator,
# [whole window, settled], of integral DNI (1 - cos p) dt, so that the accumulator above (the
# layout of the bags' log rows and of the metrics node) is unchanged.
N_LOSS = 2


@jit.njit(cache=True, error_model='numpy')
def dni_at_kernel(dni_p, t_s):
    """
    Interpolate a clear-sky DNI table linearly at a time of the window.

    Parameters
    ----------
    dni_p : numpy.ndarray
        Table ``[step_s, v_0, v_1, ...]``: DNI every ``step_s`` from the window's start
        (solartrack_engine.irradiance.clear_sky_dni_table); held beyond its ends. [s, W/m^2]
    t_s : float
        Time since the start of the window. [s]

    Returns
    -------
    float
        Direct normal irradiance. [W/m^2]

    """
    n = dni_p.shape[0] - 1
    if n <= 0:
        return 0.0
    x = t_s / dni_p[0]
    if x <= 0.0:
        return dni_p[1]
    i = int(x)
    if i >= n - 1:
        return dni_p[n]
    f = x - i
    return dni_p[1 + i] * (1.0 - f) + dni_p[2 + i] * f


@jit.njit(cache=True, error_model='numpy')
def dni_loss_kernel(loss, dt_s, t_s, settle_s, x_true, q_ref, dni_w_m2):
    """
    Integrate one sample of the collector loss DNI (1 - cos p) into `loss`, in place.

    1 - cos p is computed as 2 sin^2(p / 2), exact for the tiny pointing errors of tracking.

    Parameters
    ----------
    loss : numpy.ndarray
        float64[N_LOSS]: whole window, settled part. [J/m^2]
    dt_s : float
        Sample time. [s]
    t_s : float
        Time of the sample since the start of the window. [s]
    settle_s : float
        Start of the settled part. [s]
    x_true : numpy.ndarray
        True state (4,); its angles are the pointing direction. [rad]
    q_ref : numpy.ndarray
        Joint reference (2,), the sun's direction. [rad]
    dni_w_m2 : float
        Clear-sky direct normal irradiance at the sample. [W/m^2]

    """
    p = pointing_error_kernel(x_true[0], x_true[1], q_ref[0], q_ref[1])
    s = math.sin(0.5 * p)
    d = dni_w_m2 * 2.0 * s * s * dt_s
    loss[0] += d
    if t_s >= settle_s:
        loss[1] += d


def decode_loss(loss):
    """
    Return the collector losses of a loss accumulator in Wh/m^2.

    Parameters
    ----------
    loss : numpy.ndarray
        float64[N_LOSS] (:func:`dni_loss_kernel`). [J/m^2]

    Returns
    -------
    tuple of float
        (whole window, settled part). [Wh/m^2]

    """
    a = np.asarray(loss, dtype=np.float64)
    return float(a[0]) / 3600.0, float(a[1]) / 3600.0
