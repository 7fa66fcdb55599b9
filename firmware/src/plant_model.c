/*
 * The simulated plant (see plant_model.h): line by line the Python kernels, in the same
 * order of operations so that the host test can hold the two to ~1e-15.
 */
#include "plant_model.h"

#include <math.h>

#include "protocol.h"

/* ------------------------------------------------------------------------------------------ */
/* solartrack_sim.plant (Eq. (38)). */

static double d11_of(const double *p, double q2)
{
    double c = cos(q2);
    double s = sin(q2);
    return p[SIM_P_A] * c * c + p[SIM_P_IX2] * s * s + p[SIM_P_C0];
}

/* Eq. (38) solved for qdd (D is diagonal), with Eq. (1) or Eq. (2) for eta. */
static void accel(const double *p, double q2, double v1, double v2, double f1, double f2,
                  double e1, double e2, double *a_out, double *b_out)
{
    double c = cos(q2);
    double s = sin(q2);
    double a = p[SIM_P_A];
    double ix2 = p[SIM_P_IX2];
    double k = (a - ix2) * c * s;
    double d11 = a * c * c + ix2 * s * s + p[SIM_P_C0]; /* Eq. (38), d11 */
    double d22 = p[SIM_P_D22];                         /* Eq. (38), d22 */
    /* Row 1: sigma k q1dot q2dot (sigma = 2 Lagrangian, 0 printed); viscous friction. */
    double n1 = f1 + p[SIM_P_SIGMA] * k * v1 * v2 - p[SIM_P_B1] * v1;
    /* Row 2: c21 q1dot = k q1dot^2 and g2 = m2 gr lcm2 cos q2 (Eq. (38)). */
    double n2 = f2 - k * v1 * v1 - p[SIM_P_MGL] * c - p[SIM_P_B2] * v2;
    if (p[SIM_P_LEVEL] != 0.0) {
        *a_out = (n1 + e1) / d11; /* Eq. (1): eta is a torque */
        *b_out = (n2 + e2) / d22;
    } else {
        *a_out = n1 / d11 + e1; /* Eq. (2): eta is an acceleration */
        *b_out = n2 / d22 + e2;
    }
}

/* Implicit Euler for d v' = -fc sgn(v) after the smooth step (plant._coulomb). */
static void coulomb(double fc, double d, double h, double v_old, double v_new, double *v_out,
                    double *dq_out, bool *stuck)
{
    double dv = h * fc / d;
    if (fabs(v_new) <= dv) {
        *stuck = true;
        *v_out = 0.0;
        if (v_old == 0.0) {
            *dq_out = 0.0;
            return;
        }
        double decel = v_old - v_new + copysign(dv, v_old);
        double frac = fmin(fmax(v_old / decel, 0.0), 1.0);
        *dq_out = 0.5 * h * v_old * frac;
        return;
    }
    double v = v_new - copysign(dv, v_new);
    *stuck = false;
    *v_out = v;
    *dq_out = 0.5 * h * (v - v_new);
}

