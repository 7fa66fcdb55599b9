"""
The joint reference as it crosses the graph: Hermite knots out, the identical table back in.

The sun reference node sends the table's knots (q*, q*', q*'' of both joints every grid step h)
ahead of time, as a ``trajectory_msgs/JointTrajectory``; the controller and the metrics node
rebuild the quintic pieces from them with the same :func:`quintic.hermite_coeffs` the table
was built with, so they evaluate bit for bit the offline engine's reference at any tick, and
nothing is extrapolated (docs/graph.md, "Reference").

Times: the trajectory's stamp ``t0_ns`` is the graph time of table time 0; a message stamp
``t_ns`` is table time ``float(t_ns - t0_ns) / 1e9`` (:func:`table_time_s`), the same formula
the offline engine uses for its tick k (``float(k dt_ns) / 1e9``).

Outside the window the follower reports it: before the start the first knot is held with zero
rates (the mount waits on the start pose, as the engine's warm-up does); after the end the
reference has expired and the controller must send its safe command.

No ROS here: the node shells convert messages to the arrays these functions take.
"""

import math
from typing import NamedTuple

import numpy as np
from solartrack_ephemeris import kernel, quintic
from solartrack_ephemeris import layout as lo
from solartrack_ephemeris.errors import InputError

#: Joint names of the trajectory, axis order 0 = azimuth, 1 = elevation (docs/design.md).
JOINT_NAMES = ('azimuth_joint', 'elevation_joint')

# What a received trajectory may be (knots_from_uniform_points refuses the rest, naming it).
# Issue 18: a supervisor plan stamped before sim time had started (t0 < 0) made the lockstep
# plant publish a negative /clock, and rclpy's time source killed every sim-time node.
#: Stamps after 1970 and before 2100. [ns]
MAX_STAMP_NS = 4_102_444_800 * 1_000_000_000
#: Knot spacing between 1 ms and 400 days (the supervisor holds a pose with two knots a week
#: apart: supervisor_messages.hold_trajectory). [ns]
MIN_STEP_NS, MAX_STEP_NS = 1_000_000, 400 * 86_400 * 1_000_000_000
#: At most a million knots and 400 days.
MAX_KNOTS, MAX_DURATION_S = 1_000_000, 400 * 86_400.0
#: Joint bounds of a plausible reference: two turns of azimuth (a cable wrap), 10 rad/s and
#: 1000 rad/s^2 (the sun moves at 7e-5 rad/s; the supervisor slews at under 1 rad/s).
MAX_POSITION_RAD, MAX_VELOCITY_RAD_S, MAX_ACCELERATION_RAD_S2 = 4.0 * math.pi, 10.0, 1000.0

# Follower status.
REF_OK = 0          # inside the window
REF_BEFORE = 1      # before the window: the first knot held (zero rates); not a fault
REF_NONE = -1       # no trajectory received yet
REF_EXPIRED = -2    # after the window's end: no reference
REF_BAD_TIME = -3   # the time was not finite

STATUS_NAMES = {REF_OK: 'ok', REF_BEFORE: 'before window (holding the start pose)',
                REF_NONE: 'no reference trajectory received', REF_EXPIRED: 'reference expired',
                REF_BAD_TIME: 'bad time'}


def table_time_s(t_ns, t0_ns):
    """
    Return the table time of a graph time: ``float(t_ns - t0_ns) / 1e9``.

    Parameters
    ----------
    t_ns : int
        Graph time (a message stamp). [ns]
    t0_ns : int
        Graph time of table time 0. [ns]

    Returns
    -------
    float
        Seconds since the table's start. [s]

    """
    return float(int(t_ns) - int(t0_ns)) / 1e9


class Knots(NamedTuple):
    """
    The knot data of a reference, as a JointTrajectory carries it.

    Attributes
    ----------
    t0_ns : int
        Graph time of the first knot (the trajectory's header stamp). [ns]
    step_ns : int
        Knot spacing h (uniform). [ns]
    positions : numpy.ndarray
        (m, 2) q* per knot. [rad]
    velocities : numpy.ndarray
        (m, 2) q*'. [rad/s]
    accelerations : numpy.ndarray
        (m, 2) q*''. [rad/s^2]

    """

    t0_ns: int
    step_ns: int
    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray

    @property
    def times_from_start_ns(self):
        """Return each knot's time since the first. [ns]."""
        return np.arange(self.positions.shape[0], dtype=np.int64) * np.int64(self.step_ns)


def table_knots(table, t0_ns=None):
    """
    Return the knots of a reference table, to send.

    Parameters
    ----------
    table : solartrack_ephemeris.ReferenceTable
        A table built by :func:`solartrack_ephemeris.build_reference_table`.
    t0_ns : int, optional
        Graph time of table time 0 (default the table's own UTC start; a realtime replay of
        another day maps it onto the node's clock). [ns]

    Returns
    -------
    Knots
        The knot data.

    """
    if table.knots is None:
        raise InputError('the table carries no knots (build it with build_reference_table)')
    step_ns = int(round(table.grid_step_s * 1e9))
    if abs(step_ns / 1e9 - table.grid_step_s) > 0.0:
        raise InputError(f'grid step {table.grid_step_s!r} s is not a whole number of '
                         'nanoseconds that converts back exactly')
    k = table.knots
    return Knots(int(table.t0_ns if t0_ns is None else t0_ns), step_ns,
                 k[:, :, 0].copy(), k[:, :, 1].copy(), k[:, :, 2].copy())


