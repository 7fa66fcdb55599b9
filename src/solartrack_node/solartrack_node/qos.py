"""
QoS profiles of the solartrack graph (docs/graph.md, "QoS").

- :data:`LOOP`: the 1 kHz loop topics (``/joint_states``, ``/effort_controller/commands``,
  ``/solartrack/controller_state``, ground truth, energy, ``/clock``): reliable, volatile,
  keep all. Reliable because a lockstep step waits for its messages; keep-all because the
  metrics node and the recorder must lose none: with keep-last 100 a recorder that fell
  behind lost 93 % of a burst, with keep-all it lost none and the publisher was slowed down
  instead (Fast DDS blocks a keep-all writer whose readers' histories are full): in lockstep
  the run then goes at the pace of its slowest consumer, as a lossless simulation must
  (docs/graph.md, "QoS").
- :data:`LATEST`: a realtime loop's own input (the controller's measurements, the plant's
  commands): reliable, keep the last 1. A realtime tick acts on the newest sample; a backlog
  of old ones would only be stale (measured: with keep-all, a stall of the 2-core machine
  left the controller working through a queue of measurements older than 10 ms).
- :data:`OBSERVER`: a consumer off the loop's critical path that needs the newest sample only
  (the supervisor's joint states and controller state; a viewer): best effort, keep the last
  1. A reliable reader that stops acknowledging (a paused process: SIGSTOP, a debugger, a
  swapped-out VM) fills the keep-all writer's history and blocks the loop's publications
  (issue 18: a supervisor paused for 5.5 s blocked the lockstep plant); the writer never
  waits for a best-effort reader.
- :data:`LATCHED`: the reference trajectory: reliable, transient local, depth 1, so a
  controller started later still receives the current trajectory (as ``/robot_description``).
- :data:`STATUS`: slower status topics (sun reference, metrics): reliable, depth 10.
- :data:`DIAGNOSTICS`: ``/diagnostics`` as diagnostic_updater publishes it (reliable, depth 10).
"""

import time

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

LOOP = QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=1000,
                  reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
LATEST = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
OBSERVER = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                      reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE)
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
STATUS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                    reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)
DIAGNOSTICS = STATUS


def publish_waiting(publisher, data, timeout_s=60.0):
    """
    Publish on a keep-all topic, waiting while a slow reader's history is full.

    Fast DDS blocks a keep-all writer whose readers have not taken their samples, and gives
    up after 100 ms with "cannot publish data" (measured: a niced metrics node under the full
    test suite's load). In lockstep waiting is right (the run goes at its slowest consumer's
    pace), so the publication is retried until it succeeds or ``timeout_s`` passed.

    Parameters
    ----------
    publisher : rclpy.publisher.Publisher
        The publisher.
    data : bytes or message
        What to publish.
    timeout_s : float
        Longest total wait before the error is raised. [s]

    Returns
    -------
    int
        How many attempts failed before it went out.

    """
    from rclpy._rclpy_pybind11 import RCLError

    deadline = time.monotonic() + timeout_s
    failures = 0
    while True:
        try:
            publisher.publish(data)
            return failures
        except RCLError:
            failures += 1
            if time.monotonic() > deadline:
                raise
            time.sleep(0.001)
