"""
Shape the joint reference between modes: plans of quintic bridges, sun and hold segments.

The supervisor (solartrack_supervisor.core) changes what the mount follows: the sun, a stow
pose, an operator's target, a jog, a hold. Every change is a quintic Hermite bridge from the
reference's state (q*, q*', q*'') at the switching instant to the target's state at the
bridge's end, sized so that rate and acceleration limits hold: the same construction as the
table's keyhole and night-stow transitions (solartrack_ephemeris.table, quintic.py), so q*,
q*' and q*'' have no step at either end (C2).

A :class:`Plan` is a time-ordered tuple of segments on one axis of time, table time ``t_s``
of the sun reference (seconds since its first knot): ``'poly'`` (a quintic per joint),
``'sun'`` (the sun reference itself), ``'hold'`` (a constant pose) and ``'none'`` (no
reference: the controller's safe command). Segment boundaries lie on a lattice
``k * step_s`` whose step divides the sun table's grid step, so knots of a plan sampled on the
lattice rebuild, piece by piece, exactly the plan's polynomials (a quintic's Hermite data at
two points give back that quintic) and, on sun segments, the sun table's own pieces.

No ROS and no clock here: times come in as arguments.
"""

import math
from typing import NamedTuple

import numpy as np
from solartrack_ephemeris import kernel, quintic
from solartrack_ephemeris import layout as lo
from solartrack_ephemeris.errors import InputError

#: Bridges are sized to this fraction of the limits (the peaks are found by sampling).
LIMIT_MARGIN = 0.999
#: Peak |u'| and |u''| of the rest-to-rest quintic smoothstep: 15/8 and 10/sqrt(3).
_SMOOTHSTEP_RATE = 1.875
_SMOOTHSTEP_ACCEL = 10.0 / math.sqrt(3.0)
_GROW = 1.25
_MAX_TRIES = 60
INF = math.inf


class Limits(NamedTuple):
    """
    Joint limits a reference must respect.

    Attributes
    ----------
    q_min_rad, q_max_rad : tuple of float
        Soft position limits (azimuth unwrapped, elevation). [rad]
    rate_rad_s : tuple of float
        Largest |q*'| per joint. [rad/s]
    accel_rad_s2 : tuple of float
        Largest |q*''| per joint. [rad/s^2]
    min_bridge_s : float
        Shortest bridge. [s]
    step_s : float
        Lattice step: bridge boundaries and durations are multiples of it. [s]

    """

    q_min_rad: tuple
    q_max_rad: tuple
    rate_rad_s: tuple
    accel_rad_s2: tuple
    min_bridge_s: float
    step_s: float


class Segment(NamedTuple):
    """
    One segment of a plan, valid on [t0_s, t1_s).

    ``kind`` is ``'poly'`` (``coeffs`` (2, 6) in u = (t - t0_s) / h_s), ``'hold'``
    (``coeffs`` the pose, (2,)), ``'sun'`` or ``'none'``.
    """

    kind: str
    t0_s: float
    t1_s: float
    h_s: float = 1.0
    coeffs: tuple = ()


class Plan(NamedTuple):
    """A reference as segments in time order; the last one runs to infinity."""

    segments: tuple

    @property
    def tail(self):
        """Return the last segment (the one that runs on)."""
        return self.segments[-1]

    @property
    def settled_s(self):
        """Return when the last bridge ends (the tail's start). [s]."""
        return self.segments[-1].t0_s


class SunReference:
    """
    The sun reference as a plan reads it: the table's pieces rebuilt from its knots.

    Parameters
    ----------
    step_s : float
        Grid step of the knots. [s]
    positions, velocities, accelerations : array_like
        (m, 2) q*, q*', q*'' per knot, knot i at table time i * step_s. [rad, rad/s, rad/s^2]

    """

    def __init__(self, step_s, positions, velocities, accelerations):
        from solartrack_ephemeris import trajectory
        step_ns = int(round(step_s * 1e9))
        self.table = trajectory.table_from_knots(trajectory.Knots(
            0, step_ns, positions, velocities, accelerations))
        self.step_s = step_ns / 1e9
        self.duration_s = self.table.duration_s
        self._out = np.zeros(lo.N_OUT)

    def state(self, t_s):
        """
        Return the sun reference's state at a table time, or None after the window.

        Before the window the first knot is held with zero rates (as the controller's
        follower does).

        Returns
        -------
        numpy.ndarray or None
            (2, 3): [q, q', q''] per joint. [rad, rad/s, rad/s^2]

        """
        if not t_s <= self.duration_s:
            return None
        kernel.reference_eval_kernel(self.table.params, self.table.coeffs, float(t_s),
                                     self._out)
        o = self._out
        return np.array([[o[lo.OUT_Q1], o[lo.OUT_QD1], o[lo.OUT_QDD1]],
                         [o[lo.OUT_Q2], o[lo.OUT_QD2], o[lo.OUT_QDD2]]])


