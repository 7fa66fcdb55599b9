"""
Vectorised encoders of the solartrack topics' message types.

Each function takes numpy arrays whose first axis is the message index (N messages), or a
value of the field's own shape that all messages share, and returns the CDR messages as a
uint8 array (N, L) ready for :meth:`~solartrack_bag.BagWriter.write_many` (a list of bytes for
DiagnosticArray batches whose strings vary). Timestamps are int nanoseconds since the epoch.
"""

import numpy as np
from solartrack_bag.batch import encode_batch, stamp_fields
from solartrack_bag.cdr import encode_message
from solartrack_bag.errors import CdrError
from solartrack_bag.topics import JOINT_NAMES


def _fields(n, specs):
    """Split values into per-message arrays and constants by comparing with field shapes."""
    per_message = {}
    constant = {}
    for path, (value, shape) in specs.items():
        if value is None:
            continue
        array = np.asarray(value)
        if array.dtype.kind in 'US':
            constant[path] = str(value)
        elif array.shape == shape:
            constant[path] = array.tolist()
        elif array.shape == (n,) + shape:
            per_message[path] = array
        else:
            raise CdrError(
                f'{path}: expected shape {shape} (all messages) or {(n,) + shape}, got '
                f'{array.shape}')
    return per_message, constant


def _stamped(stamp_ns):
    stamp_ns = np.asarray(stamp_ns)
    if stamp_ns.ndim != 1:
        raise CdrError(f'stamp_ns must have shape (N,), got {stamp_ns.shape}')
    sec, nanosec = stamp_fields(stamp_ns)
    return len(stamp_ns), {'header.stamp.sec': sec, 'header.stamp.nanosec': nanosec}


def _width(value, name, n, default):
    if value is None:
        return default
    shape = np.shape(value)
    if len(shape) not in (1, 2) or (len(shape) == 2 and shape[0] != n):
        raise CdrError(f'{name}: expected shape (k,) or ({n}, k), got {shape}')
    return shape[-1]


def encode_joint_state(stamp_ns, position=None, velocity=None, effort=None, *,
                       names=JOINT_NAMES, frame_id='', registry=None):
    """
    Encode ``sensor_msgs/msg/JointState`` messages.

    Parameters
    ----------
    stamp_ns : array_like of int
        Header stamps, shape (N,). [ns]
    position, velocity, effort : array_like, optional
        Shape (N, J) with J = len(names), or (J,) shared; None for an empty field (not
        measured). [rad, rad/s, N m]
    names : sequence of str
        Joint names (constant).
    frame_id : str
        Header frame id (constant).
    registry : MsgRegistry, optional
        Definitions.

    Returns
    -------
    numpy.ndarray
        uint8 (N, L).

    """
    n, per_message = _stamped(stamp_ns)
    joints = len(names)
    specs = {'position': (position, (joints,)), 'velocity': (velocity, (joints,)),
             'effort': (effort, (joints,))}
    varying, constant = _fields(n, specs)
    for path in specs:
        if specs[path][0] is None:
            constant[path] = []
    constant['name'] = list(names)
    constant['header.frame_id'] = frame_id
    per_message.update(varying)
    return encode_batch('sensor_msgs/msg/JointState', n, per_message, constant, registry)


def encode_float64_multi_array(data, *, registry=None):
    """
    Encode ``std_msgs/msg/Float64MultiArray`` messages with an empty layout.

    An empty layout is what ros2_control's forward_command_controller expects.

    Parameters
    ----------
    data : array_like
        Shape (N, k): k values per message (the effort commands: k = 2, [N m]).
    registry : MsgRegistry, optional
        Definitions.

    Returns
    -------
    numpy.ndarray
        uint8 (N, L).

    """
    data = np.asarray(data, dtype=np.float64)
    if data.ndim != 2:
        raise CdrError(f'data: expected shape (N, k), got {data.shape}')
    return encode_batch(
        'std_msgs/msg/Float64MultiArray', data.shape[0], {'data': data},
        {'layout.dim': [], 'layout.data_offset': 0}, registry)


