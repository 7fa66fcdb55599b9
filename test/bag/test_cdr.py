"""CDR encoding checked byte for byte against rosbags and rclpy (Fast CDR)."""

import numpy as np
import pytest
import solartrack_bag as sb
from solartrack_bag import topics
from solartrack_bag.cdr import message_layout

N = 40


def _header(store, t_ns, frame_id=''):
    time_type = store.types['builtin_interfaces/msg/Time']
    header_type = store.types['std_msgs/msg/Header']
    sec, nanosec = divmod(int(t_ns), 1_000_000_000)
    return header_type(stamp=time_type(sec=sec, nanosec=nanosec), frame_id=frame_id)


def _reference_messages(store, arrays, i):
    """Return topic -> rosbags message of row i, built field by field from the arrays."""
    types = store.types
    t = arrays['t_ns'][i]
    joint_state = types['sensor_msgs/msg/JointState']
    layout = types['std_msgs/msg/MultiArrayLayout'](dim=[], data_offset=0)
    energy = arrays['energy'][i]
    diag_status = types['diagnostic_msgs/msg/DiagnosticStatus'](
        level=int(arrays['level'][i]), name='solartrack_sim: plant', message=f'step {i}',
        hardware_id='sim', values=[types['diagnostic_msgs/msg/KeyValue'](
            key='dt_s', value='0.001')])
    return {
        topics.JOINT_STATES: joint_state(
            header=_header(store, t), name=list(topics.JOINT_NAMES),
            position=arrays['q_meas'][i], velocity=arrays['qd'][i], effort=arrays['tau'][i]),
        topics.EFFORT_COMMANDS: types['std_msgs/msg/Float64MultiArray'](
            layout=layout, data=arrays['tau'][i]),
        topics.SUN_REFERENCE: types['solartrack_msgs/msg/SunReference'](
            header=_header(store, t), algorithm=1, mode=int(arrays['mode'][i]),
            sun_up=bool(arrays['elevation'][i] > 0), azimuth_rad=arrays['azimuth'][i],
            elevation_rad=arrays['elevation'][i], q_ref_rad=arrays['q_ref'][i],
            qd_ref_rad_s=arrays['qd_ref'][i], qdd_ref_rad_s2=arrays['qdd_ref'][i]),
        topics.CONTROLLER_STATE: types['solartrack_msgs/msg/ControllerState'](
            header=_header(store, t), controller='aadrc', q_ref_rad=arrays['q_ref'][i],
            q_meas_rad=arrays['q_meas'][i],
            tracking_error_rad=arrays['q_meas'][i] - arrays['q_ref'][i],
            x_hat=arrays['x_hat'][i], disturbance_hat_rad_s2=arrays['xi_hat'][i],
            observer_gain_rows=4, observer_gain=arrays['gain'][i], lambda_hat_cols=5,
            lambda_hat=arrays['lambda_hat'][i], gram_condition_number=arrays['cond'][i],
            effort_unsaturated_nm=arrays['tau'][i], effort_nm=np.clip(arrays['tau'][i], -5, 5),
            saturated=arrays['saturated'][i], fault=bool(arrays['fault'][i]),
            fault_code=2 * int(arrays['fault'][i]),
            compute_time_s=1e-5, period_error_s=2e-6, input_latency_s=3e-4),
        topics.ENERGY: types['solartrack_msgs/msg/Energy'](
            header=_header(store, t), effort_squared_nm2=energy[0], mechanical_power_w=energy[1],
            electrical_power_w=energy[2], control_effort_nm2_s=energy[3],
            mechanical_energy_j=energy[4], electrical_energy_j=energy[5]),
        topics.METRICS: types['solartrack_msgs/msg/TrackingMetrics'](
            header=_header(store, t), samples=int(arrays['samples'][i]),
            duration_s=arrays['samples'][i] * 1e-3, error_rms_rad=arrays['rms'][i],
            error_max_abs_rad=arrays['rms'][i] * 2,
            pointing_error_rms_rad=arrays['rms'][i, 0],
            pointing_error_max_rad=arrays['rms'][i, 1],
            estimation_index=arrays['estimation'][i],
            dni_loss_wh_m2=arrays['rms'][i, 0] * 3.0),
        topics.DIAGNOSTICS: types['diagnostic_msgs/msg/DiagnosticArray'](
            header=_header(store, t), status=[diag_status]),
    }


