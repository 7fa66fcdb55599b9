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
- :data:`LATCHED`: the reference trajectory: reliable, transient local, depth 1, so a
  controller started later still receives the current trajectory (as ``/robot_description``).
- :data:`STATUS`: slower status topics (sun reference, metrics): reliable, depth 10.
- :data:`DIAGNOSTICS`: ``/diagnostics`` as diagnostic_updater publishes it (reliable, depth 10).
"""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

LOOP = QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=1000,
                  reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
LATEST = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
STATUS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                    reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)
DIAGNOSTICS = STATUS
