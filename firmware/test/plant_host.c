/*
 * Host-side entry point of libsolartrack_plant (besides the kernels of plant_model.c): the
 * QEMU board's plant sequence over many periods, for test/firmware/test_plant_model.py.
 */
#include <stdint.h>

#include "plant_model.h"

#define ST_TRACE_COLUMNS 15

/*
 * Run the board model as qemu/board.c does: reset to (q1, q2), then per period sample
 * (counts, currents, duty of the period that ended), apply the period's setpoints (currents
 * where mode[k] is 1), integrate dt_s. trace gets, per period: x[4] at the period start,
 * counts[2], current_ma[2], tau_drive[2], tau_applied[2], substeps, duty[2]. Returns the
 * first non-OK plant status (the trace stops there), or 0.
 */
int st_board_run(const double *plant_p, const double *act_p, const double *plant_cur_p,
                 const double *act_cur_p, const double *enc_p, double q1, double q2,
                 const int16_t *setpoint, const uint8_t *mode, int n_periods, double dt_s,
                 double *trace)
{
    sim_model_t m;
    sim_model_init(&m, plant_p, act_p, plant_cur_p, act_cur_p, enc_p);
    if (!sim_model_reset(&m, q1, q2)) {
        return -1;
    }
    for (int k = 0; k < n_periods; k++) {
        double *row = &trace[k * ST_TRACE_COLUMNS];
        int32_t counts[2];
        int16_t current[2];
        int16_t duty[2];
        sim_model_sample(&m, counts, current, duty);
        for (int i = 0; i < 4; i++) {
            row[i] = m.x[i];
        }
        row[4] = counts[0];
        row[5] = counts[1];
        row[6] = current[0];
        row[7] = current[1];
        sim_model_apply(&m, &setpoint[2 * k], mode[k] != 0u);
        row[8] = m.tau[0];
        row[9] = m.tau[1];
        row[10] = m.tau_applied[0];
        row[11] = m.tau_applied[1];
        row[12] = sim_substeps(mode[k] ? plant_cur_p : plant_p, dt_s);
        row[13] = duty[0];
        row[14] = duty[1];
        int status = sim_model_advance(&m, dt_s);
        if (status != SIM_STATUS_OK) {
            return status;
        }
    }
    return 0;
}

int st_trace_columns(void)
{
    return ST_TRACE_COLUMNS;
}
