"""
Compile every numba kernel of the workspace into numba's on-disk cache, once.

``python -m solartrack_engine.warm`` (the last step of ``make setup``) runs each kernel on
each argument type it meets: the offline engine's loop for every controller and case, and
the node-side ticks (solartrack_sim.loop.PlantLoop, solartrack_control.loop.ControlLoop,
solartrack_engine.live_metrics.LiveMetrics, the trajectory follower). Afterwards a node loads
its kernels from the cache at start (tens of milliseconds) and never compiles; the second run
of this module reports every kernel as loaded, none compiled.
"""

import sys
import time


def warm(report=print):
    """
    Run every kernel once; return ``(compiled, loaded)`` counts of numba cache misses/hits.

    Parameters
    ----------
    report : callable
        Receives progress lines.

    Returns
    -------
    tuple of int
        Kernels compiled (cache misses) and loaded from the cache (hits) in this process.

    """
    import numba
    from solartrack_control import CONTROLLERS
    from solartrack_control.loop import ControlLoop
    from solartrack_engine import engine
    from solartrack_engine.live_metrics import LiveMetrics
    from solartrack_ephemeris import paper_reference_table, trajectory
    from solartrack_sim import cases
    from solartrack_sim.loop import PlantLoop

    start = time.perf_counter()
    for controller in CONTROLLERS:
        for case in cases.CASES:
            engine.run(engine.Scenario(controller=controller, case=case, start_h=12.0,
                                       end_h=12.0 + 0.05 / 3600.0, log_rate_hz=None,
                                       noise_std_rad=1e-4 if case == 'test_bed' else 0.0,
                                       chunk_s=0.01))
    table = paper_reference_table('cooper', 'follow', 12.0, 12.05)
    knots = trajectory.table_knots(table)
    for controller, spec in CONTROLLERS.items():
        loop = ControlLoop(spec.paper())
        loop.follower.set_knots(knots)
        for k in range(3):
            loop.step(knots.t0_ns + k * 1_000_000, 3.14, 1.3, 1e-3)
    from solartrack_sim.link.board import VirtualBoard
    for case in cases.CASES:
        board = VirtualBoard(cases.plant_setup(case, drive='voltage'), (3.14, 1.3))
        for _ in range(3):
            board.sample()
            board.actuate()
    for case in cases.CASES:
        plant = PlantLoop(cases.plant_setup(case, noise_std_rad=1e-4), (3.14, 1.3), 1e-3,
                          k_start=-1)
        for _ in range(3):
            plant.measure()
            plant.apply(0.0, 0.1)
            plant.advance()
    live = LiveMetrics(settle_s=0.0)
    live.follower.set_knots(knots)
    live.add_truth(knots.t0_ns, (3.14, 1.3, 0.0, 0.0))
    live.add_energy(knots.t0_ns, (0.0,) * 6)
    live.add_estimate(knots.t0_ns, (3.14, 1.3, 0.0, 0.0))
    compiled = loaded = 0
    for module in list(sys.modules.values()):
        if not getattr(module, '__name__', '').startswith('solartrack_'):
            continue
        for value in list(vars(module).values()):
            if isinstance(value, numba.core.registry.CPUDispatcher) and value.__module__ == \
                    module.__name__:
                stats = value.stats
                compiled += sum(stats.cache_misses.values())
                loaded += sum(stats.cache_hits.values())
    report(f'warm: {compiled} kernel signatures compiled, {loaded} loaded from the cache '
           f'({time.perf_counter() - start:.1f} s)')
    return compiled, loaded


def main():
    """Run :func:`warm` (exit status 0)."""
    warm()
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