/* Classical RK4 on x' = [qd, qdd(q2, qd)] (Eqs. (39)-(40)); q1 does not enter (plant._rk4). */
static void rk4(const double *p, double q1, double q2, double v1, double v2, double f1,
                double f2, double e1, double e2, double h, double *nq1, double *nq2,
                double *nv1, double *nv2)
{
    double a1, b1, a2, b2, a3, b3, a4, b4;
    accel(p, q2, v1, v2, f1, f2, e1, e2, &a1, &b1);
    double k1q1 = v1;
    double k1q2 = v2;
    accel(p, q2 + 0.5 * h * k1q2, v1 + 0.5 * h * a1, v2 + 0.5 * h * b1, f1, f2, e1, e2, &a2,
          &b2);
    double k2q1 = v1 + 0.5 * h * a1;
    double k2q2 = v2 + 0.5 * h * b1;
    accel(p, q2 + 0.5 * h * k2q2, v1 + 0.5 * h * a2, v2 + 0.5 * h * b2, f1, f2, e1, e2, &a3,
          &b3);
    double k3q1 = v1 + 0.5 * h * a2;
    double k3q2 = v2 + 0.5 * h * b2;
    accel(p, q2 + h * k3q2, v1 + h * a3, v2 + h * b3, f1, f2, e1, e2, &a4, &b4);
    double k4q1 = v1 + h * a3;
    double k4q2 = v2 + h * b3;
    double w = h / 6.0;
    *nq1 = q1 + w * (k1q1 + 2.0 * k2q1 + 2.0 * k3q1 + k4q1);
    *nq2 = q2 + w * (k1q2 + 2.0 * k2q2 + 2.0 * k3q2 + k4q2);
    *nv1 = v1 + w * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
    *nv2 = v2 + w * (b1 + 2.0 * b2 + 2.0 * b3 + b4);
}

/* A bound of the spectral radius of Eq. (38)'s Jacobian (plant.stiffness_bound). */
double sim_stiffness_bound(const double *p, double q2, double v1, double v2, double f1,
                           double f2, double e1, double e2)
{
    (void)f2;
    (void)e2;
    double c = cos(q2);
    double s = sin(q2);
    double a = p[SIM_P_A];
    double ix2 = p[SIM_P_IX2];
    double k = fabs((a - ix2) * c * s);
    double kp = fabs(a - ix2);
    double d11 = a * c * c + ix2 * s * s + p[SIM_P_C0];
    double d22 = p[SIM_P_D22];
    double sigma = p[SIM_P_SIGMA];
    double n1 = fabs(f1) + sigma * k * fabs(v1 * v2) + p[SIM_P_B1] * fabs(v1);
    if (p[SIM_P_LEVEL] != 0.0) {
        n1 += fabs(e1);
    }
    double av = fmax((sigma * k * (fabs(v1) + fabs(v2)) + p[SIM_P_B1]) / d11,
                     (2.0 * k * fabs(v1) + p[SIM_P_B2]) / d22);
    double aq = fmax((sigma * kp * fabs(v1 * v2) + 2.0 * k * n1 / d11) / d11,
                     (kp * v1 * v1 + p[SIM_P_MGL] * fabs(s)) / d22);
    return av + sqrt(aq);
}

/* Sub-steps of one step (plant._substeps): h / n times the bound at most 2. */
static int substeps(const double *p, double q2, double v1, double v2, double f1, double f2,
                    double e1, double e2, double h)
{
    double lam_h = h * sim_stiffness_bound(p, q2, v1, v2, f1, f2, e1, e2);
    if (!(lam_h > SIM_SUBSTEP_LAMBDA_H)) {
        return 1;
    }
    if (lam_h > SIM_STEP_MAX_SUBSTEPS * SIM_SUBSTEP_LAMBDA_H) {
        return SIM_STEP_MAX_SUBSTEPS + 1;
    }
    return (int)ceil(lam_h / SIM_SUBSTEP_LAMBDA_H);
}

static bool finite4(double a, double b, double c, double d)
{
    return isfinite(a) && isfinite(b) && isfinite(c) && isfinite(d);
}

