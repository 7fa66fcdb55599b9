/*
 * The board's command state machine (docs/protocol.md section 3, "the watchdog").
 *
 * Portable C99, no hardware and no clock of its own: every event carries the board's time
 * t_us (u32 microseconds since reset, wrapping after 71.6 min; intervals are computed modulo
 * 2^32), so the same code runs on the board, in QEMU and in the host tests, which replay the
 * scenarios of docs/protocol_vectors.json event by event.
 */
#ifndef SOLARTRACK_WATCHDOG_H
#define SOLARTRACK_WATCHDOG_H

#include <stdbool.h>
#include <stdint.h>

#include "protocol.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Section 2, SUPPLY_LOW: "supply below 9.0 V". */
#define WD_SUPPLY_LOW_MV 9000u

typedef struct {
    proto_config_t config; /* in effect (section 2, CONFIG) */
    uint16_t status;       /* section 2, status flags (TELEMETRY.status) */
    int16_t duty[2];       /* the current setpoints (duties clamped, or currents); 0 unless
                              ENABLED */
    uint16_t last_cmd_seq; /* meaningless while NO_COMMAND */
    uint32_t last_cmd_us;  /* time of the last accepted COMMAND (the watchdog's feed) */
} wd_state_t;

/* What the board measured at a period start (section 3, "At every period start t"). */
typedef struct {
    int16_t current_ma[2];
    uint16_t supply_mv;
    bool supply_measured; /* false: no divider; SUPPLY_LOW is then never set */
    bool driver_fault;    /* a VNH5019 pulls its EN/DIAG line low */
} wd_inputs_t;

/* Section 2, CONFIG: the defaults (1000 us, 5 ms, 10000, 0). */
void wd_default_config(proto_config_t *config);

/* After reset: RESET and NO_COMMAND set (plus SIMULATED on a simulated board), disabled. */
void wd_init(wd_state_t *s, bool simulated);

/* Section 3, steps 1-3: a well-formed COMMAND with sequence number seq arrived at t_us. */
void wd_command(wd_state_t *s, uint32_t t_us, uint16_t seq, const proto_command_t *cmd);

/*
 * Section 2, CONFIG: apply a requested configuration. Returns the CONFIG_ACK result
 * (PROTO_CFG_OK, _OUT_OF_RANGE or _BUSY) and writes the ACK's field (index 0-3 of the first
 * field out of range, else 0xFF). s->config is the configuration in effect afterwards.
 */
uint8_t wd_configure(wd_state_t *s, const proto_config_t *request, uint8_t *field);

/* Whether each field of a configuration is in range; *field is the first one that is not. */
bool wd_config_valid(const proto_config_t *c, uint8_t *field);

/* Section 3, "At every period start t": watchdog, over-current, driver fault, supply. */
void wd_tick(wd_state_t *s, uint32_t t_us, const wd_inputs_t *in);

/*
 * Section 2, SIM_RESET: allowed only while disabled. Returns true if the board may reset
 * its simulated plant; otherwise sets CMD_REJECTED and returns false.
 */
bool wd_sim_reset(wd_state_t *s);

/* The setpoints for the bridges now: the current ones, 0 while SUPPLY_LOW or disabled. */
void wd_duty_out(const wd_state_t *s, int16_t out[2]);
/* Whether the setpoints of wd_duty_out are currents: enabled with CURRENT_MODE and supplied.
 * Otherwise they are duties (0 when disabled: both half-bridges low, never "0 A"). */
bool wd_current_out(const wd_state_t *s);

#ifdef __cplusplus
}
#endif

#endif /* SOLARTRACK_WATCHDOG_H */
