"""
The shell every solartrack rclpy node is built on (docs/graph.md, "Node shells").

- :mod:`~solartrack_node.params`: parameters declared from :class:`Param` specs with
  descriptors; one-line :class:`ParameterError` on bad values; dataclass <-> parameters.
- :mod:`~solartrack_node.diagnostics`: the node's own health on ``/diagnostics``.
- :mod:`~solartrack_node.qos`: the graph's QoS profiles.
- :mod:`~solartrack_node.timing`: per-tick period, compute time and latency statistics
  (pure Python, no clock read: times are passed in).
- :mod:`~solartrack_node.spin`: ``main()`` of every node: EventsExecutor, clean shutdown on
  SIGINT and SIGTERM (exit 0, no traceback), a one-line error and exit 2 on bad parameters.
"""
