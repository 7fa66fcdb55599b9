"""
The offline engine and the tracking and energy metrics.

- :mod:`.engine`: the closed loop of the cores (sun reference, controller, plant) over a day,
  chunked in numba; :mod:`.simulate` is ``solartrack simulate``, :mod:`.runbag` writes a run
  as the graph's bag;
- :mod:`.metrics`: the tracking and energy metrics; :mod:`.live_metrics` the same, sample by
  sample, for the metrics node (:mod:`.nodes.metrics`);
- :mod:`.replay` (``solartrack replay``), :mod:`.recovery` (the recovery runs),
  :mod:`.board_run` (the engine through the virtual board's link), :mod:`.controller_args`,
  :mod:`.irradiance` (the clear-sky DNI), :mod:`.warm` (numba's caches).
"""
