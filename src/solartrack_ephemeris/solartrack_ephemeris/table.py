"""
Build the sun reference table: the joint reference q*, q*', q*'' of a window, computed once.

The sun position (Cooper or SPA) is evaluated on a uniform grid, never per control tick, and
turned into the mount's joint reference (docs/design.md, "Frames and joints"):

1. the geometric sun vector and its first two time derivatives at the grid knots: Cooper's
   analytically (solartrack_ephemeris.cooper), SPA's from a quintic interpolating spline of
   vectorised SPA samples (solartrack_ephemeris.spa), differentiated exactly;
2. azimuth and elevation with exact chain-rule derivatives (solartrack_ephemeris.geometry);
   the apparent elevation adds SPA's refraction, faded smoothly below SPA's switch;
3. the azimuth unwrapped into a continuous joint angle;
4. the zenith keyhole: where the sun passes close to the zenith the azimuth rate is unbounded;
   there both joints follow a quintic bridge between the sun's states before and after, sized
   so that rate and acceleration limits hold (MODE_KEYHOLE);
5. the night policy: ``'follow'`` keeps the formula below the horizon (the paper's scenario);
   ``'stow'`` moves to a stow pose after sunset and back onto the sun by sunrise along
   rate- and acceleration-limited quintic transitions (MODE_TRANSITION, MODE_STOW);
6. quintic Hermite pieces through the knot data (continuous rate and acceleration), stored as
   plain float64 coefficient arrays for :func:`solartrack_ephemeris.kernel.reference_eval_kernel`.

docs/ephemeris.md records the decisions (branches, limits, the stow pose, the window edges)
and the measured accuracy.
"""

import dataclasses
import math
from typing import NamedTuple

import numpy as np
from solartrack_ephemeris import cooper, geometry, kernel, quintic
from solartrack_ephemeris import layout as lo
from solartrack_ephemeris.errors import BuildError, ConfigError, InputError

#: Upper bound of the sun's angular speed on the sky (Earth's rotation 7.292e-5 rad/s plus the
#: sun's own motion, with margin); bounds how close to the zenith a grid segment can pass.
SUN_RATE_BOUND_RAD_S = 7.6e-5
#: The keyhole starts where the unlimited track would need this fraction of the limits.
KEYHOLE_MARGIN = 0.5
#: ... or where the sun passes within this many grid steps of sun motion of the zenith: closer
#: than that the azimuth turns faster than quintic pieces on the grid can follow.
KEYHOLE_RESOLUTION = 4.0
#: Bridges and transitions are sized to this fraction of the limits (sampling margin).
LIMIT_MARGIN = 0.999
#: Peak of |u'| and |u''| of the quintic smoothstep (the rest-to-rest bridge): 15/8, 10/sqrt(3).
_SMOOTHSTEP_RATE = 1.875
_SMOOTHSTEP_ACCEL = 10.0 / math.sqrt(3.0)
#: Peak azimuth acceleration of a straight pass at zenith distance z is this times (w/z)^2.
_PASS_ACCEL = 3.0 * math.sqrt(3.0) / 8.0
_MIN_SEGMENTS = 6


def _field_error(name, value, requirement):
    return ConfigError(f'{name} must be {requirement}, got {value!r}')


def _check_number(name, value, low=-math.inf, high=math.inf, low_open=False):
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise _field_error(name, value, 'a number')
    number = float(value)
    too_low = number <= low if low_open else number < low
    if not math.isfinite(number) or too_low or number > high:
        bracket = '(' if low_open else '['
        raise _field_error(name, value, f'finite and in {bracket}{low}, {high}]')
    return number


def _check_choice(name, value, choices):
    if value not in choices:
        raise _field_error(name, value, 'one of ' + ', '.join(repr(c) for c in choices))
    return value


def _check_pair(name, value):
    requirement = 'a pair (azimuth, elevation) of finite positive numbers'
    try:
        pair = tuple(value)
    except TypeError:
        raise _field_error(name, value, requirement) from None
    if len(pair) != 2:
        raise _field_error(name, value, requirement)
    try:
        return tuple(_check_number(name, v, 0.0, math.inf, low_open=True) for v in pair)
    except ConfigError:
        raise _field_error(name, value, requirement) from None


