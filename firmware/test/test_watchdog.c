/*
 * watchdog.c against the scenarios of docs/protocol_vectors.json, event by event: after each
 * event the status, the duties on the bridges and last_cmd_seq (or the CONFIG_ACK) are
 * exactly the expected ones. Each scenario runs as a hardware board and as a simulated one
 * (SIMULATED set, nothing else different).
 */
#include <stdbool.h>
#include <stdint.h>

#include "check.h"
#include "protocol.h"
#include "vectors.h"
#include "watchdog.h"

static void config_from(proto_config_t *c, const uint16_t v[4])
{
    c->period_us = v[0];
    c->watchdog_ms = v[1];
    c->duty_limit = v[2];
    c->current_limit_ma = v[3];
}

static void run(const vec_scenario_t *sc, bool simulated)
{
    wd_state_t s;
    wd_init(&s, simulated);
    uint16_t extra = simulated ? PROTO_ST_SIMULATED : 0u;
    CHECK(s.status == (uint16_t)(PROTO_ST_RESET | PROTO_ST_NO_COMMAND | extra),
          "status after reset 0x%04x", s.status);
    proto_config_t initial;
    config_from(&initial, sc->config);
    uint8_t field = 0;
    CHECK(wd_configure(&s, &initial, &field) == PROTO_CFG_OK, "initial configuration");
    for (size_t i = 0; i < sc->n_events; i++) {
        const vec_event_t *e = &sc->events[i];
        int16_t duty[2];
        switch (e->kind) {
        case EV_COMMAND: {
            proto_command_t cmd = {e->flags, {e->duty[0], e->duty[1]}};
            wd_command(&s, e->t_us, e->seq, &cmd);
            break;
        }
        case EV_TICK: {
            wd_inputs_t in;
            in.current_ma[0] = e->current_ma[0];
            in.current_ma[1] = e->current_ma[1];
            in.supply_measured = e->has_supply != 0;
            in.supply_mv = e->supply_mv;
            in.driver_fault = e->driver_fault != 0;
            wd_tick(&s, e->t_us, &in);
            break;
        }
        case EV_CONFIG: {
            proto_config_t req;
            config_from(&req, e->config);
            uint8_t result = wd_configure(&s, &req, &field);
            proto_config_t expect;
            config_from(&expect, e->expect_config);
            CHECK(result == e->expect_result && field == e->expect_field,
                  "event %zu (config at %u): result %u field %u, expected %u %u", i,
                  (unsigned)e->t_us, result, field, e->expect_result, e->expect_field);
            CHECK(s.config.period_us == expect.period_us &&
                      s.config.watchdog_ms == expect.watchdog_ms &&
                      s.config.duty_limit == expect.duty_limit &&
                      s.config.current_limit_ma == expect.current_limit_ma,
                  "event %zu: configuration in effect", i);
            continue;
        }
        default:
            CHECK(false, "event %zu: unknown kind", i);
            continue;
        }
        wd_duty_out(&s, duty);
        bool current = wd_current_out(&s);
        CHECK(current == ((e->expect_status & PROTO_ST_CURRENT_MODE) != 0u &&
                          (e->expect_status & PROTO_ST_ENABLED) != 0u &&
                          (e->expect_status & PROTO_ST_SUPPLY_LOW) == 0u),
              "event %zu: drive mode", i);
        uint16_t expect_status = (uint16_t)(e->expect_status | extra);
        CHECK(s.status == expect_status, "event %zu (%s at %u): status 0x%04x, expected 0x%04x",
              i, e->kind == EV_TICK ? "tick" : "command", (unsigned)e->t_us, s.status,
              expect_status);
        CHECK(duty[0] == e->expect_duty[0] && duty[1] == e->expect_duty[1],
              "event %zu: duty %d %d, expected %d %d", i, duty[0], duty[1], e->expect_duty[0],
              e->expect_duty[1]);
        if (e->has_last) {
            CHECK(s.last_cmd_seq == e->expect_last, "event %zu: last_cmd_seq %u, expected %u",
                  i, s.last_cmd_seq, e->expect_last);
        }
    }
}

