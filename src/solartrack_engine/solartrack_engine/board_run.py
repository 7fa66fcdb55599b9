"""
A run through the virtual board in lockstep, in one process: the serial path without the pty.

The lockstep graph (``solartrack board`` + ``solartrack up --plant board``) runs at about real
time, so a 12 h day through it takes 12 h. This runner closes the same loop in one process
and about 20x faster, every period:

1. the :class:`solartrack_sim.link.board.VirtualBoard` latches its encoders and runs its watchdog
   (``sample``); its TELEMETRY frame is encoded to bytes and decoded by the host's
   :class:`solartrack_sim.link.protocol.Decoder`, as the bridge receives it;
2. the bridge's :class:`solartrack_sim.link.bridge.BridgeConfig` turns the counts into angles;
3. the controller kernel (the node's and the engine's) takes them with the sun reference (the
   engine's reference table) and returns the torque;
4. the bridge's conversion makes it a duty (``drive='duty'``, the paper's PWM drive, no
   back-EMF compensation) or a current setpoint (``drive='current'``, the board's current
   loop); the COMMAND frame is encoded, decoded by the board's decoder and given to the
   watchdog;
5. the board drives the period (``actuate``); the true state at the period start and the
   energy terms of the period feed the engine's metrics accumulator.

What it leaves out of the graph: the pty, DDS, the bridge node's housekeeping (homing is the
identity on the virtual board, whose counts are absolute) and the quintic knots of the sun
reference node (the graph's reference equals the engine's table, test_graph_lockstep.py). What
it keeps: every integer the serial link carries (counts, duties, currents), the board's
watchdog and its plant. test/protocol/test_board_run.py checks it against the engine.
"""

import math
import time
from typing import NamedTuple

import numpy as np
from solartrack_cli.errors import ScenarioError
from solartrack_control import layout as cl
from solartrack_ephemeris import kernel as ek
from solartrack_ephemeris import layout as el
from solartrack_sim import cases as scases
from solartrack_sim import tick as tk
from solartrack_sim.link import board as sb
from solartrack_sim.link import protocol as p
from solartrack_sim.link.bridge import BridgeConfig

from . import engine
from . import metrics as mt

DRIVES = ('duty', 'current')


class BoardRun(NamedTuple):
    """Metrics of a run through the virtual board, and its link's counts."""

    metrics: object              # metrics.Metrics, whole window
    metrics_settled: object      # metrics.Metrics, after scenario.settle_s
    periods: int
    frames_dropped: int
    board_status: int            # the watchdog's status bits at the end
    duty_saturated: int
    wall_s: float


def _default_drive(case):
    return 'duty' if case == 'test_bed' else 'current'


