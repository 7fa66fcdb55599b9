/*
 * app.c, the board's application, driven as the boards drive it: bytes in with their
 * arrival time, app_period at each period start, frames out. The vectors' board -> host
 * frames come out byte for byte, and the watchdog scenarios replayed as wire frames give the
 * expected TELEMETRY at every tick.
 */
#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <string.h>

#include "app.h"
#include "check.h"
#include "protocol.h"
#include "vectors.h"

typedef struct {
    uint8_t out[8192];
    size_t n;
    bool full; /* refuse every frame */
    int16_t applied[2];
    bool applied_current;
    int applies;
    uint16_t period;
    int periods_set;
    float reset_q[2];
    int resets;
    bool reset_ok;
} mock_t;

static bool mock_tx(void *ctx, const uint8_t *data, size_t len)
{
    mock_t *m = ctx;
    if (m->full || len > sizeof m->out - m->n) {
        return false;
    }
    memcpy(&m->out[m->n], data, len);
    m->n += len;
    return true;
}

static void mock_apply(void *ctx, const int16_t duty[2], bool current)
{
    mock_t *m = ctx;
    m->applied[0] = duty[0];
    m->applied[1] = duty[1];
    m->applied_current = current;
    m->applies++;
}

static void mock_period(void *ctx, uint16_t period_us)
{
    mock_t *m = ctx;
    m->period = period_us;
    m->periods_set++;
}

static bool mock_reset(void *ctx, const float q[2])
{
    mock_t *m = ctx;
    m->reset_q[0] = q[0];
    m->reset_q[1] = q[1];
    m->resets++;
    return m->reset_ok;
}

static void setup(app_t *a, mock_t *m, uint8_t variant, bool sim)
{
    memset(m, 0, sizeof *m);
    m->reset_ok = true;
    app_io_t io = {m, mock_tx, mock_apply, mock_period, sim ? mock_reset : NULL};
    app_init(a, variant, &io);
}

static void send_bytes(app_t *a, const uint8_t *wire, size_t n, uint32_t t_us)
{
    for (size_t i = 0; i < n; i++) {
        app_rx_byte(a, wire[i], t_us);
    }
}

static void send_frame(app_t *a, uint8_t type, uint16_t seq, const uint8_t *body, size_t len,
                       uint32_t t_us)
{
    uint8_t wire[PROTO_MAX_FRAME];
    size_t n = proto_frame_encode(type, seq, body, len, wire, sizeof wire);
    send_bytes(a, wire, n, t_us);
}

static void send_command(app_t *a, uint16_t seq, uint8_t flags, int16_t d0, int16_t d1,
                         uint32_t t_us)
{
    proto_command_t c = {flags, {d0, d1}};
    uint8_t body[PROTO_COMMAND_LEN];
    send_frame(a, PROTO_COMMAND, seq, body, proto_pack_command(&c, body), t_us);
}

static void send_config(app_t *a, uint16_t seq, const proto_config_t *c, uint32_t t_us)
{
    uint8_t body[PROTO_CONFIG_LEN];
    send_frame(a, PROTO_CONFIG, seq, body, proto_pack_config(c, body), t_us);
}

/* Decode everything the board sent since `from`, in the host's receiver. */
typedef struct {
    proto_frame_t frames[64];
    size_t n;
    uint32_t dropped;
} sent_t;

static void sent_frames(const mock_t *m, size_t from, sent_t *s)
{
    proto_decoder_t d;
    proto_decoder_init(&d, PROTO_RX_HOST);
    s->n = 0;
    for (size_t i = from; i < m->n; i++) {
        proto_frame_t f;
        if (proto_decoder_feed(&d, m->out[i], &f) == PROTO_RX_FRAME && s->n < 64u) {
            s->frames[s->n++] = f;
        }
    }
    s->dropped = d.dropped;
}

static const vec_frame_t *vector(const char *name)
{
    for (size_t i = 0; i < VEC_COUNT(VEC_FRAMES); i++) {
        if (strcmp(VEC_FRAMES[i].name, name) == 0) {
            return &VEC_FRAMES[i];
        }
    }
    fprintf(stderr, "no vector named %s\n", name);
    return NULL;
}