int sim_plant_step(const double *p, const double *x, const double *in, double dt_s,
                   double *x_out)
{
    double q1 = x[0];
    double q2 = x[1];
    double v1 = x[2];
    double v2 = x[3];
    double f1 = in[0];
    double f2 = in[1];
    double e1 = in[2];
    double e2 = in[3];
    int status = SIM_STATUS_OK;
    if (!finite4(q1, q2, v1, v2)) {
        status = SIM_STATUS_BAD_STATE;
    } else if (!finite4(f1, f2, e1, e2)) {
        status = SIM_STATUS_BAD_INPUT;
    } else if (!(isfinite(dt_s) && dt_s > 0.0)) {
        status = SIM_STATUS_BAD_DT;
    } else if (dt_s * p[SIM_P_RATE_MAX] > SIM_RK4_REAL_STABILITY) {
        status = SIM_STATUS_STIFF;
    }
    if (status != SIM_STATUS_OK) {
        x_out[0] = q1;
        x_out[1] = q2;
        x_out[2] = v1;
        x_out[3] = v2;
        return status;
    }

    double h = dt_s;
    int n = substeps(p, q2, v1, v2, f1, f2, e1, e2, h);
    double nq1, nq2, nv1, nv2;
    if (n == 1) {
        rk4(p, q1, q2, v1, v2, f1, f2, e1, e2, h, &nq1, &nq2, &nv1, &nv2);
    } else if (n > SIM_STEP_MAX_SUBSTEPS) {
        x_out[0] = q1;
        x_out[1] = q2;
        x_out[2] = v1;
        x_out[3] = v2;
        return SIM_STATUS_STIFF;
    } else {
        /* Stiff motion (a fast spin near d11's minimum): n equal sub-steps, inputs held. */
        double hs = h / n;
        nq1 = q1;
        nq2 = q2;
        nv1 = v1;
        nv2 = v2;
        for (int i = 0; i < n; ++i) {
            rk4(p, nq1, nq2, nv1, nv2, f1, f2, e1, e2, hs, &nq1, &nq2, &nv1, &nv2);
        }
    }

    if (p[SIM_P_FC1] > 0.0) {
        double dq;
        bool stuck;
        coulomb(p[SIM_P_FC1], d11_of(p, nq2), h, v1, nv1, &nv1, &dq, &stuck);
        nq1 = stuck ? q1 + dq : nq1 + dq;
    }
    if (p[SIM_P_FC2] > 0.0) {
        double dq;
        bool stuck;
        coulomb(p[SIM_P_FC2], p[SIM_P_D22], h, v2, nv2, &nv2, &dq, &stuck);
        nq2 = stuck ? q2 + dq : nq2 + dq;
    }

    /* Inelastic end stops: a joint past one rests on it, its speed into it lost. */
    if (nq1 < p[SIM_P_STOP_LO1]) {
        nq1 = p[SIM_P_STOP_LO1];
        nv1 = fmax(nv1, 0.0);
    } else if (nq1 > p[SIM_P_STOP_HI1]) {
        nq1 = p[SIM_P_STOP_HI1];
        nv1 = fmin(nv1, 0.0);
    }
    if (nq2 < p[SIM_P_STOP_LO2]) {
        nq2 = p[SIM_P_STOP_LO2];
        nv2 = fmax(nv2, 0.0);
    } else if (nq2 > p[SIM_P_STOP_HI2]) {
        nq2 = p[SIM_P_STOP_HI2];
        nv2 = fmin(nv2, 0.0);
    }

    if (!finite4(nq1, nq2, nv1, nv2)) {
        x_out[0] = q1;
        x_out[1] = q2;
        x_out[2] = v1;
        x_out[3] = v2;
        return SIM_STATUS_BAD_STATE;
    }
    x_out[0] = nq1;
    x_out[1] = nq2;
    x_out[2] = nv1;
    x_out[3] = nv2;
    return SIM_STATUS_OK;
}

/* ------------------------------------------------------------------------------------------ */
/* solartrack_sim.actuator. */

