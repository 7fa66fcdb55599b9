"""
Define one filled sample of every solartrack_msgs message, and build and compare instances.

Every field gets a value that differs from its default and from the other fields, so a field
dropped, swapped or truncated anywhere (DDS, CDR, a bag) shows. Floats are compared exactly:
CDR carries IEEE 754 doubles bit for bit. Used by test/graph (two processes over DDS) and
test/infra/test_msgs.py (CDR against the independent rosbags codec); no ROS import here, so the
module also loads where only the data is needed.
"""

import math

NAN = float('nan')

# 2021-04-03 (day n = 93 of the paper's Section 4.1) 14:00:00.123456789 UTC.
_STAMP = {'stamp': {'sec': 1617458400, 'nanosec': 123456789}, 'frame_id': 'tracker_base'}

SAMPLES = {
    'SunReference': {
        'header': _STAMP,
        'algorithm': 1,          # ALGORITHM_SPA
        'mode': 3,               # MODE_KEYHOLE
        'sun_up': True,
        'azimuth_rad': 4.71238898038469,
        'elevation_rad': 1.2217304763960306,
        'q_ref_rad': [7.853981633974483, 1.2217304763960306],  # unwrapped: q1* > 2 pi
        'qd_ref_rad_s': [7.27220521664304e-05, -3.1e-05],
        'qdd_ref_rad_s2': [-1.5e-09, 2.5e-10],
    },
    'ControllerState': {
        'header': _STAMP,
        'controller': 'aadrc',
        'q_ref_rad': [1.25, 0.5],
        'q_meas_rad': [1.2503, 0.4998],
        'tracking_error_rad': [0.0003, -0.0002],
        'x_hat': [1.2502, 0.4999, 7.2e-05, -3.0e-05],
        'disturbance_hat_rad_s2': [-0.031, -9.5],
        'observer_gain_rows': 4,
        # L* of Section 4.1, 4 x 2 row-major: the transpose of (L*)^T.
        'observer_gain': [400.0, 0.0, 0.0, 400.0, 1.4e4, 0.0, 0.0, 4.5e4],
        'lambda_hat_cols': 5,
        'lambda_hat': [0.1, -0.2, 0.3, -0.4, 0.5, -0.6, 0.7, -0.8, 0.9, -1.0],
        'gram_condition_number': 1.5e6,
        'effort_unsaturated_nm': [9.75, -0.3125],
        'effort_nm': [9.0, -0.3125],
        'saturated': [True, False],
        'fault': True,
        'fault_code': 2,
        'compute_time_s': 4.2e-05,
        'period_error_s': -1.5e-05,
        'input_latency_s': 2.1e-04,
    },
    'Energy': {
        'header': _STAMP,
        'effort_squared_nm2': [0.0625, 0.140625],
        'mechanical_power_w': [1.8e-05, -2.2e-06],
        'electrical_power_w': [0.75, 1.125],
        'control_effort_nm2_s': [2700.5, 6075.25],
        'mechanical_energy_j': [0.7776, 0.095],
        'electrical_energy_j': [343260.0, 340848.0],  # 95.35 Wh and 94.68 Wh (Section 4.3)
    },
    'TrackingMetrics': {
        'header': _STAMP,
        'samples': 2**64 - 3,    # the top of the uint64 range
        'duration_s': 43200.0,
        'error_rms_rad': [0.0021, 0.0017],
        'error_max_abs_rad': [0.0087, 0.0079],
        'pointing_error_rms_rad': 0.0024,
        'pointing_error_max_rad': 0.0091,
        'estimation_index': NAN,  # NaN without ground truth: must survive the trip
        'dni_loss_wh_m2': 0.0123,
    },
    'SupervisorMode': {
        'header': _STAMP,
        'mode': 1,               # STOW
        'mode_name': 'STOW',
        'previous_mode': 2,      # MANUAL (not 0: a sample must differ from the defaults)
        'cause': 'wind: 3 s gust 15.2 m/s > stow_gust_m_s 14.0',
        'stow_causes': ['wind', 'operator'],
        'fault_cause': 'none, but not empty',
        'wind_gust_m_s': 15.25,
        'wind_mean_m_s': 9.875,
        'bridge_end_s': 1617458412.5,
        'transitions': 2**32 - 2,  # near the top of the uint32 range
    },
    'WindSpeed': {
        'header': _STAMP,
        'speed_m_s': 7.3125,
        'direction_rad': NAN,    # unknown direction: NaN must survive the trip
    },
}

TYPE_NAMES = tuple(sorted(SAMPLES))


def _fill(message, values):
    """Set the fields of a message (nested messages given as dicts)."""
    for name, value in values.items():
        if isinstance(value, dict):
            _fill(getattr(message, name), value)
        else:
            setattr(message, name, value)
    return message


def build(message_class):
    """
    Build the sample instance of a generated rclpy message class.

    Parameters
    ----------
    message_class : type
        E.g. ``solartrack_msgs.msg.SunReference``.

    Returns
    -------
    object
        A new instance with every field set from :data:`SAMPLES`.

    """
    return _fill(message_class(), SAMPLES[message_class.__name__])


def _same_scalar(actual, expected):
    if isinstance(expected, float) and math.isnan(expected):
        return isinstance(actual, float) and math.isnan(actual)
    if isinstance(expected, bool):
        return bool(actual) is expected and type(actual).__name__ in ('bool', 'bool_')
    return actual == expected and type(actual) is not bool


def differences(message, expected, path=''):
    """
    List the fields of a message that differ from the expected values.

    Works on rclpy messages and on rosbags dataclasses alike (attribute access, sequences and
    numpy arrays).

    Parameters
    ----------
    message : object
        The received or decoded message.
    expected : dict
        The values it should carry, e.g. ``SAMPLES['Energy']``.
    path : str
        Prefix for the field names in the report.

    Returns
    -------
    list of str
        One line per differing field; empty when the message matches.

    """
    problems = []
    for name, value in expected.items():
        where = f'{path}{name}'
        if not hasattr(message, name):
            problems.append(f'{where}: missing')
            continue
        actual = getattr(message, name)
        if isinstance(value, dict):
            problems += differences(actual, value, where + '.')
        elif isinstance(value, list):
            items = [item.item() if hasattr(item, 'item') else item for item in actual]
            if len(items) != len(value) or not all(
                    _same_scalar(a, e) for a, e in zip(items, value)):
                problems.append(f'{where}: {items!r} != {value!r}')
        else:
            scalar = actual.item() if hasattr(actual, 'item') else actual
            if not _same_scalar(scalar, value):
                problems.append(f'{where}: {scalar!r} != {value!r}')
    return problems
