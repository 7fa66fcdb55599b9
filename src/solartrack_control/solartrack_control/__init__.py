"""
Tracking controllers of solartrack: adaptive ADRC, ASSC, LADRC and PID.

The adaptive active disturbance rejection controller of S. I. Palomino-Resendiz et al.,
"Adaptive Active Disturbance Rejection Control of Solar Tracking Systems with Partially Known
Model", Mathematics 9 (2021) 2871, doi:10.3390/math9222871, and the three controllers it is
compared with. Every controller is a numba kernel
``kernel(params, state, inputs, dt_s, state_out, out)`` with the output layout of
:mod:`solartrack_control.layout`, wrapped by :func:`step`. docs/control.md records how the
paper's ambiguities were resolved.
"""

from solartrack_control.adaptive import AadrcConfig, AsscConfig
from solartrack_control.api import (
    configure,
    Controller,
    controller_names,
    CONTROLLERS,
    ControllerSpec,
    ControlOutput,
    decode,
    init_state,
    KIND_AADRC,
    KIND_ASSC,
    KIND_LADRC,
    KIND_PID,
    parse_controller,
    PRESET_SEPARATOR,
    service_name,
    spec_for,
    step,
)
from solartrack_control.errors import ConfigError, ControlError, GainError, MeasurementError
from solartrack_control.ladrc import LadrcConfig
from solartrack_control.model import NominalModel
from solartrack_control.pid import PidConfig

__all__ = [
    'AadrcConfig', 'AsscConfig', 'CONTROLLERS', 'ConfigError', 'ControlError', 'ControlOutput',
    'Controller', 'ControllerSpec', 'GainError', 'KIND_AADRC', 'KIND_ASSC', 'KIND_LADRC',
    'KIND_PID', 'LadrcConfig', 'MeasurementError', 'NominalModel', 'PRESET_SEPARATOR',
    'PidConfig', 'configure', 'controller_names', 'decode', 'init_state', 'parse_controller',
    'service_name', 'spec_for', 'step',
]
