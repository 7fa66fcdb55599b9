"""
Write an offline run to a rosbag2-compatible bag, on the same topics and types as the graph.

The engine hands over its log rows chunk by chunk; each chunk becomes one batch per topic,
merged in time order, so a run killed midway leaves every finished chunk readable.
"""

import dataclasses
import math
from pathlib import Path
import subprocess

import numpy as np
from solartrack_bag import (
    BagWriter,
    encode_controller_state,
    encode_energy,
    encode_float64_multi_array,
    encode_joint_state,
    encode_sun_reference,
    encode_tracking_metrics,
    topics,
)
from solartrack_control import layout as cl
from solartrack_engine import engine as E
from solartrack_engine import metrics as mt
from solartrack_ephemeris import layout as el
from solartrack_sim import actuator as sa

#: Topics of an offline run (no /diagnostics: the engine's faults are in the run summary).
TOPICS = {topic: topics.TOPIC_TYPES[topic] for topic in (
    topics.SUN_REFERENCE, topics.JOINT_STATES, topics.EFFORT_COMMANDS, topics.CONTROLLER_STATE,
    topics.ENERGY, topics.METRICS, topics.METRICS_SETTLED, topics.GROUND_TRUTH)}


def software_version():
    """
    Return the package version and, when run from a git checkout, the commit.

    Returns
    -------
    str
        ``'<version>'`` or ``'<version>+g<commit>[-dirty]'``.

    """
    from solartrack_cli.cli import package_version

    version = package_version()
    here = Path(__file__).resolve().parent
    try:
        commit = subprocess.run(['git', 'describe', '--always', '--dirty', '--abbrev=12'],
                                cwd=here, capture_output=True, text=True, timeout=5,
                                check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return version
    return f'{version}+g{commit}' if commit else version


def _config_dict(config):
    if config is None:
        return None
    if dataclasses.is_dataclass(config):
        return _plain(dataclasses.asdict(config))
    return repr(config)


def _plain(value):
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, float) and not math.isfinite(value):
        return repr(value)
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    return value


def run_metadata(assembly):
    """
    Return the run's configuration as plain data for the bag's metadata.

    Parameters
    ----------
    assembly : solartrack_engine.engine.Assembly
        The configured run.

    Returns
    -------
    dict
        Scenario, controller, gains, plant, sensors, disturbances, reference, version.

    """
    table = assembly.table
    return {
        'scenario': _plain(assembly.scenario.as_dict()),
        'controller': assembly.scenario.controller,
        'controller_config': _config_dict(assembly.controller_config),
        'plant_config': _config_dict(assembly.plant_config),
        'actuator_config': _config_dict(assembly.actuator_config),
        'encoder_config': _config_dict(assembly.encoder_config),
        'chen_config': _config_dict(assembly.chen_config),
        'wind_config': _config_dict(assembly.wind_config),
        'reference': _plain(getattr(table, 'info', {})),
        'reference_t0_ns': int(table.t0_ns),
        'seed': assembly.scenario.seed,
        'software_version': software_version(),
    }


class RunBag:
    """
    Engine sink writing every chunk to a bag directory.

    Parameters
    ----------
    path : path-like
        Bag directory to create (must not exist or be empty).
    assembly : solartrack_engine.engine.Assembly
        The configured run (for metadata and time base).
    compression : str
        ``'zstd'`` (default), ``'lz4'`` or ``'none'``.
    decimations : dict, optional
        Topic -> keep every n-th of the engine's log rows (counted from the window's start;
        the window's last row is always kept). Default 1 on every topic.

    """

    def __init__(self, path, assembly, compression='zstd', decimations=None):
        self.assembly = assembly
        self.decimations = {topic: int((decimations or {}).get(topic, 1)) for topic in TOPICS}
        self.row_period = assembly.scenario.decimation
        self.t0_ns = int(assembly.table.t0_ns)
        self.dt_ns = int(round(assembly.scenario.dt_s * 1e9))
        self.writer = BagWriter(path, compression=compression,
                                run_metadata=run_metadata(assembly))
        for topic, msgtype in TOPICS.items():
            self.writer.add_topic(topic, msgtype)
        self.path = self.writer.path

    def __enter__(self):
        """Return the sink."""
        return self

    def __exit__(self, *exc_info):
        """Close the bag (also after an error: the finished chunks stay readable)."""
        self.close()

    def close(self):
        """Finish the bag: summary, statistics, metadata.yaml."""
        self.writer.close()

    def __call__(self, assembly, chunk):
        """Encode and write one chunk of log rows."""
        rows = chunk.rows
        if len(rows) == 0:
            return
        batches = encode_rows(assembly, rows, self.t0_ns, self.dt_ns)
        last = assembly.scenario.n_steps - 1
        steps = rows[:, E.L_STEP].astype(np.int64)
        for topic, dec in self.decimations.items():
            if dec > 1:
                keep = (steps % (dec * self.row_period) == 0) | (steps == last)
                t_ns, payload = batches[topic]
                batches[topic] = (t_ns[keep], payload[keep])
        self.writer.write_interleaved(batches)


def _metrics(t_ns, m, loss_j_m2):
    return encode_tracking_metrics(
        t_ns, samples=m.samples.astype(np.uint64), duration_s=m.duration_s,
        error_rms_rad=m.error_rms_rad, error_max_abs_rad=m.error_max_abs_rad,
        pointing_error_rms_rad=m.pointing_error_rms_rad,
        pointing_error_max_rad=m.pointing_error_max_rad, estimation_index=m.estimation_index,
        dni_loss_wh_m2=loss_j_m2 / 3600.0)