static app_sample_t rest_sample(void)
{
    app_sample_t s;
    memset(&s, 0, sizeof s);
    s.supply_mv = 12000;
    s.supply_measured = true;
    return s;
}

static void test_vectors_out(void)
{
    app_t a;
    mock_t m;

    begin_case("boot: flush byte and INFO of the QEMU build");
    const vec_frame_t *info = vector("info of the QEMU build");
    setup(&a, &m, PROTO_VARIANT_QEMU, true);
    app_boot(&a);
    CHECK(info != NULL && m.n == 1u + info->wire_len && m.out[0] == 0u &&
              memcmp(&m.out[1], info->wire, info->wire_len) == 0,
          "%zu bytes", m.n);

    begin_case("telemetry at rest after reset");
    const vec_frame_t *tm = vector("telemetry at rest after reset");
    setup(&a, &m, PROTO_VARIANT_HARDWARE, false);
    app_sample_t s = rest_sample();
    app_period(&a, 1000, &s, NULL);
    CHECK(tm != NULL && bytes_equal(m.out, m.n, tm->wire, tm->wire_len), "telemetry bytes");
    CHECK(m.applies == 1 && m.applied[0] == 0 && m.applied[1] == 0, "zero duties applied");

    begin_case("config ack ok");
    const vec_frame_t *ack = vector("config ack ok");
    setup(&a, &m, PROTO_VARIANT_HARDWARE, false);
    a.tx_seq = 7;
    proto_config_t c = {1000, 20, 8000, 3000};
    send_config(&a, 1, &c, 100);
    app_period(&a, 1000, &s, NULL);
    CHECK(ack != NULL && m.n > ack->wire_len && memcmp(m.out, ack->wire, ack->wire_len) == 0,
          "ACK bytes");
    CHECK(m.periods_set == 0, "period unchanged: no set_period");

    begin_case("config ack out of range (watchdog_ms)");
    ack = vector("config ack out of range (watchdog_ms)");
    setup(&a, &m, PROTO_VARIANT_HARDWARE, false);
    a.tx_seq = 8;
    proto_config_t bad = {1000, 1001, 10000, 0};
    send_config(&a, 1, &bad, 100);
    app_period(&a, 1000, &s, NULL);
    CHECK(ack != NULL && m.n > ack->wire_len && memcmp(m.out, ack->wire, ack->wire_len) == 0,
          "ACK bytes");

    begin_case("sim truth");
    const vec_frame_t *truth = vector("sim truth");
    setup(&a, &m, PROTO_VARIANT_QEMU, true);
    a.tx_seq = 100;
    app_send_sim_truth(&a, &truth->truth);
    CHECK(bytes_equal(m.out, m.n, truth->wire, truth->wire_len), "SIM_TRUTH bytes");
}