int sim_actuator(const double *p, const double *u_cmd_nm, const double *qd_rad_s, double *out)
{
    bool voltage_mode = p[SIM_A_MODE] != 0.0;
    double vs = p[SIM_A_VS];
    double ratio = p[SIM_A_N];
    double kt = p[SIM_A_KT];
    double r = p[SIM_A_R];
    double kt_joint = ratio * p[SIM_A_ETA] * kt;
    double tau_lim = p[SIM_A_TAU_LIM];
    double i_lim = p[SIM_A_I_LIM];
    double p_fixed = vs * p[SIM_A_IQ] + p[SIM_A_P_OVERHEAD];
    int faults = 0;
    for (int k = 0; k < 2; k++) {
        double u = u_cmd_nm[k];
        double qd = qd_rad_s[k];
        double sat = 0.0;
        if (!(isfinite(u) && isfinite(qd))) {
            faults += 1;
            out[SIM_OUT_TAU + k] = 0.0;
            out[SIM_OUT_TAU_DRIVE + k] = 0.0;
            out[SIM_OUT_V + k] = 0.0;
            out[SIM_OUT_I + k] = 0.0;
            out[SIM_OUT_P_SUPPLY + k] = p_fixed;
            out[SIM_OUT_P_MECH + k] = 0.0;
            out[SIM_OUT_P_COPPER + k] = 0.0;
            out[SIM_OUT_SAT + k] = 0.0;
            out[SIM_OUT_FAULT + k] = 1.0;
            out[SIM_OUT_DAMP + k] = 0.0;
            continue;
        }
        if (fabs(u) > tau_lim) {
            u = copysign(tau_lim, u);
            sat += 1.0; /* SAT_TORQUE */
        }
        double w_m = ratio * qd;
        double emf = kt * w_m;
        double v, i, tau_drive;
        double damp = 0.0;
        if (voltage_mode) {
            /* Duty calibrated so that the command is the torque at standstill. */
            v = r * u / kt_joint;
            if (fabs(v) > vs) {
                v = copysign(vs, v);
                sat += 2.0; /* SAT_VOLTAGE */
            }
            i = (v - emf) / r;
            tau_drive = kt_joint * v / r;
        } else {
            i = u / kt_joint;
            if (fabs(i) > i_lim) {
                i = copysign(i_lim, i);
                sat += 4.0; /* SAT_CURRENT */
            }
            v = r * i + emf;
            if (fabs(v) > vs) {
                /* Out of voltage: the torque-speed line; the plant integrates its stiff
                 * back-EMF part (OUT_DAMP). */
                v = copysign(vs, v);
                i = (v - emf) / r;
                sat += 2.0;
                tau_drive = kt_joint * v / r;
                damp = kt_joint * kt * ratio / r;
            } else {
                tau_drive = kt_joint * i;
            }
        }
        double tau = kt_joint * i;
        double p_elec = v * i + p[SIM_A_RB] * i * i;
        if (p_elec < 0.0) {
            p_elec *= p[SIM_A_REGEN];
        }
        out[SIM_OUT_TAU + k] = tau;
        out[SIM_OUT_TAU_DRIVE + k] = tau_drive;
        out[SIM_OUT_V + k] = v;
        out[SIM_OUT_I + k] = i;
        out[SIM_OUT_P_SUPPLY + k] = p_elec + p_fixed;
        out[SIM_OUT_P_MECH + k] = tau * qd;
        out[SIM_OUT_P_COPPER + k] = r * i * i;
        out[SIM_OUT_SAT + k] = sat;
        out[SIM_OUT_FAULT + k] = 0.0;
        out[SIM_OUT_DAMP + k] = damp;
    }
    return faults;
}

/* ------------------------------------------------------------------------------------------ */
/* solartrack_sim.encoder. */