@dataclasses.dataclass(frozen=True)
class ReferenceConfig:
    """
    Configuration of a sun reference: site, algorithm, atmosphere, night policy and limits.

    Attributes
    ----------
    latitude_rad : float
        Site latitude, north positive, in [-pi/2, pi/2]. [rad]
    longitude_rad : float
        Site longitude, east positive, in [-pi, pi]. [rad]
    elevation_m : float
        Site height above sea level (SPA's parallax). [m]
    algorithm : str
        ``'spa'`` (NREL SPA through pvlib) or ``'cooper'`` (the paper's Section 4.1).
    cooper_time : str
        Cooper only: ``'utc'`` (continuous day number and equation of time from the UTC instant
        and longitude) or ``'paper'`` (the paper's formulas: the day number and solar time of
        the window's start, declination constant, hour angle 15 deg/h).
    refraction : bool
        Use the apparent elevation (SPA's refraction correction, also applied to Cooper) for
        q2* and sun-up; False uses the geometric elevation (the paper).
    pressure_pa : float
        Air pressure for the refraction correction. [Pa]
    temperature_c : float
        Air temperature for the refraction correction. [deg C]
    atmos_refract_rad : float
        Refraction at the horizon for SPA's below-horizon switch (SPA: 0.5667 deg). [rad]
    delta_t_s : float or None
        SPA's TT - UT1; None uses pvlib's estimate for the year and month of the window's
        start, for the whole window. [s]
    night : str
        ``'stow'`` (stow pose between sunset and sunrise) or ``'follow'`` (keep following the
        formula below the horizon).
    horizon_rad : float
        Sun-up threshold on the elevation (apparent if ``refraction``). [rad]
    stow_azimuth_rad : float
        Azimuth joint of the stow pose, an absolute joint angle (default pi/2, east: the
        mount unwinds in the evening and waits where the sun rises). [rad]
    stow_elevation_rad : float
        Elevation joint of the stow pose (default pi/2: collector facing the zenith, the
        usual night and wind stow of a two-axis tracker). [rad]
    rate_limit_rad_s : tuple of float
        Joint speed limits (azimuth, elevation) for keyhole bridges and transitions. [rad/s]
    accel_limit_rad_s2 : tuple of float
        Joint acceleration limits (azimuth, elevation). [rad/s^2]
    transition_min_s : float
        Shortest stow transition. [s]
    grid_step_s : float
        Knot spacing h of the table. [s]
    spa_sample_step_s : float
        Spacing of the SPA samples the sun-vector spline goes through. [s]

    """

    latitude_rad: float
    longitude_rad: float
    elevation_m: float = 0.0
    algorithm: str = 'spa'
    cooper_time: str = 'utc'
    refraction: bool = True
    pressure_pa: float = 101325.0
    temperature_c: float = 12.0
    atmos_refract_rad: float = math.radians(0.5667)
    delta_t_s: float | None = None
    night: str = 'stow'
    horizon_rad: float = 0.0
    stow_azimuth_rad: float = math.pi / 2.0
    stow_elevation_rad: float = math.pi / 2.0
    rate_limit_rad_s: tuple = (0.5, 0.5)
    accel_limit_rad_s2: tuple = (0.5, 0.5)
    transition_min_s: float = 300.0
    grid_step_s: float = 10.0
    spa_sample_step_s: float = 60.0

    def __post_init__(self):
        """Validate every field; raise ConfigError naming the field and the value."""
        def put(name, value):
            object.__setattr__(self, name, value)

        put('latitude_rad', _check_number('latitude_rad', self.latitude_rad,
                                          -math.pi / 2.0, math.pi / 2.0))
        put('longitude_rad', _check_number('longitude_rad', self.longitude_rad,
                                           -math.pi, math.pi))
        put('elevation_m', _check_number('elevation_m', self.elevation_m, -500.0, 1.0e4))
        _check_choice('algorithm', self.algorithm, ('spa', 'cooper'))
        _check_choice('cooper_time', self.cooper_time, ('utc', 'paper'))
        if not isinstance(self.refraction, (bool, np.bool_)):
            raise _field_error('refraction', self.refraction, 'True or False')
        put('refraction', bool(self.refraction))
        put('pressure_pa', _check_number('pressure_pa', self.pressure_pa, 0.0, 2.0e5))
        put('temperature_c', _check_number('temperature_c', self.temperature_c, -90.0, 70.0))
        put('atmos_refract_rad', _check_number('atmos_refract_rad', self.atmos_refract_rad,
                                               0.0, 0.05))
        if self.delta_t_s is not None:
            put('delta_t_s', _check_number('delta_t_s', self.delta_t_s, -1.0e5, 1.0e5))
        _check_choice('night', self.night, ('stow', 'follow'))
        put('horizon_rad', _check_number('horizon_rad', self.horizon_rad, -0.5, 0.5))
        put('stow_azimuth_rad', _check_number('stow_azimuth_rad', self.stow_azimuth_rad,
                                              -4.0 * math.pi, 4.0 * math.pi))
        put('stow_elevation_rad', _check_number('stow_elevation_rad', self.stow_elevation_rad,
                                                -math.pi / 2.0, math.pi / 2.0))
        put('rate_limit_rad_s', _check_pair('rate_limit_rad_s', self.rate_limit_rad_s))
        put('accel_limit_rad_s2', _check_pair('accel_limit_rad_s2', self.accel_limit_rad_s2))
        put('transition_min_s', _check_number('transition_min_s', self.transition_min_s,
                                              0.0, 86400.0))
        put('grid_step_s', _check_number('grid_step_s', self.grid_step_s, 0.0, 600.0,
                                         low_open=True))
        put('spa_sample_step_s', _check_number('spa_sample_step_s', self.spa_sample_step_s,
                                               0.0, 900.0, low_open=True))

    @property
    def algorithm_id(self):
        """Return the SunReference.msg ALGORITHM_* number."""
        return lo.ALGORITHM_IDS[self.algorithm]