static void test_requests(void)
{
    app_t a;
    mock_t m;
    sent_t out;
    app_sample_t s = rest_sample();

    begin_case("info request");
    setup(&a, &m, PROTO_VARIANT_HARDWARE, false);
    app_boot(&a);
    size_t mark = m.n;
    const vec_frame_t *req = vector("info request");
    send_bytes(&a, req->wire, req->wire_len, 500);
    app_period(&a, 1000, &s, NULL);
    sent_frames(&m, mark, &out);
    CHECK(out.n == 2u && out.frames[0].type == PROTO_INFO && out.frames[0].seq == 1u &&
              out.frames[1].type == PROTO_TELEMETRY && out.frames[1].seq == 2u,
          "INFO then TELEMETRY, seq 1 and 2 (%zu frames)", out.n);
    proto_info_t info;
    CHECK(proto_unpack_info(out.frames[0].body, out.frames[0].body_len, &info) &&
              info.variant == PROTO_VARIANT_HARDWARE && info.protocol == 1u,
          "variant 0");

    begin_case("config changes the period, busy while enabled");
    setup(&a, &m, PROTO_VARIANT_HARDWARE, false);
    proto_config_t c = {500, 50, 9000, 2500};
    send_config(&a, 1, &c, 10);
    app_period(&a, 1000, &s, NULL);
    CHECK(m.periods_set == 1 && m.period == 500u, "set_period(500)");
    CHECK(app_config(&a)->watchdog_ms == 50u, "in effect");
    send_command(&a, 2, PROTO_FLAG_ENABLE | PROTO_FLAG_CLEAR_FAULTS, 9500, -100, 1100);
    mark = m.n;
    proto_config_t c2 = {1000, 5, 10000, 0};
    send_config(&a, 3, &c2, 1200);
    app_period(&a, 1500, &s, NULL);
    sent_frames(&m, mark, &out);
    proto_config_ack_t ack;
    CHECK(out.n == 2u && proto_unpack_config_ack(out.frames[0].body, out.frames[0].body_len,
                                                 &ack) &&
              ack.result == PROTO_CFG_BUSY && ack.config.period_us == 500u,
          "BUSY, configuration unchanged");
    CHECK(m.applied[0] == 9000 && m.applied[1] == -100, "clamped to 9000: %d %d", m.applied[0],
          m.applied[1]);

    begin_case("a command acts from the first period start after it arrived");
    setup(&a, &m, PROTO_VARIANT_HARDWARE, false);
    send_command(&a, 5, PROTO_FLAG_ENABLE | PROTO_FLAG_CLEAR_FAULTS, 1234, 0, 1001);
    app_period(&a, 1000, &s, NULL);
    CHECK(m.applied[0] == 0, "not yet at 1000 us");
    app_period(&a, 2000, &s, NULL);
    CHECK(m.applied[0] == 1234, "applied at 2000 us");
    mark = m.n;
    app_period(&a, 6001, &s, NULL); /* fed at 1001: 5.000 ms later, not yet */
    app_period(&a, 6002, &s, NULL);
    sent_frames(&m, mark, &out);
    proto_telemetry_t t1, t2;
    CHECK(out.n == 2u && proto_unpack_telemetry(out.frames[0].body, 28, &t1) &&
              proto_unpack_telemetry(out.frames[1].body, 28, &t2),
          "two telemetry frames");
    CHECK(t1.status == PROTO_ST_ENABLED && t1.last_cmd_seq == 5u, "enabled at 6001: 0x%04x",
          t1.status);
    CHECK(t2.status == PROTO_ST_WATCHDOG && m.applied[0] == 0, "watchdog at 6002: 0x%04x",
          t2.status);

    begin_case("bad crc: counted, nothing applied");
    setup(&a, &m, PROTO_VARIANT_HARDWARE, false);
    uint8_t wire[PROTO_MAX_FRAME];
    proto_command_t cmd = {PROTO_FLAG_ENABLE | PROTO_FLAG_CLEAR_FAULTS, {3000, 3000}};
    uint8_t body[PROTO_COMMAND_LEN];
    size_t n = proto_frame_encode(PROTO_COMMAND, 9, body, proto_pack_command(&cmd, body), wire,
                                  sizeof wire);
    wire[n - 2] ^= 0x01; /* the last CRC byte (never a zero after the flip of bit 0) */
    if (wire[n - 2] == 0u) {
        wire[n - 2] = 0x80;
    }
    send_bytes(&a, wire, n, 100);
    mark = m.n;
    app_period(&a, 1000, &s, NULL);
    sent_frames(&m, mark, &out);
    proto_telemetry_t t;
    CHECK(out.n == 1u && proto_unpack_telemetry(out.frames[0].body, 28, &t) && t.rx_bad == 1u &&
              (t.status & PROTO_ST_ENABLED) == 0u && m.applied[0] == 0 &&
              (t.status & PROTO_ST_NO_COMMAND) != 0u,
          "rx_bad 1, not enabled");
    CHECK(a.dec.drops[PROTO_DROP_CRC] == 1u, "a crc drop");
}

