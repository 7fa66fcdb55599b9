/*
 * The board's application (see app.h).
 */
#include "app.h"

#include <math.h>
#include <string.h>

#if defined(__GNUC__)
#define APP_BARRIER() __asm__ __volatile__("" ::: "memory")
#else
#define APP_BARRIER() ((void)0)
#endif

void app_init(app_t *a, uint8_t variant, const app_io_t *io)
{
    memset(a, 0, sizeof *a);
    a->variant = variant;
    a->io = *io;
    bool simulated = variant != PROTO_VARIANT_HARDWARE;
    /* A real board drops SIM_RESET as an unknown type (section 2, SIM_RESET). */
    proto_decoder_init(&a->dec, (simulated && io->sim_reset != NULL) ? PROTO_RX_SIM_BOARD
                                                                      : PROTO_RX_BOARD);
    wd_init(&a->wd, simulated);
}

const proto_config_t *app_config(const app_t *a)
{
    return &a->wd.config;
}

static void send(app_t *a, uint8_t type, const uint8_t *body, size_t len)
{
    uint8_t wire[PROTO_MAX_FRAME];
    size_t n = proto_frame_encode(type, a->tx_seq, body, len, wire, sizeof wire);
    /* Section 1: the counter counts every frame sent; a frame the output had no room for was
     * not sent, so the host sees the gap only if it was. */
    if (n != 0u && a->io.tx(a->io.ctx, wire, n)) {
        a->tx_seq++;
    } else {
        a->tx_dropped++;
    }
}

static void send_info(app_t *a)
{
    proto_info_t info;
    uint8_t body[PROTO_INFO_LEN];
    info.protocol = (uint8_t)PROTO_VERSION;
    info.fw_major = (uint8_t)APP_FW_MAJOR;
    info.fw_minor = (uint8_t)APP_FW_MINOR;
    info.fw_patch = (uint8_t)APP_FW_PATCH;
    info.variant = a->variant;
    info.config = a->wd.config;
    send(a, PROTO_INFO, body, proto_pack_info(&info, body));
}

void app_boot(app_t *a)
{
    static const uint8_t flush = 0u;
    (void)a->io.tx(a->io.ctx, &flush, 1u);
    send_info(a);
}

void app_rx_byte(app_t *a, uint8_t byte, uint32_t t_us)
{
    uint32_t head = a->rxq_head;
    app_rx_entry_t *slot = &a->rxq[head % APP_RXQ_LEN];
    /* The decoder writes straight into the next free slot; the slot is published only when
     * a frame ended well-formed and the queue has room. */
    proto_frame_t scratch;
    bool room = (uint32_t)(head - a->rxq_tail) < APP_RXQ_LEN;
    proto_frame_t *out = room ? &slot->frame : &scratch;
    if (proto_decoder_feed(&a->dec, byte, out) != PROTO_RX_FRAME) {
        return;
    }
    if (!room) {
        a->rxq_overflow++;
        return;
    }
    slot->t_us = t_us;
    APP_BARRIER();
    a->rxq_head = head + 1u;
}

static void handle_config(app_t *a, const proto_frame_t *f)
{
    proto_config_t request;
    proto_config_ack_t ack;
    uint8_t body[PROTO_CONFIG_ACK_LEN];
    uint16_t old_period = a->wd.config.period_us;
    if (!proto_unpack_config(f->body, f->body_len, &request)) {
        return; /* cannot happen: the receiver checked the length */
    }
    ack.result = wd_configure(&a->wd, &request, &ack.field);
    ack.config = a->wd.config;
    if (ack.result == PROTO_CFG_OK && a->wd.config.period_us != old_period &&
        a->io.set_period != NULL) {
        a->io.set_period(a->io.ctx, a->wd.config.period_us);
    }
    send(a, PROTO_CONFIG_ACK, body, proto_pack_config_ack(&ack, body));
}

static void handle_sim_reset(app_t *a, const proto_frame_t *f)
{
    proto_sim_reset_t reset;
    if (a->io.sim_reset == NULL || !proto_unpack_sim_reset(f->body, f->body_len, &reset)) {
        return;
    }
    /* Section 2: accepted only while disabled; ignored with CMD_REJECTED otherwise. Values
     * the plant cannot take (NaN, beyond the 32-bit counts) are refused the same way. */
    if (!wd_sim_reset(&a->wd)) {
        return;
    }
    if (!a->io.sim_reset(a->io.ctx, reset.q)) {
        a->wd.status |= PROTO_ST_CMD_REJECTED;
    }
}