class Reference(NamedTuple):
    """
    Joint reference samples decoded from :func:`evaluate`.

    Attributes
    ----------
    q_rad : numpy.ndarray
        q* = [q1*, q2*], shape (..., 2). [rad]
    qd_rad_s : numpy.ndarray
        First time derivative, shape (..., 2). [rad/s]
    qdd_rad_s2 : numpy.ndarray
        Second time derivative, shape (..., 2). [rad/s^2]
    sun_up : numpy.ndarray
        Apparent sun elevation above the horizon threshold (bool).
    mode : numpy.ndarray
        MODE_* number (int).
    in_window : numpy.ndarray
        False where the time was outside the table's window (position held, zero rates).

    """

    q_rad: np.ndarray
    qd_rad_s: np.ndarray
    qdd_rad_s2: np.ndarray
    sun_up: np.ndarray
    mode: np.ndarray
    in_window: np.ndarray


class SunSample(NamedTuple):
    """
    Apparent sun direction samples decoded from :func:`evaluate_sun`.

    Attributes
    ----------
    azimuth_rad : numpy.ndarray
        Sun azimuth, clockwise from north, in [0, 2 pi). [rad]
    elevation_rad : numpy.ndarray
        Sun elevation (apparent if the table's config uses refraction). [rad]
    sun_up : numpy.ndarray
        Elevation above the horizon threshold (bool).
    in_window : numpy.ndarray
        False where the time was outside the table's window.

    """

    azimuth_rad: np.ndarray
    elevation_rad: np.ndarray
    sun_up: np.ndarray
    in_window: np.ndarray


