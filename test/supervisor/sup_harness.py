"""Builders shared by the supervisor tests: a synthetic sun reference with exact derivatives."""

import math

import numpy as np
from solartrack_supervisor import shaping

#: Sun rates of the synthetic reference, about the paper's at mid-morning. [rad/s]
SUN_RATE_RAD_S = (6.0e-5, 4.0e-5)


def synthetic_sun(duration_s=7200.0, step_s=10.0, q0=(1.8, 0.6), rate=SUN_RATE_RAD_S,
                  wobble_rad=0.02, period_s=1800.0):
    """
    Return a SunReference of a smooth path with known derivatives (not the table's code).

    q(t) = q0 + rate t + wobble sin(2 pi t / period): q', q'' analytic.
    """
    t = np.arange(0.0, duration_s + step_s / 2, step_s)
    w = 2.0 * math.pi / period_s
    pos = np.stack([q0[i] + rate[i] * t + wobble_rad * np.sin(w * t) for i in range(2)], 1)
    vel = np.stack([rate[i] + wobble_rad * w * np.cos(w * t) for i in range(2)], 1)
    acc = np.stack([-wobble_rad * w * w * np.sin(w * t) for _ in range(2)], 1)
    return shaping.SunReference(step_s, pos, vel, acc)


def sun_exact(t_s, q0=(1.8, 0.6), rate=SUN_RATE_RAD_S, wobble_rad=0.02, period_s=1800.0):
    """Return the synthetic path's exact (2, 3) state."""
    w = 2.0 * math.pi / period_s
    return np.array([[q0[i] + rate[i] * t_s + wobble_rad * math.sin(w * t_s),
                      rate[i] + wobble_rad * w * math.cos(w * t_s),
                      -wobble_rad * w * w * math.sin(w * t_s)] for i in range(2)])