def run(scenario, drive=None, progress=None, progress_every_s=3600.0):
    """
    Run ``scenario`` through the virtual board, one period at a time.

    Parameters
    ----------
    scenario : solartrack_engine.engine.Scenario
        The run (its controller, case, window, settle time, start offset and seed). Its dt_s
        is the board's period.
    drive : str or None
        ``'duty'`` or ``'current'``; None: duty for the test_bed case (its voltage-mode
        drive, as the engine models it), the current loop otherwise (the paper's torque).
    progress : callable or None
        Called with one line every ``progress_every_s`` of simulated time.
    progress_every_s : float
        Simulated time between progress lines. [s]

    Returns
    -------
    BoardRun
        The engine's metrics of the true state, and the link's counts.

    Raises
    ------
    solartrack_cli.errors.ScenarioError
        If the drive is unknown.
    solartrack_sim.errors.IntegrationError
        If the board's plant integration failed.

    """
    drive = drive or _default_drive(scenario.case)
    if drive not in DRIVES:
        raise ScenarioError(f'drive={drive!r}: must be one of {", ".join(DRIVES)}')
    asm = engine.assemble(scenario)
    spec, _ = engine.parse_controller(scenario.controller)
    kernel = spec.kernel
    ctl_p = asm.arrays['ctl_p']
    ref_p, ref_c = asm.arrays['ref_p'], asm.arrays['ref_c']
    dt_s = scenario.dt_s
    period_us = int(round(dt_s * 1e6))
    dt_ns = period_us * 1000
    n = int(round((scenario.end_h - scenario.start_h) * 3600.0 / dt_s))
    ref = np.zeros(el.N_OUT)
    ek.reference_eval_kernel(ref_p, ref_c, 0.0, ref)
    q0 = (ref[0] + scenario.start_offset_rad[0], ref[1] + scenario.start_offset_rad[1])
    setup = scases.plant_setup(scenario.case, scenario.sensor, scenario.noise_std_rad,
                               drive='voltage')
    board = sb.VirtualBoard(setup, q0, period_us=period_us, seed=scenario.seed)
    cfg = BridgeConfig()
    flags = p.ENABLE | (p.CURRENT if drive == 'current' else 0)
    host_rx, board_rx = p.Decoder(accept='board'), p.Decoder(accept='host')
    inputs = np.zeros(cl.N_IN)
    out = np.zeros(cl.N_OUT)
    acc = np.zeros(mt.N_ACC)
    terms = np.zeros(tk.N_TERMS)
    x = np.zeros(4)
    q_ref = np.zeros(2)
    x_hat = np.zeros(4)
    state = None
    saturated = 0
    every = max(1, int(round(progress_every_s / dt_s)))
    t0 = time.monotonic()
    for k in range(n):
        t_s = float(k * dt_ns) / 1e9
        tel = board.sample()
        frames = host_rx.feed(p.encode(tel, k % p.SEQ_MOD))
        tel = frames[0].message
        supply_v = tel.supply_mv / 1000.0
        inputs[0] = cfg.angle_rad(0, tel.counts0)
        inputs[1] = cfg.angle_rad(1, tel.counts1)
        if state is None:
            # Bumpless from the first measurement, as the controller node starts.
            state = np.asarray(spec.init_state(asm.controller_config, inputs[0:2]),
                               dtype=np.float64).copy()
        ek.reference_eval_kernel(ref_p, ref_c, t_s, ref)
        inputs[2:8] = ref[0:6]
        kernel(ctl_p, state, inputs, dt_s, state, out)
        u0, u1 = out[cl.OUT_EFFORT], out[cl.OUT_EFFORT + 1]
        if drive == 'duty':
            (d0, s0), (d1, s1) = (cfg.duty(0, u0, math.nan, supply_v),
                                  cfg.duty(1, u1, math.nan, supply_v))
        else:
            (d0, s0), (d1, s1) = cfg.current(0, u0), cfg.current(1, u1)
        saturated += s0 or s1
        for frame in board_rx.feed(p.encode(p.Command(flags, d0, d1), k % p.SEQ_MOD)):
            board.watchdog.command(board.t_us, frame.seq, frame.message)
        x[:] = board.plant.x
        board.actuate()
        tk.energy_terms_kernel(board.plant.act_out, x, terms)
        q_ref[0], q_ref[1] = ref[0], ref[1]
        x_hat[:] = out[cl.OUT_X_HAT:cl.OUT_X_HAT + 4]
        mt.accumulate_kernel(acc, dt_s, t_s, scenario.settle_s, x, q_ref, x_hat, terms)
        if progress is not None and (k + 1) % every == 0:
            settled = mt.decode(acc, 1)
            wall = time.monotonic() - t0
            progress(f'board run: {scenario.start_h + (k + 1) * dt_s / 3600.0:6.2f} h '
                     f'({100.0 * (k + 1) / n:5.1f} %), {wall / 60.0:5.1f} min, '
                     f'{(k + 1) * dt_s / max(wall, 1e-9):5.1f}x real time; settled max az/el '
                     f'{math.degrees(settled.error_max_abs_rad[0]):.3f} / '
                     f'{math.degrees(settled.error_max_abs_rad[1]):.3f} deg')
    return BoardRun(mt.decode(acc, 0), mt.decode(acc, 1), n,
                    host_rx.bad + board_rx.bad, board.watchdog.status, saturated,
                    time.monotonic() - t0)
