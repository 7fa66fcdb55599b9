"""
Recovery runs: a controller started on, or a given offset away from, the reference.

What a tracker owner asks of a controller after a start, a fault or an operator's move: how
long until the true error is inside the paper's 0.5 deg band and stays there, how far it
overshoots, and how long the actuator saturates. The errors are the true ones (ground truth
minus reference, not the encoder's), from the offline engine logged at every sample.
benchmarks/bench_recovery.py prints the table; test/tools/test_recovery.py asserts the bounds.
"""

import math
from typing import NamedTuple

import numpy as np
from solartrack_control import layout as cl
from solartrack_engine import engine

#: The paper's tracking requirement (Section 1, "0.5 degrees"). [rad]
BAND_RAD = math.radians(0.5)


class Recovery(NamedTuple):
    """What one recovery run measured (per axis where a pair)."""

    controller: str
    case: str
    start_h: float
    offset_rad: tuple          # (azimuth, elevation) start offset [rad]
    duration_s: float
    in_band_s: float           # from this time on both axes stay inside the band [s]; inf: never
    overshoot: float           # largest excursion past the reference, over the initial error
    saturated_until_s: float   # last sample with a saturated command, plus one sample [s]
    max_error_rad: tuple       # largest |true error| per axis over the run [rad]
    max_error_after_rad: tuple  # the same from `after_s` on [rad]
    after_s: float
    error_at_rad: dict         # {t_s: (az, el) true error} at the asked-for instants [rad]
    reference_at_rad: dict     # {t_s: (az, el) reference} at the same instants [rad]

    @property
    def farthest_rad(self):
        """Return the largest distance from the reference over the run, on any axis [rad]."""
        return max(self.max_error_rad)


def run(controller, case='undisturbed', start_h=8.0, offset_rad=(0.0, 0.0), duration_s=10.0,
        after_s=3.0, at_s=(), controller_start='measurement', **scenario_fields):
    """
    Run one recovery and measure it.

    Parameters
    ----------
    controller : str
        ``algorithm`` or ``algorithm:preset``.
    case : str
        Simulated case.
    start_h : float
        Local solar time of the start. [h]
    offset_rad : tuple of float
        Start offset (azimuth, elevation) from the reference, the mount at rest. [rad]
    duration_s : float
        Run length. [s]
    after_s : float
        ``max_error_after_rad`` counts from this time. [s]
    at_s : sequence of float
        Instants at which the true error is reported. [s]
    controller_start : {'measurement', 'reference'}
        ``'measurement'``: the controller starts bumpless from the first measurement, as the
        node and the engine start it; ``'reference'``: its state starts on the reference, as
        a state held over a fault while the mount moved (docs/control.md section 5.1).
    **scenario_fields
        Further :class:`solartrack_engine.engine.Scenario` fields.

    Returns
    -------
    Recovery
        The measures.

    """
    scenario = engine.Scenario(controller=controller, case=case, start_h=start_h,
                               end_h=start_h + duration_s / 3600.0, log_rate_hz=None,
                               settle_s=0.0, start_offset_rad=tuple(offset_rad),
                               chunk_s=min(60.0, duration_s), **scenario_fields)
    initial = None
    if controller_start == 'reference':
        from solartrack_control import parse_controller

        assembly = engine.assemble(scenario)
        initial = engine.initial_state(assembly)
        q_ref = initial.x[:2] - np.asarray(scenario.start_offset_rad)
        spec = parse_controller(scenario.controller)[0]
        ctl = spec.init_state(assembly.controller_config, q_ref)
        initial.ctl[:] = ctl
        result = engine.run(assembly, initial=initial)
    elif controller_start == 'measurement':
        result = engine.run(scenario)
    else:
        raise ValueError(f'controller_start={controller_start!r} must be measurement or '
                         'reference')
    log = result.log
    dt = scenario.dt_s
    t = log[:, engine.L_STEP] * dt
    err = log[:, engine.L_X:engine.L_X + 2] - log[:, engine.L_REF:engine.L_REF + 2]
    outside = np.nonzero(np.abs(err).max(axis=1) > BAND_RAD)[0]
    if outside.size == 0:
        in_band = 0.0
    elif outside[-1] == len(t) - 1:
        in_band = math.inf
    else:
        in_band = float(t[outside[-1] + 1])
    overshoot = 0.0
    for axis in range(2):
        e0 = offset_rad[axis]
        if abs(e0) > BAND_RAD:
            overshoot = max(overshoot, float(np.max(-math.copysign(1.0, e0) * err[:, axis]))
                            / abs(e0))
    sat = log[:, engine.L_CTRL + cl.OUT_SATURATED:engine.L_CTRL + cl.OUT_SATURATED + 2]
    sat_rows = np.nonzero(sat.max(axis=1) > 0.5)[0]
    saturated_until = float(t[sat_rows[-1]] + dt) if sat_rows.size else 0.0
    late = t >= after_s
    at = {}
    ref_at = {}
    for instant in at_s:
        row = int(np.argmin(np.abs(t - instant)))
        at[float(instant)] = (float(err[row, 0]), float(err[row, 1]))
        ref_at[float(instant)] = (float(log[row, engine.L_REF]),
                                  float(log[row, engine.L_REF + 1]))
    return Recovery(scenario.controller, case, start_h, tuple(offset_rad), duration_s, in_band,
                    max(overshoot, 0.0), saturated_until,
                    tuple(float(v) for v in np.abs(err).max(axis=0)),
                    tuple(float(v) for v in (np.abs(err[late]).max(axis=0) if late.any()
                                             else (math.nan, math.nan))),
                    after_s, at, ref_at)
