"""
The nodes' console entry points: a stop signal during start-up is a clean exit.

A node's imports (rclpy, numpy, numba's cached kernels) take a second or more. Python's
default SIGINT handler turns a Ctrl-C in that second into a KeyboardInterrupt traceback and a
kill (measured: Ctrl-C on ``ros2 launch`` while the nodes started left "process has died
[exit code -2]" for the plant and the controller). Every node's executable therefore starts
here: the first thing it does is take SIGINT and SIGTERM, then it imports the node's module
and runs its ``main``. A signal that came before :func:`solartrack_node.spin.run` took over is
remembered in :data:`STOPPED`, and ``run`` then stops the node at once and exits 0.

``python -m solartrack_node.entry MODULE`` runs ``MODULE:main`` the same way (``solartrack
up`` starts its nodes so).

Lean processes: the nodes in :data:`LEAN_NODES` run no 1 kHz kernel loop, so their kernels are
plain Python (solartrack_core.jit.use_python, called before the node's imports) and the
process never imports numba or scipy: 70-85 MB instead of 190-230 MB (benchmarks/
bench_graph.py prints each node's memory). The other nodes start numba without its BLAS check
(solartrack_core.jit.numba_without_blas), which would import scipy.linalg.

Test hook: ``SOLARTRACK_TEST_IMPORT_DELAY="plant=5"`` makes the named nodes wait that long
before their imports, so that a test can stop them there on purpose.
"""

import importlib
import os
import signal
import sys
import threading
import time

#: The test hook's environment variable (see the module docstring).
IMPORT_DELAY_ENV = 'SOLARTRACK_TEST_IMPORT_DELAY'

#: Set by a SIGINT or SIGTERM that arrived before the node's own handler was in place.
STOPPED = threading.Event()


def _remember(signum, frame):
    STOPPED.set()


#: The nodes whose kernels run as plain Python (see the module docstring): the sun reference
#: (a few evaluations per published message), the metrics node (one accumulator update per
#: sample), the supervisor (a plan per request) and the bag nodes (no kernels).
LEAN_NODES = frozenset({'sun_reference', 'metrics', 'supervisor', 'recorder', 'player'})


def launch(target):
    """Run ``package.module:function`` (default function ``main``) with the early handler."""
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, _remember)
    module, _, function = target.partition(':')
    name = module.rsplit('.', 1)[-1]
    from solartrack_core import jit
    if name in LEAN_NODES:
        jit.use_python()
    else:
        jit.numba_without_blas()
    for item in os.environ.get(IMPORT_DELAY_ENV, '').split(','):
        key, _, value = item.partition('=')
        if key.strip() == name and value.strip():
            time.sleep(float(value))
    main = getattr(importlib.import_module(module), function or 'main')
    return main()


def _entry(target):
    def main():
        return launch(target)
    main.__doc__ = f'Run {target} (a stop signal during start-up is a clean exit).'
    return main


#: Each node executable and the ``module:function`` it runs (the packages' setup.py name
#: ``solartrack_node.entry:<executable>``).
NODES = {
    'plant': 'solartrack_sim.nodes.plant:main',
    'stm32_bridge': 'solartrack_sim.nodes.stm32_bridge:main',
    'controller': 'solartrack_control.nodes.controller:main',
    'sun_reference': 'solartrack_ephemeris.nodes.sun_reference:main',
    'metrics': 'solartrack_engine.nodes.metrics:main',
    'supervisor': 'solartrack_supervisor.nodes.supervisor:main',
    'recorder': 'solartrack_bag.nodes.recorder:main',
    'player': 'solartrack_bag.nodes.player:main',
}
plant = _entry(NODES['plant'])
stm32_bridge = _entry(NODES['stm32_bridge'])
controller = _entry(NODES['controller'])
sun_reference = _entry(NODES['sun_reference'])
metrics = _entry(NODES['metrics'])
supervisor = _entry(NODES['supervisor'])
recorder = _entry(NODES['recorder'])
player = _entry(NODES['player'])

if __name__ == '__main__':
    sys.argv.pop(0)
    target = sys.argv[0]
    sys.argv[0] = target.partition(':')[0].rsplit('.', 1)[-1]     # the node's name, as ros2 run
    sys.exit(launch(target))
