/*
 * The board's application: one receiver, one command state machine and the period's
 * sequence of docs/protocol.md section 2 (TELEMETRY: "the encoders and the ADC are latched,
 * then the command that is current ... is put on the bridges for the period, then the frame
 * is sent").
 *
 * Portable C99: the hardware build, the QEMU build and the host tests all run this file; the
 * boards provide the byte output, the period timer and (simulations only) the plant reset
 * through app_io_t.
 *
 * Two contexts call in: the receive context (the UART interrupt) feeds bytes with their
 * arrival time, and the period context (the control-period interrupt) runs app_period. They
 * share only a single-producer single-consumer queue of decoded frames; each frame keeps its
 * arrival time, so a COMMAND feeds the watchdog at the time it arrived (section 3) and acts
 * from the first period start after it (section 2).
 */
#ifndef SOLARTRACK_APP_H
#define SOLARTRACK_APP_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "protocol.h"
#include "watchdog.h"

#ifdef __cplusplus
extern "C" {
#endif

#define APP_FW_MAJOR 0u
#define APP_FW_MINOR 1u
#define APP_FW_PATCH 0u

/* Frames that can arrive between two period starts at 921600 baud: a 1 ms period holds 92
 * bytes, at most 11 frames of the smallest size (INFO_REQUEST, 8 bytes); 10 ms, 115. */
#define APP_RXQ_LEN 128u

/*
 * Board-specific status bit outside docs/protocol.md's table (bits 10-15 are unassigned
 * there): the hardware build sets it when the PLL did not lock and the MCU runs on the 16 MHz
 * HSI (the UART's baud error is then 2.1 %). Reported to the protocol's owner as a proposal.
 */
#define APP_ST_CLOCK_FALLBACK 0x8000u

typedef struct {
    int32_t counts[2];     /* encoder counts, x4, extended to 32 bits */
    int16_t current_ma[2]; /* signed by the bridge's direction */
    int16_t duty[2];       /* duty on the bridges over the period that ended here, 1e-4 */
    uint16_t supply_mv;    /* 0 if not measured */
    bool supply_measured;
    bool driver_fault;
} app_sample_t;

typedef struct {
    void *ctx;
    /* Queue a whole frame for sending; all or nothing (false: no room, frame dropped). */
    bool (*tx)(void *ctx, const uint8_t *data, size_t len);
    /* Drive the bridges for the period that starts now: duties (1e-4), or with current true
     * currents (0.1 mA) for the board's current loop (docs/protocol.md, "Two drive modes").
     * Disabled, the setpoints are duties 0: both half-bridges low. */
    void (*apply_duty)(void *ctx, const int16_t setpoint[2], bool current);
    /* CONFIG changed the control period; takes effect from the next period on. */
    void (*set_period)(void *ctx, uint16_t period_us);
    /* Simulations only (NULL on a real board): put the plant at rest at q. False if the
     * values cannot be used (not finite, beyond the encoders' range). */
    bool (*sim_reset)(void *ctx, const float q[2]);
} app_io_t;

typedef struct {
    uint32_t t_us;
    proto_frame_t frame;
} app_rx_entry_t;

typedef struct {
    proto_decoder_t dec;
    wd_state_t wd;
    app_io_t io;
    uint8_t variant;
    uint16_t tx_seq;       /* section 1: our own counter, every frame of any type */
    uint16_t extra_status; /* board-specific bits ORed into TELEMETRY.status */
    volatile uint32_t rxq_head; /* written by the receive context only */
    volatile uint32_t rxq_tail; /* written by the period context only */
    app_rx_entry_t rxq[APP_RXQ_LEN];
    uint32_t rxq_overflow; /* frames lost because the queue was full (never at line rate) */
    uint32_t tx_dropped;   /* frames not sent because the output was full */
    uint32_t periods;
} app_t;

void app_init(app_t *a, uint8_t variant, const app_io_t *io);
/* After reset: a 0x00 to flush the host's receiver, then INFO (section 1, section 2). */
void app_boot(app_t *a);
/* Receive context: one byte that arrived at t_us. */
void app_rx_byte(app_t *a, uint8_t byte, uint32_t t_us);
/*
 * Period context, at the period start t_us with the sample latched at that instant: handle
 * the frames that arrived up to t_us, run the watchdog tick, apply the setpoints, send
 * TELEMETRY (its duty is the sample's: the period that ended). duty_out (may be NULL)
 * receives the setpoints applied.
 */
void app_period(app_t *a, uint32_t t_us, const app_sample_t *sample, int16_t duty_out[2]);
/*
 * Lockstep (a simulated board whose clock is the loop's: the QEMU build's SIM_LOCKSTEP
 * image, docs/hardware.md section 6): app_period cut in three, in the order of the virtual
 * board's --clock lockstep. app_lockstep_sample runs the watchdog tick at t_us and sends
 * TELEMETRY (its status as of the tick, before this period's command). While the board waits
 * for the answer, app_lockstep_receive handles every frame queued (INFO_REQUEST, CONFIG and
 * SIM_RESET are answered at once; the receive context stamps frames with the standing clock)
 * and returns whether a COMMAND was among them. app_lockstep_apply then applies the setpoints
 * over the period that starts at t_us and returns them in duty_out (may be NULL).
 */
void app_lockstep_sample(app_t *a, uint32_t t_us, const app_sample_t *sample);
bool app_lockstep_receive(app_t *a);
void app_lockstep_apply(app_t *a, int16_t duty_out[2]);
/* Simulations: SIM_TRUTH, sent right after the TELEMETRY of the same t_us. */
void app_send_sim_truth(app_t *a, const proto_sim_truth_t *truth);
/* The configuration in effect. */
const proto_config_t *app_config(const app_t *a);

#ifdef __cplusplus
}
#endif

#endif /* SOLARTRACK_APP_H */
