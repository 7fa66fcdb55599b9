"""
The kernels' compiler: numba's ``njit``, or the plain Python function in a lean process.

Every kernel of the numerical core (solartrack_ephemeris, solartrack_sim, solartrack_control
and the engine's metrics) is decorated with :func:`njit` from here, never with numba's
directly. In a normal process that *is* ``numba.njit``: the same options, the same cached
machine code. A process that runs no 1 kHz loop can call :func:`use_python` before it imports
any kernel; the kernels are then the plain Python functions they are written as, and the
process never imports numba (nor scipy, which numba imports for its BLAS check).

Why (issue 18, "lean processes"): numba alone is 68 MB of resident memory, and its first
cached kernel another 50-85 MB (its code generator, and scipy.linalg for the BLAS check).
The sun reference, the metrics node and the supervisor evaluate a few kernels per message,
where Python is fast enough; with numba each of them was a 190-230 MB process.
solartrack_node.entry calls :func:`use_python` for them (``LEAN_NODES`` there).

The two compile the same source, in IEEE double precision, and agree to the bit on the
graph's paths (test/graph/test_graph_equivalence.py compares the lean metrics node with the
engine bit for bit; test/core/test_jit.py compares kernels). Where Python raises and
numba's numpy error model returns inf or NaN (a division by zero, ``math.sqrt`` of a negative),
the kernels already check their inputs first.
"""

import sys

import numpy as np

_STATE = {'python': False, 'made': 0}

#: The scipy modules numba's BLAS check imports (numba.np.arraymath, at the first kernel load).
BLAS_MODULES = ('scipy.linalg.cython_blas', 'scipy.linalg.cython_lapack')


def numba_without_blas():
    """
    Start numba without its BLAS support, so that a kernel process never imports scipy.linalg.

    numba's array library checks for BLAS when it is first loaded (at the first kernel load,
    numba.np.arraymath) by importing scipy.linalg's Cython BLAS, which imports scipy.linalg:
    37 MB of resident memory that only kernels calling ``np.dot`` or ``np.linalg`` need, and
    no kernel of this project does. The check is made here with those two modules hidden, so
    it finds no BLAS; they are visible again afterwards, so code outside the kernels imports
    scipy as usual (the controller's gain design does). A kernel that did use BLAS would fail
    to compile with numba's "scipy 0.16+ is required for linear algebra", not run wrong.
    Called by solartrack_node.entry before a kernel node's imports; a no-op if numba's array
    library is already loaded.
    """
    if 'numba.np.arraymath' in sys.modules:
        return
    hidden = [name for name in BLAS_MODULES if name not in sys.modules]
    for name in hidden:
        sys.modules[name] = None      # import raises ImportError
    try:
        import numba.np.arraymath  # noqa: F401  (runs the BLAS check)
        import numba.np.linalg  # noqa: F401
    finally:
        for name in hidden:
            if sys.modules.get(name, 0) is None:
                del sys.modules[name]


def use_python():
    """
    Make every kernel defined from now on a plain Python function; numba is never imported.

    Raises
    ------
    RuntimeError
        If a kernel was already made with numba in this process (the switch would leave the
        process with both).

    """
    if _STATE['made'] and not _STATE['python']:
        raise RuntimeError('solartrack_core.jit.use_python() must come before the first '
                           f'kernel is defined ({_STATE["made"]} already are, with numba)')
    _STATE['python'] = True


def python_only():
    """Return whether kernels are plain Python functions in this process."""
    return _STATE['python']


def njit(**options):
    """
    Return the kernel decorator: numba's njit with these options, or none after use_python.

    Parameters
    ----------
    **options
        numba.njit's options (``cache=True, error_model='numpy'`` throughout the project).

    """
    def decorate(function):
        _STATE['made'] += 1
        if _STATE['python']:
            function.py_func = function
            return function
        import numba
        return numba.njit(**options)(function)
    return decorate


def vectorize(signatures, **options):
    """
    Return the ufunc decorator: numba's vectorize, or numpy's after use_python.

    Parameters
    ----------
    signatures : list of str
        numba's signatures; with Python the output type is float64 (the only one used).
    **options
        numba.vectorize's options.

    """
    def decorate(function):
        _STATE['made'] += 1
        if _STATE['python']:
            return np.vectorize(function, otypes=[np.float64])
        import numba
        return numba.vectorize(signatures, **options)(function)
    return decorate