@dataclasses.dataclass(frozen=True, eq=False)
class ReferenceTable:
    """
    A precomputed joint reference for a time window.

    Attributes
    ----------
    params : numpy.ndarray
        float64 parameters, layout ``solartrack_ephemeris.layout.P_*`` (read-only).
    coeffs : numpy.ndarray
        float64 coefficients, shape (n_segments, N_COLS), layout ``C_*`` (read-only).
    t0_ns : int
        The window's start, nanoseconds since the Unix epoch (UTC); ``t_s = 0`` there. [ns]
    config : ReferenceConfig
        The configuration the table was built from.
    info : dict
        Build diagnostics, to read only: ``keyhole_intervals_s``, ``transition_intervals_s``,
        ``stow_intervals_s``, ``sunrise_s``, ``sunset_s`` (times since the start) and
        ``max_rate_rad_s``, ``max_accel_rad_s2`` (per joint, over the whole table).
    knots : numpy.ndarray or None
        The Hermite knot data the joint pieces were built from, shape (n_segments + 1, 2, 3):
        per knot and joint (q*, q*', q*'') at ``i h`` (read-only). The graph sends these
        (solartrack_ephemeris.trajectory) and rebuilds the identical pieces. [rad, rad/s,
        rad/s^2]

    """

    params: np.ndarray
    coeffs: np.ndarray
    t0_ns: int
    config: ReferenceConfig
    info: dict
    knots: np.ndarray = None

    @property
    def grid_step_s(self):
        """Return the knot spacing h. [s]."""
        return float(self.params[lo.P_STEP_S])

    @property
    def n_segments(self):
        """Return the number of quintic segments."""
        return int(self.params[lo.P_N_SEGMENTS])

    @property
    def duration_s(self):
        """Return the window length n h (the requested duration rounded up to a step). [s]."""
        return float(self.params[lo.P_DURATION_S])

    def t_s(self, t_ns):
        """
        Convert absolute times to the table's time base.

        Parameters
        ----------
        t_ns : int or array_like of int
            Nanoseconds since the Unix epoch (UTC). [ns]

        Returns
        -------
        float or numpy.ndarray
            Seconds since ``t0_ns``. [s]

        """
        delta = np.asarray(t_ns, dtype=np.int64) - np.int64(self.t0_ns)
        return (delta.astype(float) / 1e9)[()]

    def evaluate(self, t_s):
        """
        Evaluate the reference; see :func:`evaluate`.

        Parameters
        ----------
        t_s : float or array_like
            Seconds since ``t0_ns``. [s]

        Returns
        -------
        Reference
            The decoded samples.

        """
        return evaluate(self, t_s)


def _times(t_s):
    t = np.asarray(t_s, dtype=float)
    if np.any(np.isnan(t)):
        raise InputError('t_s must not be NaN')
    return t


def evaluate(table, t_s):
    """
    Evaluate a table's joint reference at times since its start (scalar or array).

    Parameters
    ----------
    table : ReferenceTable
        The table.
    t_s : float or array_like
        Seconds since ``table.t0_ns``; outside [0, duration] the end position is held with zero
        rates (``in_window`` False). [s]

    Returns
    -------
    Reference
        Arrays with the shape of ``t_s`` (plus a trailing axis of 2 for the joints).

    Raises
    ------
    InputError
        If any time is NaN.

    """
    t = _times(t_s)
    flat = np.ascontiguousarray(t.ravel())
    out = np.empty((flat.size, lo.N_OUT))
    status = np.empty(flat.size, dtype=np.int64)
    kernel.reference_eval_many(table.params, table.coeffs, flat, out, status)
    shape = t.shape
    return Reference(q_rad=out[:, lo.OUT_Q].reshape(shape + (2,)),
                     qd_rad_s=out[:, lo.OUT_QD].reshape(shape + (2,)),
                     qdd_rad_s2=out[:, lo.OUT_QDD].reshape(shape + (2,)),
                     sun_up=(out[:, lo.OUT_SUN_UP] > 0.5).reshape(shape)[()],
                     mode=out[:, lo.OUT_MODE].astype(np.int64).reshape(shape)[()],
                     in_window=(status == lo.STATUS_OK).reshape(shape)[()])


def evaluate_sun(table, t_s):
    """
    Evaluate a table's sun direction at times since its start (scalar or array).

    Parameters
    ----------
    table : ReferenceTable
        The table.
    t_s : float or array_like
        Seconds since ``table.t0_ns``. [s]

    Returns
    -------
    SunSample
        Arrays with the shape of ``t_s``.

    Raises
    ------
    InputError
        If any time is NaN.

    """
    t = _times(t_s)
    flat = np.ascontiguousarray(t.ravel())
    out = np.empty((flat.size, lo.N_SUN_OUT))
    status = np.empty(flat.size, dtype=np.int64)
    kernel.sun_eval_many(table.params, table.coeffs, flat, out, status)
    shape = t.shape
    return SunSample(azimuth_rad=out[:, lo.SUN_OUT_AZIMUTH].reshape(shape)[()],
                     elevation_rad=out[:, lo.SUN_OUT_ELEVATION].reshape(shape)[()],
                     sun_up=(out[:, lo.SUN_OUT_UP] > 0.5).reshape(shape)[()],
                     in_window=(status == lo.STATUS_OK).reshape(shape)[()])


# ----------------------------------------------------------------------------------------------
# Building.


