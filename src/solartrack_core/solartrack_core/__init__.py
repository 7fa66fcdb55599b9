"""
What every numerical core of the workspace shares (no ROS, no other solartrack package).

- :mod:`.jit`: the kernels' compiler: numba's ``njit``, or the plain Python function in a
  lean process (``jit.use_python()`` before any kernel is defined);
- :mod:`.checks`: the field checks of the configuration dataclasses, each raising the
  package's own error with the field and the value named.
"""
