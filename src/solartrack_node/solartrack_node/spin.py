"""
``main()`` of every solartrack node: build, spin, shut down cleanly, fail loudly.

- rclpy's own signal handlers are off; SIGINT and SIGTERM set a flag, the spin loop returns
  within 50 ms, the node's ``shutdown()`` hook runs while the context is still up (the
  recorder closes its bag, the metrics node publishes its last message), and the process
  exits 0 with no traceback.
- A bad parameter or configuration (:class:`~solartrack_node.params.ParameterError`, or the
  ValueError a core's config class raises) ends the start with one line on stderr,
  ``<executable>: error: <message>``, and exit status 2.
- An exception escaping a callback is logged with its traceback and ends the process with
  status 1: a node never dies silently and never keeps running half-broken.

The executor is rclpy's EventsExecutor (measured best at 1 kHz here, docs/graph.md); its
``spin()`` never returns events with these wheels, so the loop calls ``spin_once``.
``SOLARTRACK_EXECUTOR=single`` selects the SingleThreadedExecutor instead (benchmarks).
"""

import gc
import os
import signal
import sys
import threading
import time
import traceback

import rclpy
from rclpy.signals import SignalHandlerOptions
import rclpy.task
from solartrack_node import dds, entry


def settle_memory():
    """
    Collect garbage once and freeze what is left out of later collections.

    A node's heap after start-up (rclpy, numpy, numba, the reference trajectory) holds some
    hundred thousand objects; each full collection of them stalled a 1 kHz loop for several
    milliseconds about once a second (docs/graph.md, "Timing"). Frozen objects are never
    scanned again; the few objects a tick allocates stay in the young generations.
    """
    gc.collect()
    gc.freeze()


def _profiler():
    """Profile the spin loop into $SOLARTRACK_PROFILE.<node>.prof when set (a debugging aid)."""
    if not os.environ.get('SOLARTRACK_PROFILE'):
        return None
    import cProfile
    profile = cProfile.Profile()
    profile.enable()
    return profile


def make_executor(context=None):
    """Return the executor the nodes use (``SOLARTRACK_EXECUTOR``: events or single)."""
    choice = os.environ.get('SOLARTRACK_EXECUTOR', 'events')
    if choice == 'single':
        from rclpy.executors import SingleThreadedExecutor
        return SingleThreadedExecutor(context=context)
    from rclpy.experimental import EventsExecutor
    return EventsExecutor(context=context)


def run(node_factory, args=None, executable=None):
    """
    Run one node until SIGINT, SIGTERM or the node's own end.

    Parameters
    ----------
    node_factory : callable
        Builds the node (raises ParameterError/ValueError on bad parameters). The node may
        define ``finished`` (bool attribute: stop spinning), ``shutdown()`` (called before the
        node is destroyed), ``exit_code`` (int, default 0), and ``drain_s`` with
        ``idle_s()``: after the stop, spin on until nothing arrived for ``drain_s`` (at most
        ten times that), so a recorder takes the messages still queued; ``batch_period_s``:
        a passive consumer (metrics, recorder) sleeps that long between batches of callbacks
        (docs/graph.md: a wake-up costs 100-150 us of CPU here, a queued message 20-30 us);
        ``nice_increment``: such a node lowers its scheduling priority by that much;
        ``poll()``: called after every spin of the loop (the recorder takes its messages
        there).
    args : list of str, optional
        Command-line arguments (``--ros-args ...``).
    executable : str, optional
        Name for error messages (default: the program name).

    Returns
    -------
    int
        Exit status: 0 after a clean stop, 1 after an error in a callback, 2 on bad
        parameters.

    """
    executable = executable or os.path.basename(sys.argv[0])
    stop = threading.Event()

    def handler(signum, frame):
        stop.set()

    dds.use_in_process()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    # Kept until the process ends: a signal during shutdown (a launch stopping everything
    # while this node finishes by itself) must not turn a clean end into a kill.
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, handler)
    if entry.STOPPED.is_set():
        # Stopped while it was still importing (solartrack_node.entry): a clean exit.
        stop.set()
    node = None
    status = 0
    try:
        if stop.is_set():
            return 0
        try:
            node = node_factory()
        except ValueError as error:
            print(f'{executable}: error: {" ".join(str(error).split())}', file=sys.stderr)
            return 2
        executor = make_executor()
        executor.add_node(node)
        settle_memory()
        try:
            apply_realtime([node])
        except ValueError as error:
            print(f'{executable}: error: {error}', file=sys.stderr)
            return 2
        if getattr(node, 'nice_increment', 0):
            # A passive consumer yields the CPU to the loop's nodes; its keep-all queues absorb
            # the delay (docs/graph.md, "Process layout").
            os.nice(node.nice_increment)
        batch_s = getattr(node, 'batch_period_s', 0.0)
        poll = getattr(node, 'poll', None) or (lambda: None)
        never = rclpy.task.Future()
        profile = _profiler()
        try:
            while not stop.is_set() and not getattr(node, 'finished', False) and rclpy.ok():
                if batch_s:
                    # A passive consumer: wake every batch_s and take what queued up, so it
                    # pays one wake-up per batch instead of one per message.
                    time.sleep(batch_s)
                    executor.spin_until_future_complete(never, timeout_sec=0.001)
                else:
                    executor.spin_once(timeout_sec=0.05)
                poll()
        except Exception:  # a bug: say so loudly, stop, exit non-zero
            node.get_logger().fatal(f'unhandled error, stopping:\n{traceback.format_exc()}')
            status = 1
        if profile is not None:
            profile.disable()
            profile.dump_stats(f'{os.environ["SOLARTRACK_PROFILE"]}.{node.get_name()}.prof')
        drain_s = getattr(node, 'drain_s', 0.0)
        if drain_s and status == 0:
            # Take what is still queued (a recorder): until nothing came for drain_s.
            deadline = time.monotonic() + 10.0 * drain_s
            while time.monotonic() < deadline and node.idle_s() < drain_s and rclpy.ok():
                executor.spin_once(timeout_sec=0.01)
                poll()
        status = shut_down(node, status)
        executor.remove_node(node)
        return status
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        # The node is done: a signal from now on (a launch stopping everything just as this
        # node ended by itself) must not kill the exit. Python's own finalisation would put
        # the default handlers back, and a SIGINT then ends the process with status -2.
        for s in (signal.SIGINT, signal.SIGTERM):
            signal.signal(s, signal.SIG_IGN)