def encode_sun_reference(stamp_ns, *, azimuth_rad, elevation_rad, q_ref_rad, qd_ref_rad_s,
                         qdd_ref_rad_s2, sun_up, mode=0, algorithm=0, frame_id='',
                         registry=None):
    """
    Encode ``solartrack_msgs/msg/SunReference`` messages.

    Parameters
    ----------
    stamp_ns : array_like of int
        Header stamps (the instants the references are for), shape (N,). [ns]
    azimuth_rad, elevation_rad : array_like
        Sun azimuth and apparent elevation, shape (N,). [rad]
    q_ref_rad, qd_ref_rad_s, qdd_ref_rad_s2 : array_like
        Joint reference and its derivatives, shape (N, 2). [rad, rad/s, rad/s^2]
    sun_up : array_like of bool
        Shape (N,) or one value.
    mode, algorithm : int or array_like of int
        ``MODE_*`` and ``ALGORITHM_*`` constants, one value or shape (N,).
    frame_id : str
        Header frame id.
    registry : MsgRegistry, optional
        Definitions.

    Returns
    -------
    numpy.ndarray
        uint8 (N, L).

    """
    n, per_message = _stamped(stamp_ns)
    varying, constant = _fields(n, {
        'algorithm': (algorithm, ()), 'mode': (mode, ()), 'sun_up': (sun_up, ()),
        'azimuth_rad': (azimuth_rad, ()), 'elevation_rad': (elevation_rad, ()),
        'q_ref_rad': (q_ref_rad, (2,)), 'qd_ref_rad_s': (qd_ref_rad_s, (2,)),
        'qdd_ref_rad_s2': (qdd_ref_rad_s2, (2,))})
    per_message.update(varying)
    constant['header.frame_id'] = frame_id
    return encode_batch('solartrack_msgs/msg/SunReference', n, per_message, constant, registry)