def encode_rows(assembly, rows, t0_ns, dt_ns):
    """
    Encode engine log rows as the graph's messages.

    Parameters
    ----------
    assembly : solartrack_engine.engine.Assembly
        The configured run.
    rows : numpy.ndarray
        Log rows (N, engine.N_LOG).
    t0_ns : int
        Time of tick 0 (UTC). [ns]
    dt_ns : int
        Sample time. [ns]

    Returns
    -------
    dict
        Topic -> (t_ns, payloads), for BagWriter.write_interleaved.

    """
    steps = rows[:, E.L_STEP].astype(np.int64)
    t_ns = t0_ns + steps * dt_ns
    ref = rows[:, E.L_REF:E.L_REF + el.N_OUT]
    sun = rows[:, E.L_SUN:E.L_SUN + el.N_SUN_OUT]
    ctl = rows[:, E.L_CTRL:E.L_CTRL + cl.N_OUT]
    act = rows[:, E.L_ACT:E.L_ACT + sa.N_OUT]
    x = rows[:, E.L_X:E.L_X + 4]
    acc = rows[:, E.L_ACC:E.L_ACC + mt.N_ACC]
    m = mt.decode(acc)
    m_settled = mt.decode(acc, 1)
    tau = act[:, sa.OUT_TAU:sa.OUT_TAU + 2]
    n_rows = int(ctl[0, cl.OUT_OBSERVER_ROWS])
    n_cols = int(ctl[0, cl.OUT_LAMBDA_COLS])
    gain = ctl[:, cl.OUT_OBSERVER_GAIN:cl.OUT_OBSERVER_GAIN + 2 * n_rows]
    lam = ctl[:, cl.OUT_LAMBDA_HAT:cl.OUT_LAMBDA_HAT + 2 * n_cols]
    algorithm = el.ALGORITHM_IDS[assembly.scenario.algorithm]
    out = {
        topics.SUN_REFERENCE: encode_sun_reference(
            t_ns, azimuth_rad=sun[:, el.SUN_OUT_AZIMUTH],
            elevation_rad=sun[:, el.SUN_OUT_ELEVATION],
            q_ref_rad=ref[:, el.OUT_Q], qd_ref_rad_s=ref[:, el.OUT_QD],
            qdd_ref_rad_s2=ref[:, el.OUT_QDD], sun_up=ref[:, el.OUT_SUN_UP] > 0.5,
            mode=ref[:, el.OUT_MODE].astype(np.uint8), algorithm=algorithm),
        # What the sensors measure at t_k: quantised angles, no velocity sensor, the torque
        # applied over the sample before (the graph's plant publishes this before it has the
        # command of t_k).
        topics.JOINT_STATES: encode_joint_state(
            t_ns, position=rows[:, E.L_Q_MEAS:E.L_Q_MEAS + 2], velocity=None,
            effort=rows[:, E.L_TAU_PREV:E.L_TAU_PREV + 2]),
        topics.EFFORT_COMMANDS: encode_float64_multi_array(ctl[:, cl.OUT_EFFORT_SL]),
        topics.CONTROLLER_STATE: encode_controller_state(
            t_ns, controller=assembly.scenario.controller, q_ref_rad=ref[:, el.OUT_Q],
            q_meas_rad=rows[:, E.L_Q_MEAS:E.L_Q_MEAS + 2],
            tracking_error_rad=ctl[:, cl.OUT_TRACKING_ERROR_SL],
            x_hat=ctl[:, cl.OUT_X_HAT_SL], disturbance_hat_rad_s2=ctl[:, cl.OUT_XI_HAT_SL],
            effort_nm=ctl[:, cl.OUT_EFFORT_SL],
            effort_unsaturated_nm=ctl[:, cl.OUT_EFFORT_UNSAT_SL],
            saturated=ctl[:, cl.OUT_SATURATED_SL] > 0.5,
            observer_gain=gain if n_rows else None, lambda_hat=lam if n_cols else None,
            gram_condition_number=ctl[:, cl.OUT_GRAM_COND], fault=ctl[:, cl.OUT_FAULT] > 0.5,
            compute_time_s=np.nan),
        topics.ENERGY: encode_energy(
            t_ns, effort_squared_nm2=tau * tau, mechanical_power_w=tau * x[:, 2:4],
            electrical_power_w=act[:, sa.OUT_P_SUPPLY:sa.OUT_P_SUPPLY + 2],
            control_effort_nm2_s=m.control_effort_nm2_s,
            mechanical_energy_j=m.mechanical_energy_j,
            electrical_energy_j=m.electrical_energy_j),
        topics.METRICS: _metrics(t_ns, m, rows[:, E.L_LOSS]),
        # The same from the scenario's settle_s on (NaN before: nothing integrated yet).
        topics.METRICS_SETTLED: _metrics(t_ns, m_settled, rows[:, E.L_LOSS + 1]),
        # Simulation only: true angle and rate, and the torque applied over the next sample.
        topics.GROUND_TRUTH: encode_joint_state(
            t_ns, position=x[:, 0:2], velocity=x[:, 2:4],
            effort=act[:, sa.OUT_TAU_DRIVE:sa.OUT_TAU_DRIVE + 2]),
    }
    return {topic: (t_ns, payload) for topic, payload in out.items()}