def shut_down(node, status):
    """
    Call a node's ``shutdown()``; return the process status that follows.

    Parameters
    ----------
    node : rclpy.node.Node
        The node; ``shutdown()`` and ``exit_code`` are optional.
    status : int
        The status so far (non-zero after an error in a callback).

    Returns
    -------
    int
        ``status`` if non-zero, else 1 if ``shutdown()`` raised (its traceback is logged),
        else the node's ``exit_code`` (0 when it has none).

    """
    try:
        if hasattr(node, 'shutdown'):
            node.shutdown()
    except Exception:
        node.get_logger().error(f'error while shutting down:\n{traceback.format_exc()}')
        status = status or 1
    return status or int(getattr(node, 'exit_code', 0))


def start_loop_thread(node, loop, name, what):
    """
    Start a node's own loop thread; an exception in it stops the node with status 1, loudly.

    The plant's 1 kHz loop and the STM32 bridge's serial thread run beside the executor. An
    exception there would end the thread silently and leave the node spinning without its
    loop: instead its traceback is logged as FATAL, ``node.exit_code`` becomes 1 and
    ``node.finished`` True, which :func:`run` turns into the process's exit.

    Parameters
    ----------
    node : rclpy.node.Node
        The node; it has ``exit_code`` and ``finished`` attributes.
    loop : callable
        The thread's body.
    name : str
        The thread's name.
    what : str
        What failed, for the log line (``'the 1 kHz loop'``).

    Returns
    -------
    threading.Thread
        The started (daemon) thread.

    """
    def body():
        try:
            loop()
        except Exception:
            node.get_logger().fatal(f'{what} failed, stopping:\n{traceback.format_exc()}')
            node.exit_code = 1
            node.finished = True
    thread = threading.Thread(target=body, name=name, daemon=True)
    thread.start()
    return thread


def apply_realtime(nodes):
    """
    Apply the nodes' real-time options (solartrack_node.realtime) to this thread and process.

    Call in the thread that spins the nodes, before the first spin. A node with options has
    a ``realtime_values`` mapping (its ``realtime.*`` parameters). Several nodes (a container,
    one loop thread) lock memory if any asks, and take the highest priority and CPU asked.

    Raises
    ------
    solartrack_node.params.ParameterError
        One line: an option this process is not permitted.

    """
    from solartrack_node import realtime
    asked = [getattr(n, 'realtime_values', None) or {} for n in nodes]
    asked = [a for a in asked if realtime.requested(a)]
    if not asked:
        return
    merged = {'realtime.lock_memory': any(a.get('realtime.lock_memory') for a in asked),
              'realtime.priority': max(a.get('realtime.priority', 0) for a in asked),
              'realtime.cpu': max(a.get('realtime.cpu', -1) for a in asked)}
    done = realtime.apply(merged)
    for node in nodes:
        node.get_logger().info(f'real time: {done}')


def run_with_parameters(node_factory, node_name, parameters, executable=None, ros_args=()):
    """
    Run a node in this process with parameters given as Python values (the CLI commands).

    The values go through a temporary ``--params-file`` (YAML), so strings with any
    characters, lists and floats keep their types, exactly as ``ros2 run ... --ros-args
    --params-file`` would give them.

    Parameters
    ----------
    node_factory : callable
        As for :func:`run`.
    node_name : str
        The node's name (``-r __node:=``).
    parameters : mapping
        Parameter name -> value (float, int, bool, str or a list of one of them).
    executable : str, optional
        Name for error messages.
    ros_args : sequence of str
        More ``--ros-args`` arguments (remappings, ``use_sim_time`` ...).

    Returns
    -------
    int
        The exit status of :func:`run`.

    """
    import tempfile

    import yaml
    with tempfile.TemporaryDirectory(prefix='solartrack-') as tmp:
        path = os.path.join(tmp, 'params.yaml')
        with open(path, 'w', encoding='utf-8') as handle:
            yaml.safe_dump({'/**': {'ros__parameters': dict(parameters)}}, handle)
        return run(node_factory, ['--ros-args', '-r', f'__node:={node_name}',
                                  '--params-file', path, *ros_args], executable=executable)