class TrajectoryTable(NamedTuple):
    """
    Joint pieces rebuilt from knots, for :func:`solartrack_ephemeris.reference_eval_kernel`.

    Only the joint columns are filled (the sun-vector columns and the mode are zero: the
    controller needs q*, q*', q*'' only).
    """

    t0_ns: int
    params: np.ndarray
    coeffs: np.ndarray
    n_knots: int

    @property
    def duration_s(self):
        """Return the window length. [s]."""
        return float(self.params[lo.P_DURATION_S])

    @property
    def end_ns(self):
        """Return the graph time of the last knot. [ns]."""
        return self.t0_ns + int(round(self.duration_s * 1e9))


def table_from_knots(knots):
    """
    Rebuild the quintic joint pieces from knot data, exactly as the table builder made them.

    Parameters
    ----------
    knots : Knots
        Received knot data (at least two knots, uniform spacing, finite values).

    Returns
    -------
    TrajectoryTable
        The pieces.

    Raises
    ------
    InputError
        If the knots are too few, not finite, or the arrays disagree in shape (naming what).

    """
    pos = np.asarray(knots.positions, dtype=np.float64)
    vel = np.asarray(knots.velocities, dtype=np.float64)
    acc = np.asarray(knots.accelerations, dtype=np.float64)
    m = pos.shape[0] if pos.ndim == 2 else 0
    if pos.ndim != 2 or pos.shape[1] != 2 or m < 2:
        raise InputError(f'positions must be (m >= 2, 2), got shape {pos.shape}')
    for name, array in (('velocities', vel), ('accelerations', acc)):
        if array.shape != pos.shape:
            raise InputError(f'{name} has shape {array.shape}, positions {pos.shape}')
    for name, array in (('positions', pos), ('velocities', vel), ('accelerations', acc)):
        if not np.all(np.isfinite(array)):
            raise InputError(f'{name} has non-finite values')
    step_ns = int(knots.step_ns)
    if step_ns <= 0:
        raise InputError(f'step_ns={step_ns} must be positive')
    h = step_ns / 1e9
    q = quintic.hermite_coeffs(pos[:-1], vel[:-1], acc[:-1], pos[1:], vel[1:], acc[1:], h)
    n = m - 1
    coeffs = np.zeros((n, lo.N_COLS))
    coeffs[:, lo.C_Q1:lo.C_Q1 + 6] = q[:, 0]
    coeffs[:, lo.C_Q2:lo.C_Q2 + 6] = q[:, 1]
    params = np.zeros(lo.N_PARAMS)
    params[lo.P_STEP_S] = h
    params[lo.P_INV_STEP] = 1.0 / h
    params[lo.P_N_SEGMENTS] = n
    params[lo.P_DURATION_S] = n * h
    params[lo.P_COS_HORIZON] = 1.0
    params[lo.P_N_COLS] = lo.N_COLS
    params.flags.writeable = False
    coeffs.flags.writeable = False
    return TrajectoryTable(int(knots.t0_ns), params, coeffs, m)


def knots_from_uniform_points(t0_ns, times_from_start_ns, positions, velocities, accelerations):
    """
    Check that trajectory points are on a uniform grid from 0 and return their Knots.

    Parameters
    ----------
    t0_ns : int
        The trajectory's stamp. [ns]
    times_from_start_ns : array_like of int
        Each point's time_from_start. [ns]
    positions, velocities, accelerations : array_like
        (m, 2) per point. [rad, rad/s, rad/s^2]

    Returns
    -------
    Knots
        The knot data.

    Raises
    ------
    InputError
        If the grid does not start at 0 or is not uniform, its spacing or length is beyond
        MIN/MAX_STEP_NS, MAX_KNOTS or MAX_DURATION_S, the stamp is not between 1970 and
        2100, or the knots are not (m, 2), not finite or beyond the plausible bounds
        (MAX_POSITION_RAD, MAX_VELOCITY_RAD_S, MAX_ACCELERATION_RAD_S2): what a received
        trajectory must be.

    """
    times = np.asarray(times_from_start_ns, dtype=np.int64)
    if times.ndim != 1 or times.size < 2:
        raise InputError(f'a trajectory needs at least 2 points, got {times.size}')
    if times[0] != 0:
        raise InputError(f'the first point must be at time_from_start 0, got {times[0]} ns')
    step = int(times[1] - times[0])
    if step <= 0 or np.any(np.diff(times) != step):
        raise InputError('trajectory points must be on a uniform grid of time_from_start '
                         "(the reference table's knots)")
    if not MIN_STEP_NS <= step <= MAX_STEP_NS:
        raise InputError(f'knots every {step} ns: the spacing must be between {MIN_STEP_NS} '
                         f'and {MAX_STEP_NS} ns')
    if times.size > MAX_KNOTS or (times.size - 1) * step / 1e9 > MAX_DURATION_S:
        raise InputError(f'{times.size} knots every {step / 1e9:g} s: more than {MAX_KNOTS} '
                         f'knots or {MAX_DURATION_S / 86400:g} days')
    t0_ns = int(t0_ns)
    if not 0 < t0_ns < MAX_STAMP_NS:
        raise InputError(f'stamp {t0_ns / 1e9:.3f} s is not between 1970 and 2100 (sent before '
                         "the graph's time had started?)")
    arrays = []
    for name, values, bound in (('positions', positions, MAX_POSITION_RAD),
                                ('velocities', velocities, MAX_VELOCITY_RAD_S),
                                ('accelerations', accelerations, MAX_ACCELERATION_RAD_S2)):
        array = np.asarray(values, dtype=np.float64)
        if array.shape != (times.size, 2):
            raise InputError(f'{name} has shape {array.shape}, expected ({times.size}, 2)')
        if not np.all(np.isfinite(array)):
            raise InputError(f'{name} has non-finite values')
        worst = float(np.max(np.abs(array)))
        if worst > bound:
            raise InputError(f'{name} reach {worst:.6g}, beyond the plausible {bound:.6g}')
        arrays.append(array)
    return Knots(t0_ns, step, *arrays)


