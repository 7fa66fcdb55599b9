"""
Shared fixtures of the solartrack_bag tests: ROS environment, reference serializers, data.

References are independent of the code under test: rosbags' type system (types registered from
the .msg text by rosbags' own parser), rclpy's serializer (Fast CDR) for the standard types, and
the rosidl-generated ``share/<pkg>/msg/<Type>.json`` files for type hashes.
"""

import os
from pathlib import Path
import sys

import numpy as np
import pytest

# Every process that may load rclpy stays on loopback with a private domain.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', '62')

REPO = Path(__file__).resolve().parents[2]
try:
    import solartrack_bag  # noqa: F401
except ImportError:  # not installed yet: run from the source tree
    sys.path.insert(0, str(REPO / 'src' / 'solartrack_bag'))

OUR_TYPES = ('ControllerState', 'Energy', 'SunReference', 'SupervisorMode', 'TrackingMetrics',
             'WindSpeed')
T0_NS = 1_632_130_200_000_000_000  # 2021-09-20 09:30 UTC


@pytest.fixture(scope='session')
def typestore():
    """Return a rosbags Jazzy typestore with solartrack_msgs registered from the .msg files."""
    from rosbags.typesys import get_types_from_msg, get_typestore, Stores
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for name in OUR_TYPES:
        text = (REPO / 'src' / 'solartrack_msgs' / 'msg' / f'{name}.msg').read_text()
        types.update(get_types_from_msg(text, f'solartrack_msgs/msg/{name}'))
    store.register(types)
    return store


@pytest.fixture(scope='session')
def rclpy_serialization():
    """Return rclpy.serialization, or skip when rclpy is not installed."""
    return pytest.importorskip('rclpy.serialization')


def make_run_arrays(n, seed=7):
    """Return arrays for every project topic: n samples at 1 kHz from T0_NS, with NaNs."""
    rng = np.random.default_rng(seed)
    t_ns = T0_NS + np.arange(n, dtype=np.int64) * 1_000_000 + 17
    q = np.cumsum(rng.normal(scale=1e-3, size=(n, 2)), axis=0)
    data = {
        't_ns': t_ns,
        'q_meas': np.round(q / 1e-4) * 1e-4,
        'qd': rng.normal(size=(n, 2)),
        'tau': rng.normal(scale=5.0, size=(n, 2)),
        'q_true': q,
        'q_ref': q + rng.normal(scale=1e-3, size=(n, 2)),
        'qd_ref': rng.normal(scale=1e-4, size=(n, 2)),
        'qdd_ref': rng.normal(scale=1e-6, size=(n, 2)),
        'x_hat': rng.normal(size=(n, 4)),
        'xi_hat': rng.normal(size=(n, 2)),
        'gain': rng.normal(size=(n, 8)),
        'lambda_hat': rng.normal(size=(n, 10)),
        'cond': rng.uniform(1, 1e6, size=n),
        'saturated': rng.uniform(size=(n, 2)) > 0.8,
        'fault': rng.uniform(size=n) > 0.9,
        'energy': rng.uniform(size=(n, 6, 2)),
        'azimuth': rng.uniform(0, 2 * np.pi, size=n),
        'elevation': rng.uniform(-0.1, 1.5, size=n),
        'mode': rng.integers(0, 4, size=n),
        'samples': np.arange(1, n + 1, dtype=np.uint64),
        'rms': rng.uniform(size=(n, 2)),
        'level': rng.integers(0, 4, size=n),
    }
    data['qd'][3, 1] = np.nan
    data['x_hat'][5, :] = np.nan
    data['cond'][7] = np.inf
    data['estimation'] = np.where(np.arange(n) % 3 == 0, np.nan, rng.uniform(size=n))
    return data


@pytest.fixture
def run_arrays():
    """Return the arrays of a 600-sample run."""
    return make_run_arrays(600)


