"""
The supervisor: the tracker's modes and the plans that move it between them.

- :mod:`.core`: the mode machine (TRACK, STOW, MANUAL, FAULT) and its plans, pure (no clock,
  no ROS);
- :mod:`.shaping`: the quintic bridges and the slices of the sun's path the plans are made of;
- :mod:`.nodes.supervisor`: the node shell, with its message glue
  (:mod:`.nodes.supervisor_messages`).
"""
