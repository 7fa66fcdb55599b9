"""
The plant side of one control tick, as jitted kernels shared by the offline engine and the node.

One tick (docs/design.md, "One tick") splits at the controller: the plant side measures before
it and actuates and integrates after it. The offline engine
(``solartrack_engine.engine.run_chunk_kernel``) calls these kernels inside its jitted loop;
the plant node (:class:`solartrack_sim.loop.PlantLoop`) calls the very same kernels once per
tick from Python. There is no second implementation of the plant's tick.

1. :func:`sense_kernel`: true joint angle -> encoder reading (Section 4.3's encoders);
2. (the controller computes its command from the reading);
3. :func:`actuate_kernel`: command -> applied torque, electrical quantities (actuator), wind
   torque at the current pose, Chen disturbance output (Section 4.2), the plant's input vector;
4. :func:`energy_terms_kernel`: the instantaneous energy terms u^2, u qdot and supply power
   that both the Energy message and the metrics integrate;
5. :func:`advance_kernel`: plant RK4 over the sample with the inputs held (Eq. (38)), then the
   Chen and wind states.

Every kernel returns fault bits (``FAULT_*``) or a plant status and never raises.
"""

from solartrack_core import jit
from solartrack_sim import actuator as sa
from solartrack_sim import chen as sc
from solartrack_sim import encoder as se
from solartrack_sim import plant as sp
from solartrack_sim import wind as sw

# Fault bits, shared with the offline engine's fault mask.
FAULT_ENCODER = 1
FAULT_ACTUATOR = 4
FAULT_PLANT = 8

#: Length of the tick's plant input: plant.N_INPUT values, then the actuator's back-EMF
#: damping per axis (``actuator.OUT_DAMP``, see :func:`plant_step_damped_kernel`).
N_PLANT_IN = 6

# energy_terms_kernel output, float64[N_TERMS]; the order of the metrics accumulator's energy
# block (solartrack_engine.metrics: ACC_EFFORT, ACC_MECH, ACC_ELEC) and of Energy.msg.
T_EFFORT_SQ = 0     # 2: u^2 [N^2 m^2]
T_MECH = 2          # 2: u qdot [W]
T_ELEC = 4          # 2: supply power [W]
N_TERMS = 6


@jit.njit(cache=True, error_model='numpy')
def sense_kernel(enc_p, x, noise, enc_out):
    """
    Read both joint angles of the plant state through the encoders.

    Parameters
    ----------
    enc_p : numpy.ndarray
        Encoder parameters (:meth:`solartrack_sim.EncoderConfig.params`).
    x : numpy.ndarray
        Plant state [q1, q2, q1dot, q2dot]. [rad, rad/s]
    noise : numpy.ndarray
        float64[2] standard normal samples (ignored without noise). [-]
    enc_out : numpy.ndarray
        float64[encoder.N_OUT]; ``enc_out[encoder.OUT_Q:+2]`` is the reading. [rad]

    Returns
    -------
    int
        FAULT_ENCODER if an axis read NaN, else 0.

    """
    q_true = x[0:2]
    if se.encoder_kernel(enc_p, q_true, noise, enc_out) > 0:
        return FAULT_ENCODER
    return 0


@jit.njit(cache=True, error_model='numpy')
def actuate_kernel(act_p, chen_p, wind_p, use_chen, use_wind, u, x, chen, wind, act_out,
                   wind_out, eta, plant_in):
    """
    Apply a torque command: actuator, disturbances and the plant's input vector.

    Parameters
    ----------
    act_p, chen_p, wind_p : numpy.ndarray
        Actuator, Chen and wind parameters.
    use_chen, use_wind : bool
        Whether the Chen load and the wind act.
    u : numpy.ndarray
        float64[2] commanded joint torques. [N m]
    x : numpy.ndarray
        Plant state at the sample. [rad, rad/s]
    chen, wind : numpy.ndarray
        Chen and gust states (read only).
    act_out : numpy.ndarray
        float64[actuator.N_OUT] receiving the actuator outputs.
    wind_out : numpy.ndarray
        float64[wind.N_OUT] receiving the wind outputs (untouched without wind).
    eta : numpy.ndarray
        float64[2] receiving the external disturbance at the plant's level (untouched
        without the Chen load).
    plant_in : numpy.ndarray
        float64[N_PLANT_IN] receiving [tau1, tau2, eta1, eta2, b1, b2] for
        :func:`advance_kernel`: the plant's inputs and the actuator's back-EMF damping of the
        sample (``actuator.OUT_DAMP``). [N m, N m s/rad]

    Returns
    -------
    int
        FAULT_ACTUATOR if an axis had a non-finite command or rate (that bridge is off), else 0.

    """
    fault = 0
    if sa.actuator_kernel(act_p, u, x[2:4], act_out) > 0:
        fault = FAULT_ACTUATOR
    if use_wind:
        sw.wind_torque_kernel(wind_p, wind, x[0:2], wind_out)
    if use_chen:
        sc.chen_output_kernel(chen_p, chen, eta)
    plant_in[0] = act_out[sa.OUT_TAU_DRIVE] + wind_out[sw.OUT_TAU]
    plant_in[1] = act_out[sa.OUT_TAU_DRIVE + 1] + wind_out[sw.OUT_TAU + 1]
    plant_in[2] = eta[0]
    plant_in[3] = eta[1]
    plant_in[4] = act_out[sa.OUT_DAMP]
    plant_in[5] = act_out[sa.OUT_DAMP + 1]
    return fault


