/*
 * The simulated plant of the QEMU build: the project's Python kernels ported to C99 double.
 *
 * - sim_plant_step: solartrack_sim.plant.plant_step_kernel, Eq. (38) of Palomino-Resendiz et
 *   al. (Mathematics 9 (2021) 2871, doi:10.3390/math9222871) by classical RK4 with the input
 *   held, viscous friction inside RK4 and Coulomb friction as the kernel's implicit Euler
 *   projection after the step;
 * - sim_actuator: solartrack_sim.actuator.actuator_kernel (torque and voltage branches);
 * - sim_encoder: solartrack_sim.encoder.encoder_kernel (quantisation; noise as an input).
 *
 * Parameter arrays have the Python layouts (PlantConfig.params(), ActuatorConfig.params(),
 * EncoderConfig.params()); the firmware's come from sim_params.h, which
 * tools/gen_sim_params.py writes from the Python configuration. The host tests compare every
 * function here with the Python kernels. The functions allocate nothing and never fail
 * silently: they return the same status codes as the kernels.
 *
 * sim_model_*: the board around them (duty -> voltage -> torque, current, counts), the
 * QEMU build's replacement for the encoder, PWM and ADC drivers.
 */
#ifndef SOLARTRACK_PLANT_MODEL_H
#define SOLARTRACK_PLANT_MODEL_H

#include <stdbool.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* solartrack_sim.plant: parameter layout and status codes. */
#define SIM_P_A 0
#define SIM_P_IX2 1
#define SIM_P_C0 2
#define SIM_P_D22 3
#define SIM_P_MGL 4
#define SIM_P_SIGMA 5
#define SIM_P_LEVEL 6
#define SIM_P_B1 7
#define SIM_P_B2 8
#define SIM_P_FC1 9
#define SIM_P_FC2 10
#define SIM_P_RATE_MAX 11
#define SIM_P_STOP_LO1 12
#define SIM_P_STOP_HI1 13
#define SIM_P_STOP_LO2 14
#define SIM_P_STOP_HI2 15
#define SIM_PLANT_N_PARAMS 16
#define SIM_STATUS_OK 0
#define SIM_STATUS_BAD_INPUT 1
#define SIM_STATUS_BAD_DT 2
#define SIM_STATUS_STIFF 3
#define SIM_STATUS_BAD_STATE 4
#define SIM_RK4_REAL_STABILITY 2.785
#define SIM_SUBSTEP_LAMBDA_H 2.0
#define SIM_STEP_MAX_SUBSTEPS 100000

/* solartrack_sim.actuator: parameter and output layouts. */
#define SIM_A_MODE 0
#define SIM_A_VS 1
#define SIM_A_N 2
#define SIM_A_ETA 3
#define SIM_A_KT 4
#define SIM_A_R 5
#define SIM_A_TAU_LIM 6
#define SIM_A_I_LIM 7
#define SIM_A_RB 8
#define SIM_A_IQ 9
#define SIM_A_P_OVERHEAD 10
#define SIM_A_REGEN 11
#define SIM_ACT_N_PARAMS 12
#define SIM_OUT_TAU 0
#define SIM_OUT_TAU_DRIVE 2
#define SIM_OUT_V 4
#define SIM_OUT_I 6
#define SIM_OUT_P_SUPPLY 8
#define SIM_OUT_P_MECH 10
#define SIM_OUT_P_COPPER 12
#define SIM_OUT_SAT 14
#define SIM_OUT_FAULT 16
#define SIM_OUT_DAMP 18
#define SIM_ACT_N_OUT 20

/* solartrack_sim.encoder: parameter and output layouts. */
#define SIM_E_QUANTUM 0
#define SIM_E_OFFSET1 1
#define SIM_E_OFFSET2 2
#define SIM_E_CENTRE 3
#define SIM_E_NOISE 4
#define SIM_E_STAGE 5
#define SIM_ENC_N_PARAMS 6
#define SIM_ENC_OUT_Q 0
#define SIM_ENC_OUT_COUNT 2
#define SIM_ENC_OUT_FAULT 4
#define SIM_ENC_N_OUT 6

