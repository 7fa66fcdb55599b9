"""
The solartrack graph, described once.

:mod:`.graph` plans it (the nodes, their parameters, the loop's topics and who waits for
whom); :mod:`.up` (``solartrack up``) starts and watches it; ``launch/sim.launch.py`` starts the
same plan under ``ros2 launch``.
"""