static void test_current_mode(void)
{
    app_t a;
    mock_t m;
    app_sample_t s = rest_sample();

    begin_case("current mode: currents unclamped, duty mode on disable");
    setup(&a, &m, PROTO_VARIANT_HARDWARE, false);
    a.wd.config.duty_limit = 2000;
    send_command(&a, 1, PROTO_FLAG_ENABLE | PROTO_FLAG_CLEAR_FAULTS | PROTO_FLAG_CURRENT, 6800,
                 -9000, 100);
    app_period(&a, 1000, &s, NULL);
    CHECK(m.applied_current && m.applied[0] == 6800 && m.applied[1] == -9000,
          "currents as given");
    CHECK((a.wd.status & PROTO_ST_CURRENT_MODE) != 0u, "CURRENT_MODE");
    send_command(&a, 2, PROTO_FLAG_CURRENT, 100, 100, 1100);
    app_period(&a, 2000, &s, NULL);
    CHECK(!m.applied_current && m.applied[0] == 0 && m.applied[1] == 0,
          "disabled: duty 0 (brake), not 0 A");
    CHECK((a.wd.status & PROTO_ST_CURRENT_MODE) != 0u, "CURRENT_MODE follows the command");
    send_command(&a, 3, PROTO_FLAG_ENABLE, 3000, 3000, 2100);
    app_period(&a, 3000, &s, NULL);
    CHECK(!m.applied_current && m.applied[0] == 2000, "duties clamped again");
    CHECK((a.wd.status & PROTO_ST_CURRENT_MODE) == 0u, "CURRENT_MODE cleared");
}

static void test_sim_reset(void)
{
    app_t a;
    mock_t m;
    app_sample_t s = rest_sample();
    proto_sim_reset_t r = {{1.75f, 0.5f}};
    uint8_t body[PROTO_SIM_RESET_LEN];
    proto_pack_sim_reset(&r, body);

    begin_case("sim reset on a real board: unknown type");
    setup(&a, &m, PROTO_VARIANT_HARDWARE, false);
    send_frame(&a, PROTO_SIM_RESET, 1, body, sizeof body, 10);
    app_period(&a, 1000, &s, NULL);
    CHECK(a.dec.drops[PROTO_DROP_TYPE] == 1u && m.resets == 0, "dropped as a type");

    begin_case("sim reset while disabled, refused while enabled");
    setup(&a, &m, PROTO_VARIANT_QEMU, true);
    send_frame(&a, PROTO_SIM_RESET, 1, body, sizeof body, 10);
    app_period(&a, 1000, &s, NULL);
    CHECK(m.resets == 1 && m.reset_q[0] == 1.75f && m.reset_q[1] == 0.5f, "reset to the pose");
    CHECK((a.wd.status & PROTO_ST_SIMULATED) != 0u, "SIMULATED");
    send_command(&a, 2, PROTO_FLAG_ENABLE | PROTO_FLAG_CLEAR_FAULTS, 100, 100, 1100);
    send_frame(&a, PROTO_SIM_RESET, 3, body, sizeof body, 1200);
    app_period(&a, 2000, &s, NULL);
    CHECK(m.resets == 1 && (a.wd.status & PROTO_ST_CMD_REJECTED) != 0u &&
              (a.wd.status & PROTO_ST_ENABLED) != 0u,
          "ignored, CMD_REJECTED, still enabled");

    begin_case("sim reset the plant cannot take");
    setup(&a, &m, PROTO_VARIANT_QEMU, true);
    m.reset_ok = false;
    proto_sim_reset_t nan_pose = {{NAN, 0.0f}};
    proto_pack_sim_reset(&nan_pose, body);
    send_frame(&a, PROTO_SIM_RESET, 1, body, sizeof body, 10);
    app_period(&a, 1000, &s, NULL);
    CHECK(m.resets == 1 && (a.wd.status & PROTO_ST_CMD_REJECTED) != 0u, "CMD_REJECTED");
}

static void test_limits(void)
{
    app_t a;
    mock_t m;
    app_sample_t s = rest_sample();

    begin_case("output full: frame dropped whole, seq kept");
    setup(&a, &m, PROTO_VARIANT_HARDWARE, false);
    m.full = true;
    app_period(&a, 1000, &s, NULL);
    CHECK(a.tx_dropped == 1u && a.tx_seq == 0u && m.n == 0u, "dropped");
    m.full = false;
    app_period(&a, 2000, &s, NULL);
    CHECK(a.tx_seq == 1u, "next frame has seq 0");

    begin_case("receive queue full");
    setup(&a, &m, PROTO_VARIANT_HARDWARE, false);
    const vec_frame_t *req = vector("info request");
    for (int i = 0; i < 200; i++) {
        send_bytes(&a, req->wire, req->wire_len, 10);
    }
    CHECK(a.rxq_overflow == 200u - APP_RXQ_LEN, "%u lost", (unsigned)a.rxq_overflow);
    m.n = 0;
    app_period(&a, 1000, &s, NULL);
    CHECK(a.tx_seq == APP_RXQ_LEN + 1u, "%u replies and one telemetry", (unsigned)a.tx_seq);

    begin_case("frames after the period start wait");
    setup(&a, &m, PROTO_VARIANT_HARDWARE, false);
    send_command(&a, 1, PROTO_FLAG_ENABLE | PROTO_FLAG_CLEAR_FAULTS, 50, 50, 999);
    send_command(&a, 2, PROTO_FLAG_ENABLE, 60, 60, 1001);
    app_period(&a, 1000, &s, NULL);
    CHECK(m.applied[0] == 50 && a.wd.last_cmd_seq == 1u, "only the first");
    app_period(&a, 2000, &s, NULL);
    CHECK(m.applied[0] == 60 && a.wd.last_cmd_seq == 2u, "then the second");
}