def write_project_bag(path, arrays, **writer_kwargs):
    """Write every project topic of `arrays` into a bag at `path`; return the payloads."""
    import solartrack_bag as sb
    from solartrack_bag import topics
    t = arrays['t_ns']
    payloads = {
        topics.JOINT_STATES: sb.encode_joint_state(t, arrays['q_meas'], arrays['qd'],
                                                   arrays['tau']),
        topics.GROUND_TRUTH: sb.encode_joint_state(t, arrays['q_true'], arrays['qd'],
                                                   arrays['tau']),
        topics.EFFORT_COMMANDS: sb.encode_float64_multi_array(arrays['tau']),
        topics.SUN_REFERENCE: sb.encode_sun_reference(
            t, azimuth_rad=arrays['azimuth'], elevation_rad=arrays['elevation'],
            q_ref_rad=arrays['q_ref'], qd_ref_rad_s=arrays['qd_ref'],
            qdd_ref_rad_s2=arrays['qdd_ref'], sun_up=arrays['elevation'] > 0,
            mode=arrays['mode'], algorithm=1),
        topics.CONTROLLER_STATE: sb.encode_controller_state(
            t, controller='aadrc', q_ref_rad=arrays['q_ref'], q_meas_rad=arrays['q_meas'],
            tracking_error_rad=arrays['q_meas'] - arrays['q_ref'], x_hat=arrays['x_hat'],
            disturbance_hat_rad_s2=arrays['xi_hat'], effort_nm=np.clip(arrays['tau'], -5, 5),
            effort_unsaturated_nm=arrays['tau'], saturated=arrays['saturated'],
            observer_gain=arrays['gain'], lambda_hat=arrays['lambda_hat'],
            gram_condition_number=arrays['cond'], fault=arrays['fault'],
            fault_code=arrays['fault'].astype(np.uint8) * 2, compute_time_s=1e-5,
            period_error_s=2e-6, input_latency_s=3e-4),
        topics.ENERGY: sb.encode_energy(
            t, effort_squared_nm2=arrays['energy'][:, 0],
            mechanical_power_w=arrays['energy'][:, 1],
            electrical_power_w=arrays['energy'][:, 2],
            control_effort_nm2_s=arrays['energy'][:, 3],
            mechanical_energy_j=arrays['energy'][:, 4],
            electrical_energy_j=arrays['energy'][:, 5]),
        topics.METRICS: sb.encode_tracking_metrics(
            t, samples=arrays['samples'], duration_s=arrays['samples'] * 1e-3,
            error_rms_rad=arrays['rms'], error_max_abs_rad=arrays['rms'] * 2,
            pointing_error_rms_rad=arrays['rms'][:, 0], pointing_error_max_rad=arrays['rms'][:, 1],
            estimation_index=arrays['estimation'], dni_loss_wh_m2=arrays['rms'][:, 0] * 3.0),
        topics.METRICS_SETTLED: sb.encode_tracking_metrics(
            t, samples=arrays['samples'] // 2, duration_s=arrays['samples'] * 5e-4,
            error_rms_rad=arrays['rms'] / 2, error_max_abs_rad=arrays['rms'],
            pointing_error_rms_rad=arrays['rms'][:, 1], pointing_error_max_rad=arrays['rms'][:, 0],
            estimation_index=arrays['estimation']),
        topics.DIAGNOSTICS: sb.encode_diagnostic_array(
            t, level=arrays['level'], name='solartrack_sim: plant',
            message=[f'step {i}' for i in range(len(t))], hardware_id='sim',
            values={'dt_s': '0.001'}),
    }
    run_metadata = {'controller': 'aadrc', 'gains': {'omega_o': 60.0, 'lambda': [1.0, 2.0]},
                    'scenario': 'chen', 'seed': 7, 'software_version': '0.1.0'}
    with sb.BagWriter(path, run_metadata=run_metadata, **writer_kwargs) as bag:
        for topic, payload in payloads.items():
            bag.add_topic(topic, topics.TOPIC_TYPES[topic])
        bag.write_interleaved({topic: (t, payload) for topic, payload in payloads.items()})
    return payloads, run_metadata


@pytest.fixture(scope='session')
def make_arrays():
    """Return :func:`make_run_arrays`."""
    return make_run_arrays


@pytest.fixture(scope='session')
def write_bag():
    """Return :func:`write_project_bag`."""
    return write_project_bag


@pytest.fixture
def project_bag(tmp_path, run_arrays):
    """Write a bag of every project topic; return (path, arrays, payloads, run_metadata)."""
    path = tmp_path / 'run'
    payloads, run_metadata = write_project_bag(path, run_arrays, chunk_size_bytes=64 * 1024)
    return path, run_arrays, payloads, run_metadata