/* plant_step_kernel: x = [q1, q2, q1dot, q2dot], in = [tau1, tau2, eta1, eta2]; x_out may
 * be x. Returns SIM_STATUS_*; on any error x_out = x. */
int sim_plant_step(const double *p, const double *x, const double *in, double dt_s,
                   double *x_out);
/* actuator_kernel: returns the number of axes in fault. */
int sim_actuator(const double *p, const double *u_cmd_nm, const double *qd_rad_s, double *out);
/* encoder_kernel: returns the number of axes in fault. */
int sim_encoder(const double *p, const double *q_true_rad, const double *noise, double *out);

/* Equal RK4 substeps of one period (inputs held): the virtual board's rule, half the RK4
 * stability bound of the stiffest damping; 1 for the test_bed plant at 1 ms, 46 for the
 * paper's plant behind the voltage-mode drive. */
#define SIM_MAX_SUBSTEPS 1000
int sim_substeps(const double *plant_p, double dt_s);
/* solartrack_sim.plant.stiffness_bound: the bound the step's own sub-steps are chosen by. */
double sim_stiffness_bound(const double *p, double q2, double v1, double v2, double f1,
                           double f2, double e1, double e2);

typedef struct {
    /* The two drives (docs/protocol.md, "Two drive modes"), as solartrack_sim.link.board has them:
     * duties through the voltage-mode actuator into the plant with the back-EMF damping, or
     * currents through the actuator's torque mode (an ideal current loop within the supply
     * voltage) into the plant without it. */
    const double *plant_p;     /* PlantConfig with the drive's back-EMF (with_back_emf) */
    const double *act_p;       /* ActuatorConfig.test_bed(): voltage mode */
    const double *plant_cur_p; /* PlantConfig alone */
    const double *act_cur_p;   /* the same actuator in torque mode */
    const double *enc_p;
    double x[4];         /* true state [rad], [rad/s] */
    bool current;        /* the drive of the period running: the current loop */
    double u[2];         /* its torque command [N m] */
    double v[2];         /* the motor voltage over it (PWM average) [V] */
    double tau[2];       /* plant input over it (OUT_TAU_DRIVE) [N m] */
    double damp[2];      /* back-EMF damping the plant adds over it (OUT_DAMP) [N m s/rad] */
    double tau_applied[2]; /* joint torque at its start's speed (OUT_TAU) [N m] */
    int status;          /* last plant status; the state freezes on an error */
    uint32_t errors;     /* periods whose step failed */
} sim_model_t;

void sim_model_init(sim_model_t *m, const double *plant_p, const double *act_p,
                    const double *plant_cur_p, const double *act_cur_p, const double *enc_p);
/* SIM_RESET: at rest at q, duty 0. False (nothing changed) if q is not finite or the counts
 * of q do not fit in 32 bits. */
bool sim_model_reset(sim_model_t *m, double q1, double q2);
/* The sample at the period start: counts (floor(q / quantum)), the motor currents that flow
 * before the new setpoints act (the period's drive against the present back-EMF), in mA, and
 * the duty of the period that ended (its voltage over the supply), in 1e-4; rounded half to
 * even and saturated to int16 (as Python's round). */
void sim_model_sample(const sim_model_t *m, int32_t counts[2], int16_t current_ma[2],
                      int16_t duty[2]);
/* Setpoints for the period that starts now. Duties (1e-4): the torque command whose
 * calibrated voltage is duty x V_s, u = d x stall torque (actuator.py: "the command is the
 * torque at standstill"), through the voltage branch with its limits. Currents (0.1 mA):
 * u = N eta Kt x setpoint x 1e-4 A through the torque branch. Gives the plant's input
 * (OUT_TAU_DRIVE) and the torque SIM_TRUTH reports (OUT_TAU, as the virtual board does). */
void sim_model_apply(sim_model_t *m, const int16_t setpoint[2], bool current);
double sim_duty_to_torque(const double *act_p, int16_t duty);
double sim_current_to_torque(const double *act_p, int16_t current);
/* Integrate over dt_s with the input held (the drive's plant, sim_substeps steps). */
int sim_model_advance(sim_model_t *m, double dt_s);

#ifdef __cplusplus
}
#endif

#endif /* SOLARTRACK_PLANT_MODEL_H */