int sim_encoder(const double *p, const double *q_true_rad, const double *noise, double *out)
{
    double quantum = p[SIM_E_QUANTUM];
    double sigma = p[SIM_E_NOISE];
    bool post = p[SIM_E_STAGE] != 0.0;
    int faults = 0;
    for (int k = 0; k < 2; k++) {
        double q = q_true_rad[k];
        double n = sigma > 0.0 ? noise[k] : 0.0;
        if (!(isfinite(q) && isfinite(n))) {
            faults += 1;
            out[SIM_ENC_OUT_Q + k] = NAN;
            out[SIM_ENC_OUT_COUNT + k] = 0.0;
            out[SIM_ENC_OUT_FAULT + k] = 1.0;
            continue;
        }
        double nz = sigma * n;
        if (!post) {
            q += nz;
        }
        double count, reading;
        if (quantum > 0.0) {
            double offset = p[SIM_E_OFFSET1 + k];
            count = floor((q - offset) / quantum);
            reading = offset + count * quantum;
            if (p[SIM_E_CENTRE] != 0.0) {
                reading += 0.5 * quantum;
            }
        } else {
            count = 0.0;
            reading = q;
        }
        if (post) {
            reading += nz;
        }
        out[SIM_ENC_OUT_Q + k] = reading;
        out[SIM_ENC_OUT_COUNT + k] = count;
        out[SIM_ENC_OUT_FAULT + k] = 0.0;
    }
    return faults;
}

/* ------------------------------------------------------------------------------------------ */
/* The board around the kernels. */

int sim_substeps(const double *plant_p, double dt_s)
{
    /* solartrack_sim.link.board.VirtualBoard: max(1, ceil(dt / (0.5 max_dt))) with max_dt the
     * RK4 bound 2.785 / rate_max (|lambda h| <= 1.39), the same count as the virtual board. */
    double rate = plant_p[SIM_P_RATE_MAX];
    if (!(rate > 0.0) || !(dt_s > 0.0)) {
        return 1; /* no damping (or a bad dt, which the step reports) */
    }
    double max_dt = SIM_RK4_REAL_STABILITY / rate;
    double n = ceil(dt_s / (0.5 * max_dt));
    if (!(n > 1.0)) {
        return 1;
    }
    return n > (double)SIM_MAX_SUBSTEPS ? SIM_MAX_SUBSTEPS : (int)n;
}

static void model_zero_drive(sim_model_t *m)
{
    m->current = false;
    for (int k = 0; k < 2; k++) {
        m->u[k] = 0.0;
        m->v[k] = 0.0;
        m->tau[k] = 0.0;
        m->damp[k] = 0.0;
        m->tau_applied[k] = 0.0;
    }
}

void sim_model_init(sim_model_t *m, const double *plant_p, const double *act_p,
                    const double *plant_cur_p, const double *act_cur_p, const double *enc_p)
{
    m->plant_p = plant_p;
    m->act_p = act_p;
    m->plant_cur_p = plant_cur_p;
    m->act_cur_p = act_cur_p;
    m->enc_p = enc_p;
    for (int k = 0; k < 4; k++) {
        m->x[k] = 0.0;
    }
    model_zero_drive(m);
    m->status = SIM_STATUS_OK;
    m->errors = 0u;
}

static bool count_fits(const double *enc_p, int axis, double q)
{
    double quantum = enc_p[SIM_E_QUANTUM];
    if (!isfinite(q)) {
        return false;
    }
    if (!(quantum > 0.0)) {
        return true;
    }
    double c = floor((q - enc_p[SIM_E_OFFSET1 + axis]) / quantum);
    return c >= -2147483648.0 && c <= 2147483647.0;
}

bool sim_model_reset(sim_model_t *m, double q1, double q2)
{
    if (!count_fits(m->enc_p, 0, q1) || !count_fits(m->enc_p, 1, q2)) {
        return false;
    }
    m->x[0] = q1;
    m->x[1] = q2;
    m->x[2] = 0.0;
    m->x[3] = 0.0;
    model_zero_drive(m);
    m->status = SIM_STATUS_OK;
    return true;
}

static int32_t sat_i32(double v)
{
    if (!(v == v)) {
        return 0;
    }
    if (v >= 2147483647.0) {
        return INT32_MAX;
    }
    if (v <= -2147483648.0) {
        return INT32_MIN;
    }
    return (int32_t)v;
}