def knots_from_message(data, derivatives=True):
    """
    Return the Knots of a serialized trajectory_msgs/JointTrajectory (the graph's reference).

    The one conversion every node that takes the reference uses (controller, plant, metrics,
    supervisor): the CDR bytes of an rclpy ``raw=True`` subscription are decoded into arrays
    (solartrack_bag.wire.decode_joint_trajectory: 0.4 ms for 1441 points, against 18 ms for
    rclpy's message objects), the joints are put in :data:`JOINT_NAMES` order by the
    message's ``joint_names``, and :func:`knots_from_uniform_points` checks the rest.

    Parameters
    ----------
    data : bytes-like
        The serialized message.
    derivatives : bool
        False: take the positions only, with zero rates and accelerations (a start pose).

    Returns
    -------
    Knots
        The knot data.

    Raises
    ------
    ValueError
        solartrack_bag.CdrError for a malformed message, InputError for one that names no
        azimuth or elevation joint, whose points lack them, or that
        :func:`knots_from_uniform_points` refuses.

    """
    from solartrack_bag import wire
    arrays = wire.decode_joint_trajectory(data)
    names = list(arrays.joint_names)
    try:
        index = [names.index(j) for j in JOINT_NAMES]
    except ValueError:
        raise InputError(f'joint_names {names} lack {JOINT_NAMES}') from None
    fields = (('positions', arrays.positions), ('velocities', arrays.velocities),
              ('accelerations', arrays.accelerations))
    picked = []
    for name, values in (fields if derivatives else fields[:1]):
        if values.shape[0] and values.shape[1] <= max(index):
            raise InputError(f'the points have {values.shape[1]} {name} for joint_names {names}')
        picked.append(values[:, index] if values.shape[0] else values.reshape(0, 2))
    if not derivatives:
        picked += [np.zeros_like(picked[0]), np.zeros_like(picked[0])]
    return knots_from_uniform_points(arrays.stamp_ns, arrays.times_ns, *picked)


class ReferenceFollower:
    """
    Evaluate the latest received trajectory at message stamps (controller and metrics nodes).

    Attributes
    ----------
    table : TrajectoryTable or None
        The current pieces (None until a trajectory arrived).
    out : numpy.ndarray
        float64[layout.N_OUT] written by :meth:`evaluate`: [q1*, q2*, qd1*, qd2*, qdd1*,
        qdd2*, sun_up, mode].

    """

    def __init__(self):
        self.table = None
        self.out = np.zeros(lo.N_OUT)

    def set_knots(self, knots):
        """
        Replace the trajectory (raises InputError and keeps the old one on bad knots).

        Parameters
        ----------
        knots : Knots
            Received knot data.

        """
        self.table = table_from_knots(knots)

    def evaluate(self, t_ns):
        """
        Evaluate q*, q*', q*'' at a graph time into :attr:`out`.

        Parameters
        ----------
        t_ns : int
            Graph time, e.g. a measurement's stamp. [ns]

        Returns
        -------
        int
            REF_OK, REF_BEFORE (first knot held, zero rates), or a negative status (REF_NONE,
            REF_EXPIRED, REF_BAD_TIME) with :attr:`out` NaN: no reference.

        """
        table = self.table
        out = self.out
        if table is None:
            out[:] = math.nan
            return REF_NONE
        t_s = table_time_s(t_ns, table.t0_ns)
        if t_s > table.duration_s:
            out[:] = math.nan
            return REF_EXPIRED
        status = kernel.reference_eval_kernel(table.params, table.coeffs, t_s, out)
        if status == lo.STATUS_NAN:
            return REF_BAD_TIME
        return REF_BEFORE if status == lo.STATUS_CLAMPED else REF_OK