def _true_sun_vector(config, t0_ns, t_s):
    """Return the geometric ENU sun vector, rate and acceleration at times since t0."""
    t0_s = t0_ns * 1e-9
    if config.algorithm == 'cooper':
        if config.cooper_time == 'paper':
            start_h = float(cooper.solar_time_h(t0_s, config.longitude_rad))
            day = math.floor(float(cooper.day_number(t0_s, config.longitude_rad)) + 0.5)
            day = min(max(day, 1), 366)
            return cooper.sun_vector_paper(start_h + t_s / 3600.0, day, config.latitude_rad)
        return cooper.sun_vector_utc(t0_s + t_s, config.latitude_rad, config.longitude_rad)
    from solartrack_ephemeris import spa  # pvlib is imported only for SPA tables
    step = config.spa_sample_step_s
    pad = 3
    count = int(math.ceil(t_s[-1] / step)) + 2 * pad + 1
    samples_s = (np.arange(count) - pad) * step
    # One delta-T for the whole window: pvlib's estimate steps at month boundaries.
    delta_t = (float(spa.default_delta_t_s(t0_s)) if config.delta_t_s is None
               else config.delta_t_s)
    vec = spa.sun_vector(t0_s + samples_s, config.latitude_rad, config.longitude_rad,
                         config.elevation_m, delta_t)
    # Imported here: scipy.interpolate costs every node 0.2-0.35 s at start, and only the
    # builders of tables need it.
    from scipy.interpolate import make_interp_spline
    spline = make_interp_spline(samples_s, vec, k=5, axis=0)
    return spline(t_s), spline(t_s, 1), spline(t_s, 2)


def _apparent_elevation(config, hz):
    """Return the reference elevation and its derivatives (refraction faded below SPA's switch)."""
    el, el_d, el_dd = hz.elevation_rad, hz.elevation_rate_rad_s, hz.elevation_accel_rad_s2
    if not config.refraction:
        return el, el_d, el_dd
    from solartrack_ephemeris import spa
    r, r_d, r_dd = spa.refraction_derivatives(el, config.pressure_pa, config.temperature_c,
                                              config.atmos_refract_rad)
    return el + r, (1.0 + r_d) * el_d, r_dd * el_d * el_d + (1.0 + r_d) * el_dd


def _fill_gaps(values):
    """Replace NaN by the nearest earlier (else later) finite value, for unwrapping."""
    out = values.copy()
    bad = ~np.isfinite(out)
    if bad.all():
        raise BuildError('the sun azimuth is undefined over the whole window')
    if bad.any():
        index = np.where(~bad, np.arange(out.size), 0)
        np.maximum.accumulate(index, out=index)
        first = np.argmax(~bad)
        index[:first] = first
        out = out[index]
    return out


def _runs(mask):
    """Return (start, stop) index pairs of the runs of True in a boolean array."""
    padded = np.concatenate([[False], mask, [False]])
    edges = np.flatnonzero(np.diff(padded.astype(np.int8)))
    return list(zip(edges[0::2].tolist(), edges[1::2].tolist()))


def _bridge_coeffs(start, end, duration_s):
    """Return quintic coefficients (2, 6) joining two knot states of shape (2, 3)."""
    return quintic.hermite_coeffs(start[:, 0], start[:, 1], start[:, 2],
                                  end[:, 0], end[:, 1], end[:, 2], duration_s)


def _within_limits(coeffs, duration_s, rate_limit, accel_limit):
    rate, accel = quintic.max_rate_accel(coeffs, duration_s)
    return bool(np.all(rate <= LIMIT_MARGIN * rate_limit)
                and np.all(accel <= LIMIT_MARGIN * accel_limit))


def _write_bridge(knots, a, b, h):
    """Overwrite knots a..b with the quintic bridge between the states at a and b."""
    start, end = knots[a].copy(), knots[b].copy()
    coeffs = _bridge_coeffs(start, end, (b - a) * h)
    u = np.arange(b - a + 1) / (b - a)
    value, rate, accel = quintic.evaluate(coeffs[None, :, :], u[:, None], (b - a) * h)
    knots[a:b + 1, :, 0] = value
    knots[a:b + 1, :, 1] = rate
    knots[a:b + 1, :, 2] = accel
    # The end states stay bit-identical, so the neighbouring pieces are unchanged.
    knots[a], knots[b] = start, end


