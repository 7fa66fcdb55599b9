"""
Studies on Dask: many offline engine runs from one spec (``solartrack sweep``).

- :mod:`.point`: one point of a study, a scenario with its site, day and configuration
  overrides, assembled and run through the offline engine's kernels (pure: no Dask, no ROS);
- :mod:`.spec`: the spec file, parsed and validated into points before anything runs;
- :mod:`.store`: the Parquet results table, written row by row, and the keys already done;
- :mod:`.execute`: the points on a dask.distributed cluster, with progress and resume;
- :mod:`.report`: Pareto fronts, best configurations and sensitivities of a results table.
"""
