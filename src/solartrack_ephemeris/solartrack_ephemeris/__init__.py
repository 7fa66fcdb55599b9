"""
Sun position and the two-axis tracker's joint reference (solartrack_ephemeris).

Pure numerical core (numpy, scipy, numba; pvlib for SPA, imported only by ``spa`` and where an
SPA table is built): no ROS imports.

- ``cooper``: Cooper's declination and hour angle as the paper's Section 4.1 uses them.
- ``spa``: NREL's SPA through pvlib, refraction and incidence.
- ``geometry``: azimuth/elevation with exact derivatives, great-circle pointing error.
- ``table``: the precomputed reference table, ``kernel``: its jitted evaluators,
  ``layout``: their array layouts and the SunReference.msg numbers.
- ``paper``: the paper's scenario; ``compare``: Cooper against SPA; ``cli``: ``solartrack sun``.

The kernels are compiled by solartrack_core.jit (numba, or plain Python in a lean process).
The names below are loaded on first use (PEP 562), so that importing one submodule defines no
other's kernels: a lean process must be able to choose plain Python before any is made.
"""

import importlib

#: Each exported name and the submodule that defines it.
_EXPORTS = {
    'ArgumentError': 'errors', 'BuildError': 'errors', 'ConfigError': 'errors',
    'EphemerisError': 'errors', 'InputError': 'errors',
    'pointing_error_kernel': 'geometry', 'pointing_error_rad': 'geometry',
    'reference_eval_kernel': 'kernel', 'sun_eval_kernel': 'kernel',
    'ALGORITHM_COOPER': 'layout', 'ALGORITHM_SPA': 'layout', 'MODE_KEYHOLE': 'layout',
    'MODE_STOW': 'layout', 'MODE_TRACK': 'layout', 'MODE_TRANSITION': 'layout',
    'N_OUT': 'layout',
    'paper_config': 'paper', 'paper_reference_table': 'paper', 'paper_start_ns': 'paper',
    'build_reference_table': 'table', 'evaluate': 'table', 'evaluate_sun': 'table',
    'Reference': 'table', 'ReferenceConfig': 'table', 'ReferenceTable': 'table',
}

__all__ = sorted(_EXPORTS)


def __getattr__(name):
    """Load an exported name from its submodule on first use (PEP 562)."""
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
    value = getattr(importlib.import_module(f'{__name__}.{module}'), name)
    globals()[name] = value
    return value


def __dir__():
    """List the exported names with the loaded ones."""
    return sorted(set(globals()) | set(_EXPORTS))