@jit.njit(cache=True, error_model='numpy')
def plant_step_damped_kernel(plant_p, x, plant_in, dt_s, x_out):
    """
    One plant step with the actuator's back-EMF damping of the sample (``plant_in[4:6]``).

    Without damping (the current loop within its voltage, or the voltage drive, whose
    damping is in the plant's parameters) this is ``plant.plant_step_kernel`` itself; with
    it, the step runs on a copy of the parameters whose viscous friction includes it, so the
    plant's stiffness bound sub-steps it (solartrack_sim.actuator, docs/sim.md 2.5).
    """
    if plant_in[4] == 0.0 and plant_in[5] == 0.0:
        return sp.plant_step_kernel(plant_p, x, plant_in, dt_s, x_out)
    p = plant_p.copy()
    p[sp.P_B1] += plant_in[4]
    p[sp.P_B2] += plant_in[5]
    return sp.plant_step_kernel(p, x, plant_in, dt_s, x_out)


@jit.njit(cache=True, error_model='numpy')
def energy_terms_kernel(act_out, x, terms):
    """
    Write the instantaneous energy terms of a sample (docs/design.md, "Energy").

    Parameters
    ----------
    act_out : numpy.ndarray
        Actuator outputs of the sample.
    x : numpy.ndarray
        Plant state at the sample. [rad, rad/s]
    terms : numpy.ndarray
        float64[N_TERMS] receiving [u1^2, u2^2, u1 q1dot, u2 q2dot, P1, P2], u the applied
        joint torque at the sampled speed. [N^2 m^2, W, W]

    """
    for axis in range(2):
        tau = act_out[sa.OUT_TAU + axis]
        terms[T_EFFORT_SQ + axis] = tau * tau
        terms[T_MECH + axis] = tau * x[2 + axis]
        terms[T_ELEC + axis] = act_out[sa.OUT_P_SUPPLY + axis]


@jit.njit(cache=True, error_model='numpy')
def energy_accumulate_kernel(acc, base, dt_s, terms):
    """
    Integrate one sample's energy terms, in place (rectangle rule: u is held over the sample).

    ``acc[base:base + 6]`` holds [integral u1^2 dt, u2^2 dt, |u1 q1dot| dt, |u2 q2dot| dt,
    P1 dt, P2 dt]: the Energy message's integrals and the metrics accumulator's energy block.

    Parameters
    ----------
    acc : numpy.ndarray
        Accumulator, updated in place. [N^2 m^2 s, J]
    base : int
        Offset of the six integrals in ``acc``.
    dt_s : float
        Sample time. [s]
    terms : numpy.ndarray
        From :func:`energy_terms_kernel`.

    """
    acc[base] += terms[T_EFFORT_SQ] * dt_s
    acc[base + 1] += terms[T_EFFORT_SQ + 1] * dt_s
    acc[base + 2] += abs(terms[T_MECH]) * dt_s
    acc[base + 3] += abs(terms[T_MECH + 1]) * dt_s
    acc[base + 4] += terms[T_ELEC] * dt_s
    acc[base + 5] += terms[T_ELEC + 1] * dt_s


@jit.njit(cache=True, error_model='numpy')
def advance_kernel(plant_p, chen_p, wind_p, use_chen, use_wind, x, plant_in, chen, wind,
                   wind_normals, dt_s):
    """
    Integrate the plant and the disturbance states over one sample, in place.

    Parameters
    ----------
    plant_p, chen_p, wind_p : numpy.ndarray
        Plant (with the actuator's back-EMF in voltage mode), Chen and wind parameters.
    use_chen, use_wind : bool
        Whether the Chen load and the wind act.
    x : numpy.ndarray
        Plant state, advanced in place (unchanged if the step fails).
    plant_in : numpy.ndarray
        From :func:`actuate_kernel`, held over the sample (ZOH).
    chen, wind : numpy.ndarray
        Chen and gust states, advanced in place.
    wind_normals : numpy.ndarray
        float64[2] standard normal samples driving the gusts over this sample.
    dt_s : float
        Sample time. [s]

    Returns
    -------
    int
        The plant's status (``plant.STATUS_*``); the disturbances advance only when it is OK.

    """
    status = plant_step_damped_kernel(plant_p, x, plant_in, dt_s, x)
    if status != sp.STATUS_OK:
        return status
    if use_chen:
        sc.chen_step_kernel(chen_p, chen, dt_s, chen)
    if use_wind:
        sw.wind_step_kernel(wind_p, wind, wind_normals, dt_s, wind)
    return status


@jit.njit(cache=True, error_model='numpy')
def advance_substeps_kernel(plant_p, chen_p, use_chen, x, plant_in, chen, dt_s, substeps):
    """
    Integrate the plant (and the Chen load) over one sample in ``substeps`` equal RK4 steps.

    For a plant too stiff for one RK4 step per sample (the paper's mount behind a
    voltage-mode driver, solartrack_sim.link.board); the inputs are held over the sample. No wind:
    its gust process is defined per sample.

    Returns
    -------
    int
        The plant's status of the first step that failed, else ``plant.STATUS_OK``.

    """
    h = dt_s / substeps
    for _ in range(substeps):
        status = plant_step_damped_kernel(plant_p, x, plant_in, h, x)
        if status != sp.STATUS_OK:
            return status
        if use_chen:
            sc.chen_step_kernel(chen_p, chen, h, chen)
    return sp.STATUS_OK
