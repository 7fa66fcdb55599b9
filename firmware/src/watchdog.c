/*
 * The board's command state machine (docs/protocol.md section 3).
 */
#include "watchdog.h"

#include <stddef.h>

void wd_default_config(proto_config_t *config)
{
    config->period_us = 1000u;
    config->watchdog_ms = 5u;
    config->duty_limit = 10000u;
    config->current_limit_ma = 0u;
}

void wd_init(wd_state_t *s, bool simulated)
{
    wd_default_config(&s->config);
    /* Section 2: RESET "the board was reset and no CLEAR_FAULTS came since"; NO_COMMAND "no
     * COMMAND accepted since reset"; SIMULATED for variants 1 and 2. */
    s->status = (uint16_t)(PROTO_ST_RESET | PROTO_ST_NO_COMMAND |
                           (simulated ? PROTO_ST_SIMULATED : 0u));
    s->duty[0] = 0;
    s->duty[1] = 0;
    s->last_cmd_seq = 0u;
    s->last_cmd_us = 0u;
}

static void disable(wd_state_t *s)
{
    s->status = (uint16_t)(s->status & ~PROTO_ST_ENABLED);
    s->duty[0] = 0;
    s->duty[1] = 0;
}

static int16_t clamp_duty(int16_t duty, uint16_t limit)
{
    int32_t lim = (int32_t)limit;
    int32_t d = duty;
    if (d > lim) {
        d = lim;
    } else if (d < -lim) {
        d = -lim;
    }
    return (int16_t)d;
}

void wd_command(wd_state_t *s, uint32_t t_us, uint16_t seq, const proto_command_t *cmd)
{
    /* Step 1: a setpoint outside [-10000, 10000] or an unknown flag bit: CMD_REJECTED,
     * nothing else changes and the watchdog is not fed. */
    if ((cmd->flags & (uint8_t)~PROTO_FLAGS_KNOWN) != 0u || cmd->duty[0] > PROTO_DUTY_MAX ||
        cmd->duty[0] < -PROTO_DUTY_MAX || cmd->duty[1] > PROTO_DUTY_MAX ||
        cmd->duty[1] < -PROTO_DUTY_MAX) {
        s->status |= PROTO_ST_CMD_REJECTED;
        return;
    }

    /* Step 2: accepted. CLEAR_FAULTS clears the latched faults and RESET; CURRENT_MODE
     * follows every accepted command's CURRENT bit. */
    bool current = (cmd->flags & PROTO_FLAG_CURRENT) != 0u;
    s->last_cmd_seq = seq;
    s->last_cmd_us = t_us;
    s->status = (uint16_t)(s->status & ~(PROTO_ST_NO_COMMAND | PROTO_ST_CMD_REJECTED |
                                          PROTO_ST_CURRENT_MODE));
    if (current) {
        s->status |= PROTO_ST_CURRENT_MODE;
    }
    if ((cmd->flags & PROTO_FLAG_CLEAR_FAULTS) != 0u) {
        s->status = (uint16_t)(s->status & ~(PROTO_ST_FAULTS | PROTO_ST_RESET));
    }

    /* Step 3: ENABLE with a latched fault is refused; else the setpoints become current,
     * duties clamped to +-duty_limit, currents as given (the loop's duty is bounded by
     * duty_limit instead). Without ENABLE the board is disabled with zero setpoints. */
    if ((cmd->flags & PROTO_FLAG_ENABLE) == 0u) {
        disable(s);
        return;
    }
    if ((s->status & PROTO_ST_FAULTS) != 0u) {
        disable(s);
        s->status |= PROTO_ST_CMD_REJECTED;
        return;
    }
    s->status |= PROTO_ST_ENABLED;
    if (current) {
        s->duty[0] = cmd->duty[0];
        s->duty[1] = cmd->duty[1];
    } else {
        s->duty[0] = clamp_duty(cmd->duty[0], s->config.duty_limit);
        s->duty[1] = clamp_duty(cmd->duty[1], s->config.duty_limit);
    }
}