/* The scenarios again, as wire frames through the whole application. */
static void test_lockstep(void)
{
    app_t a;
    mock_t m;
    app_sample_t s = rest_sample();
    sent_t out;

    begin_case("lockstep: TELEMETRY before the command, the command over the same period");
    setup(&a, &m, PROTO_VARIANT_QEMU, true);
    size_t from = m.n;
    app_lockstep_sample(&a, 1000, &s);
    sent_frames(&m, from, &out);
    CHECK(out.n == 1u && out.frames[0].type == PROTO_TELEMETRY, "one TELEMETRY first");
    CHECK(!app_lockstep_receive(&a), "nothing queued yet");
    CHECK(m.applies == 0, "nothing applied before the command");
    /* A CONFIG is answered while the board waits, and is not the cue to go on. */
    proto_config_t c;
    wd_default_config(&c);
    send_config(&a, 7, &c, 1000);
    from = m.n;
    CHECK(!app_lockstep_receive(&a), "a CONFIG is not a COMMAND");
    sent_frames(&m, from, &out);
    CHECK(out.n == 1u && out.frames[0].type == PROTO_CONFIG_ACK, "the CONFIG answered at once");
    CHECK(m.applies == 0, "still nothing applied");
    /* The COMMAND (stamped with the standing clock) is the cue. */
    send_command(&a, 8, PROTO_FLAG_ENABLE | PROTO_FLAG_CLEAR_FAULTS, 1234, -4321, 1000);
    CHECK(app_lockstep_receive(&a), "the COMMAND");
    int16_t duty[2] = {0, 0};
    app_lockstep_apply(&a, duty);
    CHECK(duty[0] == 1234 && duty[1] == -4321 && m.applied[0] == 1234 && m.applies == 1,
          "the answer to this period's TELEMETRY drives this period");
    /* The next TELEMETRY reports the command applied. */
    from = m.n;
    app_lockstep_sample(&a, 2000, &s);
    sent_frames(&m, from, &out);
    proto_telemetry_t tm;
    CHECK(out.n == 1u && proto_unpack_telemetry(out.frames[0].body, out.frames[0].body_len, &tm),
          "TELEMETRY at 2000");
    CHECK(tm.t_us == 2000u && tm.last_cmd_seq == 8u && (tm.status & PROTO_ST_ENABLED) != 0u,
          "reports command 8, enabled");
    /* No command for longer than the watchdog (5 ms of board time): the tick at the period
     * start trips it, before the next TELEMETRY. */
    app_lockstep_apply(&a, duty);
    app_lockstep_sample(&a, 7000, &s);
    app_lockstep_apply(&a, duty);
    CHECK((a.wd.status & PROTO_ST_WATCHDOG) != 0u && duty[0] == 0 && duty[1] == 0,
          "watchdog after 5 ms without a command: motors off");
}