def encode_controller_state(stamp_ns, *, controller, q_ref_rad, q_meas_rad,
                            tracking_error_rad, x_hat, disturbance_hat_rad_s2, effort_nm,
                            effort_unsaturated_nm, saturated, observer_gain=None,
                            lambda_hat=None, gram_condition_number=np.nan,
                            compute_time_s=np.nan, period_error_s=np.nan, input_latency_s=np.nan,
                            fault=False, fault_code=0, frame_id='', registry=None):
    """
    Encode ``solartrack_msgs/msg/ControllerState`` messages.

    Parameters
    ----------
    stamp_ns : array_like of int
        Header stamps (the measurement instants used), shape (N,). [ns]
    controller : str
        ``'aadrc'``, ``'assc'``, ``'ladrc'`` or ``'pid'`` (constant).
    q_ref_rad, q_meas_rad, tracking_error_rad : array_like
        Shape (N, 2). [rad]
    x_hat : array_like
        Estimated state [q1, q2, q1dot, q2dot], shape (N, 4). [rad, rad/s]
    disturbance_hat_rad_s2 : array_like
        xi-hat, shape (N, 2). [rad/s^2]
    effort_nm, effort_unsaturated_nm : array_like
        Sent and unsaturated commands, shape (N, 2). [N m]
    saturated : array_like of bool
        Shape (N, 2).
    observer_gain : array_like, optional
        L(t) flattened row-major, shape (N, 2 r) or (2 r,) with r rows (0 if None).
    lambda_hat : array_like, optional
        Lambda-hat(t) flattened row-major, shape (N, 2 c) or (2 c,) with c columns.
    gram_condition_number : float or array_like
        Shape (N,) or one value.
    fault : bool or array_like of bool
        The step produced the safe command, shape (N,) or one value.
    fault_code : int or array_like of int
        Why (the message's FAULT_* constants; 0, FAULT_NONE, without a fault), shape (N,) or
        one value.
    compute_time_s : float or array_like
        Wall time of each step, shape (N,) or one value. [s]
    period_error_s : float or array_like
        Measured period minus the nominal one (the live graph), shape (N,) or one value. [s]
    input_latency_s : float or array_like
        Age of the measurement when the step started, shape (N,) or one value. [s]
    frame_id : str
        Header frame id.
    registry : MsgRegistry, optional
        Definitions.

    Returns
    -------
    numpy.ndarray
        uint8 (N, L).

    """
    n, per_message = _stamped(stamp_ns)
    gain_width = _width(observer_gain, 'observer_gain', n, 0)
    lambda_width = _width(lambda_hat, 'lambda_hat', n, 0)
    for name, width in (('observer_gain', gain_width), ('lambda_hat', lambda_width)):
        if width % 2:
            raise CdrError(f'{name}: {width} values is not a whole number of 2-column rows')
    varying, constant = _fields(n, {
        'q_ref_rad': (q_ref_rad, (2,)), 'q_meas_rad': (q_meas_rad, (2,)),
        'tracking_error_rad': (tracking_error_rad, (2,)), 'x_hat': (x_hat, (4,)),
        'disturbance_hat_rad_s2': (disturbance_hat_rad_s2, (2,)),
        'observer_gain': (observer_gain, (gain_width,)),
        'lambda_hat': (lambda_hat, (lambda_width,)),
        'gram_condition_number': (gram_condition_number, ()),
        'effort_unsaturated_nm': (effort_unsaturated_nm, (2,)), 'effort_nm': (effort_nm, (2,)),
        'saturated': (saturated, (2,)), 'fault': (fault, ()), 'fault_code': (fault_code, ()),
        'compute_time_s': (compute_time_s, ()), 'period_error_s': (period_error_s, ()),
        'input_latency_s': (input_latency_s, ())})
    per_message.update(varying)
    constant.setdefault('observer_gain', [])
    constant.setdefault('lambda_hat', [])
    if 'observer_gain' in per_message:
        del constant['observer_gain']
    if 'lambda_hat' in per_message:
        del constant['lambda_hat']
    constant.update({'header.frame_id': frame_id, 'controller': str(controller),
                     'observer_gain_rows': gain_width // 2, 'lambda_hat_cols': lambda_width // 2})
    return encode_batch(
        'solartrack_msgs/msg/ControllerState', n, per_message, constant, registry)


def encode_energy(stamp_ns, *, effort_squared_nm2, mechanical_power_w, electrical_power_w,
                  control_effort_nm2_s, mechanical_energy_j, electrical_energy_j, frame_id='',
                  registry=None):
    """
    Encode ``solartrack_msgs/msg/Energy`` messages.

    Parameters
    ----------
    stamp_ns : array_like of int
        Header stamps, shape (N,). [ns]
    effort_squared_nm2 : array_like
        u^2 per actuator, shape (N, 2). [N^2 m^2]
    mechanical_power_w, electrical_power_w : array_like
        Shape (N, 2). [W]
    control_effort_nm2_s : array_like
        Integral of u^2 dt, shape (N, 2). [N^2 m^2 s]
    mechanical_energy_j, electrical_energy_j : array_like
        Shape (N, 2). [J]
    frame_id : str
        Header frame id.
    registry : MsgRegistry, optional
        Definitions.

    Returns
    -------
    numpy.ndarray
        uint8 (N, L).

    """
    n, per_message = _stamped(stamp_ns)
    varying, constant = _fields(n, {
        'effort_squared_nm2': (effort_squared_nm2, (2,)),
        'mechanical_power_w': (mechanical_power_w, (2,)),
        'electrical_power_w': (electrical_power_w, (2,)),
        'control_effort_nm2_s': (control_effort_nm2_s, (2,)),
        'mechanical_energy_j': (mechanical_energy_j, (2,)),
        'electrical_energy_j': (electrical_energy_j, (2,))})
    per_message.update(varying)
    constant['header.frame_id'] = frame_id
    return encode_batch('solartrack_msgs/msg/Energy', n, per_message, constant, registry)


def encode_tracking_metrics(stamp_ns, *, samples, duration_s, error_rms_rad, error_max_abs_rad,
                            pointing_error_rms_rad, pointing_error_max_rad,
                            estimation_index=np.nan, dni_loss_wh_m2=np.nan, frame_id='',
                            registry=None):
    """
    Encode ``solartrack_msgs/msg/TrackingMetrics`` messages.

    Parameters
    ----------
    stamp_ns : array_like of int
        Header stamps, shape (N,). [ns]
    samples : array_like of int
        Control samples integrated, shape (N,).
    duration_s : array_like
        Integrated time, shape (N,). [s]
    error_rms_rad, error_max_abs_rad : array_like
        Per axis, shape (N, 2). [rad]
    pointing_error_rms_rad, pointing_error_max_rad : array_like
        Shape (N,). [rad]
    estimation_index : float or array_like
        J (NaN without the true state), shape (N,) or one value.
    dni_loss_wh_m2 : float or array_like
        Collector loss from pointing error (NaN where unknown), shape (N,) or one value.
        [Wh/m^2]
    frame_id : str
        Header frame id.
    registry : MsgRegistry, optional
        Definitions.

    Returns
    -------
    numpy.ndarray
        uint8 (N, L).

    """
    n, per_message = _stamped(stamp_ns)
    varying, constant = _fields(n, {
        'samples': (samples, ()), 'duration_s': (duration_s, ()),
        'error_rms_rad': (error_rms_rad, (2,)), 'error_max_abs_rad': (error_max_abs_rad, (2,)),
        'pointing_error_rms_rad': (pointing_error_rms_rad, ()),
        'pointing_error_max_rad': (pointing_error_max_rad, ()),
        'estimation_index': (estimation_index, ()),
        'dni_loss_wh_m2': (dni_loss_wh_m2, ())})
    per_message.update(varying)
    constant['header.frame_id'] = frame_id
    return encode_batch(
        'solartrack_msgs/msg/TrackingMetrics', n, per_message, constant, registry)


def _per_message_strings(value, n, name):
    if isinstance(value, str):
        return None
    values = list(value)
    if len(values) != n:
        raise CdrError(f'{name}: expected one string or {n} strings, got {len(values)}')
    return [str(item) for item in values]


def encode_diagnostic_array(stamp_ns, *, level, name, message='', hardware_id='', values=None,
                            frame_id='', registry=None):
    """
    Encode ``diagnostic_msgs/msg/DiagnosticArray`` messages with one status each.

    Parameters
    ----------
    stamp_ns : array_like of int
        Header stamps, shape (N,). [ns]
    level : int or array_like of int
        ``DiagnosticStatus`` level (0 OK, 1 WARN, 2 ERROR, 3 STALE), one or shape (N,).
    name, message, hardware_id : str or sequence of str
        One string for all messages, or N strings.
    values : mapping or sequence of mapping, optional
        Key -> value pairs (``KeyValue``), one mapping for all or N mappings.
    frame_id : str
        Header frame id.
    registry : MsgRegistry, optional
        Definitions.

    Returns
    -------
    numpy.ndarray or list of bytes
        uint8 (N, L) when all strings are shared, else N bytes objects.

    """
    n, stamps = _stamped(stamp_ns)
    levels = np.broadcast_to(np.asarray(level), (n,))
    strings = {key: _per_message_strings(value, n, key) for key, value in (
        ('name', name), ('message', message), ('hardware_id', hardware_id))}
    if values is None or isinstance(values, dict):
        shared_values = [{'key': str(k), 'value': str(v)} for k, v in (values or {}).items()]
        per_values = None
    else:
        per_values = [[{'key': str(k), 'value': str(v)} for k, v in dict(item).items()]
                      for item in values]
        if len(per_values) != n:
            raise CdrError(f'values: expected one mapping or {n}, got {len(per_values)}')
    if per_values is None and all(value is None for value in strings.values()):
        status = {'level': 0, 'name': name, 'message': message, 'hardware_id': hardware_id,
                  'values': shared_values}
        stamps['status.level'] = levels[:, None]
        return encode_batch('diagnostic_msgs/msg/DiagnosticArray', n, stamps,
                            {'header.frame_id': frame_id, 'status': [status]}, registry)
    payloads = []
    for index in range(n):
        status = {
            'level': int(levels[index]),
            'values': per_values[index] if per_values is not None else shared_values}
        for key, value in (('name', name), ('message', message), ('hardware_id', hardware_id)):
            status[key] = strings[key][index] if strings[key] is not None else value
        payloads.append(encode_message('diagnostic_msgs/msg/DiagnosticArray', {
            'header': {'stamp': {'sec': int(stamps['header.stamp.sec'][index]),
                                 'nanosec': int(stamps['header.stamp.nanosec'][index])},
                       'frame_id': frame_id},
            'status': [status]}, registry))
    return payloads