@pytest.fixture(scope='module')
def encoded(write_bag, make_arrays, tmp_path_factory):
    arrays = make_arrays(N)
    payloads, _ = write_bag(tmp_path_factory.mktemp('cdr') / 'bag', arrays)
    return arrays, payloads


def test_batch_encoders_match_rosbags_byte_for_byte(encoded, typestore):
    arrays, payloads = encoded
    for i in range(N):
        for topic, message in _reference_messages(typestore, arrays, i).items():
            expected = typestore.serialize_cdr(message, topics.TOPIC_TYPES[topic])
            assert bytes(payloads[topic][i]) == expected, (topic, i)


def test_fixed_layout_topics_come_as_matrices(encoded):
    _, payloads = encoded
    for topic, payload in payloads.items():
        if topic == topics.DIAGNOSTICS:
            assert isinstance(payload, list)  # per-message strings
        else:
            assert isinstance(payload, np.ndarray) and payload.dtype == np.uint8
            assert payload.shape[0] == N


def test_generic_encoder_matches_rosbags_and_round_trips(encoded, typestore):
    arrays, _ = encoded
    for topic, message in _reference_messages(typestore, arrays, 3).items():
        msgtype = topics.TOPIC_TYPES[topic]
        expected = typestore.serialize_cdr(message, msgtype)
        assert sb.encode_message(msgtype, message) == expected, topic
        decoded = sb.decode_message(msgtype, expected)
        assert sb.encode_message(msgtype, decoded) == expected, topic


def test_decode_values_against_rosbags(typestore):
    rng = np.random.default_rng(3)
    joint_state = typestore.types['sensor_msgs/msg/JointState']
    message = joint_state(header=_header(typestore, 5_000_000_123, 'base'), name=['a', 'bcd'],
                          position=np.array([np.nan, -np.inf]), velocity=np.array([]),
                          effort=rng.normal(size=2))
    data = typestore.serialize_cdr(message, 'sensor_msgs/msg/JointState')
    decoded = sb.decode_message('sensor_msgs/msg/JointState', data)
    assert decoded['header'] == {'stamp': {'sec': 5, 'nanosec': 123}, 'frame_id': 'base'}
    assert decoded['name'] == ['a', 'bcd']
    assert np.isnan(decoded['position'][0]) and decoded['position'][1] == -np.inf
    assert decoded['velocity'].shape == (0,)
    np.testing.assert_array_equal(decoded['effort'], message.effort)


def test_nan_payload_bits_are_preserved():
    weird_nan = np.array([0x7FF8_0000_DEAD_BEEF], dtype='<u8').view('<f8')
    data = sb.encode_joint_state(np.array([0]), np.array([[weird_nan[0], 1.0]]))
    leaves, _, _ = message_layout('sensor_msgs/msg/JointState', bytes(data[0]))
    offset = leaves['position'][1]
    assert bytes(data[0][offset:offset + 8]) == weird_nan.tobytes()


def _mask_padding(mine, theirs, zero_reference):
    """Positions where rclpy differs must be padding: zero in the zero-padded reference."""
    differ = np.flatnonzero(np.frombuffer(mine, np.uint8) != np.frombuffer(theirs, np.uint8))
    return all(zero_reference[index] == 0 for index in differ)


def _rclpy_messages(arrays, i):
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray
    sec, nanosec = divmod(int(arrays['t_ns'][i]), 1_000_000_000)
    joint_state = JointState()
    joint_state.header.stamp.sec, joint_state.header.stamp.nanosec = sec, nanosec
    joint_state.name = list(topics.JOINT_NAMES)
    joint_state.position = arrays['q_meas'][i].tolist()
    joint_state.velocity = arrays['qd'][i].tolist()
    joint_state.effort = arrays['tau'][i].tolist()
    command = Float64MultiArray(data=arrays['tau'][i].tolist())
    diagnostics = DiagnosticArray()
    diagnostics.header.stamp.sec, diagnostics.header.stamp.nanosec = sec, nanosec
    diagnostics.status = [DiagnosticStatus(
        level=bytes([int(arrays['level'][i])]), name='solartrack_sim: plant',
        message=f'step {i}', hardware_id='sim', values=[KeyValue(key='dt_s', value='0.001')])]
    return {topics.JOINT_STATES: joint_state, topics.EFFORT_COMMANDS: command,
            topics.DIAGNOSTICS: diagnostics}