static int16_t sat_i16(double v)
{
    if (!(v == v)) {
        return 0;
    }
    double r = rint(v); /* half to even, as Python's round */
    if (r >= 32767.0) {
        return INT16_MAX;
    }
    if (r <= -32768.0) {
        return INT16_MIN;
    }
    return (int16_t)r;
}

void sim_model_sample(const sim_model_t *m, int32_t counts[2], int16_t current_ma[2],
                      int16_t duty[2])
{
    double enc[SIM_ENC_N_OUT];
    double noise[2] = {0.0, 0.0};
    double act[SIM_ACT_N_OUT];
    (void)sim_encoder(m->enc_p, &m->x[0], noise, enc);
    (void)sim_actuator(m->current ? m->act_cur_p : m->act_p, m->u, &m->x[2], act);
    for (int k = 0; k < 2; k++) {
        counts[k] = sat_i32(enc[SIM_ENC_OUT_COUNT + k]);
        current_ma[k] = sat_i16(act[SIM_OUT_I + k] * 1000.0);
        duty[k] = sat_i16(m->v[k] / m->act_p[SIM_A_VS] * 10000.0);
    }
}

static double joint_torque_per_amp(const double *act_p)
{
    return act_p[SIM_A_N] * act_p[SIM_A_ETA] * act_p[SIM_A_KT];
}

double sim_duty_to_torque(const double *act_p, int16_t duty)
{
    /* u = d x stall torque, stall = N eta Kt V_s / R (ActuatorConfig.stall_torque_nm), as
     * solartrack_sim.link.board.VirtualBoard scales it. */
    double stall = joint_torque_per_amp(act_p) * act_p[SIM_A_VS] / act_p[SIM_A_R];
    return (double)duty * (stall / 10000.0);
}

double sim_current_to_torque(const double *act_p, int16_t current)
{
    return (double)current * (joint_torque_per_amp(act_p) * PROTO_CURRENT_UNIT_A);
}

void sim_model_apply(sim_model_t *m, const int16_t setpoint[2], bool current)
{
    double act[SIM_ACT_N_OUT];
    const double *act_p = current ? m->act_cur_p : m->act_p;
    m->current = current;
    for (int k = 0; k < 2; k++) {
        m->u[k] = current ? sim_current_to_torque(act_p, setpoint[k])
                          : sim_duty_to_torque(act_p, setpoint[k]);
    }
    (void)sim_actuator(act_p, m->u, &m->x[2], act);
    for (int k = 0; k < 2; k++) {
        m->v[k] = act[SIM_OUT_V + k];
        m->tau[k] = act[SIM_OUT_TAU_DRIVE + k];
        m->damp[k] = act[SIM_OUT_DAMP + k];
        m->tau_applied[k] = act[SIM_OUT_TAU + k];
    }
}

int sim_model_advance(sim_model_t *m, double dt_s)
{
    const double *plant_p = m->current ? m->plant_cur_p : m->plant_p;
    double in[4] = {m->tau[0], m->tau[1], 0.0, 0.0};
    double damped_p[SIM_PLANT_N_PARAMS];
    if (m->damp[0] != 0.0 || m->damp[1] != 0.0) {
        /* solartrack_sim.tick.plant_step_damped_kernel. */
        for (int k = 0; k < SIM_PLANT_N_PARAMS; k++) {
            damped_p[k] = plant_p[k];
        }
        damped_p[SIM_P_B1] += m->damp[0];
        damped_p[SIM_P_B2] += m->damp[1];
        plant_p = damped_p;
    }
    int n = sim_substeps(plant_p, dt_s);
    double h = dt_s / (double)n;
    int status = SIM_STATUS_OK;
    for (int k = 0; k < n && status == SIM_STATUS_OK; k++) {
        status = sim_plant_step(plant_p, m->x, in, h, m->x);
    }
    m->status = status;
    if (status != SIM_STATUS_OK) {
        m->errors++;
    }
    return status;
}