def poly_segment(t0_s, h_s, start, end):
    """Return the quintic segment joining two states (2, 3) over [t0_s, t0_s + h_s]."""
    start = np.asarray(start, dtype=float)
    end = np.asarray(end, dtype=float)
    coeffs = quintic.hermite_coeffs(start[:, 0], start[:, 1], start[:, 2],
                                    end[:, 0], end[:, 1], end[:, 2], h_s)
    return Segment('poly', float(t0_s), float(t0_s + h_s), float(h_s), coeffs)


def linear_segment(t0_s, h_s, q_rad, rate_rad_s):
    """Return a constant-rate segment starting at q_rad (2,) with rates (2,)."""
    coeffs = np.zeros((2, quintic.N_COEFFS))
    coeffs[:, 0] = q_rad
    coeffs[:, 1] = np.asarray(rate_rad_s, dtype=float) * h_s
    return Segment('poly', float(t0_s), float(t0_s + h_s), float(h_s), coeffs)


def evaluate(plan, t_s, sun):
    """
    Return the plan's state at a time, or None where it gives no reference.

    Parameters
    ----------
    plan : Plan
        The plan.
    t_s : float
        Table time. [s]
    sun : SunReference or None
        The sun reference (for sun segments).

    Returns
    -------
    numpy.ndarray or None
        (2, 3): [q, q', q''] per joint. [rad, rad/s, rad/s^2]

    """
    segment = plan.segments[0]
    for candidate in plan.segments:
        if candidate.t0_s <= t_s:
            segment = candidate
        else:
            break
    return evaluate_segment(segment, t_s, sun)


def evaluate_segment(segment, t_s, sun):
    """Return one segment's state at a time (see :func:`evaluate`)."""
    if segment.kind == 'poly':
        u = (t_s - segment.t0_s) / segment.h_s
        value, rate, accel = quintic.evaluate(segment.coeffs, u, segment.h_s)
        return np.stack([value, rate, accel], axis=-1)
    if segment.kind == 'hold':
        state = np.zeros((2, 3))
        state[:, 0] = segment.coeffs
        return state
    if segment.kind == 'sun':
        return None if sun is None else sun.state(t_s)
    return None


def lattice_ceil(t_s, step_s):
    """Return the first lattice time at or after t_s. [s]."""
    return math.ceil(t_s / step_s - 1e-9) * step_s


def lattice_floor(t_s, step_s):
    """Return the last lattice time at or before t_s. [s]."""
    return math.floor(t_s / step_s + 1e-9) * step_s


def switch(plan, t_s, segments):
    """
    Return a plan that follows ``plan`` until t_s and then the new segments.

    The old segment in force at t_s is cut there (its polynomial unchanged); segments that
    ended before it are kept for the history a publication may need.
    """
    kept = []
    for segment in plan.segments:
        if segment.t0_s >= t_s:
            break
        kept.append(segment._replace(t1_s=min(segment.t1_s, t_s)))
    return Plan(tuple(kept) + tuple(segments))


def forget(plan, t_s):
    """Drop the segments that ended before t_s (keeping at least the last one)."""
    segments = [s for s in plan.segments if s.t1_s > t_s]
    return Plan(tuple(segments) if segments else plan.segments[-1:])


def within_rate_accel(segment, limits):
    """Return whether a poly segment keeps |q*'| and |q*''| within the limits."""
    rate, accel = quintic.max_rate_accel(segment.coeffs, segment.h_s)
    return bool(np.all(rate <= LIMIT_MARGIN * np.asarray(limits.rate_rad_s))
                and np.all(accel <= LIMIT_MARGIN * np.asarray(limits.accel_rad_s2)))


def within_positions(segment, limits, samples=129):
    """Return whether a poly segment stays inside the soft position limits."""
    u = np.linspace(0.0, 1.0, samples)
    value, _, _ = quintic.evaluate(segment.coeffs[:, None, :], u[None, :], segment.h_s)
    return bool(np.all(value >= np.asarray(limits.q_min_rad)[:, None] - 1e-12)
                and np.all(value <= np.asarray(limits.q_max_rad)[:, None] + 1e-12))


def position_ok(q_rad, limits):
    """Return whether a pose (2,) is inside the soft limits."""
    q = np.asarray(q_rad, dtype=float)
    return bool(np.all(np.isfinite(q)) and np.all(q >= np.asarray(limits.q_min_rad) - 1e-12)
                and np.all(q <= np.asarray(limits.q_max_rad) + 1e-12))