def test_standard_types_match_rclpy(encoded, typestore, rclpy_serialization):
    arrays, payloads = encoded
    for i in range(0, N, 7):
        references = _reference_messages(typestore, arrays, i)
        for topic, message in _rclpy_messages(arrays, i).items():
            msgtype = topics.TOPIC_TYPES[topic]
            mine = bytes(payloads[topic][i])
            theirs = rclpy_serialization.serialize_message(message)
            assert len(mine) == len(theirs), topic
            zero_padded = typestore.serialize_cdr(references[topic], msgtype)
            assert _mask_padding(mine, theirs, zero_padded), topic
            back = rclpy_serialization.deserialize_message(mine, type(message))
            assert back == message, topic


def test_rclpy_bytes_decode(rclpy_serialization):
    from sensor_msgs.msg import JointState
    message = JointState(name=['x'], position=[1.5], velocity=[], effort=[2.5])
    message.header.stamp.sec = 42
    data = rclpy_serialization.serialize_message(message)
    decoded = sb.decode_message('sensor_msgs/msg/JointState', data)
    assert decoded['header']['stamp']['sec'] == 42
    assert decoded['name'] == ['x']
    assert decoded['position'].tolist() == [1.5] and decoded['effort'].tolist() == [2.5]


@pytest.mark.parametrize('call, fragment', [
    (lambda: sb.encode_joint_state(np.arange(3), np.zeros((3, 3))), 'position'),
    (lambda: sb.encode_joint_state(np.arange(3.0), np.zeros((3, 2))), 'integer'),
    (lambda: sb.encode_tracking_metrics(
        np.arange(2), samples=np.array([-1, 2]), duration_s=0.0, error_rms_rad=[0, 0],
        error_max_abs_rad=[0, 0], pointing_error_rms_rad=0.0, pointing_error_max_rad=0.0),
     'uint64'),
    (lambda: sb.encode_message('std_msgs/msg/Header', {'stamp': {}, 'frameid': 'x'}),
     'frameid'),
    (lambda: sb.encode_message('std_msgs/msg/UInt8', {'data': 256}), 'data'),
    (lambda: sb.encode_batch('std_msgs/msg/Float64MultiArray', 2, {'datum': np.zeros(2)}),
     'datum'),
])
def test_bad_values_get_a_clear_error(call, fragment):
    with pytest.raises(sb.CdrError, match=fragment):
        call()


def test_truncated_message_is_an_error():
    data = bytes(sb.encode_joint_state(np.array([1]), np.zeros((1, 2)))[0])
    with pytest.raises(sb.CdrError, match='ends at byte'):
        sb.decode_message('sensor_msgs/msg/JointState', data[:-3])
    with pytest.raises(ValueError):  # CdrError is a ValueError too
        sb.decode_message('sensor_msgs/msg/JointState', b'\x01\x00\x00\x00' + data[4:])


def test_stamp_fields_split_and_range():
    sec, nanosec = sb.stamp_fields(np.array([1_999_999_999, -1]))
    assert sec.tolist() == [1, -1] and nanosec.tolist() == [999_999_999, 999_999_999]
    with pytest.raises(sb.CdrError, match='int32'):
        sb.stamp_fields(np.array([2 ** 31 * 1_000_000_000]))


