"""
Run several solartrack nodes in one process, on one executor (a Python component container).

``python -m solartrack_node.container solartrack_sim.nodes.plant:PlantNode
solartrack_control.nodes.controller:ControllerNode --ros-args --params-file graph.yaml``

The nodes stay separate ROS nodes (own names, parameters, topics, diagnostics); only the
process is shared, as in a rclcpp component container. A lockstep exchange between two nodes
of one process needs no wake-up of another process, which is the layout ``solartrack up
--layout composed`` measures (docs/graph.md, "Process layout"). The container stops when any
node is finished, runs every node's ``shutdown()``, and exits as
:func:`solartrack_node.spin.run` does.
"""

import importlib
import signal
import sys
import threading
import traceback

import rclpy
from rclpy.signals import SignalHandlerOptions
from solartrack_node import dds
from solartrack_node.spin import apply_realtime, make_executor, settle_memory, shut_down


def _factory(spec):
    module, _, name = spec.partition(':')
    if not name:
        raise ValueError(f'{spec!r}: expected module:Class')
    return getattr(importlib.import_module(module), name)


def run(specs, args=None):
    """
    Build the nodes named ``module:Class`` and spin them together until a stop.

    Returns
    -------
    int
        0 after a clean stop, 1 after an error in a callback, 2 on bad parameters.

    """
    stop = threading.Event()
    dds.use_in_process()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, lambda signum, frame: stop.set())
    nodes = []
    status = 0
    try:
        try:
            for spec in specs:
                nodes.append(_factory(spec)())
        except ValueError as error:
            print(f'container: error: {" ".join(str(error).split())}', file=sys.stderr)
            return 2
        executor = make_executor()
        for node in nodes:
            executor.add_node(node)
        settle_memory()
        try:
            apply_realtime(nodes)
        except ValueError as error:
            print(f'container: error: {error}', file=sys.stderr)
            return 2
        try:
            while not stop.is_set() and rclpy.ok() and not any(
                    getattr(node, 'finished', False) for node in nodes):
                executor.spin_once(timeout_sec=0.05)
        except Exception:
            nodes[0].get_logger().fatal(f'unhandled error, stopping:\n{traceback.format_exc()}')
            status = 1
        for node in nodes:
            status = shut_down(node, status)
        return status
    finally:
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()


def main(argv=None):
    """Run the container: node specs first, then ROS arguments."""
    from solartrack_core import jit
    jit.numba_without_blas()     # the container runs the kernel nodes (solartrack_node.entry)
    argv = sys.argv[1:] if argv is None else argv
    specs = [a for a in argv if ':' in a and not a.startswith('-')
             and '--ros-args' not in argv[:argv.index(a)]]
    rest = [a for a in argv if a not in specs]
    raise SystemExit(run(specs, ['container'] + rest))


if __name__ == '__main__':
    main()