static void test_scenarios_through_app(void)
{
    for (size_t k = 0; k < VEC_COUNT(VEC_WATCHDOG); k++) {
        const vec_scenario_t *sc = &VEC_WATCHDOG[k];
        begin_case(sc->name);
        app_t a;
        mock_t m;
        setup(&a, &m, PROTO_VARIANT_HARDWARE, false);
        a.wd.config.period_us = sc->config[0];
        a.wd.config.watchdog_ms = sc->config[1];
        a.wd.config.duty_limit = sc->config[2];
        a.wd.config.current_limit_ma = sc->config[3];
        uint16_t seq = 0;
        const vec_event_t *pending[16];
        size_t n_pending = 0;
        for (size_t i = 0; i < sc->n_events; i++) {
            const vec_event_t *e = &sc->events[i];
            if (e->kind == EV_COMMAND) {
                send_command(&a, e->seq, e->flags, e->duty[0], e->duty[1], e->t_us);
                continue;
            }
            if (e->kind == EV_CONFIG) {
                proto_config_t c = {e->config[0], e->config[1], e->config[2], e->config[3]};
                send_config(&a, seq++, &c, e->t_us);
                if (n_pending < 16u) {
                    pending[n_pending++] = e;
                }
                continue;
            }
            app_sample_t s;
            memset(&s, 0, sizeof s);
            s.duty[0] = (int16_t)(i * 7);
            s.duty[1] = (int16_t)-(int)(i * 3);
            s.current_ma[0] = e->current_ma[0];
            s.current_ma[1] = e->current_ma[1];
            s.supply_measured = e->has_supply != 0;
            s.supply_mv = e->supply_mv;
            s.driver_fault = e->driver_fault != 0;
            size_t mark = m.n;
            app_period(&a, e->t_us, &s, NULL);
            sent_t out;
            sent_frames(&m, mark, &out);
            CHECK(out.n >= 1u && out.frames[out.n - 1u].type == PROTO_TELEMETRY,
                  "event %zu: telemetry", i);
            if (out.n < 1u) {
                continue;
            }
            proto_telemetry_t t;
            proto_unpack_telemetry(out.frames[out.n - 1u].body, 28, &t);
            CHECK(t.t_us == e->t_us && t.status == e->expect_status,
                  "event %zu (tick at %u): status 0x%04x, expected 0x%04x", i,
                  (unsigned)e->t_us, t.status, e->expect_status);
            /* The duty TELEMETRY reports is the board's measurement of the period that
             * ended (the sample's); the setpoints go to the bridges. */
            CHECK(t.duty[0] == s.duty[0] && t.duty[1] == s.duty[1], "event %zu: duty", i);
            CHECK(!e->has_last || t.last_cmd_seq == e->expect_last, "event %zu: last %u", i,
                  t.last_cmd_seq);
            CHECK(m.applied[0] == e->expect_duty[0] && m.applied[1] == e->expect_duty[1],
                  "event %zu: bridges %d %d, expected %d %d", i, m.applied[0], m.applied[1],
                  e->expect_duty[0], e->expect_duty[1]);
            bool current = (e->expect_status & PROTO_ST_CURRENT_MODE) != 0u &&
                           (e->expect_status & PROTO_ST_ENABLED) != 0u &&
                           (e->expect_status & PROTO_ST_SUPPLY_LOW) == 0u;
            CHECK(m.applied_current == current, "event %zu: drive mode", i);
            /* Every CONFIG since the last tick was answered, in order, before it. */
            CHECK(out.n == n_pending + 1u, "event %zu: %zu replies for %zu CONFIG", i,
                  out.n - 1u, n_pending);
            for (size_t f = 0; f + 1u < out.n && f < n_pending; f++) {
                proto_config_ack_t ack;
                const vec_event_t *c = pending[f];
                CHECK(out.frames[f].type == PROTO_CONFIG_ACK &&
                          proto_unpack_config_ack(out.frames[f].body, out.frames[f].body_len,
                                                  &ack) &&
                          ack.result == c->expect_result && ack.field == c->expect_field &&
                          ack.config.period_us == c->expect_config[0] &&
                          ack.config.watchdog_ms == c->expect_config[1] &&
                          ack.config.duty_limit == c->expect_config[2] &&
                          ack.config.current_limit_ma == c->expect_config[3],
                      "event %zu: CONFIG_ACK %zu (config at %u)", i, f, (unsigned)c->t_us);
            }
            n_pending = 0;
        }
    }
}

int main(void)
{
    test_vectors_out();
    test_requests();
    test_current_mode();
    test_sim_reset();
    test_limits();
    test_scenarios_through_app();
    test_lockstep();
    return finish("test_app");
}