def _rclpy_ours(msg_module, arrays, i):
    sec, nanosec = divmod(int(arrays['t_ns'][i]), 1_000_000_000)
    energy = arrays['energy'][i]

    def stamped(message):
        message.header.stamp.sec, message.header.stamp.nanosec = sec, nanosec
        return message

    return {
        topics.SUN_REFERENCE: stamped(msg_module.SunReference(
            algorithm=1, mode=int(arrays['mode'][i]), sun_up=bool(arrays['elevation'][i] > 0),
            azimuth_rad=float(arrays['azimuth'][i]), elevation_rad=float(arrays['elevation'][i]),
            q_ref_rad=arrays['q_ref'][i], qd_ref_rad_s=arrays['qd_ref'][i],
            qdd_ref_rad_s2=arrays['qdd_ref'][i])),
        topics.CONTROLLER_STATE: stamped(msg_module.ControllerState(
            controller='aadrc', q_ref_rad=arrays['q_ref'][i], q_meas_rad=arrays['q_meas'][i],
            tracking_error_rad=arrays['q_meas'][i] - arrays['q_ref'][i],
            x_hat=arrays['x_hat'][i], disturbance_hat_rad_s2=arrays['xi_hat'][i],
            observer_gain_rows=4, observer_gain=arrays['gain'][i].tolist(), lambda_hat_cols=5,
            lambda_hat=arrays['lambda_hat'][i].tolist(),
            gram_condition_number=float(arrays['cond'][i]),
            effort_unsaturated_nm=arrays['tau'][i], effort_nm=np.clip(arrays['tau'][i], -5, 5),
            saturated=arrays['saturated'][i].tolist(), fault=bool(arrays['fault'][i]),
            fault_code=2 * int(arrays['fault'][i]),
            compute_time_s=1e-5, period_error_s=2e-6, input_latency_s=3e-4)),
        topics.ENERGY: stamped(msg_module.Energy(
            effort_squared_nm2=energy[0], mechanical_power_w=energy[1],
            electrical_power_w=energy[2], control_effort_nm2_s=energy[3],
            mechanical_energy_j=energy[4], electrical_energy_j=energy[5])),
        topics.METRICS: stamped(msg_module.TrackingMetrics(
            samples=int(arrays['samples'][i]), duration_s=float(arrays['samples'][i] * 1e-3),
            error_rms_rad=arrays['rms'][i], error_max_abs_rad=arrays['rms'][i] * 2,
            pointing_error_rms_rad=float(arrays['rms'][i, 0]),
            pointing_error_max_rad=float(arrays['rms'][i, 1]),
            estimation_index=float(arrays['estimation'][i]),
            dni_loss_wh_m2=float(arrays['rms'][i, 0] * 3.0))),
    }


def _same_message(left, right):
    """Compare rclpy messages field by field, NaN equal to NaN."""
    for name in left.get_fields_and_field_types():
        a, b = getattr(left, name), getattr(right, name)
        if hasattr(a, 'get_fields_and_field_types'):
            if not _same_message(a, b):
                return False
        elif isinstance(a, str) or np.ndim(a) == 0 and not isinstance(a, float):
            if a != b:
                return False
        elif not np.array_equal(np.asarray(a, dtype=float), np.asarray(b, dtype=float),
                                equal_nan=True):
            return False
    return True


def test_our_types_match_rclpy_once_built(encoded, typestore, rclpy_serialization):
    msg_module = pytest.importorskip('solartrack_msgs.msg')
    arrays, payloads = encoded
    for i in range(0, N, 9):
        references = _reference_messages(typestore, arrays, i)
        for topic, message in _rclpy_ours(msg_module, arrays, i).items():
            mine = bytes(payloads[topic][i])
            theirs = rclpy_serialization.serialize_message(message)
            assert len(mine) == len(theirs), topic
            zero_padded = typestore.serialize_cdr(references[topic], topics.TOPIC_TYPES[topic])
            assert _mask_padding(mine, theirs, zero_padded), topic
            back = rclpy_serialization.deserialize_message(mine, type(message))
            assert _same_message(back, message), topic


def test_pid_controller_state_has_empty_gain_matrices(typestore):
    t = np.array([10 ** 18, 10 ** 18 + 1])
    two = np.ones((2, 2))
    payloads = sb.encode_controller_state(
        t, controller='pid', q_ref_rad=two, q_meas_rad=two, tracking_error_rad=0 * two,
        x_hat=np.zeros(4), disturbance_hat_rad_s2=[0.0, 0.0], effort_nm=two,
        effort_unsaturated_nm=two, saturated=[True, False])
    for row in payloads:
        message = typestore.deserialize_cdr(bytes(row), 'solartrack_msgs/msg/ControllerState')
        assert message.controller == 'pid'
        assert message.observer_gain_rows == 0 and message.observer_gain.shape == (0,)
        assert message.lambda_hat_cols == 0 and message.lambda_hat.shape == (0,)
        assert message.saturated.tolist() == [True, False]
        assert message.fault is False
        assert np.isnan(message.gram_condition_number) and np.isnan(message.compute_time_s)