def _fit_keyhole_bridge(knots, a, b, h, rate_limit, accel_limit):
    n = knots.shape[0] - 1
    while True:
        if np.all(np.isfinite(knots[a])) and np.all(np.isfinite(knots[b])):
            coeffs = _bridge_coeffs(knots[a], knots[b], (b - a) * h)
            if _within_limits(coeffs, (b - a) * h, rate_limit, accel_limit):
                return a, b
        if a == 0 and b == n:
            raise BuildError('no keyhole bridge within the rate and acceleration limits fits '
                             'in the window; lengthen the window or raise the limits')
        grow = max(1, (b - a) // 4)
        a, b = max(0, a - grow), min(n, b + grow)


def _keyhole(knots, zenith_rad, modes, config, h):
    """Replace the track near the zenith by limited quintic bridges; return their intervals."""
    n = knots.shape[0] - 1
    rate_limit = np.asarray(config.rate_limit_rad_s)
    accel_limit = np.asarray(config.accel_limit_rad_s2)
    w = SUN_RATE_BOUND_RAD_S
    # Zenith distance below which a pass would exceed a fraction KEYHOLE_MARGIN of the limits
    # (azimuth rate ~ w/z, azimuth acceleration ~ 0.65 (w/z)^2, elevation acceleration ~ w^2/z)
    # or would turn faster than the grid resolves.
    z_key = max(w / (KEYHOLE_MARGIN * rate_limit[0]),
                w * math.sqrt(_PASS_ACCEL / (KEYHOLE_MARGIN * accel_limit[0])),
                w * w / (KEYHOLE_MARGIN * accel_limit[1]),
                KEYHOLE_RESOLUTION * w * h)
    closest = np.minimum(zenith_rad[:-1], zenith_rad[1:]) - 0.5 * w * h
    finite = np.all(np.isfinite(knots.reshape(n + 1, -1)), axis=1)
    flag = (closest < z_key) | ~finite[:-1] | ~finite[1:]
    # Safety net: any other piece of the unlimited track that would exceed the margin.
    with np.errstate(invalid='ignore'):
        pieces = quintic.hermite_coeffs(knots[:-1, :, 0], knots[:-1, :, 1], knots[:-1, :, 2],
                                        knots[1:, :, 0], knots[1:, :, 1], knots[1:, :, 2], h)
        rate, accel = quintic.max_rate_accel(pieces.reshape(-1, quintic.N_COEFFS), h,
                                             samples=17)
        rate, accel = rate.reshape(n, 2), accel.reshape(n, 2)
        flag |= np.any(rate > KEYHOLE_MARGIN * rate_limit, axis=1)
        flag |= np.any(accel > KEYHOLE_MARGIN * accel_limit, axis=1)
    bridges = [_fit_keyhole_bridge(knots, a, b, h, rate_limit, accel_limit)
               for a, b in _runs(flag)]
    merged = True
    while merged:
        merged = False
        for k in range(len(bridges) - 1):
            if bridges[k][1] >= bridges[k + 1][0]:
                a, b = bridges[k][0], max(bridges[k][1], bridges[k + 1][1])
                bridges[k:k + 2] = [_fit_keyhole_bridge(knots, a, b, h, rate_limit,
                                                        accel_limit)]
                merged = True
                break
    for a, b in bridges:
        _write_bridge(knots, a, b, h)
        modes[a:b] = lo.MODE_KEYHOLE
    return [(a * h, b * h) for a, b in bridges]


def _transition_steps(start, end, config, h):
    """Return the number of grid steps of a limited quintic transition between two states."""
    rate_limit = np.asarray(config.rate_limit_rad_s)
    accel_limit = np.asarray(config.accel_limit_rad_s2)
    distance = np.abs(end[:, 0] - start[:, 0])
    duration = max(config.transition_min_s,
                   float(np.max(_SMOOTHSTEP_RATE * distance / (LIMIT_MARGIN * rate_limit))),
                   float(np.max(np.sqrt(_SMOOTHSTEP_ACCEL * distance
                                        / (LIMIT_MARGIN * accel_limit)))))
    steps = max(1, int(math.ceil(duration / h - 1e-9)))
    for _ in range(200):
        if _within_limits(_bridge_coeffs(start, end, steps * h), steps * h, rate_limit,
                          accel_limit):
            return steps
        steps = int(math.ceil(steps * 1.25)) + 1
    raise BuildError('no stow transition within the rate and acceleration limits found')


def _night(knots, modes, sun_up, config, h):
    """Apply the stow policy in place; return the transition and stow intervals (knots)."""
    n = knots.shape[0] - 1
    stow = np.array([[config.stow_azimuth_rad, 0.0, 0.0],
                     [config.stow_elevation_rad, 0.0, 0.0]])
    transitions, stows = [], []
    for s, stop in _runs(~sun_up):
        r = stop - 1  # last knot with the sun down
        evening, morning = s > 0, r < n
        shift = 0.0
        if morning:
            # The day after the night starts on the branch nearest the stow azimuth.
            turns = round((config.stow_azimuth_rad - knots[r, 0, 0]) / (2.0 * math.pi))
            shift = 2.0 * math.pi * turns
        rise_state = knots[r].copy()
        rise_state[0, 0] += shift
        n_eve = _transition_steps(knots[s], stow, config, h) if evening else 0
        n_morn = _transition_steps(stow, rise_state, config, h) if morning else 0
        first_stow, last_stow = s + n_eve, r - n_morn
        if first_stow > last_stow or last_stow < 0 or first_stow > n:
            continue  # too short a night for both transitions: keep following the sun
        if shift:
            knots[r:, 0, 0] += shift
        if evening:
            knots[first_stow] = stow
            _write_bridge(knots, s, first_stow, h)
            modes[s:first_stow] = lo.MODE_TRANSITION
            transitions.append((s * h, first_stow * h))
        knots[first_stow:last_stow + 1] = stow
        modes[first_stow:last_stow] = lo.MODE_STOW
        stows.append((first_stow * h, last_stow * h))
        if morning:
            _write_bridge(knots, last_stow, r, h)
            modes[last_stow:r] = lo.MODE_TRANSITION
            transitions.append((last_stow * h, r * h))
    return transitions, stows


def _crossings(t_s, elevation, horizon):
    """Return the linearly interpolated times where the elevation crosses the threshold."""
    above = elevation > horizon
    change = np.flatnonzero(above[1:] != above[:-1])
    e0, e1 = elevation[change] - horizon, elevation[change + 1] - horizon
    times = t_s[change] + (t_s[change + 1] - t_s[change]) * e0 / (e0 - e1)
    rising = above[change + 1]
    return tuple(times[rising].tolist()), tuple(times[~rising].tolist())


def _sun_vector_coeffs(t_s, vec, h):
    """Return per-segment quintic coefficients (n, 3, 6) of an interpolating quintic spline."""
    from scipy.interpolate import make_interp_spline
    spline = make_interp_spline(t_s, vec, k=5, axis=0)
    starts = t_s[:-1]
    derivatives = np.stack([spline(starts, k) for k in range(quintic.N_COEFFS)], axis=-1)
    return quintic.taylor_coeffs(derivatives, h)


def build_reference_table(config, t0_ns, duration_s):
    """
    Build the joint reference table of a window.

    Parameters
    ----------
    config : ReferenceConfig
        Site, algorithm, atmosphere, night policy and limits.
    t0_ns : int
        Start of the window, nanoseconds since the Unix epoch (UTC). [ns]
    duration_s : float
        Length of the window, rounded up to a whole number of grid steps (at least 6). [s]

    Returns
    -------
    ReferenceTable
        The table (read-only arrays).

    Raises
    ------
    InputError
        If ``t0_ns`` or ``duration_s`` is invalid.
    BuildError
        If no keyhole bridge or transition satisfies the limits inside the window.

    """
    if not isinstance(config, ReferenceConfig):
        raise TypeError(f'config must be a ReferenceConfig, got {type(config).__name__}')
    if isinstance(t0_ns, bool) or not isinstance(t0_ns, (int, np.integer)):
        raise InputError(f't0_ns must be an integer number of nanoseconds, got {t0_ns!r}')
    t0_ns = int(t0_ns)
    if not -62_135_596_800 * 10**9 <= t0_ns <= 253_402_300_799 * 10**9:
        raise InputError(f't0_ns must be within the years 1 to 9999, got {t0_ns!r}')
    h = config.grid_step_s
    try:
        duration = float(duration_s)
    except (TypeError, ValueError):
        raise InputError(f'duration_s must be a number, got {duration_s!r}') from None
    if not (math.isfinite(duration) and duration >= _MIN_SEGMENTS * h):
        raise InputError(f'duration_s must be finite and at least {_MIN_SEGMENTS} grid steps '
                         f'({_MIN_SEGMENTS * h} s), got {duration_s!r}')
    n = int(math.ceil(duration / h - 1e-9))
    t_s = np.arange(n + 1) * h

    vec, vec_d, vec_dd = _true_sun_vector(config, t0_ns, t_s)
    hz = geometry.horizontal_from_enu(vec, vec_d, vec_dd)
    el, el_d, el_dd = _apparent_elevation(config, hz)
    azimuth = np.unwrap(_fill_gaps(hz.azimuth_rad))
    knots = np.empty((n + 1, 2, 3))
    knots[:, 0, 0] = np.where(np.isfinite(hz.azimuth_rad), azimuth, np.nan)
    knots[:, 0, 1] = hz.azimuth_rate_rad_s
    knots[:, 0, 2] = hz.azimuth_accel_rad_s2
    knots[:, 1, 0], knots[:, 1, 1], knots[:, 1, 2] = el, el_d, el_dd
    # The first day starts on the azimuth branch nearest the stow azimuth.
    first = int(np.argmax(np.isfinite(knots[:, 0, 0])))
    turns = round((config.stow_azimuth_rad - knots[first, 0, 0]) / (2.0 * math.pi))
    knots[:, 0, 0] += 2.0 * math.pi * turns

    modes = np.full(n, lo.MODE_TRACK, dtype=float)
    keyholes = _keyhole(knots, np.pi / 2.0 - hz.elevation_rad, modes, config, h)
    sun_up = el > config.horizon_rad
    transitions, stows = [], []
    if config.night == 'stow':
        transitions, stows = _night(knots, modes, sun_up, config, h)
    if not np.all(np.isfinite(knots)):
        raise BuildError('the reference has non-finite samples outside any keyhole bridge')

    q_coeffs = quintic.hermite_coeffs(knots[:-1, :, 0], knots[:-1, :, 1], knots[:-1, :, 2],
                                      knots[1:, :, 0], knots[1:, :, 1], knots[1:, :, 2], h)
    apparent = geometry.enu_from_horizontal(np.nan_to_num(hz.azimuth_rad), el)
    sun_coeffs = _sun_vector_coeffs(t_s, apparent, h)
    coeffs = np.empty((n, lo.N_COLS))
    coeffs[:, lo.C_Q1:lo.C_Q1 + 6] = q_coeffs[:, 0]
    coeffs[:, lo.C_Q2:lo.C_Q2 + 6] = q_coeffs[:, 1]
    coeffs[:, lo.C_SUN_E:lo.C_SUN_E + 6] = sun_coeffs[:, 0]
    coeffs[:, lo.C_SUN_N:lo.C_SUN_N + 6] = sun_coeffs[:, 1]
    coeffs[:, lo.C_SUN_U:lo.C_SUN_U + 6] = sun_coeffs[:, 2]
    coeffs[:, lo.C_MODE] = modes
    params = np.zeros(lo.N_PARAMS)
    params[lo.P_STEP_S] = h
    params[lo.P_INV_STEP] = 1.0 / h
    params[lo.P_N_SEGMENTS] = n
    params[lo.P_DURATION_S] = n * h
    params[lo.P_SIN_HORIZON] = math.sin(config.horizon_rad)
    params[lo.P_COS_HORIZON] = math.cos(config.horizon_rad)
    params[lo.P_ALGORITHM] = config.algorithm_id
    params[lo.P_N_COLS] = lo.N_COLS
    max_rate, max_accel = quintic.max_rate_accel(q_coeffs.reshape(-1, quintic.N_COEFFS), h,
                                                 samples=17)
    sunrise, sunset = _crossings(t_s, el, config.horizon_rad)
    info = {
        'keyhole_intervals_s': tuple(keyholes),
        'transition_intervals_s': tuple(transitions),
        'stow_intervals_s': tuple(stows),
        'sunrise_s': sunrise,
        'sunset_s': sunset,
        'max_rate_rad_s': tuple(max_rate.reshape(n, 2).max(axis=0).tolist()),
        'max_accel_rad_s2': tuple(max_accel.reshape(n, 2).max(axis=0).tolist()),
    }
    params.flags.writeable = False
    coeffs.flags.writeable = False
    knots = np.ascontiguousarray(knots)
    knots.flags.writeable = False
    return ReferenceTable(params=params, coeffs=coeffs, t0_ns=t0_ns, config=config,
                          info=info, knots=knots)