/* Cases the vectors leave open, decided in watchdog.c (and reported with the firmware). */
static void test_decisions(void)
{
    begin_case("busy before range");
    wd_state_t s;
    wd_init(&s, false);
    proto_command_t enable = {PROTO_FLAG_ENABLE | PROTO_FLAG_CLEAR_FAULTS, {100, 100}};
    wd_command(&s, 0, 1, &enable);
    proto_config_t bad = {1, 0, 20000, 40000};
    uint8_t field = 0;
    CHECK(wd_configure(&s, &bad, &field) == PROTO_CFG_BUSY && field == PROTO_CFG_NO_FIELD,
          "an enabled board answers BUSY whatever the request");

    begin_case("faults only while enabled");
    wd_init(&s, false);
    proto_config_t limited = {1000, 5, 10000, 100};
    CHECK(wd_configure(&s, &limited, &field) == PROTO_CFG_OK, "configure");
    wd_inputs_t in = {{500, 0}, 12000, true, true};
    wd_tick(&s, 1000, &in);
    CHECK((s.status & PROTO_ST_FAULTS) == 0u, "disabled: no fault latched, 0x%04x", s.status);

    begin_case("supply not measured");
    wd_inputs_t none = {{0, 0}, 0, false, false};
    wd_tick(&s, 2000, &none);
    CHECK((s.status & PROTO_ST_SUPPLY_LOW) == 0u, "0 mV not measured is not low");
    wd_inputs_t zero = {{0, 0}, 0, true, false};
    wd_tick(&s, 3000, &zero);
    CHECK((s.status & PROTO_ST_SUPPLY_LOW) != 0u, "0 mV measured is low");

    begin_case("command stamped after the tick");
    wd_init(&s, false);
    wd_command(&s, 10000, 1, &enable);
    wd_inputs_t ok = {{0, 0}, 12000, true, false};
    wd_tick(&s, 9000, &ok); /* a tick before the command's time: no trip */
    CHECK((s.status & PROTO_ST_ENABLED) != 0u, "a negative interval is not a timeout");

    begin_case("sim reset");
    CHECK(!wd_sim_reset(&s) && (s.status & PROTO_ST_CMD_REJECTED) != 0u,
          "refused while enabled");
    proto_command_t off = {0, {0, 0}};
    wd_command(&s, 10100, 2, &off);
    CHECK(wd_sim_reset(&s) && (s.status & PROTO_ST_CMD_REJECTED) == 0u, "taken while disabled");

    begin_case("duty extremes");
    wd_init(&s, false);
    proto_command_t edge = {PROTO_FLAG_ENABLE | PROTO_FLAG_CLEAR_FAULTS, {-10000, 10000}};
    wd_command(&s, 0, 3, &edge);
    int16_t duty[2];
    wd_duty_out(&s, duty);
    CHECK(duty[0] == -10000 && duty[1] == 10000, "full scale accepted");
    proto_command_t over = {PROTO_FLAG_ENABLE, {-10001, 0}};
    wd_command(&s, 1, 4, &over);
    wd_duty_out(&s, duty);
    CHECK(duty[0] == -10000 && s.last_cmd_seq == 3 && (s.status & PROTO_ST_CMD_REJECTED),
          "-10001 rejected, nothing changed");
    proto_command_t extreme = {PROTO_FLAG_ENABLE, {INT16_MIN, INT16_MAX}};
    wd_command(&s, 2, 5, &extreme);
    CHECK(s.last_cmd_seq == 3, "int16 extremes rejected");
}

int main(void)
{
    for (size_t i = 0; i < VEC_COUNT(VEC_WATCHDOG); i++) {
        begin_case(VEC_WATCHDOG[i].name);
        run(&VEC_WATCHDOG[i], false);
        run(&VEC_WATCHDOG[i], true);
    }
    test_decisions();
    return finish("test_watchdog");
}