def _first_duration(start, end, limits):
    distance = np.abs(end[:, 0] - start[:, 0])
    rate = LIMIT_MARGIN * np.asarray(limits.rate_rad_s)
    accel = LIMIT_MARGIN * np.asarray(limits.accel_rad_s2)
    return max(limits.min_bridge_s, float(np.max(_SMOOTHSTEP_RATE * distance / rate)),
               float(np.max(np.sqrt(_SMOOTHSTEP_ACCEL * distance / accel))), limits.step_s)


def fit_bridge(t0_s, start, end_at, limits, check_positions=True):
    """
    Return the shortest lattice-length quintic bridge within the rate and acceleration limits.

    Parameters
    ----------
    t0_s : float
        Start of the bridge (a lattice time). [s]
    start : array_like
        (2, 3) state at t0_s. [rad, rad/s, rad/s^2]
    end_at : callable
        ``end_at(t1_s) -> (2, 3)`` the target's state at the bridge's end (a fixed pose, the
        sun at t1_s, ...), or None where the target has none.
    limits : Limits
        The limits.
    check_positions : bool
        Also require the bridge to stay inside the soft position limits (or, where it starts
        outside them, not to go further out).

    Returns
    -------
    Segment or None
        The bridge, or None when no duration up to about 60 growth steps fits (or the target
        left the limits or gave no state).

    """
    start = np.asarray(start, dtype=float)
    # Starting outside the soft limits (a mount that fell in FAULT), a bridge may not go
    # further out than where it starts.
    limits = limits._replace(q_min_rad=tuple(np.minimum(limits.q_min_rad, start[:, 0])),
                             q_max_rad=tuple(np.maximum(limits.q_max_rad, start[:, 0])))
    step = limits.step_s
    end = end_at(t0_s + step)
    if end is None:
        return None
    duration = lattice_ceil(_first_duration(start, np.asarray(end), limits), step)
    for _ in range(_MAX_TRIES):
        end = end_at(t0_s + duration)
        if end is None:
            return None
        segment = poly_segment(t0_s, duration, start, end)
        if within_rate_accel(segment, limits):
            if check_positions and not within_positions(segment, limits):
                return None
            return segment
        duration = lattice_ceil(duration * _GROW, step)
    return None


def stop_target(start, duration_s):
    """
    Return the rest state a quintic reaches from ``start`` over duration_s without overshoot.

    From (q0, v0, a0) the end pose q0 + v0 D / 2 + a0 D^2 / 12 with zero rate and
    acceleration makes the bridge's rate (1 - u)^2 (1 + 2u) v0 for a0 = 0: monotone, no
    reversal.
    """
    start = np.asarray(start, dtype=float)
    end = np.zeros((2, 3))
    end[:, 0] = start[:, 0] + start[:, 1] * duration_s / 2.0 \
        + start[:, 2] * duration_s ** 2 / 12.0
    return end


def rest_state(q_rad):
    """Return the (2, 3) state at rest at a pose."""
    state = np.zeros((2, 3))
    state[:, 0] = q_rad
    return state


def knots(plan, t_from_s, t_to_s, step_s, sun):
    """
    Sample a plan on the lattice from t_from_s to t_to_s (both lattice times) as knot data.

    Returns
    -------
    tuple of numpy.ndarray
        positions, velocities, accelerations, each (m, 2). [rad, rad/s, rad/s^2]

    Raises
    ------
    InputError
        If the plan gives no reference somewhere in the span.

    """
    n = int(round((t_to_s - t_from_s) / step_s)) + 1
    if n < 2:
        raise InputError(f'a span of {t_to_s - t_from_s!r} s gives fewer than two knots')
    out = np.zeros((n, 2, 3))
    for i in range(n):
        state = evaluate(plan, t_from_s + i * step_s, sun)
        if state is None:
            raise InputError(f'the plan gives no reference at t = {t_from_s + i * step_s} s')
        out[i] = state
    return out[:, :, 0].copy(), out[:, :, 1].copy(), out[:, :, 2].copy()


def nearest_turn(azimuth_rad, reference_rad, q_min_rad, q_max_rad):
    """
    Return the joint angle of a compass azimuth nearest a reference angle, inside the limits.

    The azimuth joint is unwrapped (docs/design.md): a compass azimuth names a family
    azimuth + 2 pi k; the cable wrap allows only those inside [q_min_rad, q_max_rad].

    Returns
    -------
    float or None
        The joint angle, or None if no turn lies inside the limits. [rad]

    """
    base = math.fmod(azimuth_rad, 2.0 * math.pi)
    first = math.ceil((q_min_rad - base) / (2.0 * math.pi) - 1e-12)
    last = math.floor((q_max_rad - base) / (2.0 * math.pi) + 1e-12)
    if first > last:
        return None
    candidates = [base + 2.0 * math.pi * k for k in range(first, last + 1)]
    return min(candidates, key=lambda q: abs(q - reference_rad))
