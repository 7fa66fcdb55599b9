"""
QoS profiles of the solartrack graph (docs/graph.md, "QoS").

- :data:`LOOP`: the 1 kHz loop topics (``/joint_states``, ``/effort_controller/commands``,
  ``/solartrack/controller_state``, ground truth, energy, ``/clock``): reliable, volatile,
  keep the last 100. Reliable because a lockstep step waits for its messages and a recorder
  must lose none; the depth covers a subscriber stalled for 100 ms at 1 kHz.
- :data:`LATCHED`: the reference trajectory: reliable, transient local, depth 1, so a
  controller started later still receives the current trajectory (as ``/robot_description``).
- :data:`STATUS`: slower status topics (sun reference, metrics): reliable, depth 10.
- :data:`DIAGNOSTICS`: ``/diagnostics`` as diagnostic_updater publishes it (reliable, depth 10).
"""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

LOOP = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                  reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
STATUS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                    reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)
DIAGNOSTICS = STATUS