bool wd_config_valid(const proto_config_t *c, uint8_t *field)
{
    /* Section 2, CONFIG: ranges, checked in field order (the ACK names the first). */
    if (c->period_us < PROTO_PERIOD_US_MIN || c->period_us > PROTO_PERIOD_US_MAX) {
        *field = 0u;
        return false;
    }
    if (c->watchdog_ms < PROTO_WATCHDOG_MS_MIN || c->watchdog_ms > PROTO_WATCHDOG_MS_MAX) {
        *field = 1u;
        return false;
    }
    if (c->duty_limit > PROTO_DUTY_LIMIT_MAX) {
        *field = 2u;
        return false;
    }
    if (c->current_limit_ma > PROTO_CURRENT_LIMIT_MAX) {
        *field = 3u;
        return false;
    }
    *field = PROTO_CFG_NO_FIELD;
    return true;
}

uint8_t wd_configure(wd_state_t *s, const proto_config_t *request, uint8_t *field)
{
    /* "configuration is accepted only while disabled": BUSY is checked before the ranges,
     * so an enabled board answers BUSY whatever the request holds. */
    if ((s->status & PROTO_ST_ENABLED) != 0u) {
        *field = PROTO_CFG_NO_FIELD;
        return PROTO_CFG_BUSY;
    }
    if (!wd_config_valid(request, field)) {
        return PROTO_CFG_OUT_OF_RANGE;
    }
    s->config = *request;
    *field = PROTO_CFG_NO_FIELD;
    return PROTO_CFG_OK;
}

static void latch_fault(wd_state_t *s, uint16_t fault)
{
    s->status |= fault;
    disable(s);
}

void wd_tick(wd_state_t *s, uint32_t t_us, const wd_inputs_t *in)
{
    /* Section 3: "if ENABLED and t - (last command time) > watchdog_ms". The difference is
     * taken modulo 2^32 (the clock wraps); a command stamped after t (negative interval)
     * counts as fresh. */
    if ((s->status & PROTO_ST_ENABLED) != 0u) {
        uint32_t elapsed = t_us - s->last_cmd_us;
        if ((elapsed & 0x80000000u) != 0u) {
            elapsed = 0u;
        }
        if (elapsed > (uint32_t)s->config.watchdog_ms * 1000u) {
            latch_fault(s, PROTO_ST_WATCHDOG);
        }
    }
    /* "The same happens with OVERCURRENT ... and with DRIVER_FAULT": the same condition,
     * checked while ENABLED (as solartrack_sim.link.board.Watchdog does); a disabled board's
     * bridges brake and carry no drive current. */
    if ((s->status & PROTO_ST_ENABLED) != 0u && s->config.current_limit_ma != 0u) {
        int32_t lim = (int32_t)s->config.current_limit_ma;
        for (size_t k = 0; k < 2u; k++) {
            int32_t i = in->current_ma[k];
            if (i > lim || i < -lim) {
                latch_fault(s, PROTO_ST_OVERCURRENT);
            }
        }
    }
    if ((s->status & PROTO_ST_ENABLED) != 0u && in->driver_fault) {
        latch_fault(s, PROTO_ST_DRIVER_FAULT);
    }
    /* SUPPLY_LOW is not latched: duties are held at 0 while it is set, ENABLED stays. */
    if (in->supply_measured && in->supply_mv < WD_SUPPLY_LOW_MV) {
        s->status |= PROTO_ST_SUPPLY_LOW;
    } else {
        s->status = (uint16_t)(s->status & ~PROTO_ST_SUPPLY_LOW);
    }
}

bool wd_sim_reset(wd_state_t *s)
{
    if ((s->status & PROTO_ST_ENABLED) != 0u) {
        s->status |= PROTO_ST_CMD_REJECTED;
        return false;
    }
    return true;
}

static bool driving(const wd_state_t *s)
{
    return (s->status & PROTO_ST_ENABLED) != 0u && (s->status & PROTO_ST_SUPPLY_LOW) == 0u;
}

void wd_duty_out(const wd_state_t *s, int16_t out[2])
{
    bool on = driving(s);
    out[0] = on ? s->duty[0] : 0;
    out[1] = on ? s->duty[1] : 0;
}

bool wd_current_out(const wd_state_t *s)
{
    return driving(s) && (s->status & PROTO_ST_CURRENT_MODE) != 0u;
}