static void handle(app_t *a, const app_rx_entry_t *e)
{
    const proto_frame_t *f = &e->frame;
    switch (f->type) {
    case PROTO_COMMAND: {
        proto_command_t cmd;
        if (proto_unpack_command(f->body, f->body_len, &cmd)) {
            wd_command(&a->wd, e->t_us, f->seq, &cmd);
        }
        break;
    }
    case PROTO_CONFIG:
        handle_config(a, f);
        break;
    case PROTO_INFO_REQUEST:
        send_info(a);
        break;
    case PROTO_SIM_RESET:
        handle_sim_reset(a, f);
        break;
    default:
        break; /* the receiver accepts no other type in this direction */
    }
}

/* Handle the queued frames that arrived up to t_us. */
static void take_frames(app_t *a, uint32_t t_us)
{
    for (;;) {
        uint32_t tail = a->rxq_tail;
        if (tail == a->rxq_head) {
            break;
        }
        APP_BARRIER();
        const app_rx_entry_t *e = &a->rxq[tail % APP_RXQ_LEN];
        if ((int32_t)(e->t_us - t_us) > 0) {
            break;
        }
        handle(a, e);
        APP_BARRIER();
        a->rxq_tail = tail + 1u;
    }
}

static void tick(app_t *a, uint32_t t_us, const app_sample_t *sample)
{
    wd_inputs_t in;
    in.current_ma[0] = sample->current_ma[0];
    in.current_ma[1] = sample->current_ma[1];
    in.supply_mv = sample->supply_mv;
    in.supply_measured = sample->supply_measured;
    in.driver_fault = sample->driver_fault;
    wd_tick(&a->wd, t_us, &in);
}

static void apply(app_t *a, int16_t duty_out[2])
{
    int16_t duty[2];
    wd_duty_out(&a->wd, duty);
    if (a->io.apply_duty != NULL) {
        a->io.apply_duty(a->io.ctx, duty, wd_current_out(&a->wd));
    }
    if (duty_out != NULL) {
        duty_out[0] = duty[0];
        duty_out[1] = duty[1];
    }
}

static void send_telemetry(app_t *a, uint32_t t_us, const app_sample_t *sample)
{
    proto_telemetry_t tm;
    uint8_t body[PROTO_TELEMETRY_LEN];
    tm.t_us = t_us;
    tm.counts[0] = sample->counts[0];
    tm.counts[1] = sample->counts[1];
    tm.current_ma[0] = sample->current_ma[0];
    tm.current_ma[1] = sample->current_ma[1];
    tm.supply_mv = sample->supply_measured ? sample->supply_mv : 0u;
    /* Section 2, TELEMETRY.duty: the duty over the period that ended at this sample, under
     * which the current was sensed (the board measures it; in current mode the loop's). */
    tm.duty[0] = sample->duty[0];
    tm.duty[1] = sample->duty[1];
    tm.status = (uint16_t)(a->wd.status | a->extra_status);
    tm.last_cmd_seq = a->wd.last_cmd_seq;
    tm.rx_bad = (uint16_t)(a->dec.dropped & 0xFFFFu);
    send(a, PROTO_TELEMETRY, body, proto_pack_telemetry(&tm, body));
}

void app_period(app_t *a, uint32_t t_us, const app_sample_t *sample, int16_t duty_out[2])
{
    /* The command that is current is the last one accepted before this instant: frames that
     * arrived after t_us (while this period's work started) wait for the next period. */
    take_frames(a, t_us);
    tick(a, t_us, sample);
    apply(a, duty_out);
    send_telemetry(a, t_us, sample);
    a->periods++;
}

void app_lockstep_sample(app_t *a, uint32_t t_us, const app_sample_t *sample)
{
    tick(a, t_us, sample);
    send_telemetry(a, t_us, sample);
}

bool app_lockstep_receive(app_t *a)
{
    bool command = false;
    for (;;) {
        uint32_t tail = a->rxq_tail;
        if (tail == a->rxq_head) {
            break;
        }
        APP_BARRIER();
        const app_rx_entry_t *e = &a->rxq[tail % APP_RXQ_LEN];
        command = command || e->frame.type == PROTO_COMMAND;
        handle(a, e);
        APP_BARRIER();
        a->rxq_tail = tail + 1u;
    }
    return command;
}

void app_lockstep_apply(app_t *a, int16_t duty_out[2])
{
    (void)app_lockstep_receive(a);
    apply(a, duty_out);
    a->periods++;
}

void app_send_sim_truth(app_t *a, const proto_sim_truth_t *truth)
{
    uint8_t body[PROTO_SIM_TRUTH_LEN];
    send(a, PROTO_SIM_TRUTH, body, proto_pack_sim_truth(truth, body));
}
